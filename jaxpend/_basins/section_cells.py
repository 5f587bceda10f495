"""`SectionCells`: a coarse grid over the stroboscopic section, and cell sets as bitsets.

A non-periodic attractor (chaotic, quasi-periodic, or periodic with a period longer
than the longest one detected) is identified by where its stroboscopic samples lie:
the set of cells of a coarse grid that they visit, in the spirit of Attractors.jl's
recurrences (Datseris & Wagemakers 2022). Each component of the state is cut into
`counts[c]` equal intervals: an angle over the whole circle [-pi, pi), any other
component over [lower[c], upper[c]], where a sample outside falls in the edge cell (it
is not "lost": a long excursion off the box is divergence only past the horizon,
`AttractorSettings.horizon`). Cells are numbered in C order, the last component
fastest.

A member's cell set is a bitset of `words` uint32 words (bit `cell % 32` of word
`cell // 32`), held batch-last on the device, (words, batch); the host reads it back as
sorted cell ids. Setting or testing a bit is written as a one-hot select over the
words rather than a scatter, so that every operation is elementwise over the batch:
members stay independent and a batch sharded over devices needs no communication.
"""

import dataclasses
import itertools
import math

import numpy as np

from .._core.errors import InputError

__all__ = [
    "SectionCells",
    "default_counts",
    "cell_index",
    "set_bit",
    "has_bit",
    "cells_of_bits",
    "bits_of_cells",
    "dilate",
]

# Cells of the default grid, over all components together: 32 x 32 for a 2-D state,
# 10 x 10 x 10 for a 3-D one. A member carries two bitsets of this size (the cells seen
# and the cells of its attractor). Finer grids separate closer chaotic attractors but
# take longer to pass the recurrence test (100 consecutive samples in visited cells).
# Measured for 8 members on the pendulum's chaotic attractor at A = 1.5 (paper's
# values, v over [-4, 4]): 250-460 periods at 16 x 16 cells, 420-910 at 32 x 32,
# 930-1500 at 64 x 64; on the double-well Duffing's at gamma = 0.29 (the default box)
# the first of 256 members took 670 periods at 32 x 32 and 1400 at 64 x 64.
DEFAULT_TOTAL_CELLS = 1024
# The most cells any grid may have: bitsets of 2^16 cells are 8 KiB per set and member.
MAX_TOTAL_CELLS = 2**16


def default_counts(n: int) -> tuple[int, ...]:
    """Cells per component of the default grid: floor(1024^(1/n)) each (32 for n = 2)."""
    per_axis = max(2, int(math.floor(DEFAULT_TOTAL_CELLS ** (1.0 / n) + 1e-9)))
    return (per_axis,) * n


@dataclasses.dataclass(frozen=True)
class SectionCells:
    """A coarse grid over the section (module docstring).

    - `counts`: cells per component (n integers >= 1).
    - `angles`: the components that are angles (their interval is [-pi, pi)).
    - `lower`, `upper`: each component's interval (n floats; an angle's are ignored).

    Frozen and hashable: the counts and angles are static in a compiled step, the
    bounds are passed in as numbers (`bounds`), so another box costs no compile.

    **Raises:** `InputError` for counts < 1, more than 2^16 cells, or a bound that is
    not finite or an interval of zero width.
    """

    counts: tuple[int, ...]
    angles: tuple[int, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]

    def __post_init__(self):
        n = len(self.counts)
        if len(self.lower) != n or len(self.upper) != n:
            raise InputError(f"the cell box needs {n} lower and upper bounds")
        for c, count in enumerate(self.counts):
            if isinstance(count, bool) or int(count) != count or count < 1:
                raise InputError(f"cells must be integers >= 1, got {self.counts!r}")
        if math.prod(self.counts) > MAX_TOTAL_CELLS:
            raise InputError(
                f"cells = {self.counts} makes {math.prod(self.counts)} cells; at most "
                f"{MAX_TOTAL_CELLS} are allowed"
            )
        for c in range(n):
            if c in self.angles:
                continue
            lo, hi = float(self.lower[c]), float(self.upper[c])
            if not (math.isfinite(lo) and math.isfinite(hi) and hi > lo):
                raise InputError(
                    f"the cell box of component {c} must be finite with upper > lower, "
                    f"got ({lo}, {hi})"
                )
        object.__setattr__(self, "counts", tuple(int(c) for c in self.counts))
        object.__setattr__(self, "lower", tuple(float(x) for x in self.lower))
        object.__setattr__(self, "upper", tuple(float(x) for x in self.upper))

    @property
    def total(self) -> int:
        return math.prod(self.counts)

    @property
    def words(self) -> int:
        """uint32 words of one bitset."""
        return -(-self.total // 32)

    def bounds(self) -> tuple[np.ndarray, np.ndarray]:
        """(lower, upper) as arrays, angles' set to [-pi, pi)."""
        lower, upper = np.asarray(self.lower, float), np.asarray(self.upper, float)
        for c in self.angles:
            lower[c], upper[c] = -np.pi, np.pi
        return lower, upper

    def index(self, y, lower, upper):
        """The cell of each member's state, `y` (n, batch) -> (batch,) int32 (JAX);
        `lower`, `upper` as `bounds()` gives them, in y's dtype."""
        return cell_index(y, self.counts, lower, upper)

    def index_np(self, points: np.ndarray) -> np.ndarray:
        """The cells of points (m, n) on the host -> (m,) int64 (the same arithmetic)."""
        lower, upper = self.bounds()
        points = np.asarray(points, float).reshape(-1, len(self.counts))
        cell = np.zeros(points.shape[0], np.int64)
        for c, count in enumerate(self.counts):
            width = (upper[c] - lower[c]) / count
            x = np.where(np.isfinite(points[:, c]), points[:, c], lower[c])
            i = np.clip(np.floor((x - lower[c]) / width), 0, count - 1).astype(np.int64)
            cell = cell * count + i
        return cell


def cell_index(y, counts, lower, upper):
    """The cell of each member's state on a grid of `counts` cells per component over
    [lower, upper] (angles: [-pi, pi)), `y` (n, batch) -> (batch,) int32 (JAX)."""
    import jax.numpy as jnp

    cell = jnp.zeros(y.shape[1:], jnp.int32)
    for c, count in enumerate(counts):
        width = (upper[c] - lower[c]) / count
        # A non-finite state lands in cell 0; the member is reported as diverged.
        x = jnp.where(jnp.isfinite(y[c]), y[c], lower[c])
        i = jnp.clip(jnp.floor((x - lower[c]) / width), 0, count - 1).astype(jnp.int32)
        cell = cell * count + i
    return cell


def set_bit(bits, cell, where):
    """`bits` (words, batch) uint32 with bit `cell` (batch,) set where `where` (JAX)."""
    import jax.numpy as jnp

    select, mask = _select(bits, cell)
    return jnp.where(select & where[None, :], bits | mask[None, :], bits)


def has_bit(bits, cell):
    """Whether bit `cell` (batch,) of `bits` (words, batch) is set, (batch,) bool (JAX)."""
    import jax.numpy as jnp

    select, mask = _select(bits, cell)
    return jnp.any(select & ((bits & mask[None, :]) != 0), axis=0)


def _select(bits, cell):
    import jax.numpy as jnp

    words = bits.shape[0]
    word = cell // 32
    mask = jnp.left_shift(jnp.uint32(1), (cell % 32).astype(jnp.uint32))
    select = jnp.arange(words, dtype=jnp.int32)[:, None] == word[None, :]
    return select, mask


def cells_of_bits(words: np.ndarray) -> np.ndarray:
    """The sorted cell ids of one bitset, (words,) uint32 -> (m,) int64."""
    words = np.ascontiguousarray(words, np.uint32).reshape(-1)
    bits = np.unpackbits(words.view(np.uint8), bitorder="little")
    return np.flatnonzero(bits).astype(np.int64)


def bits_of_cells(cells, words: int) -> np.ndarray:
    """The bitset (words,) uint32 of cell ids."""
    bits = np.zeros(words * 32, np.uint8)
    bits[np.asarray(cells, np.int64)] = 1
    return np.packbits(bits, bitorder="little").view(np.uint32)


def dilate(cells, grid: SectionCells) -> np.ndarray:
    """The cells and their neighbours (every cell within one step along each axis,
    diagonals included; an angle's axis wraps around), sorted."""
    cells = np.asarray(cells, np.int64)
    if cells.size == 0:
        return cells
    counts = grid.counts
    index = np.stack(np.unravel_index(cells, counts), axis=-1)  # (m, n)
    out = []
    for shift in itertools.product((-1, 0, 1), repeat=len(counts)):
        moved = index + np.asarray(shift)
        keep = np.ones(len(moved), bool)
        for c, count in enumerate(counts):
            if c in grid.angles:
                moved[:, c] %= count
            else:
                keep &= (moved[:, c] >= 0) & (moved[:, c] < count)
        out.append(np.ravel_multi_index(tuple(moved[keep].T), counts))
    return np.unique(np.concatenate(out))
