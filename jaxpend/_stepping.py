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
    # Time in the state's own precision, so that float32 runs stay float32 throughout.
    tau0 = jnp.asarray(period_index, jnp.result_type(*jax.tree_util.tree_leaves(y)))
    h = 1.0 / steps_per_period
    tableau = _explicit_tableau(solver)
    if tableau is not None:
        return _advance_unrolled(term, tableau, steps_per_period, y, tau0, args)
    state = solver.init(term, tau0, tau0 + h, y, args)

    def step(j, carry):
        y, state = carry
        t_start = tau0 + j * h
        t_end = jnp.where(j + 1 == steps_per_period, tau0 + 1.0, tau0 + (j + 1) * h)
        y, _, _, state, _ = solver.step(term, t_start, t_end, y, args, state, made_jump=False)
        return y, state

    y, _ = jax.lax.fori_loop(0, steps_per_period, step, (y, state))
    return y


# Performance note. diffrax's generic Runge-Kutta step keeps the stages in a buffer of
# shape (stages, *y) and loops over them with `lax.scan`, so that one code path serves
# every tableau, implicit ones included. On XLA's CPU backend that costs a buffer write
# and a small matrix-vector product per stage; for an explicit tableau written out stage
# by stage (zero coefficients dropped) the whole step fuses into a few loops over the
# batch, 2.7x faster for Dopri8 at 20000 members (benchmarks/README.md, "levers"). The
# arithmetic is the same Butcher tableau, so results agree with `solver.step` to
# rounding; the FSAL stage is not reused across steps, which costs nothing here because
# XLA drops the unused last stage and recomputes the first (same count of evaluations).


def _explicit_tableau(solver):
    """(a_lower, b_sol, c) as Python floats for a diffrax explicit RK solver, else None."""
    tableau = getattr(solver, "tableau", None)
    if not isinstance(solver, diffrax.AbstractERK) or tableau is None:
        return None
    if not isinstance(tableau, diffrax.ButcherTableau):  # e.g. a multi-tableau method
        return None
    a_lower = tuple(tuple(float(x) for x in row) for row in tableau.a_lower)
    b_sol = tuple(float(x) for x in tableau.b_sol)
    c = (0.0, *(float(x) for x in tableau.c))
    return a_lower, b_sol, c


def _advance_unrolled(term, tableau, steps_per_period, y, tau0, args):
    """`steps_per_period` explicit RK steps of size 1/steps_per_period, stages unrolled."""
    a_lower, b_sol, c = tableau
    h = 1.0 / steps_per_period
    # The last stage whose value the solution uses; later ones (error estimate, FSAL)
    # are not evaluated.
    last = max(i for i, b in enumerate(b_sol) if b != 0.0)

    def combine(y, weights, ks, scale):
        terms = [(scale * w, k) for w, k in zip(weights, ks) if w != 0.0]
        return jax.tree_util.tree_map(
            lambda y_leaf, *k_leaves: _axpy_sum(y_leaf, [(w, k) for (w, _), k in
                                                         zip(terms, k_leaves)]),
            y, *[k for _, k in terms],
        )

    def step(j, y):
        t = tau0 + j * h
        # The last step ends on the integer exactly: no drift of the stroboscopic phase.
        h_j = jnp.where(j + 1 == steps_per_period, tau0 + 1.0 - t, h)
        ks = [term.vf(t, y, args)]
        for i in range(1, last + 1):
            y_i = combine(y, a_lower[i - 1], ks, h_j)
            ks.append(term.vf(t + c[i] * h_j, y_i, args))
        return combine(y, b_sol, ks, h_j)

    return jax.lax.fori_loop(0, steps_per_period, step, y)


def _axpy_sum(y, weighted):
    out = y
    for w, k in weighted:
        out = out + jnp.asarray(w, k.dtype) * k
    return out
