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

from ._options import DEFAULT_STEPS_PER_PERIOD
from ._runge_kutta import ExplicitTableau, combine, explicit_rk_step, rk_stages

__all__ = ["PhaseTime", "advance_one_period", "DEFAULT_SOLVER", "DEFAULT_STEPS_PER_PERIOD"]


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

    - `term`: a diffrax term whose time is tau and which is 1-periodic in tau, as every
      `PhaseTime` term is (autonomous terms are too).
    - `solver`: any explicit diffrax solver, e.g. `diffrax.Dopri8()`.
    - `steps_per_period`: the fixed number of steps in one drive period.
    - `y`: the state at tau = period_index.
    - `period_index`: integer-valued scalar, which period this is. By periodicity the
      arithmetic does not depend on it (see the comment in the body).

    **Returns:** the state at tau = period_index + 1. The last step ends on the integer
    exactly, so repeated calls accumulate no drift in the stroboscopic phase.
    """
    # A PhaseTime term is 1-periodic in tau, so every period is integrated over the local
    # time [0, 1]: k + j h would lose the phase in float32 (resolution 5e-4 periods at
    # k = 5000, i.e. 3e-3 rad of drive phase), whereas j h is exact in any precision.
    # Time is in the state's own precision, so float32 runs stay float32 throughout.
    del period_index
    tau0 = jnp.zeros((), jnp.result_type(*jax.tree_util.tree_leaves(y)))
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


def _explicit_tableau(solver) -> ExplicitTableau | None:
    """The `ExplicitTableau` of a diffrax explicit RK solver, else None."""
    tableau = getattr(solver, "tableau", None)
    if not isinstance(solver, diffrax.AbstractERK) or tableau is None:
        return None
    if not isinstance(tableau, diffrax.ButcherTableau):  # e.g. a multi-tableau method
        return None
    a_lower = tuple(tuple(float(x) for x in row) for row in tableau.a_lower)
    b_sol = tuple(float(x) for x in tableau.b_sol)
    c = (0.0, *(float(x) for x in tableau.c))
    return ExplicitTableau(a_lower, b_sol, c)


def _advance_unrolled(term, tableau, steps_per_period, y, tau0, args):
    """`steps_per_period` explicit RK steps of size 1/steps_per_period, stages unrolled."""
    # Every step is h, the last one included. Each period restarts at local time 0, so
    # the phase cannot drift, and where steps_per_period * h misses 1 by an ulp the last
    # step is an ulp short, which is far below the method's error. A Python-constant h
    # also runs 2x faster on XLA's CPU backend than a traced one chosen per step
    # (benchmarks/README.md, "levers"; we did not pin down which XLA pass makes the
    # difference).
    h = 1.0 / steps_per_period

    def step(j, y):
        return explicit_rk_step(term.vf, tableau, tau0 + j * h, h, y, args)

    return jax.lax.fori_loop(0, steps_per_period, step, y)


class _UnrolledDopri8(diffrax.Dopri8):
    """`diffrax.Dopri8` with its step written out stage by stage (see the note above).

    Same tableau, same error estimate, same dense output and FSAL state as diffrax's
    step, so it works inside `diffeqsolve` with any step-size controller and `SaveAt`.
    """

    def step(self, terms, t0, t1, y0, args, solver_state, made_jump):
        # Only the term's public interface (vf, contr, prod) is used, which every term
        # that diffeqsolve hands a solver provides (it wraps the user's ODETerm).
        if solver_state is None:
            return super().step(terms, t0, t1, y0, args, solver_state, made_jump)
        tableau = _explicit_tableau(self)
        b_error = tuple(float(x) for x in self.tableau.b_error)
        first_step, f0 = solver_state
        f0 = jax.lax.cond(first_step | made_jump, lambda: terms.vf(t0, y0, args), lambda: f0)
        control = terms.contr(t0, t1)

        def k_of(vf):
            return terms.prod(vf, control)

        last = len(tableau.a_lower) - 1
        y1, ks = rk_stages(terms.vf, k_of, tableau, t0, t1 - t0, y0, args, f0, last)
        # First same as last: the final stage is the vector field at (t1, y1).
        f1 = terms.vf(t1, y1, args)
        ks.append(k_of(f1))
        zero = jax.tree_util.tree_map(jnp.zeros_like, y0)
        y_error = combine(zero, b_error, ks)
        k = jax.tree_util.tree_map(lambda *leaves: jnp.stack(leaves), *ks)
        dense_info = dict(y0=y0, y1=y1, k=k)
        return y1, y_error, dense_info, (jnp.array(False), f1), diffrax.RESULTS.successful


class DiffraxStepping(eqx.Module):
    """A diffrax solver behind the stepping protocol of `_runge_kutta.Dopri8`, for
    `_fixed_steps.solve_constant_steps`: `init`, `step` (diffrax's own, reporting its
    root finder's failures), `interpolate` (the solver's dense output) and `tableau`
    (for the unrolled steps that save nothing; None for implicit solvers)."""

    solver: diffrax.AbstractSolver

    @property
    def tableau(self) -> ExplicitTableau | None:
        return _explicit_tableau(self.solver)

    def init(self, vf, t0, t1, y0, args):
        return self.solver.init(diffrax.ODETerm(vf), t0, t1, y0, args)

    def step(self, vf, t0, t1, y0, args, state, made_jump):
        y1, _, dense_info, state, result = self.solver.step(
            diffrax.ODETerm(vf), t0, t1, y0, args, state, made_jump=made_jump
        )
        return y1, dense_info, state, result != diffrax.RESULTS.successful

    def interpolate(self, dense, t0, t1, t):
        return self.solver.interpolation_cls(t0=t0, t1=t1, **dense).evaluate(t)


# Dopri8 with 32 steps per drive period: error 7e-10 at t = 200 on the paper's problem
# (8 amplitudes in [1.30, 1.40]; at most 2.4e-9 over 51) against DOP853 at rtol 1e-13,
# 400-1400x smaller than scipy odeint's defaults (1e-6), for the same number of
# vector-field evaluations as Tsit5 at 64 steps (error 2e-7). Measured by
# benchmarks/solver_choice.py and docs/design.md.
DEFAULT_SOLVER = _UnrolledDopri8()
