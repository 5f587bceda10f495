"""The initial states and parameter values of an attractor search, from keywords.

Three ways to give the initial states, one per call:

- a **grid**: components of the initial state as arrays (`theta0=np.linspace(-3.14,
  3.14, 400), v0=np.linspace(-3, 3, 400)`), the others numbers; the labels come back
  on the grid's shape, axes in the order given (as `jaxpend.basins`);
- **random samples**: `samples=N` and components as boxes `(lower, upper)` (`x0=(-1,
  1), v0=(-0.5, 1)`), uniform and independent, from `numpy.random.default_rng(seed)`;
  the others numbers;
- **explicit states**: `y0`, an array (N, n).

A component not given takes the model's default initial state. Parameters of the model
are numbers (`find_attractors`) or, for `global_continuation`, one or two of them
arrays (the continuation's axes).
"""

import dataclasses
import operator

import numpy as np

from .._core.errors import InputError
from ..models._base import initial_state_names, parameter_names, state_names_of

__all__ = ["InitialStates", "initial_states", "split_names", "model_with"]


@dataclasses.dataclass(frozen=True)
class InitialStates:
    """`states` (S, n); `kind` "grid", "samples" or "states"; `shape` the grid's shape
    ((S,) otherwise); `axes` {name: values} of a grid; `box` {name: (lower, upper)} of
    random samples; `fixed` {name: value} of the components given as one number."""

    states: np.ndarray
    kind: str
    shape: tuple
    axes: dict
    box: dict
    fixed: dict


def split_names(model, keywords: dict, settings_names) -> tuple[dict, dict, dict]:
    """(settings, initial-state components, parameters) among `keywords`.

    **Raises:** `InputError` for a name that is none of them, listing the allowed ones.
    """
    states = set(initial_state_names(model))
    parameters = set(parameter_names(model))
    settings, state, params = {}, {}, {}
    for name, value in keywords.items():
        if name in settings_names:
            settings[name] = value
        elif name in states:
            state[name] = value
        elif name in parameters:
            params[name] = value
        else:
            allowed = [*parameter_names(model), *initial_state_names(model), *settings_names]
            raise InputError(
                f"unknown keyword {name!r} for {type(model).__name__}; allowed: "
                f"{', '.join(allowed)}"
            )
    return settings, state, params


def _finite(name, values) -> np.ndarray:
    try:
        array = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        raise InputError(
            f"{name} must be a number or an array of numbers, got {values!r}"
        ) from None
    if not np.all(np.isfinite(array)):
        raise InputError(f"{name} must be finite, got {values!r}")
    return array


def initial_states(model, given: dict, *, samples=None, seed=0, y0=None) -> InitialStates:
    """The initial states from the keywords `given` (module docstring).

    **Raises:** `InputError` for `y0` together with components, a `y0` that is not
    (N, n), `samples` < 1, a box that is empty (upper <= lower) or not a pair, random
    samples without any box, or a grid axis of more than one dimension.
    """
    names = initial_state_names(model)
    n = len(names)
    defaults = tuple(getattr(model, "initial_state", ()) or ()) or (0.0,) * n
    if y0 is not None:
        if given:
            raise InputError(
                f"give the initial states either as y0 or as {', '.join(names)}, not both"
            )
        states = _finite("y0", y0)
        if states.ndim == 1:
            states = states[None, :]
        if states.ndim != 2 or states.shape[1] != n or states.shape[0] < 1:
            raise InputError(
                f"y0 must have shape (N, {n}) for the state ({', '.join(state_names_of(model))}), "
                f"got {np.shape(y0)}"
            )
        return InitialStates(states, "states", (states.shape[0],), {}, {}, {})
    if samples is not None:
        return _random(names, defaults, given, samples, seed)
    axes, fixed = {}, {}
    for name in names:
        if name not in given:
            continue
        values = _finite(name, given[name])
        if values.ndim > 1:
            raise InputError(f"{name} must be a number or a 1-D array, got shape {values.shape}")
        if values.size == 0:
            raise InputError(f"{name} is empty; give at least one value")
        if values.size > 1:
            axes[name] = values.reshape(-1)
        else:
            fixed[name] = float(values.reshape(-1)[0])
    order = [name for name in given if name in axes]
    axes = {name: axes[name] for name in order}
    shape = tuple(len(v) for v in axes.values())
    columns = []
    mesh = np.meshgrid(*axes.values(), indexing="ij") if axes else []
    for c, name in enumerate(names):
        if name in axes:
            columns.append(mesh[order.index(name)].reshape(-1))
        else:
            columns.append(np.full(max(1, int(np.prod(shape))), fixed.get(name, defaults[c])))
    return InitialStates(np.stack(columns, axis=-1), "grid", shape or (1,), axes, {}, fixed)


def _integer(value, name: str, *, minimum: int) -> int:
    """`value` as an int >= minimum.

    **Raises:** `InputError` naming `name` for a bool (True is not a count), a
    non-integer or a value below `minimum`.
    """
    wrong = f"{name} must be an integer >= {minimum}, got"
    if isinstance(value, bool):
        raise InputError(f"{wrong} {value!r}")
    try:
        number = operator.index(value)
    except TypeError:
        raise InputError(f"{wrong} {value!r}") from None
    if number < minimum:
        raise InputError(f"{wrong} {number}")
    return number


def _random(names, defaults, given, samples, seed) -> InitialStates:
    count = _integer(samples, "samples", minimum=1)
    seed = _integer(seed, "seed", minimum=0)
    box, fixed = {}, {}
    for name in names:
        if name not in given:
            continue
        values = _finite(name, given[name])
        if values.size == 1:
            fixed[name] = float(values.reshape(-1)[0])
            continue
        if values.shape != (2,):
            raise InputError(
                f"{name} must be a box (lower, upper) for random samples, got {given[name]!r}"
            )
        lower, upper = float(values[0]), float(values[1])
        if not upper > lower:
            raise InputError(
                f"{name} = ({lower:g}, {upper:g}) is an empty box; give (lower, upper) with "
                "upper > lower"
            )
        box[name] = (lower, upper)
    if not box:
        raise InputError(
            f"samples = {count} needs a box: give at least one of {', '.join(names)} as "
            "(lower, upper)"
        )
    rng = np.random.default_rng(seed)
    columns = []
    for c, name in enumerate(names):
        if name in box:
            columns.append(rng.uniform(*box[name], size=count))
        else:
            columns.append(np.full(count, fixed.get(name, defaults[c])))
    return InitialStates(np.stack(columns, axis=-1), "samples", (count,), {}, box, fixed)


def model_with(model, parameters: dict):
    """`model` with the parameters given as numbers (validated by the model).

    **Raises:** `InputError` for an array of more than one value (a parameter range is
    a continuation: `global_continuation`), or a value the model refuses.
    """
    fields = {name: getattr(model, name) for name in parameter_names(model)}
    for name, value in parameters.items():
        array = _finite(name, value)
        if array.size != 1:
            raise InputError(
                f"{name} must be one number here, got {array.size} values; for attractors "
                f"over a range of {name} use jaxpend.global_continuation({name}=...)"
            )
        fields[name] = float(array.reshape(-1)[0])
    try:
        return type(model)(**fields)
    except InputError:
        raise
    except (TypeError, ValueError) as error:
        raise InputError(str(error)) from None
