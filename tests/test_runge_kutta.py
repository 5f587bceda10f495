"""`_runge_kutta.py`: jaxpend's own Dopri8 against diffrax's, bit for bit.

The default `simulate` path steps `DOPRI8` without importing diffrax. It must be the
same method to the last bit, not merely to rounding: the same coefficients (compared
exactly with diffrax's), the same step (compared with the package's unrolled diffrax
solver, whose sums are in the same order) and the same dense output (compared with
diffrax's own interpolation evaluated on the same stages).
"""

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import DENSE_SAVES

import jaxpend
from jaxpend._integration.diffrax_solvers import UnrolledDopri8, explicit_tableau
from jaxpend._integration.fixed_steps import constant_step_plan
from jaxpend._numerics.runge_kutta import DOPRI8, state_shaped
from jaxpend.models import cast_model


def test_coefficients_are_diffrax_dopri8s_exactly():
    theirs = explicit_tableau(diffrax.Dopri8())
    assert DOPRI8.tableau == theirs  # tuples of floats, compared exactly
    np.testing.assert_array_equal(
        np.asarray(DOPRI8.dense_coefficients), diffrax.Dopri8.interpolation_cls.eval_coeffs
    )


def _problem(dtype):
    model = cast_model(jaxpend.DampedDrivenPendulum(A=jnp.asarray([1.2, 1.35, 1.5])), dtype)
    y0 = jnp.stack([jnp.asarray([0.5, -2.0, 3.0], dtype), jnp.asarray([0.0, 1.0, -0.5], dtype)])
    return model, y0


@pytest.mark.parametrize("dtype", [jnp.float64, jnp.float32])
def test_step_and_dense_output_equal_diffrax_bit_for_bit(dtype):
    model, y0 = _problem(dtype)
    t0, t1 = jnp.asarray(0.7, dtype), jnp.asarray(0.7 + 3 * np.pi / 32, dtype)
    save = jnp.asarray(0.81, dtype)
    vf = state_shaped(model)
    term = diffrax.ODETerm(model)

    @jax.jit
    def ours(y):
        state = DOPRI8.init(vf, t0, t1, y, None)
        y1, dense, _, failed = DOPRI8.step(vf, t0, t1, y, None, state, made_jump=True)
        return y1, DOPRI8.interpolate(dense, t0, t1, save), dense[1], failed

    @jax.jit
    def theirs(y):
        solver = UnrolledDopri8()
        state = solver.init(term, t0, t1, y, None)
        y1, _, info, _, _ = solver.step(term, t0, t1, y, None, state, made_jump=True)
        interpolation = diffrax.Dopri8.interpolation_cls(t0=t0, t1=t1, **info)
        return y1, interpolation.evaluate(save), info["k"]

    y1, at_save, k, failed = ours(y0)
    y1_ref, at_save_ref, k_ref = theirs(y0)
    assert k.shape == (14, *y0.shape) and not bool(failed)
    np.testing.assert_array_equal(y1, y1_ref)
    np.testing.assert_array_equal(k, k_ref)
    np.testing.assert_array_equal(at_save, at_save_ref)


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_simulate_default_equals_the_diffrax_solver_bit_for_bit(precision):
    """Off-grid saves (dense output) and on-grid saves, against the same loop stepping
    the package's diffrax Dopri8."""
    # helpers.DENSE_SAVES dense saves of three members, and 4 on-grid ones, which
    # test_fixed_steps.py's whole-period run shares.
    model = jaxpend.DampedDrivenPendulum(A=jnp.asarray([1.2, 1.35, 1.5]))
    # simulate rounds the step T / 32 to the precision before it plans the steps, so
    # whole periods are step ends as 32 such steps: in float32, 3 pi k falls between
    # step ends, and the "on-grid" case would take the dense output too.
    dt = float(np.asarray(float(model.drive_period) / 32, precision))
    dense = dict(t1=30.0, n_save=DENSE_SAVES)
    on_grid = dict(ts=32 * dt * np.arange(4), t1=10.0 * np.pi)
    assert not constant_step_plan(0.0, dense["t1"], dt, np.linspace(0.0, 30.0, DENSE_SAVES))[2]
    assert constant_step_plan(0.0, on_grid["t1"], dt, on_grid["ts"])[2]
    for kwargs in (dense, on_grid):
        ours = jaxpend.simulate(model, precision=precision, **kwargs)
        theirs = jaxpend.simulate(model, solver=UnrolledDopri8(), precision=precision, **kwargs)
        assert ours.ys.dtype == np.dtype(precision)
        np.testing.assert_array_equal(ours.ys, theirs.ys)
