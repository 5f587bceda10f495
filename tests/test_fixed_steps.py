"""The plain constant-step loop of `_fixed_steps.py` against `diffeqsolve`.

Where t1 - t0 is a whole number of steps, diffrax's `ConstantStepSize` takes the same
steps as the loop, and both evaluate the same `solver.step` and dense interpolation, so
they agree to rounding: a few ulps per step, hence 1e-13 in float64 after 40 steps of a
regular member (1e-5 in float32).
"""

import diffrax
import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest

import jaxpend
from jaxpend._integration.diffrax_solvers import DiffraxStepping
from jaxpend._integration.fixed_steps import constant_step_plan, solve_constant_steps
from jaxpend._numerics.runge_kutta import DOPRI8, state_shaped
from jaxpend.models import cast_model

TOL = {"float64": 1e-13, "float32": 1e-5}
DT = 3 * np.pi / 32  # the paper's drive period in 32 steps


def _traced(dtype, t0, t1, dt, n_steps):
    """The span and step count as `simulate` passes them: arrays, traced under jit, so
    that spans with the same number of saves share one program (here: the dense loop of
    Dopri8 in both tests below)."""
    return (*(np.asarray(x, dtype) for x in (t0, t1, dt)), np.asarray(n_steps, np.int32))


def test_plan_counts_steps_and_assigns_each_save_to_its_step():
    n_steps, step_of_save, on_grid = constant_step_plan(
        0.0, 1.0, 0.3, np.array([0.0, 0.3, 0.31, 0.95, 1.0])
    )
    # Steps end at 0.3, 0.6, 0.9 and 1.0 (a short last step); a save on a step's end
    # belongs to that step, t0 to the first. 0.31 and 0.95 need the dense output.
    assert n_steps == 4 and not on_grid
    np.testing.assert_array_equal(step_of_save, [0, 0, 1, 3, 3])


def test_plan_on_grid_when_every_save_is_t0_or_a_step_end():
    n_steps, step_of_save, on_grid = constant_step_plan(
        0.0, 1.0, 0.3, np.array([0.0, 0.3, 0.6 + 1e-16, 1.0])
    )
    # On the grid, t0 is saved before the first step (step -1); 8 ulps count as the end.
    assert n_steps == 4 and on_grid
    np.testing.assert_array_equal(step_of_save, [-1, 0, 1, 3])
    assert not constant_step_plan(0.0, 1.0, 0.3, np.array([0.6 + 1e-12]))[2]


def test_plan_merges_a_last_step_shorter_than_a_millionth_of_dt():
    assert constant_step_plan(0.0, 3 * 0.3 + 1e-9, 0.3, np.array([0.9]))[0] == 3
    assert constant_step_plan(0.0, 3 * 0.3 + 1e-4, 0.3, np.array([0.9]))[0] == 4


_OWN_DOPRI8 = (diffrax.Dopri8(), DOPRI8)
_TSIT5 = (diffrax.Tsit5(), DiffraxStepping(diffrax.Tsit5()))
_HEUN = (diffrax.Heun(), DiffraxStepping(diffrax.Heun()))


# Every tableau in float64; float32 for jaxpend's own Dopri8 and for one diffrax solver
# behind DiffraxStepping (Tsit5: first-same-as-last, with its own dense output). The
# loop's float32 arithmetic (times, saves) is the same for every method, and the
# wrapper's too, so Heun's float32 case would check nothing that these do not. The
# unrolled diffrax Dopri8 behind the wrapper is no case of its own: in this loop it
# equals DOPRI8 to the last bit, for saves between steps and on step ends, in both
# precisions
# (test_runge_kutta.py::test_simulate_default_equals_the_diffrax_solver_bit_for_bit),
# and DOPRI8's loop is compared with diffeqsolve here; the wrapper's own code (its step,
# its dense output) is compared through Tsit5's and Heun's cases.
@pytest.mark.parametrize(
    "solver, method, precision",
    [
        pytest.param(*_OWN_DOPRI8, "float64", id="own-dopri8-float64"),
        pytest.param(*_TSIT5, "float64", id="tsit5-float64"),
        pytest.param(*_HEUN, "float64", id="heun-float64"),
        pytest.param(*_OWN_DOPRI8, "float32", id="own-dopri8-float32"),
        pytest.param(*_TSIT5, "float32", id="tsit5-float32"),
    ],
)
def test_loop_matches_diffeqsolve_with_constant_steps(solver, method, precision):
    dtype = jnp.float64 if precision == "float64" else jnp.float32
    model = cast_model(jaxpend.DampedDrivenPendulum(A=jnp.asarray([1.2, 1.35])), dtype)
    y0 = jnp.stack([jnp.full((2,), 0.5, dtype), jnp.zeros((2,), dtype)])
    t1 = 40 * DT
    # Saves on step ends, between steps, two inside one step, and at both ends.
    save_ts = np.array([0.0, 0.5 * DT, DT, 7.25 * DT, 7.75 * DT, 20 * DT, 33.9 * DT, t1])
    term = diffrax.ODETerm(model)
    reference = diffrax.diffeqsolve(
        term,
        solver,
        jnp.asarray(0.0, dtype),
        jnp.asarray(t1, dtype),
        jnp.asarray(DT, dtype),
        y0,
        saveat=diffrax.SaveAt(ts=jnp.asarray(save_ts, dtype)),
        max_steps=64,
    )
    n_steps, step_of_save, on_grid = constant_step_plan(0.0, t1, DT, save_ts)
    assert n_steps == 40 == int(reference.stats["num_steps"]) and not on_grid
    t0_, t1_, dt_, n_steps_ = _traced(dtype, 0.0, t1, DT, n_steps)
    ys, failed = eqx.filter_jit(solve_constant_steps)(
        state_shaped(model),
        method,
        t0_,
        t1_,
        dt_,
        y0,
        jnp.asarray(save_ts, dtype),
        step_of_save,
        n_steps_,
    )
    assert ys.dtype == dtype and not bool(failed)
    np.testing.assert_allclose(ys, reference.ys, rtol=0, atol=TOL[precision])


def test_simulate_steps_land_on_whole_drive_periods():
    """Steps are T / steps_per_period from t0, so a save at a whole drive period is a step
    end (no interpolation), even when t1 is not: it matches the stroboscope's sample,
    which is integrated in drive periods, to rounding."""
    # The members of test_runge_kutta's on-grid case, with as many saves (four, all on
    # step ends): its compiled program (t1 is traced).
    model = jaxpend.DampedDrivenPendulum(A=jnp.asarray([1.2, 1.35, 1.5]))
    period = 3 * np.pi
    sol = jaxpend.simulate(model, ts=period * np.arange(1, 5), t1=4 * period + 1.0)
    section = jaxpend.stroboscope(model, transient=1, samples=4)
    np.testing.assert_allclose(
        jaxpend.wrap_angle(sol.ys[..., 0]), section.theta, rtol=0, atol=1e-12
    )
    np.testing.assert_allclose(sol.ys[..., 1], section.v, rtol=0, atol=1e-12)


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_saves_on_step_ends_equal_the_dense_output_there(precision):
    """The on-grid loop saves each state as its step reaches it; the dense loop
    interpolates at the same times. Dopri8's interpolant meets the step's end state to
    rounding, so both agree to 1e-13 (float32: 1e-5)."""
    dtype = jnp.float64 if precision == "float64" else jnp.float32
    model = cast_model(jaxpend.DampedDrivenPendulum(A=jnp.asarray([1.2, 1.35])), dtype)
    y0 = jnp.stack([jnp.full((2,), 0.5, dtype), jnp.zeros((2,), dtype)])
    t1 = 40.5 * DT  # a short last step
    # With a repeat; eight saves, as in the test above, so that the dense run below is
    # its program (own-dopri8).
    save_ts = np.array([0.0, DT, 2 * DT, 7 * DT, 20 * DT, 32 * DT, 32 * DT, t1])
    n_steps, step_of_save, on_grid = constant_step_plan(0.0, t1, DT, save_ts)
    assert on_grid and n_steps == 41
    dense_plan = np.minimum(np.maximum(step_of_save, 0), n_steps - 1)
    solve = eqx.filter_jit(solve_constant_steps)
    t0_, t1_, dt_, n_steps_ = _traced(dtype, 0.0, t1, DT, n_steps)
    args = (state_shaped(model), DOPRI8, t0_, t1_, dt_, y0, jnp.asarray(save_ts, dtype))
    on_grid_ys, _ = solve(*args, step_of_save, n_steps_, on_grid=True)
    dense_ys, _ = solve(*args, dense_plan, n_steps_)
    assert on_grid_ys.dtype == dtype
    np.testing.assert_array_equal(on_grid_ys[0], y0)
    np.testing.assert_allclose(on_grid_ys, dense_ys, rtol=0, atol=TOL[precision])
