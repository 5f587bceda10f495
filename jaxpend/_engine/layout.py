"""Chunk layouts: which members of the flattened grid each chunk of a sweep holds.

A sweep kept in memory cuts the C-ordered grid into runs of `chunk` members
(`UniformLayout`). A sweep streamed into a Zarr store needs more: each chunk must be
exactly one Zarr chunk of every output, so that two chunks (two workers) never write
into one Zarr chunk. `AlignedLayout` takes blocks of `block` consecutive values of one
axis (`axis`), with every axis after it whole and every axis before it one value: the
Zarr chunk shape `(1, ..., 1, block, n_(axis+1), ..., n_last, *trailing)`. The last
block of each row may be shorter; every chunk is padded to the same computed size
(`size`, a multiple of 8 x the device count, by repeating its last member), so one
program serves them all, and a member's bits do not depend on its chunk
(docs/explorer.md, "Same results everywhere").
"""

import dataclasses
import math

import numpy as np

__all__ = ["UniformLayout", "AlignedLayout", "aligned_layout", "round_up"]


def round_up(members: int, quantum: int) -> int:
    return -(-int(members) // quantum) * quantum


@dataclasses.dataclass(frozen=True)
class UniformLayout:
    """Chunks of `chunk` consecutive members (the last one shorter)."""

    n_points: int
    chunk: int

    @property
    def n_chunks(self) -> int:
        return -(-self.n_points // self.chunk)

    @property
    def members(self) -> int:
        """The most members a chunk holds."""
        return self.chunk

    def bounds(self, index: int) -> tuple[int, int]:
        start = index * self.chunk
        return start, min(self.n_points, start + self.chunk)


@dataclasses.dataclass(frozen=True)
class AlignedLayout:
    """Chunks that are Zarr chunks of a grid of `shape` (module docstring)."""

    shape: tuple[int, ...]
    axis: int
    block: int

    @property
    def _row(self) -> int:
        """Members per value of `axis` (every later axis whole)."""
        return math.prod(self.shape[self.axis + 1 :])

    @property
    def _per_row(self) -> int:
        """Blocks along `axis`."""
        return -(-self.shape[self.axis] // self.block) if self.shape else 1

    @property
    def n_chunks(self) -> int:
        return math.prod(self.shape[: self.axis]) * self._per_row if self.shape else 1

    @property
    def members(self) -> int:
        return self.block * self._row if self.shape else 1

    def bounds(self, index: int) -> tuple[int, int]:
        if not self.shape:
            return 0, 1
        prefix, k = divmod(index, self._per_row)
        n = self.shape[self.axis]
        base = prefix * n * self._row
        return base + k * self.block * self._row, base + min(n, (k + 1) * self.block) * self._row

    def region(self, index: int) -> tuple:
        """Chunk `index` as an index of the grid-shaped arrays (a Zarr chunk)."""
        if not self.shape:
            return ()
        prefix, k = divmod(index, self._per_row)
        before = np.unravel_index(prefix, self.shape[: self.axis]) if self.axis else ()
        n = self.shape[self.axis]
        block = slice(k * self.block, min(n, (k + 1) * self.block))
        return (*(slice(int(i), int(i) + 1) for i in before), block)

    def zarr_chunks(self, trailing: tuple[int, ...]) -> tuple[int, ...]:
        """The Zarr chunk shape of an output with these trailing axes."""
        lead = (1,) * self.axis + (self.block,) + tuple(self.shape[self.axis + 1 :])
        return (lead if self.shape else ()) + tuple(max(1, t) for t in trailing)

    def describe(self) -> dict:
        return {"axis": self.axis, "block": self.block}


def aligned_layout(shape: tuple[int, ...], target: int) -> AlignedLayout:
    """The `AlignedLayout` of chunks of at most about `target` members (at least one
    value of the last axis): whole axes from the last one back while they fit, then
    blocks of the next axis of nearly equal length."""
    shape = tuple(int(n) for n in shape)
    if not shape:
        return AlignedLayout(shape, 0, 1)
    row = 1
    for axis in range(len(shape) - 1, -1, -1):
        n = shape[axis]
        if axis == 0 or row * n > target:
            most = max(1, min(n, target // row))
            blocks = -(-n // most)
            return AlignedLayout(shape, axis, -(-n // blocks))
        row *= n
    raise AssertionError("unreachable")
