"""The unrolled explicit Runge-Kutta steps in `_stepping.py` against diffrax's own.

Reference: diffrax's generic `solver.step` on the same tableau. Both compute the same
sums in a different order, so they agree to rounding: after 96 steps of a non-chaotic
problem (A = 1.2, period 1) the difference is a few hundred ulps of values of order 1,
hence the 1e-11 bound in float64 (1e-4 in float32, where one ulp is 1.2e-7).
"""

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import DENSE_SAVES

import jaxpend
from jaxpend._integration import stepping as _stepping
from jaxpend._integration.diffrax_solvers import UnrolledDopri8, explicit_tableau
from jaxpend._integration.stepping import PhaseTime, advance_one_period
from jaxpend._numerics.runge_kutta import DOPRI8, explicit_rk_step
from jaxpend.models import cast_model

TOL = {"float64": 1e-11, "float32": 1e-4}


def _periods(solver, model, y0, generic):
    term = diffrax.ODETerm(PhaseTime(model, model.drive_period))
    original = _stepping.tableau_of
    if generic:
        _stepping.tableau_of = lambda solver: None
    try:
        fn = jax.jit(
            lambda y: jax.lax.fori_loop(
                0, 3, lambda k, y: advance_one_period(term, solver, 32, y, k), y
            )
        )
        return np.asarray(fn(y0))
    finally:
        _stepping.tableau_of = original


# Every tableau in float64; float32 for Dopri8's, the default and the largest. The
# unrolled step's float32 arithmetic (Python-float coefficients on float32 stages) is
# the same code for every tableau, and the generic side is diffrax's own step, so
# Tsit5's and Heun's float32 cases would check nothing that Dopri8's does not.
@pytest.mark.parametrize(
    "solver, precision",
    [
        pytest.param(diffrax.Dopri8(), "float64", id="dopri8-float64"),
        pytest.param(diffrax.Tsit5(), "float64", id="tsit5-float64"),
        pytest.param(diffrax.Heun(), "float64", id="heun-float64"),
        pytest.param(diffrax.Dopri8(), "float32", id="dopri8-float32"),
    ],
)
def test_advance_one_period_matches_diffrax_step(solver, precision):
    dtype = jnp.float64 if precision == "float64" else jnp.float32
    model = cast_model(jaxpend.DampedDrivenPendulum(A=jnp.asarray([1.2, 1.25])), dtype)
    y0 = jnp.stack([jnp.full((2,), 0.5, dtype), jnp.zeros((2,), dtype)])
    fast = _periods(solver, model, y0, generic=False)
    slow = _periods(solver, model, y0, generic=True)
    assert fast.dtype == np.dtype(precision)
    np.testing.assert_allclose(fast, slow, rtol=0, atol=TOL[precision])


def test_unrolled_dopri8_in_diffeqsolve_matches_dopri8():
    """Same error estimate (hence the same adaptive steps) and dense output (saves
    between steps) as diffrax's Dopri8; one adaptive run checks both. The default
    solver under an adaptive controller is this one."""
    # Three members, helpers.DENSE_SAVES saves: the default solver's run is the program
    # of test_solve's adaptive batch-mates test (which differs in t1 only).
    model = jaxpend.DampedDrivenPendulum(A=jnp.asarray([1.2, 1.25, 1.35]))
    controller = diffrax.PIDController(rtol=1e-8, atol=1e-8)
    kwargs = dict(t1=30.0, n_save=DENSE_SAVES, stepsize_controller=controller)
    fast = jaxpend.simulate(model, **kwargs)
    slow = jaxpend.simulate(model, solver=diffrax.Dopri8(), **kwargs)
    np.testing.assert_array_equal(fast.stats["num_steps"], slow.stats["num_steps"])
    np.testing.assert_allclose(fast.ys, slow.ys, rtol=0, atol=1e-11)
    assert isinstance(UnrolledDopri8(), diffrax.Dopri8)


def test_explicit_rk_step_equals_the_solver_step_bit_for_bit():
    """`_fixed_steps.py` mixes both within one run (steps without a save take the
    unrolled one), which is sound only if they give the same state to the last bit."""
    model = jaxpend.DampedDrivenPendulum(A=jnp.linspace(1.2, 1.5, 64))
    y = jnp.stack([jnp.linspace(-3.0, 3.0, 64), jnp.linspace(-2.0, 2.0, 64)])
    term = diffrax.ODETerm(model)
    t0 = jnp.asarray(12.1)
    t1 = t0 + 3 * np.pi / 32

    def unrolled(y):
        assert explicit_tableau(diffrax.Dopri8()) == DOPRI8.tableau
        return explicit_rk_step(term.vf, DOPRI8.tableau, t0, t1 - t0, y, None)

    def solver_step(y):
        solver = UnrolledDopri8()
        state = solver.init(term, t0, t1, y, None)
        return solver.step(term, t0, t1, y, None, state, made_jump=True)[0]

    np.testing.assert_array_equal(jax.jit(unrolled)(y), jax.jit(solver_step)(y))
