"""`AttractorSettings`: the settings of `find_attractors` and `global_continuation`,
resolved once (the library's keywords; the CLI's flags with dashes). No JAX here.

Each setting is defined once, with its default, its limits and its help
(`_core.options.option`); `jaxpend attractors` builds its flags from these fields.
"""

import dataclasses
import math
from typing import Any

from .._core.defaults import DEFAULT_STEPS_PER_PERIOD, MAX_PERIOD, PRECISIONS
from .._core.errors import InputError
from .._core.options import check_options, is_number, option

__all__ = ["AttractorSettings"]

# Period tolerance by precision, as the sweeps' (`_engine/settings.py` explains them).
_PERIOD_TOL = {"float64": 1e-6, "float32": 1e-4}


@dataclasses.dataclass(frozen=True)
class AttractorSettings:
    """Every setting of an attractor search (docs/attractors.md, "Finding attractors").

    Integration: `steps_per_period` (32), `precision` ("float64"), `solver` (None:
    Dopri8), as every sweep's. Periodic attractors: `tol` (None: 1e-6 in float64, 1e-4
    in float32), `max_period` (64), `min_repeat` (16), `match_tol` (1e-3). Early stop:
    `segment` (8), `home_tol` (None: 10 x `match_tol`), `consecutive` (3), `max_periods`
    (2000). Non-periodic attractors: `cells` (None: 32 per component of a 2-D state),
    `box` (None: from the first segment), `recurrences` (100), `locate` (128),
    `chaotic_hits` (16), `witnesses` (8). `horizon` (1e6), `batch` (None: 4096 slots
    per CPU device, 65536 per GPU), `lyapunov` (None: for the non-periodic attractors
    only), `lyapunov_periods` (500), `quiet` (True).

    **Raises:** `InputError` naming the setting, the value and what is allowed.
    """

    steps_per_period: int = option(
        DEFAULT_STEPS_PER_PERIOD, "fixed steps per drive period", minimum=1
    )
    precision: str = option("float64", "floating-point precision", metavar="NAME")
    solver: Any = option(None, "a diffrax explicit solver (default Dopri8)", cli=False)
    tol: float | None = option(
        None,
        "period-detection tolerance (default 1e-6 in float64, 1e-4 in float32)",
        metavar="X",
    )
    max_period: int = option(MAX_PERIOD, "longest period detected", minimum=1)
    min_repeat: int = option(
        16, "lag-p comparisons a short period p must pass (at least p)", minimum=1
    )
    match_tol: float = option(
        1e-3, "distance within which two cycle points are one attractor", metavar="X"
    )
    segment: int = option(8, "drive periods between two checks of every member", minimum=1)
    home_tol: float | None = option(
        None,
        "distance to a known cycle that sends a member home (default: 10 x match-tol)",
        metavar="X",
    )
    consecutive: int = option(
        3, "consecutive samples near a known cycle that send a member home", minimum=1
    )
    max_periods: int = option(2000, "drive periods after which a member is unsettled", minimum=1)
    cells: Any = option(
        None,
        "cells per state component of the section grid (default 32 for a 2-D state)",
        metavar="N",
    )
    box: Any = option(
        None,
        "the section grid's box, {component: (lower, upper)} (default: from the first segment)",
        cli=False,
    )
    recurrences: int = option(
        100,
        "consecutive samples in visited cells before a non-periodic attractor is located",
        minimum=1,
    )
    locate: int = option(128, "samples whose cells make a located attractor's set", minimum=1)
    chaotic_hits: int = option(
        16,
        "consecutive samples in a known non-periodic attractor's cells that send a member home",
        minimum=1,
    )
    witnesses: int = option(
        8,
        "members per non-periodic attractor that run on to max-periods to confirm it "
        "(one that leaves it shows a chaotic transient; 0: none)",
        minimum=0,
    )
    horizon: float = option(
        1e6, "a member beyond this (any non-angle component) has diverged", metavar="X"
    )
    batch: int | None = option(
        None,
        "members integrated at once (default 4096 per CPU device, 65536 per GPU)",
        minimum=1,
        affects_results=False,
    )
    lyapunov: bool | None = option(
        None,
        "lambda_1 of every attractor (default: of the non-periodic ones, to name them)",
        cli=False,
    )
    lyapunov_periods: int = option(500, "drive periods of each attractor's lambda_1", minimum=1)
    quiet: bool = option(True, "no progress output", cli=False, affects_results=False)

    def __post_init__(self):
        check_options(self)
        if self.precision not in PRECISIONS:
            raise InputError(
                f"precision must be one of {', '.join(PRECISIONS)}, got {self.precision!r}"
            )
        if self.tol is None:
            object.__setattr__(self, "tol", _PERIOD_TOL[self.precision])
        for name in ("tol", "match_tol", "horizon"):
            _positive(name, getattr(self, name))
        if self.home_tol is None:
            # 10 x match_tol (1e-2): a member that close to a stable cycle for
            # `consecutive` samples is deep in its basin; against home_tol = 1e-4 no
            # label changed on the grids of benchmarks/attractors_home_tol.py, and the
            # weakly damped Duffing's members run 25% fewer periods than at 1e-3.
            object.__setattr__(self, "home_tol", 10.0 * float(self.match_tol))
        _positive("home_tol", self.home_tol)
        for name in ("tol", "match_tol", "home_tol", "horizon"):
            object.__setattr__(self, name, float(getattr(self, name)))
        if self.lyapunov not in (None, True, False):
            raise InputError(f"lyapunov must be True, False or None, got {self.lyapunov!r}")
        if self.recurrences <= self.segment:
            raise InputError(
                f"recurrences must be > segment = {self.segment} (the first segment sets "
                f"the cell box), got {self.recurrences}"
            )
        object.__setattr__(self, "box", _as_box(self.box))
        if self.cells is not None and not is_number(self.cells):
            try:
                object.__setattr__(self, "cells", tuple(self.cells))
            except TypeError:
                raise InputError(
                    f"cells must be an integer >= 1 or one per state component, got {self.cells!r}"
                ) from None

    def counts(self, n: int) -> tuple[int, ...]:
        """Cells per component for an n-component state."""
        from .section_cells import default_counts

        if self.cells is None:
            return default_counts(n)
        cells = (self.cells,) * n if is_number(self.cells) else tuple(self.cells)
        if len(cells) != n or not all(
            not isinstance(c, bool) and is_number(c) and int(c) == c and c >= 1 for c in cells
        ):
            raise InputError(
                f"cells must be an integer >= 1 or {n} of them (one per state component), "
                f"got {self.cells!r}"
            )
        return tuple(int(c) for c in cells)

    def describe(self) -> dict:
        """The settings that determine the results, as plain values."""
        out = {
            field.name: getattr(self, field.name)
            for field in dataclasses.fields(self)
            if field.compare and field.name not in ("solver", "box", "cells")
        }
        out["cells"] = None if self.cells is None else self.cells
        out["box"] = None if self.box is None else {k: list(v) for k, v in self.box}
        out["solver"] = "Dopri8" if self.solver is None else type(self.solver).__name__
        return out


def _as_box(box):
    """The box as a sorted tuple of (component, (lower, upper)), or None."""
    if box is None:
        return None
    items = box.items() if isinstance(box, dict) else box
    try:
        out = []
        for name, bounds in items:
            lower, upper = (float(b) for b in bounds)
            if not (math.isfinite(lower) and math.isfinite(upper) and upper > lower):
                raise ValueError
            out.append((str(name), (lower, upper)))
    except (TypeError, ValueError):
        raise InputError(
            f"box must be {{component: (lower, upper)}} with finite upper > lower, got {box!r}"
        ) from None
    return tuple(sorted(out))


def _positive(name, value) -> None:
    if not (is_number(value) and float(value) > 0 and math.isfinite(float(value))):
        raise InputError(f"{name} must be a finite number > 0, got {value!r}")
