"""The interface every periodically forced model implements: `DrivenModel`.

A model is an immutable pytree (an `eqx.Module`) whose fields are its parameters and
whose `__call__(t, y, args)` is the vector field, exactly as diffrax takes it. The state
is component first, `y` of shape (n, *batch), so that each component is contiguous in
memory (XLA vectorises that 1.5x better on CPU; benchmarks/layout.py). Parameters are
scalars or arrays that broadcast together, and with the initial state, into the batch:
`Duffing(gamma=jnp.linspace(0.2, 0.65, 2000))` is 2000 oscillators.

What the engine needs to know besides the field, declared once per class:

- `state_names`: the components, e.g. `("theta", "v")`; the initial state of component
  `name` is the grid name `name + "0"` (`theta0`, `v0`).
- `angles`: indices of the components that are angles. The field must be 2 pi-periodic
  in them: the engine wraps them to [-pi, pi) once per drive period (which keeps them
  where floats are dense), compares them modulo 2 pi when it detects a period, counts
  the whole turns removed as the winding, and plots them wrapped.
- `initial_state`: the default initial state (the literature's usual one).
- `positive`: the fields that must be > 0 (checked with the other values at
  construction, `__check_init__`).
- `units`: a short description of each field and state component, for help texts.
- `drive_period`: the period T of the forcing, per member (by default 2 pi / omega);
  every stroboscopic sample is taken at t = k T.

A user's own model needs nothing else from jaxpend (docs/explorer.md has an example).
"""

import abc
import dataclasses
import math
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, ArrayLike, Float

from .._core.errors import InputError

__all__ = [
    "DrivenModel",
    "as_parameter",
    "parameter_names",
    "fixed_parameters",
    "initial_state_names",
    "state_names_of",
    "angles_of",
    "batch_shape",
    "cast_model",
]


def as_parameter(value: ArrayLike) -> Array:
    """A parameter as a floating-point array (the converter of every model field).

    A JAX array (or, inside `jit`, a tracer) is kept as it is; any other value becomes
    a numpy array, on the host: a model is built before anything is traced, and an
    eager `jnp.asarray` would be a small XLA program of its own per field (traced,
    lowered and loaded on every process start). `jit` takes numpy leaves as it takes
    JAX arrays.
    """
    if isinstance(value, jax.Array):
        array = value
    else:
        try:
            array = np.asarray(value)
            if array.dtype.kind not in "biufc":
                raise TypeError(array.dtype)
        except (TypeError, ValueError):
            raise InputError(
                f"a model parameter must be a number or an array of numbers, got {value!r}"
            ) from None
    if not jnp.issubdtype(array.dtype, jnp.floating):
        array = array.astype(float)
    return array


class DrivenModel(eqx.Module):
    """Base class of periodically forced models (see the module docstring).

    Subclasses declare their parameters as fields, e.g.
    `delta: Float[Array, "..."] = eqx.field(default=0.3, converter=as_parameter)`, and
    the class variables `state_names`, `angles`, `initial_state`, `positive`, `units`;
    they implement `__call__(t, y, args)` and, unless their drive frequency is a field
    `omega`, the `drive_period` property.

    **Raises** (at construction): `ValueError` naming the field for a non-finite value,
    or a value <= 0 of a field in `positive`. Values traced inside `jit` are not checked.
    """

    state_names: ClassVar[tuple[str, ...]] = ()
    angles: ClassVar[tuple[int, ...]] = ()
    initial_state: ClassVar[tuple[float, ...]] = ()
    positive: ClassVar[tuple[str, ...]] = ()
    units: ClassVar[dict[str, str]] = {}

    def __check_init__(self):
        for name in parameter_names(self):
            _check_parameter(name, getattr(self, name), positive=name in self.positive)

    @abc.abstractmethod
    def __call__(self, t, y, args=None):
        """dy/dt at time t (scalar or broadcastable to the batch), y of shape (n, *batch)."""

    @property
    def drive_period(self) -> Float[Array, "..."]:
        """The period of the forcing in seconds, per member: 2 pi / omega for a model
        whose drive frequency is its field `omega` (every built-in one); a model whose
        drive is written otherwise overrides this."""
        omega = getattr(self, "omega", None)
        if omega is None:
            raise AttributeError(
                f"{type(self).__name__} has no field omega: define its drive_period"
            )
        return 2 * jnp.pi / omega


def _check_parameter(name: str, value, *, positive: bool) -> None:
    if isinstance(value, jax.core.Tracer):  # inside jit: the caller checked it outside
        return
    try:
        host = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be a number or an array of numbers, got {value!r}") from None
    if not bool((host == host).all() and (abs(host) != math.inf).all()):
        raise InputError(f"{name} must be finite, got {_show(host)}")
    if positive and not bool((host > 0).all()):
        raise InputError(f"{name} must be > 0, got {_show(host)}")


def _show(host) -> str:
    return repr(host.item()) if host.size == 1 else f"an array of shape {host.shape}"


def parameter_names(model) -> tuple[str, ...]:
    """The model's parameters: its dataclass fields that are not static."""
    return tuple(
        field.name for field in dataclasses.fields(model) if not field.metadata.get("static", False)
    )


def fixed_parameters(model) -> dict[str, float]:
    """The parameters with one value for the whole batch, as floats (the others vary
    per member)."""
    fixed = {}
    for name in parameter_names(model):
        value = np.asarray(getattr(model, name))
        if value.size == 1:
            fixed[name] = float(value.reshape(-1)[0])
    return fixed


def state_names_of(model) -> tuple[str, ...]:
    """The model's state components; a model without `state_names` gets y1, y2, ..."""
    names = tuple(getattr(model, "state_names", ()) or ())
    if names:
        return names
    initial = tuple(getattr(model, "initial_state", ()) or ())
    if not initial:
        raise InputError(
            f"{type(model).__name__} declares neither state_names nor initial_state; "
            "give it state_names = ('x', 'v'), say (see jaxpend.DrivenModel)"
        )
    return tuple(f"y{i + 1}" for i in range(len(initial)))


def initial_state_names(model) -> tuple[str, ...]:
    """The grid names of the initial state: `theta0`, `v0`, ..."""
    return tuple(f"{name}0" for name in state_names_of(model))


def angles_of(model) -> tuple[int, ...]:
    """Indices of the angle components (none unless the model declares them)."""
    return tuple(int(i) for i in getattr(model, "angles", ()) or ())


def batch_shape(model) -> tuple[int, ...]:
    """The broadcast shape of all of a model's parameters."""
    leaves = jax.tree_util.tree_leaves(model)
    return jnp.broadcast_shapes(*(jnp.shape(leaf) for leaf in leaves))


def cast_model(model, dtype):
    """The same model with every parameter converted to `dtype`."""
    return jax.tree_util.tree_map(lambda leaf: jnp.asarray(leaf, dtype), model)
