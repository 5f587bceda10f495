"""The one place where the explorer calls the library.

Every computation the page asks for goes through these functions, which call the same
public functions as the command line (`jaxpend.bifurcation`, `jaxpend.period_map`,
`jaxpend.stroboscope`, `jaxpend.simulate`, `jaxpend.tangent_lyapunov`,
`jaxpend.find_attractors`, `jaxpend.global_continuation`, and the sweeps' own period
test, the core of `jaxpend.detect_period`). The rest of the explorer sees only numpy
arrays keyed as in the CLI's npz files (and the attractor views the library's
`Attractors` and `Continuation`), so a change of the library's signatures is a change
here alone.
"""

import functools
import math

import numpy as np

import jaxpend
from jaxpend._analysis.periods import DEFAULT_PERIOD_TOL, MAX_PERIOD, detect_period_of_states
from jaxpend._core.memory import check_fits_in_memory, format_bytes
from jaxpend.models import MODELS
from jaxpend.models._base import angles_of, initial_state_names, parameter_names, state_names_of

__all__ = [
    "MODELS",
    "catalog",
    "check_values",
    "check_window_fits",
    "orbit_chunk",
    "map_chunk",
    "point_orbit",
    "attractor_basins",
    "attractor_fractions",
]


@functools.cache
def catalog() -> dict:
    """Every model the CLI knows: its fields with their defaults, its state and angles."""
    out = {}
    for name, cls in MODELS.items():
        model = cls()
        states = state_names_of(model)
        out[name] = {
            "class": cls.__name__,
            "parameters": {p: float(np.asarray(getattr(model, p))) for p in parameter_names(model)},
            "initial_state": {
                s: float(v) for s, v in zip(initial_state_names(model), _initial_state(model))
            },
            "state_names": list(states),
            "angles": [states[i] for i in angles_of(model)],
            "positive": list(getattr(cls, "positive", ())),
            "units": dict(getattr(cls, "units", {})),
        }
    return out


def _initial_state(model) -> tuple[float, ...]:
    return tuple(float(x) for x in model.initial_state)


def check_values(model_name: str, values: dict) -> None:
    """The model's own checks (finite, > 0 where it must be) on `values`, before any
    work: each value is a number or an array of a window's two ends.

    **Raises:** `ValueError` with the model's message, e.g. "g must be > 0, got -1.0".
    """
    cls = MODELS[model_name]
    fields = set(parameter_names(cls()))
    cls(**{k: np.asarray(v, float) for k, v in values.items() if k in fields})


def check_window_fits(points: int, samples: int, n_state: int, *, keep_samples: bool) -> None:
    """The library's memory refusal for a whole window, before any of its chunks runs.

    The explorer runs a window as several library calls of one chunk each (so that a
    newer request can cancel it between chunks); each call checks only its own chunk,
    so the window as a whole is checked here with the library's own test and message.

    **Raises:** `ValueError` with the numbers when the window's result would not fit.
    """
    per_point = 8 * (6 + 2 + n_state) + (8 * samples * n_state if keep_samples else 0)
    needed = points * per_point
    check_fits_in_memory(
        needed,
        f"{points} points x {format_bytes(per_point)} per point",
        advice="use a smaller resolution or fewer samples",
    )


def _split(model_name: str, values: dict) -> tuple[dict, tuple]:
    """Model fields and the initial state (in state order) from one dict of names."""
    cls = MODELS[model_name]
    fields = parameter_names(cls())
    state = initial_state_names(cls())
    return {k: v for k, v in values.items() if k in fields}, tuple(values[s] for s in state)


def orbit_chunk(
    model_name: str,
    axis: str,
    values: np.ndarray,
    fixed: dict,
    *,
    transient: int,
    samples: int,
    lyapunov: bool,
) -> dict:
    """The orbit diagram of one chunk (one library call): the CLI's npz arrays, with
    `lambda_max` and `spectrum` when `lyapunov`."""
    result = jaxpend.bifurcation(
        MODELS[model_name](),
        lyapunov=lyapunov,
        transient=transient,
        samples=samples,
        chunk_size=len(values),
        quiet=True,
        **{axis: values},
        **fixed,
    )
    return dict(result.arrays())


def map_chunk(
    model_name: str,
    axis_y: str,
    values_y: np.ndarray,
    axis_x: str,
    values_x: np.ndarray,
    fixed: dict,
    *,
    transient: int,
    samples: int,
    lyapunov: bool,
) -> dict:
    """The two-parameter map of one chunk of rows: arrays of shape (rows, columns)."""
    result = jaxpend.period_map(
        MODELS[model_name](),
        lyapunov=lyapunov,
        transient=transient,
        samples=samples,
        chunk_size=len(values_y) * len(values_x),
        quiet=True,
        **{axis_y: values_y, axis_x: values_x},
        **fixed,
    )
    return dict(result.arrays())


def point_orbit(
    model_name: str,
    values: dict,
    *,
    transient: int,
    samples: int,
    portrait_periods: int = 20,
    points_per_period: int = 100,
) -> dict:
    """What happens at one point: section, portrait, time series, spectrum and period.

    **Arguments:** `values`: every field and initial-state name of the model (numbers);
    `transient`, `samples`: as in the sweeps, so the point's period and lambda_1 are the
    ones the map shows there.

    **Returns:** a dict of numpy arrays: `section` (n_state, samples), angles wrapped,
    after `transient` periods; `ts` and `ys` (n_state, portrait_periods *
    points_per_period) from the first section point on; `period` (0 = none),
    `spectrum` (n_state,), descending.
    """
    fields, y0 = _split(model_name, values)
    model = MODELS[model_name](**fields)
    angles = angles_of(model)
    section = jaxpend.stroboscope(model, y0, transient=transient, samples=samples)
    states = np.moveaxis(np.asarray(section.ys), -1, 0)  # (n_state, samples)
    # The sweeps' own period test: their tolerance and their cap of samples // 2.
    max_period = max(1, min(MAX_PERIOD, samples // 2))
    period = int(detect_period_of_states(states, DEFAULT_PERIOD_TOL, max_period, angles))
    drive = float(np.asarray(model.drive_period))
    t0 = transient * drive
    t1 = t0 + portrait_periods * drive
    n = portrait_periods * points_per_period
    ts = t0 + (t1 - t0) * np.arange(n + 1) / n
    sim = jaxpend.simulate(model, tuple(float(s[0]) for s in states), t0, t1, ts=ts)
    spectrum = jaxpend.tangent_lyapunov(model, y0, periods=samples, transient=transient)
    return {
        "section": states,
        "ts": np.asarray(sim.ts),
        "ys": np.moveaxis(np.asarray(sim.ys), -1, 0),  # (n_state, n_save)
        "period": period,
        "spectrum": np.asarray(spectrum.exponents).reshape(-1),
        "drive_period": drive,
    }


def attractor_basins(model_name: str, axes: dict, fixed: dict, *, max_periods: int):
    """The attractors reached from the grid `axes` {initial-state name: values} (two, in
    order) of initial states (one library call): a `jaxpend.Attractors`, labels of shape
    (len(first values), len(second values)). `fixed`: every other field and
    initial-state value of the model."""
    fields, states = _fields_and_states(model_name, fixed)
    return jaxpend.find_attractors(
        MODELS[model_name](**fields),
        max_periods=max_periods,
        quiet=True,
        **axes,
        **states,
    )


def attractor_fractions(
    model_name: str,
    axes: dict,
    box: dict,
    fixed: dict,
    *,
    samples: int,
    seed: int,
    threshold: float,
    max_periods: int,
):
    """The attractors' basin fractions over `axes` {parameter: values} (one library
    call), from `samples` random initial states in `box` {initial-state name: (lo, hi)}:
    a `jaxpend.Continuation`."""
    fields, states = _fields_and_states(model_name, fixed)
    return jaxpend.global_continuation(
        MODELS[model_name](**fields),
        samples=samples,
        seed=seed,
        threshold=threshold,
        max_periods=max_periods,
        quiet=True,
        **axes,
        **{name: tuple(bounds) for name, bounds in box.items()},
        **states,
    )


def _fields_and_states(model_name: str, values: dict) -> tuple[dict, dict]:
    """Model fields and initial-state components (by name) from one dict of names."""
    cls = MODELS[model_name]
    fields = set(parameter_names(cls()))
    state = set(initial_state_names(cls()))
    return (
        {k: v for k, v in values.items() if k in fields},
        {k: v for k, v in values.items() if k in state},
    )


def finite_or_none(array) -> list:
    """A nested list for JSON, with None where the value is NaN or infinite."""
    array = np.asarray(array)
    if array.dtype.kind in "iub":
        return array.tolist()
    out = array.astype(float)
    listed = out.tolist()
    if np.all(np.isfinite(out)):
        return listed
    return _replace_nonfinite(listed)


def _replace_nonfinite(value):
    if isinstance(value, list):
        return [_replace_nonfinite(v) for v in value]
    return value if math.isfinite(value) else None
