"""The explorer's attractor views: requests, limits and answers (docs/explore.md).

- **basins**: a grid of the initial-state plane, `x` and `y` two initial-state names
  (`theta0`, `v0`), each point coloured by the attractor it reaches
  (`jaxpend.find_attractors` on the grid). A zoom is the same request on a sub-box.
- **fractions**: the attractors' basin fractions over one model parameter `x` in
  [xmin, xmax] at `nx` values, from `samples` random initial states in a box given per
  component (`theta0min=-3.14&theta0max=3.14&v0min=-3&v0max=3`), the same states at
  every value (`jaxpend.global_continuation`, ids matched across values).

Both are parsed here in `_requests.py`'s way: every value is checked before any work,
and bad input raises `InputError` (a `ValueError`, answered with HTTP 400) naming the
field, the value given and what is allowed. Sizes are bounded (`MAX_GRID`,
`MAX_VALUES`, `MAX_SAMPLES`, `MAX_MEMBERS`): a request that would keep an interactive
view busy for minutes is refused, not run. Each runs as one library call (the
search's work queue cannot be cut into chunks without changing its labels), so it is
superseded only before it starts or once it ends.
"""

import dataclasses
import math
from typing import ClassVar

import numpy as np

from .._core.errors import InputError
from . import _engine
from ._requests import (
    GridRequest,
    LineRequest,
    _checked,
    _choice,
    _fixed,
    _integer,
    _model,
    _number,
    parse_query,
)

__all__ = [
    "BasinsRequest",
    "FractionsRequest",
    "parse_attractors",
    "basins",
    "fractions",
    "basins_json",
    "fractions_json",
    "DEFAULT_ATTRACTOR_VIEWS",
    "LIMITS",
]

# Interactive bounds. A grid of 256 x 256 (65536 members) of the paper's pendulum takes
# ~30 s on the 2-core development machine (benchmarks/results/attractors_basins.md);
# a continuation costs what its members need, values x samples of them.
MAX_GRID = 256
MAX_VALUES = 100
MAX_SAMPLES = 10000
MAX_MEMBERS = MAX_GRID * MAX_GRID
# A member still running after this many drive periods is unsettled (the library's
# default, and its cost bound per member).
MAX_PERIODS = 2000
# Section points sent per attractor (the legend's and the hover's; the library keeps more).
POINTS_SHOWN = 16

LIMITS = {
    "grid": MAX_GRID,
    "values": MAX_VALUES,
    "samples": MAX_SAMPLES,
    "members": MAX_MEMBERS,
    "max_periods": MAX_PERIODS,
}

# The first window of each model's attractor views (fixed fields beside the model's
# defaults): the paper's pendulum at A = 1.35 (two period-1 rotations), pybasin's
# five-attractor Duffing oscillator, and the double-well Duffing's tipping
# (Attractors.jl's test system), docs/attractors.md.
DEFAULT_ATTRACTOR_VIEWS = {
    "pendulum": {
        "basins": {"fixed": {"A": 1.35}, "box": {"theta0": (-3.14159, 3.14159), "v0": (-3, 3)}},
        "fractions": {
            "axis": ("A", 1.3, 1.45),
            "box": {"theta0": (-3.14159, 3.14159), "v0": (-3, 3)},
            "threshold": 0.3,
        },
    },
    "duffing": {
        "basins": {
            "fixed": {"delta": 0.08, "alpha": 0.0, "beta": 1.0, "gamma": 0.2, "omega": 1.0},
            "box": {"x0": (-1, 1), "v0": (-0.5, 1)},
        },
        "fractions": {
            "fixed": {"delta": 0.15, "alpha": -1.0, "beta": 1.0, "omega": 1.0},
            "axis": ("gamma", 0.1, 0.4),
            "box": {"x0": (-2.2, 2.2), "v0": (-2.2, 2.2)},
            "threshold": 0.3,
        },
    },
}


@dataclasses.dataclass(frozen=True)
class BasinsRequest(GridRequest):
    """Basins by attractor: `axis_y` (rows) against `axis_x` (columns), both
    initial-state names; `fixed` every other field and initial-state value."""

    kind: ClassVar[str] = "basins"

    max_periods: int


@dataclasses.dataclass(frozen=True)
class FractionsRequest(LineRequest):
    """Basin fractions over parameter `axis` in [lo, hi] at n values, from `samples`
    random initial states (`seed`) uniform in `box` {initial-state name: (lo, hi)}."""

    kind: ClassVar[str] = "fractions"

    box: dict
    samples: int
    seed: int
    threshold: float
    fixed: dict
    max_periods: int

    @property
    def members(self) -> int:
        return self.n * self.samples


def _range(query: dict, name: str, lo_key: str, hi_key: str) -> tuple[float, float]:
    lo, hi = _number(query, lo_key), _number(query, hi_key)
    if not lo < hi:
        raise InputError(
            f"{lo_key} must be < {hi_key} (an empty {name} range), got {lo!r} and {hi!r}"
        )
    return lo, hi


def _count(query: dict, key: str, maximum: int, what: str) -> int:
    text = query.get(key)
    if text is None or text == "":
        raise InputError(f"{key} is required (an integer in 2..{maximum})")
    n = _integer(query, key, 0, 2)
    if n > maximum:
        raise InputError(f"{key} must be an integer in 2..{maximum} ({what}), got {n}")
    return n


def _max_periods(query: dict) -> int:
    value = _integer(query, "max_periods", MAX_PERIODS, 1)
    if value > MAX_PERIODS:
        raise InputError(f"max_periods must be an integer in 1..{MAX_PERIODS}, got {value}")
    return value


def _threshold(query: dict) -> float:
    text = query.pop("threshold", None)
    if text is None or text == "" or text == "inf":
        return math.inf
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"threshold must be a number > 0 or inf, got {text[:40]!r}") from None
    if not (value > 0 and not math.isnan(value)):
        raise InputError(f"threshold must be a number > 0 or inf, got {value!r}")
    return value


def _basins(q: dict, model_name: str, entry: dict) -> BasinsRequest:
    states = list(entry["initial_state"])
    axis_x = _choice(q, "x", states, states[0])
    axis_y = _choice(q, "y", states, states[1 if len(states) > 1 else 0])
    if axis_x == axis_y:
        raise InputError(f"x and y must be two different initial-state names, got {axis_x!r} twice")
    x_lo, x_hi = _range(q, axis_x, "xmin", "xmax")
    y_lo, y_hi = _range(q, axis_y, "ymin", "ymax")
    nx = _count(q, "nx", MAX_GRID, f"the basins view's grid is at most {MAX_GRID} x {MAX_GRID}")
    ny = _count(q, "ny", MAX_GRID, f"the basins view's grid is at most {MAX_GRID} x {MAX_GRID}")
    max_periods = _max_periods(q)
    fixed = _fixed(q, entry, model_name, (axis_x, axis_y))
    _checked(model_name, fixed, {})
    return BasinsRequest(
        model_name, axis_x, x_lo, x_hi, nx, axis_y, y_lo, y_hi, ny, fixed, max_periods
    )


def _fractions(q: dict, model_name: str, entry: dict) -> FractionsRequest:
    parameters = list(entry["parameters"])
    axis = _choice(q, "x", parameters, parameters[0])
    lo, hi = _range(q, axis, "xmin", "xmax")
    n = _count(q, "nx", MAX_VALUES, "parameter values of the fractions view")
    box = {}
    for name in entry["initial_state"]:
        given = [key for key in (f"{name}min", f"{name}max") if q.get(key, "") != ""]
        if len(given) == 1:
            raise InputError(f"{name}min and {name}max must be given together")
        if given:
            box[name] = _range(q, name, f"{name}min", f"{name}max")
        q.pop(f"{name}min", None), q.pop(f"{name}max", None)
    if not box:
        names = ", ".join(f"{s}min/{s}max" for s in entry["initial_state"])
        raise InputError(f"the random initial states need a box: give {names}")
    if q.get("samples", "") == "":
        raise InputError(f"samples is required (an integer in 1..{MAX_SAMPLES})")
    samples = _integer(q, "samples", 0, 1)
    if samples > MAX_SAMPLES:
        raise InputError(f"samples must be an integer in 1..{MAX_SAMPLES}, got {samples}")
    if n * samples > MAX_MEMBERS:
        raise InputError(
            f"nx x samples must be at most {MAX_MEMBERS} initial states for an interactive "
            f"view, got {n} x {samples} = {n * samples}"
        )
    seed = _integer(q, "seed", 0, 0)
    threshold = _threshold(q)
    max_periods = _max_periods(q)
    fixed = _fixed(q, entry, model_name, (axis, *box))
    _checked(model_name, fixed, {axis: (lo, hi)})
    return FractionsRequest(
        model_name, axis, lo, hi, n, box, samples, seed, threshold, fixed, max_periods
    )


def parse_attractors(kind: str, query: str):
    """The request of `kind` ("basins" or "fractions") from a URL query string.

    **Raises:** `InputError` (a `ValueError`) for a malformed query, an unknown model or
    name, a value that is not a number or not finite, an empty range, a grid, a count
    of values or samples beyond the limits above.
    """
    q = parse_query(query)
    q.pop("view", None)  # the page's own URL names its view; the API path already does
    model_name, entry = _model(q)
    if kind == "basins":
        return _basins(q, model_name, entry)
    if kind == "fractions":
        return _fractions(q, model_name, entry)
    raise InputError(f"unknown request {kind!r}; allowed: basins, fractions")


def basins(request: BasinsRequest):
    """The request's `jaxpend.Attractors` (one library call, through the engine)."""
    return _engine.attractor_basins(
        request.model, request.axes(), request.fixed, max_periods=request.max_periods
    )


def fractions(request: FractionsRequest):
    """The request's `jaxpend.Continuation` (one library call, through the engine)."""
    return _engine.attractor_fractions(
        request.model,
        request.axes(),
        request.box,
        request.fixed,
        samples=request.samples,
        seed=request.seed,
        threshold=request.threshold,
        max_periods=request.max_periods,
    )


def basins_json(request: BasinsRequest, result) -> dict:
    """What the basins view shows: the labels (rows = y), each attractor's summary and
    the unsettled and diverged shares."""
    labels = np.asarray(result.labels)  # (nx, ny): the axes in the order given
    summary = result.summary()
    attractors = [a.summary(max_points=POINTS_SHOWN) for a in result.attractors]
    entry = _engine.catalog()[request.model]
    return {
        "view": "basins",
        "axis_x": request.axis_x,
        "axis_y": request.axis_y,
        "x": np.asarray(result.axes[request.axis_x], float).tolist(),
        "y": np.asarray(result.axes[request.axis_y], float).tolist(),
        "labels": labels.T.tolist(),
        "attractors": [_json_safe(a) for a in attractors],
        "unsettled": summary["unsettled"],
        "unsettled_error": summary["unsettled_error"],
        "diverged": summary["diverged"],
        "diverged_error": summary["diverged_error"],
        "members": summary["members"],
        "warnings": summary["warnings"],
        "state_names": entry["state_names"],
        "angles": entry["angles"],
    }


def fractions_json(request: FractionsRequest, result) -> dict:
    """What the fractions view shows: the matched fractions (values x ids) with their
    errors, each id's kinds and periods, the unsettled and diverged, the events."""
    ids = [int(i) for i in result.attractor_ids]
    periods = np.asarray(result.period, float)
    return {
        "view": "fractions",
        "axis": request.axis,
        "x": np.asarray(result.parameters[request.axis], float).tolist(),
        "attractor_ids": ids,
        "fractions": _engine.finite_or_none(result.fractions),
        "fraction_errors": _engine.finite_or_none(result.fraction_errors),
        "unsettled": _engine.finite_or_none(result.unsettled),
        "diverged": _engine.finite_or_none(result.diverged),
        "period": _engine.finite_or_none(periods),
        "kinds": {str(i): sorted(result.kinds[i]) for i in ids},
        "periods": {
            str(i): sorted({int(p) for p in periods[:, k] if np.isfinite(p)})
            for k, i in enumerate(ids)
        },
        "events": [_json_safe(e) for e in result.events],
        "threshold": None if math.isinf(request.threshold) else request.threshold,
        "samples": request.samples,
    }


def _json_safe(value):
    """numpy scalars and arrays as Python numbers and lists; NaN and infinity as None."""
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple | set):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return _json_safe(value.tolist())
    if isinstance(value, np.integer | bool | np.bool_):
        return value.item() if isinstance(value, np.generic) else value
    if isinstance(value, float | np.floating):
        value = float(value)
        return value if math.isfinite(value) else None
    return value
