"""Requests from the page, parsed and checked before any work.

A request is a URL query (`/api/orbit?model=pendulum&x=A&xmin=1.3&...`); the same query
in the page's own URL reproduces the view. Every value is parsed here into a number or a
name from a fixed list, so nothing a request sends reaches the server as a path or as
code. Bad input raises `ValueError` with a message that names the argument, the value
given and what is allowed, worded as the library words its own (the server answers it
with HTTP 400 and the page shows it).
"""

import dataclasses
import math
from typing import ClassVar
from urllib.parse import parse_qsl

import numpy as np

from .._core.errors import InputError
from . import _engine

__all__ = ["OrbitRequest", "MapRequest", "PointRequest", "parse_query", "parse", "request_key"]

# The first window of each model's views: (axis, lo, hi) for the orbit diagram, and
# (x, lo, hi, y, lo, hi) for the map, around each model's literature values; the
# transient where 300 drive periods are too few.
DEFAULT_VIEWS = {
    "pendulum": {"orbit": ("A", 1.3, 1.5), "map": ("omega", 0.5, 0.8, "A", 1.0, 1.5)},
    "duffing": {"orbit": ("gamma", 0.2, 0.65), "map": ("omega", 0.8, 1.6, "gamma", 0.2, 0.65)},
    "vanderpol": {"orbit": ("A", 0.5, 5.0), "map": ("omega", 0.5, 2.0, "A", 0.5, 5.0)},
    # Oscillations decay as exp(-beta t / 2), over 20 s = 2000 drive periods of 0.01 s.
    "parametric": {
        "orbit": ("a", 0.005, 0.04),
        "map": ("omega", 314.0, 942.0, "a", 0.0, 0.04),
        "transient": 3000,
    },
}

# Rows of the orbit diagram's density image: display only, so bounded here.
MAX_BINS = 2000
DEFAULT_BINS = 300


def parse_query(query: str) -> dict:
    """`a=1&b=2` as a dict; a malformed query or a repeated name is a ValueError."""
    try:
        pairs = parse_qsl(
            query,
            keep_blank_values=True,
            strict_parsing=bool(query),
            errors="strict",
            max_num_fields=200,
        )
    except (ValueError, UnicodeDecodeError) as error:
        raise InputError(f"malformed query string {query[:80]!r}: {error}") from None
    out = {}
    for key, value in pairs:
        if key in out:
            raise InputError(f"parameter {key!r} given twice")
        out[key] = value
    return out


def _number(query: dict, name: str, default=None) -> float:
    text = query.pop(name, None)
    if text is None or text == "":
        if default is None:
            raise InputError(f"{name} is required (a number)")
        return float(default)
    try:
        value = float(text)
    except ValueError:
        raise InputError(f"{name} must be a number, got {text[:40]!r}") from None
    if not math.isfinite(value):
        raise InputError(f"{name} must be finite, got {value!r}")
    return value


def _integer(query: dict, name: str, default: int, minimum: int) -> int:
    text = query.pop(name, None)
    if text is None or text == "":
        return default
    try:
        value = int(text)
    except ValueError:
        raise InputError(f"{name} must be an integer >= {minimum}, got {text[:40]!r}") from None
    if value < minimum:
        raise InputError(f"{name} must be an integer >= {minimum}, got {value!r}")
    return value


def _flag(query: dict, name: str, default: bool) -> bool:
    text = query.pop(name, None)
    if text is None or text == "":
        return default
    if text not in ("0", "1"):
        raise InputError(f"{name} must be 0 or 1, got {text[:40]!r}")
    return text == "1"


def _choice(query: dict, name: str, allowed, default=None) -> str:
    text = query.pop(name, None)
    if text is None or text == "":
        if default is None:
            raise InputError(f"{name} is required; allowed: {', '.join(allowed)}")
        return default
    if text not in allowed:
        raise InputError(f"unknown {name} {text[:40]!r}; allowed: {', '.join(allowed)}")
    return text


def _model(query: dict) -> tuple[str, dict]:
    models = _engine.catalog()
    name = query.pop("model", None) or next(iter(models))
    if name not in models:
        raise InputError(f"unknown model {name[:40]!r}; allowed: {', '.join(models)}")
    return name, models[name]


def _names(entry: dict) -> list:
    return [*entry["parameters"], *entry["initial_state"]]


def _window(query, entry, axis_key, default_axis):
    names = _names(entry)
    axis = _choice(query, axis_key, names, default_axis)
    lo = _number(query, f"{axis_key}min")
    hi = _number(query, f"{axis_key}max")
    if not lo < hi:
        raise InputError(f"{axis_key}min must be < {axis_key}max, got {lo!r} and {hi!r}")
    n = _integer(query, f"n{axis_key}", 0, 2)
    if n == 0:
        raise InputError(f"n{axis_key} is required (an integer >= 2)")
    return axis, lo, hi, n


def _fixed(query: dict, entry: dict, model_name: str, axes: tuple) -> dict:
    """Every remaining name is a fixed field or initial state of the model."""
    names = _names(entry)
    values = {}
    for key in list(query):
        if key not in names:
            raise InputError(
                f"unknown parameter {key[:40]!r} for model {model_name!r}; "
                f"allowed: {', '.join(names)}"
            )
        if key in axes:
            raise InputError(f"[{key!r}] given both as an axis and as a fixed value")
        values[key] = _number(query, key)
    defaults = {**entry["parameters"], **entry["initial_state"]}
    return {k: values.get(k, v) for k, v in defaults.items() if k not in axes}


def _checked(model_name: str, fixed: dict, windows: dict) -> None:
    """The model's own checks on the fixed values and on each window's two ends."""
    _engine.check_values(model_name, {**fixed, **{k: list(v) for k, v in windows.items()}})


def _sweep_options(query):
    return dict(
        transient=_integer(query, "transient", 300, 0),
        samples=_integer(query, "samples", 200, 2),
    )


def request_key(kind: str, request) -> tuple:
    """What a request's result is cached under: its kind and every field, a dict as
    its sorted items (two requests with equal keys ask for the same computation)."""
    values = (getattr(request, field.name) for field in dataclasses.fields(request))
    return (kind, *(tuple(sorted(v.items())) if isinstance(v, dict) else v for v in values))


@dataclasses.dataclass(frozen=True)
class CachedRequest:
    """A request whose result is cached under `key()`: its `kind` and every field."""

    kind: ClassVar[str]

    def key(self) -> tuple:
        return request_key(self.kind, self)


@dataclasses.dataclass(frozen=True)
class LineRequest(CachedRequest):
    """A view along one name of `model`: `axis` at `n` values in [lo, hi]. The orbit
    diagram and the basin fractions are ones."""

    model: str
    axis: str
    lo: float
    hi: float
    n: int

    def values(self) -> np.ndarray:
        return np.linspace(self.lo, self.hi, self.n)

    def axes(self) -> dict:
        """{axis: values}, as the library's drivers take a swept name."""
        return {self.axis: self.values()}


@dataclasses.dataclass(frozen=True)
class OrbitRequest(LineRequest):
    """An orbit diagram: `component`'s samples against `axis` in [lo, hi] at n values."""

    kind: ClassVar[str] = "orbit"

    component: str
    fixed: dict
    transient: int
    samples: int
    lyapunov: bool
    bins: int
    ylo: float | None
    yhi: float | None


@dataclasses.dataclass(frozen=True)
class GridRequest(CachedRequest):
    """A view over a grid of two names: `axis_y` (rows, `ny` values in [y_lo, y_hi])
    against `axis_x` (columns, `nx` in [x_lo, x_hi]); `fixed` every other field and
    initial-state value. The two-parameter map and the basins view are ones."""

    model: str
    axis_x: str
    x_lo: float
    x_hi: float
    nx: int
    axis_y: str
    y_lo: float
    y_hi: float
    ny: int
    fixed: dict

    @property
    def members(self) -> int:
        return self.nx * self.ny

    def xs(self) -> np.ndarray:
        return np.linspace(self.x_lo, self.x_hi, self.nx)

    def ys(self) -> np.ndarray:
        return np.linspace(self.y_lo, self.y_hi, self.ny)

    def axes(self) -> dict:
        """{axis_x: xs, axis_y: ys}, in that order: the library's grid axes by name."""
        return {self.axis_x: self.xs(), self.axis_y: self.ys()}


@dataclasses.dataclass(frozen=True)
class MapRequest(GridRequest):
    """A two-parameter map: `axis_y` (rows) against `axis_x` (columns)."""

    kind: ClassVar[str] = "map"

    transient: int
    samples: int
    lyapunov: bool


@dataclasses.dataclass(frozen=True)
class PointRequest:
    """One point: every field and initial-state value of the model."""

    model: str
    values: dict
    transient: int
    samples: int


def parse(kind: str, query: str):
    """The request of `kind` ("orbit", "map" or "point") from a URL query string.

    **Raises:** `ValueError` for a malformed query, an unknown model or name, a value
    that is not a number or not finite, an empty window, or a bad resolution.
    """
    q = parse_query(query)
    q.pop("view", None)  # the page's own URL names its view; the API path already does
    q.pop("observable", None)  # which map panel the page shows; computed either way
    model_name, entry = _model(q)
    options = _sweep_options(q)
    axes_names = _names(entry)
    if kind == "orbit":
        axis, lo, hi, n = _window(q, entry, "x", axes_names[0])
        component = _choice(q, "component", entry["state_names"], entry["state_names"][0])
        lyapunov = _flag(q, "lyapunov", True)
        bins = _integer(q, "bins", DEFAULT_BINS, 2)
        if bins > MAX_BINS:
            raise InputError(f"bins must be an integer in 2..{MAX_BINS}, got {bins!r}")
        ylo = _number(q, "ymin", float("nan")) if q.get("ymin") else None
        yhi = _number(q, "ymax", float("nan")) if q.get("ymax") else None
        q.pop("ymin", None), q.pop("ymax", None)
        if (ylo is None) != (yhi is None):
            raise InputError("ymin and ymax must be given together")
        if ylo is not None and not ylo < yhi:
            raise InputError(f"ymin must be < ymax, got {ylo!r} and {yhi!r}")
        fixed = _fixed(q, entry, model_name, (axis,))
        _checked(model_name, fixed, {axis: (lo, hi)})
        return OrbitRequest(
            model_name,
            axis,
            lo,
            hi,
            n,
            component,
            fixed,
            lyapunov=lyapunov,
            bins=bins,
            ylo=ylo,
            yhi=yhi,
            **options,
        )
    if kind == "map":
        axis_x, x_lo, x_hi, nx = _window(
            q, entry, "x", axes_names[-1 if len(axes_names) < 2 else 1]
        )
        axis_y, y_lo, y_hi, ny = _window(q, entry, "y", axes_names[0])
        if axis_x == axis_y:
            raise InputError(f"x and y must be two different parameters, got {axis_x!r} twice")
        lyapunov = _flag(q, "lyapunov", False)
        fixed = _fixed(q, entry, model_name, (axis_x, axis_y))
        _checked(model_name, fixed, {axis_x: (x_lo, x_hi), axis_y: (y_lo, y_hi)})
        return MapRequest(
            model_name,
            axis_x,
            x_lo,
            x_hi,
            nx,
            axis_y,
            y_lo,
            y_hi,
            ny,
            fixed,
            lyapunov=lyapunov,
            **options,
        )
    if kind == "point":
        for key in (
            "x",
            "xmin",
            "xmax",
            "nx",
            "y",
            "ymin",
            "ymax",
            "ny",
            "component",
            "lyapunov",
            "bins",
        ):
            q.pop(key, None)  # the view's window travels with a click; the point ignores it
        values = _fixed(q, entry, model_name, ())
        _checked(model_name, values, {})
        return PointRequest(model_name, values, **options)
    raise InputError(f"unknown request {kind!r}; allowed: orbit, map, point")
