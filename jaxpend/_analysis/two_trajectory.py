"""The largest Lyapunov exponent from two nearby trajectories, renormalised.

## Description

The renormalised two-trajectory method of ChaosTools.jl's `lyapunov` (after Benettin et
al. 1976): a test trajectory starts at distance `d0` from the reference one (d0 / sqrt(2)
added to each of theta and theta'). Once per drive period the Euclidean distance d of
the pair in (theta, theta') is measured; whenever it has left [d0_lower, d0_upper], and
at the end, log(d / d0) is added to a sum and the test trajectory is pulled back along
the separation to distance d0. Then

    lambda_max = (sum of log(d / d0)) / (elapsed time).

Unlike the paper's literal method (`_lyapunov_paper.py`: one never-renormalised pair from
eps = 2.2e-16, and a straight line fitted to log|dtheta|), the separation never reaches
the size of the attractor, where it saturates, nor the rounding floor, so the estimate
converges as the averaging time grows. The angle is not wrapped: both trajectories are
continuous, and their difference is the small separation even while the pendulum
rotates.

Both trajectories are stepped together by the phase-time fixed-step loop
(`_stepping.py`), so the batch is independent member by member.
"""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float, Int

from .._core.errors import InputError
from .._core.memory import check_fits_in_memory
from .._core.precision import resolve_dtype
from .._core.status import STATUS_NONFINITE, STATUS_OK
from .._integration.lanes import FEWEST_MEMBERS, padded_batch, unpadded
from .._integration.simulate import batched_initial_state
from .._integration.stepping import (
    DEFAULT_SOLVER,
    DEFAULT_STEPS_PER_PERIOD,
    PhaseTime,
    advance_one_period,
)
from .._numerics.runge_kutta import VectorFieldTerm
from ..models import cast_model

__all__ = ["TwoTrajectoryLyapunov", "two_trajectory_lyapunov"]


def recentre_shift(y: Float[Array, "2 *batch"]) -> Float[Array, "2 *batch"]:  # noqa: F821 (jaxtyping shape)
    """The multiple of 2 pi nearest the angle y[0], as an offset for the whole state.

    Subtracting the same offset from both trajectories keeps the unwrapped angle of a
    rotating orbit within pi of zero, where floats are dense, and their difference exact;
    the pendulum's field is 2 pi-periodic in theta, so the dynamics are unchanged (up to
    the rounding of 2 pi n, a perturbation of the orbit of ~1e-16 n).
    """
    two_pi = jnp.asarray(2 * jnp.pi, y.dtype)
    shift = two_pi * jnp.round(y[0] / two_pi)
    return jnp.stack([shift, jnp.zeros_like(shift)])


class TwoTrajectoryLyapunov(eqx.Module):
    """The result of `two_trajectory_lyapunov`.

    - `lambda_max`: (*batch), in 1/s.
    - `history`: (*batch, periods) running estimate after each period (or None).
    - `rescalings`: (*batch) number of renormalisations made.
    - `status`, `precision`: as elsewhere.
    """

    lambda_max: Float[Array, "*batch"]
    history: Float[Array, "*batch periods"] | None
    rescalings: Int[Array, "*batch"]
    status: Int[Array, "*batch"]
    precision: str = eqx.field(static=True)


class _Pair(eqx.Module):
    vector_field: object

    def __call__(self, t, state, args):
        return tuple(self.vector_field(t, y, args) for y in state)


def two_trajectory_lyapunov(
    model: eqx.Module,
    y0=(0.5, 0.0),
    *,
    periods: int = 2000,
    transient: int = 200,
    d0: float = 1e-9,
    d0_lower: float | None = None,
    d0_upper: float | None = None,
    history: bool = False,
    recentre: bool = True,
    solver=DEFAULT_SOLVER,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
    precision: str = "float64",
) -> TwoTrajectoryLyapunov:
    """Largest Lyapunov exponent by the renormalised two-trajectory method, batched.

    **Arguments:**

    - `model`: a driven model with a `drive_period`; array parameters make a batch.
    - `y0`: initial state `(theta0, v0)` or an array (2, *batch).
    - `periods`: drive periods averaged over (default 2000); the distance is checked
      once per period.
    - `transient`: drive periods of the reference alone, discarded first (default 200).
    - `d0`: separation, in the Euclidean norm of (rad, rad/s), default 1e-9.
    - `d0_lower`, `d0_upper`: renormalise when the distance leaves this interval
      (defaults d0 * 1e-3 and d0 * 1e3, ChaosTools' defaults).
    - `history`: also return the running estimate after every period (default False).
    - `recentre`: treat y[0] as an angle and shift both trajectories by the same
      multiple of 2 pi every period (default True; see the comment in the loop). Turn it
      off for a model that is not 2 pi-periodic in y[0].
    - `solver`, `steps_per_period`, `precision`: as in `tangent_lyapunov`.

    **Returns:** a `TwoTrajectoryLyapunov`.

    **Raises:** `ValueError` unless 0 < d0_lower <= d0 <= d0_upper (finite), for counts
    out of range, or before any work for a history that would not fit in memory. Memory
    does not grow with `periods` unless `history=True`.
    """
    d0_lower = d0 * 1e-3 if d0_lower is None else d0_lower
    d0_upper = d0 * 1e3 if d0_upper is None else d0_upper
    for name, value in (("d0", d0), ("d0_lower", d0_lower), ("d0_upper", d0_upper)):
        if not (isinstance(value, int | float) and 0 < value < float("inf")):
            raise InputError(f"{name} must be a finite number > 0, got {value!r}")
    if not d0_lower <= d0 <= d0_upper:
        raise InputError(
            f"need d0_lower <= d0 <= d0_upper, got d0_lower={d0_lower}, d0={d0}, "
            f"d0_upper={d0_upper}"
        )
    for name, value, low in (
        ("periods", periods, 1),
        ("transient", transient, 0),
        ("steps_per_period", steps_per_period, 1),
    ):
        if isinstance(value, bool) or int(value) != value or value < low:
            raise InputError(f"{name} must be an integer >= {low}, got {value!r}")
    dtype = resolve_dtype(precision)
    model = cast_model(model, dtype)
    y0, shape = batched_initial_state(model, y0, dtype)
    if history:  # the only buffer that grows with the run: counted before any work
        members, itemsize = math.prod(shape), np.dtype(dtype).itemsize
        check_fits_in_memory(
            members * periods * itemsize,
            f"{members} members x {periods} periods of history x {itemsize} B",
            advice="use fewer members or periods, or no history",
        )
    lam, estimates, rescalings, status = _two_trajectory(
        model,
        y0,
        periods,
        transient,
        jnp.asarray(d0, dtype),
        jnp.asarray(d0_lower, dtype),
        jnp.asarray(d0_upper, dtype),
        history,
        recentre,
        solver,
        steps_per_period,
    )
    return TwoTrajectoryLyapunov(
        lambda_max=lam, history=estimates, rescalings=rescalings, status=status, precision=precision
    )


@eqx.filter_jit
def _two_trajectory(
    model,
    y0,
    periods,
    transient,
    d0,
    d0_lower,
    d0_upper,
    history,
    recentre,
    solver,
    steps_per_period,
):
    # A lone member runs with a copy of itself, as in the pass (`integrate_pass`): alone
    # it would compile to other code, which rounds otherwise.
    batch = y0.shape[1:]
    model, y0 = padded_batch(model, y0, batch, max(math.prod(batch), FEWEST_MEMBERS))
    shape = y0.shape[1:]
    dtype = y0.dtype
    period = jnp.broadcast_to(model.drive_period, shape)
    state_term = VectorFieldTerm(PhaseTime(model, period))
    pair_term = VectorFieldTerm(PhaseTime(_Pair(model), period))

    def advance_state(j, y):
        return advance_one_period(state_term, solver, steps_per_period, y, j)

    y = jax.lax.fori_loop(0, transient, advance_state, y0)
    if recentre:
        y = y - recentre_shift(y)
    test = y + d0 / jnp.sqrt(jnp.asarray(2.0, dtype))

    def one_period(j, carry):
        y, test, log_sum, count = carry[:4]
        y, test = advance_one_period(pair_term, solver, steps_per_period, (y, test), transient + j)
        # Shift both angles by the same multiple of 2 pi: an unwrapped angle of a rotating
        # orbit grows without bound, and at |theta| ~ 1e4 its spacing of floats (2e-12)
        # would swamp a separation of d0_lower = 1e-12. The shift is exact in the
        # difference (both angles lie within pi of it, Sterbenz's lemma).
        if recentre:
            shift = recentre_shift(y)
            y, test = y - shift, test - shift
        separation = test - y
        d = jnp.sqrt(jnp.sum(separation * separation, axis=0))
        rescale = (d < d0_lower) | (d > d0_upper) | (j + 1 == periods)
        ratio = d / d0
        log_sum = jnp.where(rescale, log_sum + jnp.log(ratio), log_sum)
        count = count + rescale.astype(jnp.int32)
        test = jnp.where(rescale[None], y + separation / ratio[None], test)
        elapsed = (j + 1).astype(dtype) * period
        # Running estimate including the current, not yet folded-in separation.
        if not history:
            return y, test, log_sum, count
        estimate = jnp.where(rescale, log_sum, log_sum + jnp.log(ratio)) / elapsed
        estimates = jax.lax.dynamic_update_index_in_dim(carry[4], estimate, j, 0)
        return y, test, log_sum, count, estimates

    # A fori_loop carrying running sums: memory does not grow with `periods` (a scan
    # over jnp.arange(periods) would hold that index array, 8 B a period); the history,
    # when asked for, is one preallocated buffer.
    carry = (y, test, jnp.zeros(shape, dtype), jnp.zeros(shape, jnp.int32))
    if history:
        carry = (*carry, jnp.zeros((periods, *shape), dtype))
    carry = jax.lax.fori_loop(0, periods, one_period, carry)
    y, test, log_sum, count = carry[:4]
    estimates = carry[4] if history else None
    lam = log_sum / (periods * period)
    finite = jnp.isfinite(lam) & jnp.all(jnp.isfinite(y), axis=0)
    lam = jnp.where(finite, lam, jnp.nan)
    if estimates is not None:
        estimates = jnp.moveaxis(unpadded(estimates, batch), 0, -1)
    status = jnp.where(finite, STATUS_OK, STATUS_NONFINITE).astype(jnp.int32)
    return unpadded(lam, batch), estimates, unpadded(count, batch), unpadded(status, batch)
