"""The models against analytic solutions and invariants."""

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.special import ellipk

import jaxpend


def test_oscillator_matches_cosine():
    # x(t) = x0 cos(sqrt(k/m) t); Dopri8 with 32 steps per period has a per-period error
    # ~1e-11 relative, so 5 periods of an amplitude-5 oscillation stay within 1e-8.
    sol = jaxpend.simulate(
        jaxpend.SpringOscillator(k=9.0, m=1.0), (5.0, 0.0), 0.0, 10.0, n_save=1000
    )
    ts = np.asarray(sol.ts)
    np.testing.assert_allclose(sol.ys[:, 0], 5.0 * np.cos(3.0 * ts), atol=1e-8)
    np.testing.assert_allclose(sol.ys[:, 1], -15.0 * np.sin(3.0 * ts), atol=1e-8)


def test_oscillator_period_is_two_pi_over_three():
    assert float(jaxpend.SpringOscillator(k=9.0, m=1.0).period) == pytest.approx(2 * np.pi / 3)


def _undamped(theta0, steps_per_period=32):
    model = jaxpend.DampedDrivenPendulum(beta=0.0, A=0.0)
    sol = jaxpend.simulate(
        model, (theta0, 0.0), 0.0, 40.0, n_save=8001, steps_per_period=steps_per_period
    )
    return np.asarray(sol.ts), np.asarray(sol.ys)


def _energy_drift(ys):
    # E = v^2 / 2 - (g/L) cos(theta) is conserved without damping or drive.
    energy = 0.5 * ys[:, 1] ** 2 - np.cos(ys[:, 0])
    return np.max(np.abs(energy - energy[0]))


def _period_from_velocity_sign_changes(ts, v):
    """Period from successive downward zero crossings of v, linearly interpolated."""
    down = np.nonzero((v[:-1] > 0) & (v[1:] <= 0))[0]
    crossings = ts[down] + (ts[down + 1] - ts[down]) * v[down] / (v[down] - v[down + 1])
    return np.mean(np.diff(crossings))


@pytest.mark.parametrize("theta0", [0.5, 2.0, 3.0])
def test_undamped_pendulum_conserves_energy_and_has_the_exact_period(theta0):
    ts, ys = _undamped(theta0)
    # The default step (T_drive / 32 = 0.29 s) is coarse for the fast swing through the
    # bottom near the separatrix (theta0 = 3): the global error of Dopri8 there is ~3e-8.
    # Doubling the steps must shrink the drift like an order-8 method (>= 2^5 to leave
    # room for the pre-asymptotic regime), which shows it is truncation error, not a leak.
    drift = _energy_drift(ys)
    assert drift < 5e-8
    assert _energy_drift(_undamped(theta0, steps_per_period=64)[1]) < drift / 2**5
    # T = 4 sqrt(L/g) K(m), m = sin^2(theta0/2). The linear interpolation of the crossing
    # over a save interval of 0.005 s costs ~1e-6 s in each crossing time.
    exact = 4.0 * ellipk(np.sin(theta0 / 2) ** 2)
    assert _period_from_velocity_sign_changes(ts, ys[:, 1]) == pytest.approx(exact, abs=2e-5)


def test_small_angle_limit():
    # theta = theta0 cos(t) to first order; the neglected cubic term of sin shifts the
    # frequency by theta0^2 / 16, a phase error of 2.5e-4 rad by t = 40 s at theta0 = 1e-2.
    theta0 = 1e-2
    ts, ys = _undamped(theta0)
    np.testing.assert_allclose(ys[:, 0], theta0 * np.cos(ts), atol=theta0 * 4e-4)


def test_parameters_broadcast_into_a_batch():
    model = jaxpend.DampedDrivenPendulum(
        A=jnp.linspace(1.0, 1.5, 7)[:, None], omega=jnp.array([0.6, 0.7])[None, :]
    )
    sol = jaxpend.simulate(model, (0.5, 0.0), 0.0, 10.0, n_save=11)
    assert sol.ys.shape == (7, 2, 11, 2)
    assert sol.status.shape == (7, 2)


@pytest.mark.parametrize(
    "name,value", [("L", -1.0), ("g", 0.0), ("omega", -0.1), ("A", np.nan), ("beta", np.inf)]
)
def test_bad_parameters_are_refused(name, value):
    with pytest.raises(ValueError, match=name):
        jaxpend.DampedDrivenPendulum(**{name: value})
