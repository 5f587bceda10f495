"""Fixed steps per drive period, with a diffrax solver stepped by hand.

Time is measured in drive periods: tau = (t - t0) / T with T = 2 pi / omega for each
member, so that dy/dtau = T f(t0 + T tau, y). Every member then has period 1, one step
size h = 1 / steps_per_period serves the whole batch whatever each member's omega is,
and the end of every period lands exactly on an integer tau: stroboscopic samples need
no interpolation. Because the step size is a constant of the method, not of the batch,
the arithmetic for one member never reads another member's state: batch members are
independent (see `docs/design.md`).
"""

from collections.abc import Callable

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, Float, PyTree

__all__ = ["PhaseTime", "advance_one_period", "DEFAULT_SOLVER", "DEFAULT_STEPS_PER_PERIOD"]

# Dopri8 with 32 steps per drive period: error 7e-10 at t = 200 on the paper's problem
# (A in [1.30, 1.40]) against DOP853 at rtol 1e-13, 600x smaller than scipy odeint's
# defaults (4e-7), for the same number of vector-field evaluations as Tsit5 at 64 steps
# (error 2e-7). Measured by benchmarks/solver_choice.py.
DEFAULT_SOLVER = diffrax.Dopri8()
DEFAULT_STEPS_PER_PERIOD = 32


class PhaseTime(eqx.Module):
    """A periodically driven vector field rewritten in drive periods.

    `PhaseTime(f, period, t0)(tau, y, args) = period * f(t0 + period * tau, y, args)`,
    with `period` of the batch's shape (or a scalar).
    """

    vector_field: Callable
    period: Float[Array, "..."]
    t0: Float[Array, ""] | float = 0.0

    def __call__(self, tau, y, args):
        t = self.t0 + self.period * tau
        dy_dt = self.vector_field(t, y, args)
        # Explicit broadcast: period has shape batch, d has shape (n, *batch).
        return jax.tree_util.tree_map(
            lambda d: jnp.broadcast_to(jnp.asarray(self.period, d.dtype), d.shape) * d, dy_dt
        )


def advance_one_period(
    term: diffrax.AbstractTerm,
    solver: diffrax.AbstractSolver,
    steps_per_period: int,
    y: PyTree,
    period_index: Array,
    args: PyTree = None,
) -> PyTree:
    """Integrate from tau = period_index to period_index + 1 in `steps_per_period` steps.

    **Arguments:**

    - `term`: a diffrax term whose time is tau (see `PhaseTime`).
    - `solver`: any explicit diffrax solver, e.g. `diffrax.Dopri8()`.
    - `steps_per_period`: the fixed number of steps in one drive period.
    - `y`: the state at tau = period_index.
    - `period_index`: integer-valued scalar.

    **Returns:** the state at tau = period_index + 1. The last step ends on the integer
    exactly, so repeated calls accumulate no drift in the stroboscopic phase.
    """
    tau0 = jnp.asarray(period_index, jnp.result_type(float))
    h = 1.0 / steps_per_period
    state = solver.init(term, tau0, tau0 + h, y, args)

    def step(j, carry):
        y, state = carry
        t_start = tau0 + j * h
        t_end = jnp.where(j + 1 == steps_per_period, tau0 + 1.0, tau0 + (j + 1) * h)
        y, _, _, state, _ = solver.step(term, t_start, t_end, y, args, state, made_jump=False)
        return y, state

    y, _ = jax.lax.fori_loop(0, steps_per_period, step, (y, state))
    return y
