"""Constant steps shared by a whole batch: a diffrax solver stepped in one plain loop.

`simulate`'s default (constant steps, one drive period shared by the batch) needs
nothing of `diffeqsolve` beyond the solver's `step` and its dense interpolation:
there is no step-size control, no event, and the step count is known before the
loop starts. `diffeqsolve` traces the step twice and wraps it in a checkpointed while
loop, which for the unrolled Dopri8 of a pendulum took 0.7 s of tracing and 0.1 s of
lowering on every process start; this loop traces the step once (0.2 s), which is
most of what separates a short `jaxpend` run from its import
(benchmarks/README.md, "levers"). The arithmetic is diffrax's own: the same
`solver.step` and `solver.interpolation_cls` at the same times, so results agree with
`diffeqsolve` to rounding (tests/test_solve.py).
"""

import jax
import jax.numpy as jnp
import numpy as np
from diffrax import RESULTS

from ._stepping import _explicit_tableau, explicit_rk_step

__all__ = ["constant_step_plan", "solve_constant_steps"]


def constant_step_plan(t0: float, t1: float, dt: float, save_ts: np.ndarray):
    """Step count and, for each save time, the step whose interval holds it.

    Step j covers [t0 + j dt, t0 + (j + 1) dt], the last one ending on t1 exactly. A
    last step shorter than a millionth of dt is merged into the one before (diffrax
    does the same within 100 ulp), so that no interval is too short for its dense
    output.

    **Returns:** `(n_steps, step_of_save)`, an int and an int array like `save_ts`.
    """
    n_steps = max(1, int(np.ceil((t1 - t0) / dt - 1e-6)))
    ends = t0 + dt * np.arange(1, n_steps + 1, dtype=float)
    ends[-1] = t1
    step_of_save = np.minimum(np.searchsorted(ends, save_ts, side="left"), n_steps - 1)
    return n_steps, step_of_save.astype(np.int32)


def solve_constant_steps(term, solver, t0, t1, dt, y0, save_ts, step_of_save, n_steps, args=None):
    """Integrate `n_steps` constant steps from t0 to t1, saving at `save_ts`.

    Must be called under `jit`; `y0` is an array (the batch's state), and every scalar
    argument may be traced, so spans with the same number of saves share one program.

    **Returns:** `(ys, failed)`: states of shape (n_save, *y0.shape), and whether the
    solver reported a failure on any step (only implicit solvers can).
    """
    dtype = y0.dtype
    t0, t1, dt = (jnp.asarray(x, dtype) for x in (t0, t1, dt))
    n_save = save_ts.shape[0]
    # A step that holds no save needs neither the dense output (stacking every stage,
    # a copy of 14 states per Dopri8 step) nor the first-same-as-last stage: for an
    # explicit tableau such steps take the cheaper unrolled step, the same arithmetic
    # to the last bit (measured 1.3x faster for 20000 members saved only at t1).
    tableau = _explicit_tableau(solver)

    def step(j, carry):
        y, state, fsal_valid, out, next_save, failed = carry
        t_start = t0 + j.astype(dtype) * dt
        # The last step ends on t1 exactly, whatever the rounding of n_steps * dt.
        t_end = jnp.where(j + 1 == n_steps, t1, t0 + (j + 1).astype(dtype) * dt)
        has_save = (next_save < n_save) & (step_of_save[jnp.minimum(next_save, n_save - 1)] == j)

        def step_and_save(y, state, out, next_save):
            # After a step without dense output the cached stage is stale: made_jump
            # asks the solver to evaluate it afresh.
            y_next, _, dense_info, state, result = solver.step(
                term, t_start, t_end, y, args, state, made_jump=~fsal_valid
            )
            interpolation = solver.interpolation_cls(t0=t_start, t1=t_end, **dense_info)

            def saves_left_in_this_step(saving):
                i, _ = saving
                return (i < n_save) & (step_of_save[jnp.minimum(i, n_save - 1)] == j)

            def save(saving):
                i, out = saving
                return i + 1, out.at[i].set(interpolation.evaluate(save_ts[i]).astype(dtype))

            next_save, out = jax.lax.while_loop(saves_left_in_this_step, save, (next_save, out))
            return y_next, state, jnp.array(True), out, next_save, result != RESULTS.successful

        def step_only(y, state, out, next_save):
            y_next = explicit_rk_step(term, tableau, t_start, t_end - t_start, y, args)
            return y_next, state, jnp.array(False), out, next_save, jnp.array(False)

        if tableau is None:
            outcome = step_and_save(y, state, out, next_save)
        else:
            outcome = jax.lax.cond(has_save, step_and_save, step_only, y, state, out, next_save)
        y, state, fsal_valid, out, next_save, step_failed = outcome
        return y, state, fsal_valid, out, next_save, failed | step_failed

    state = solver.init(term, t0, t0 + dt, y0, args)
    carry = (y0, state, jnp.array(True), jnp.zeros((n_save, *y0.shape), dtype))
    carry = (*carry, jnp.zeros((), jnp.int32), jnp.zeros((), bool))
    _, _, _, out, _, failed = jax.lax.fori_loop(0, n_steps, step, carry)
    return out, failed
