"""Stroboscopic (Poincare) sections: the state once per drive period, after a transient.

Sampling at t = t0 + k T (drive phase 0) is the Poincare section of the driven
pendulum's extended phase space. With fixed steps per period (`_stepping.py`) the
samples are step end-points: no interpolation, and the cost in memory is
batch x samples, independent of the number of integration steps.
"""

import math

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from ._models import cast_model
from ._precision import resolve_dtype
from ._solve import batched_initial_state
from ._status import STATUS_NONFINITE, STATUS_OK
from ._stepping import DEFAULT_SOLVER, DEFAULT_STEPS_PER_PERIOD, PhaseTime, advance_one_period
from ._sweep import check_fits_in_memory

__all__ = ["Section", "stroboscope", "wrap_angle"]


def wrap_angle(theta: Float[Array, "..."]) -> Float[Array, "..."]:
    """theta mapped to [-pi, pi)."""
    return jnp.mod(theta + jnp.pi, 2 * jnp.pi) - jnp.pi


class Section(eqx.Module):
    """Stroboscopic samples of a batch.

    - `theta`: wrapped to [-pi, pi), shape (*batch, samples).
    - `v`: theta', shape (*batch, samples).
    - `turns`: whole turns of the unwrapped angle between consecutive samples, shape
      (*batch, samples - 1); non-zero for a rotating orbit.
    - `status`: per member (see `jaxpend.STATUS_NAMES`); failed members hold NaN.
    - `precision`: "float64" or "float32".
    """

    theta: Float[Array, "*batch samples"]
    v: Float[Array, "*batch samples"]
    turns: Int[Array, "*batch samples_minus_1"]
    status: Int[Array, "*batch"]
    precision: str = eqx.field(static=True)


def stroboscope(
    model: eqx.Module,
    y0=(0.5, 0.0),
    *,
    transient: int = 300,
    samples: int = 200,
    solver: diffrax.AbstractSolver = DEFAULT_SOLVER,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
    precision: str = "float64",
) -> Section:
    """Sample a batch once per drive period after `transient` periods.

    **Arguments:**

    - `model`: a driven model with a `drive_period` (e.g. `DampedDrivenPendulum`); array
      parameters make a batch, and omega may differ from member to member.
    - `y0`: initial state at t = 0, a pair `(theta0, v0)` or an array (2, *batch).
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
    check_fits_in_memory(
        members * samples * (2 * itemsize + 4),
        f"{members} members x {samples} samples x (theta, v, turns)",
        advice="use fewer members or fewer samples",
    )
    theta, v, turns, status = _stroboscope(model, y0, transient, samples, solver, steps_per_period)
    return Section(theta=theta, v=v, turns=turns, status=status, precision=precision)


def _check_counts(**counts):
    for name, value in counts.items():
        minimum = 0 if name == "transient" else 1
        if int(value) != value or value < minimum:
            raise ValueError(f"{name} must be an integer >= {minimum}, got {value!r}")


def _wrap_turns(y):
    """Wrap the angle y[0] to [-pi, pi) and count the whole turns removed.

    The vector field sees theta only through sin(theta), so wrapping once per period
    changes nothing in the dynamics, but it keeps theta bounded: a rotating orbit winds
    2 pi per period, and after 300 periods an unwrapped float32 theta (~2000 rad) would
    carry only 1e-4 rad of resolution.
    """
    wrapped = wrap_angle(y[0])
    turns = jnp.round((y[0] - wrapped) / (2 * jnp.pi)).astype(jnp.int32)
    return y.at[0].set(wrapped), turns


@eqx.filter_jit
def _stroboscope(model, y0, transient, samples, solver, steps_per_period):
    """theta (wrapped), v of shape (*batch, samples), turns (*batch, samples - 1), status."""
    term = diffrax.ODETerm(PhaseTime(model, model.drive_period))

    def advance(k, y):
        return _wrap_turns(advance_one_period(term, solver, steps_per_period, y, k))

    y, _ = _wrap_turns(y0)
    y = jax.lax.fori_loop(0, transient, lambda k, y: advance(k, y)[0], y)

    def sample(y, k):
        y_next, turns = advance(k, y)
        return y_next, (y_next, turns)

    _, (ys, turns) = jax.lax.scan(sample, y, transient + jnp.arange(samples - 1))
    ys = jnp.concatenate([y[None], ys])  # (samples, 2, *batch)
    theta = jnp.moveaxis(ys[:, 0], 0, -1)
    v = jnp.moveaxis(ys[:, 1], 0, -1)
    turns = jnp.moveaxis(turns, 0, -1)
    finite = jnp.all(jnp.isfinite(theta) & jnp.isfinite(v), axis=-1)
    status = jnp.where(finite, STATUS_OK, STATUS_NONFINITE)
    theta = jnp.where(finite[..., None], theta, jnp.nan)
    v = jnp.where(finite[..., None], v, jnp.nan)
    turns = jnp.where(finite[..., None], turns, 0)
    return theta, v, turns, status
