"""Stroboscopic (Poincare) sections: the state once per drive period, after a transient.

Sampling at t = t0 + k T (drive phase 0) is the Poincare section of a driven model's
extended phase space. With fixed steps per period (`_stepping.py`) the samples are step
end-points: no interpolation, and the cost in memory is batch x samples, independent of
the number of integration steps. The loop itself is the pass every sweep uses
(`_pass.py`), without tangent vectors.
"""

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from .._core.defaults import DEFAULT_STEPS_PER_PERIOD
from .._core.errors import InputError
from .._core.memory import check_fits_in_memory
from .._core.precision import resolve_dtype
from .._core.status import mask_failed, status_of
from .._integration.one_pass import integrate_pass, wrap_angle
from .._integration.simulate import batched_initial_state
from .._integration.stepping import DEFAULT_SOLVER
from ..models import cast_model
from ..models._base import state_names_of

__all__ = ["Section", "stroboscope", "wrap_angle"]


class Section(eqx.Module):
    """Stroboscopic samples of a batch.

    - `ys`: (*batch, samples, n) states, component last, angles wrapped to [-pi, pi).
      Each component is also an attribute by its name: `section.theta`, `section.v`
      (*batch, samples).
    - `turns`: whole turns of the first angle between consecutive samples, shape
      (*batch, samples - 1); non-zero for a rotating orbit (zeros without angles).
    - `status`: per member (see `jaxpend.STATUS_NAMES`); failed members hold NaN.
    - `state_names`, `precision`: the components' names; "float64" or "float32".
    """

    ys: Float[Array, "*batch samples n"]
    turns: Int[Array, "*batch samples_minus_1"]
    status: Int[Array, "*batch"]
    state_names: tuple[str, ...] = eqx.field(static=True)
    precision: str = eqx.field(static=True)

    def __getattr__(self, name):
        names = self.__dict__.get("state_names", ())
        if name in names:
            return self.ys[..., names.index(name)]
        raise AttributeError(f"{type(self).__name__} has no attribute {name!r}")


def stroboscope(
    model: eqx.Module,
    y0=None,
    *,
    transient: int = 300,
    samples: int = 200,
    solver=DEFAULT_SOLVER,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
    precision: str = "float64",
) -> Section:
    """Sample a batch once per drive period after `transient` periods.

    **Arguments:**

    - `model`: a driven model with a `drive_period` (any `DrivenModel`); array
      parameters make a batch, and the drive period may differ from member to member.
    - `y0`: initial state at t = 0, a tuple of its components or an array (n, *batch);
      default the model's `initial_state`.
    - `transient`: drive periods discarded first (default 300).
    - `samples`: states kept, one per drive period (default 200).
    - `solver`, `steps_per_period`: fixed-step method (default Dopri8, 32 steps).
    - `precision`: "float64" (default) or "float32".

    **Returns:** a `Section`; the first sample is at t = transient * T.

    **Raises:** `ValueError` for bad arguments, and before any work for a result that
    would not fit in the available host memory.
    """
    _check_counts(transient=transient, samples=samples, steps_per_period=steps_per_period)
    dtype = resolve_dtype(precision)
    model = cast_model(model, dtype)
    y0, shape = batched_initial_state(model, y0, dtype)
    members, itemsize = math.prod(shape), np.dtype(dtype).itemsize
    n = y0.shape[0]
    check_fits_in_memory(
        members * samples * (n * itemsize + 4),
        f"{members} members x {samples} samples x ({n} components, turns)",
        advice="use fewer members or fewer samples",
    )
    ys, turns, status = _stroboscope(model, y0, transient, samples, solver, steps_per_period)
    return Section(
        ys=ys, turns=turns, status=status, state_names=state_names_of(model), precision=precision
    )


def _check_counts(**counts):
    for name, value in counts.items():
        minimum = 0 if name == "transient" else 1
        if isinstance(value, bool) or int(value) != value or value < minimum:
            raise InputError(f"{name} must be an integer >= {minimum}, got {value!r}")


@eqx.filter_jit
def _stroboscope(model, y0, transient, samples, solver, steps_per_period):
    """ys (*batch, samples, n), turns (*batch, samples - 1), status."""
    record = integrate_pass(
        model,
        y0,
        transient=transient,
        periods=samples,
        solver=solver,
        steps_per_period=steps_per_period,
    )
    status = status_of(record.finite)
    ys = jnp.moveaxis(record.samples, (0, 1), (-2, -1))
    turns = jnp.moveaxis(record.turns, 0, -1)
    masked = mask_failed({"ys": ys, "turns": turns}, status)
    return masked["ys"], masked["turns"], status
