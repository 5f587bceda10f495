"""The models: each against scipy's DOP853, their construction checks and batches, the
pendulum against its analytic solutions and invariants, and a user's own model.

Each model's physical property of its own (energy, limit cycle, entrainment, Kapitza's
stability) is in test_model_properties.py.
"""

from typing import ClassVar

import diffrax
import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import dop853, duffing_rhs, parametric_rhs, pendulum_rhs, van_der_pol_rhs
from scipy.special import ellipk

import jaxpend
from jaxpend.models import as_parameter
from jaxpend.models._base import parameter_names


def test_oscillator_matches_cosine():
    # x(t) = x0 cos(sqrt(k/m) t); Dopri8 with 32 steps per period has a per-period error
    # ~1e-11 relative, so 5 periods of an amplitude-5 oscillation stay within 1e-8.
    # diffrax's Dopri8 (the default's tableau) as `jaxpend paper` calls it for the paper's
    # figs. 2, 3 (`_paper/results.py`): one compiled program for this test and
    # tests/test_paper.py's run. The default Dopri8 is checked on every model below.
    sol = jaxpend.simulate(
        jaxpend.SpringOscillator(k=9.0, m=1.0),
        (5.0, 0.0),
        0.0,
        10.0,
        n_save=1000,
        solver=diffrax.Dopri8(),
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
    # (A batched omega, a drive period per member, is checked against an analytic
    # solution by the user-model test below.)
    model = jaxpend.DampedDrivenPendulum(
        A=jnp.linspace(1.0, 1.5, 7)[:, None], beta=jnp.array([0.4, 0.5])[None, :]
    )
    # Saved at whole drive periods (step ends): a shapes test needs no dense output, and
    # its program is then about half the size (the dense path is the DOP853 test's).
    # Heun's two stages for the same reason: the shapes are the loop's, whatever the
    # tableau (the default Dopri8 on a batch: test_model_agrees_with_dop853).
    sol = jaxpend.simulate(
        model, (0.5, 0.0), 0.0, 20.0, ts=3 * np.pi * np.arange(3), solver=diffrax.Heun()
    )
    assert sol.ys.shape == (7, 2, 3, 2)
    assert sol.status.shape == (7, 2)


# ---------------------------------------------------------------------------------------
# Every built-in model against scipy's DOP853 (rtol = atol = 1e-12) of the same equation,
# written again in numpy in helpers.py, with jaxpend's defaults: Dopri8, 32 fixed steps
# per drive period. Each batch has three values of one parameter, the others default.
#
# Tolerances are per member, about 3x the error measured on this machine (listed on
# each line). Unless said otherwise that error is the 32-step run's own: the same run at
# 256 steps per period is within the reference's error of the reference. Horizons are a
# few drive periods: the error of the chaotic members (pendulum A = 1.07 and 1.5,
# Duffing gamma = 0.5) grows ~2.5x per period, and ~1000x in the 7th period at A = 1.5
# (measured period by period), so that a longer comparison would measure the chaos,
# not the method.
#
# "step ends" are the saves at multiples of T/8, ends of steps (T/32 each): the method's
# own error. "between steps" are saves in the middle of every step, through diffrax's
# dense output of Dopri8, whose error is up to 30x larger at 32 steps per period.
MODEL_CASES = {
    # name: (class, numpy field, parameter, its values, drive periods, tolerances of
    # the step ends, tolerances between steps)
    "pendulum": (
        jaxpend.DampedDrivenPendulum,
        pendulum_rhs,
        "A",
        (0.5, 1.07, 1.5),
        3,
        # measured 6.6e-12, 1.8e-9, 4.3e-9
        (2e-11, 5e-9, 1.5e-8),
        # measured 3.8e-10, 1.8e-8, 2.8e-8
        (1.5e-9, 5e-8, 1e-7),
    ),
    "duffing": (
        jaxpend.Duffing,
        duffing_rhs,
        "gamma",
        (0.2, 0.35, 0.5),
        4,
        # measured 5.0e-11, 7.4e-11, 4.7e-10
        (1.5e-10, 2.5e-10, 1.5e-9),
        # measured 9.3e-10, 1.5e-9, 1.6e-9
        (3e-9, 5e-9, 5e-9),
    ),
    "vanderpol": (
        jaxpend.VanDerPol,
        van_der_pol_rhs,
        "mu",
        (0.5, 1.0, 2.0),
        4,
        # measured 1.5e-9, 2.9e-8, 2.7e-6: the fast jumps of the relaxation oscillation
        # at mu = 2 are coarse for T/32 steps (the 256-step run is within 3e-11)
        (5e-9, 1e-7, 1e-5),
        # measured 4.0e-8, 4.7e-7, 1.1e-5
        (1.5e-7, 1.5e-6, 3.5e-5),
    ),
    "parametric": (
        jaxpend.ParametricPendulum,
        parametric_rhs,
        "a",
        (0.005, 0.01, 0.02),
        40,  # 0.4 s at 100 Hz; theta' up to 7 rad/s in the micromotion
        # measured 2.2e-11, 2.3e-10, 1.6e-10, all the reference's own error over its
        # ~1000 steps through 40 fast periods: 32 and 256 steps agree to 2.3e-11
        (1e-10, 1e-9, 5e-10),
        # measured 3.5e-11, 2.4e-10, 1.1e-9 (32 - 256: 3.5e-11)
        (1e-10, 1e-9, 3e-9),
    ),
}


def _save_times(model, periods):
    """Step ends (multiples of T/8) and middles of steps over `periods` drive periods,
    in one array (one compiled program per model), and the mask of the step ends."""
    period = float(model.drive_period)
    ends = np.arange(8 * periods + 1) * (period / 8)
    middles = (np.arange(32 * periods) + 0.5) * (period / 32)
    ts = np.concatenate([ends, middles])
    order = np.argsort(ts, kind="stable")
    is_end = np.arange(ts.size) < ends.size
    return ts[order], is_end[order], periods * period


@pytest.mark.parametrize("name", list(MODEL_CASES))
def test_model_agrees_with_dop853(name):
    cls, rhs, parameter, values, periods, tol_ends, tol_between = MODEL_CASES[name]
    model = cls(**{parameter: jnp.asarray(values)})
    ts, is_end, t1 = _save_times(model, periods)
    y0 = cls.initial_state
    sol = jaxpend.simulate(model, y0, 0.0, t1, ts=ts)
    assert sol.ys.shape == (len(values), len(ts), 2)
    for member, value in enumerate(values):
        reference = dop853(rhs(**{parameter: value}), y0, ts)
        error = np.max(np.abs(np.asarray(sol.ys[member]) - reference), axis=1)
        ends, between = error[is_end].max(), error[~is_end].max()
        assert ends < tol_ends[member], f"{parameter}={value}: {ends:.2e} at step ends"
        assert between < tol_between[member], f"{parameter}={value}: {between:.2e} between"


# ---------------------------------------------------------------------------------------
# Construction: every field is checked when the model is built.
ALL_MODELS = [
    jaxpend.DampedDrivenPendulum,
    jaxpend.Duffing,
    jaxpend.VanDerPol,
    jaxpend.ParametricPendulum,
]


def _fields(cls):
    return parameter_names(cls())


def test_registry_names_the_four_models():
    assert jaxpend.models.MODELS == {
        "pendulum": jaxpend.DampedDrivenPendulum,
        "duffing": jaxpend.Duffing,
        "vanderpol": jaxpend.VanDerPol,
        "parametric": jaxpend.ParametricPendulum,
    }


@pytest.mark.parametrize(
    "cls,field",
    [(cls, field) for cls in ALL_MODELS for field in _fields(cls)],
    ids=lambda x: x if isinstance(x, str) else x.__name__,
)
@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
def test_non_finite_field_is_refused_by_name(cls, field, bad):
    with pytest.raises(ValueError, match=rf"^{field} must be finite, got {bad!r}"):
        cls(**{field: bad})
    # One bad member spoils the batch: the message names the field and the array.
    with pytest.raises(ValueError, match=rf"^{field} must be finite, got an array of shape \(3,\)"):
        cls(**{field: np.array([1.0, bad, 2.0])})


@pytest.mark.parametrize(
    "cls,field",
    [(cls, field) for cls in ALL_MODELS for field in cls.positive],
    ids=lambda x: x if isinstance(x, str) else x.__name__,
)
@pytest.mark.parametrize("bad", [0.0, -1.5])
def test_non_positive_field_in_positive_is_refused_by_name(cls, field, bad):
    with pytest.raises(ValueError, match=rf"^{field} must be > 0, got {bad!r}"):
        cls(**{field: bad})


@pytest.mark.parametrize("cls", ALL_MODELS, ids=lambda c: c.__name__)
def test_fields_outside_positive_take_zero_and_negative_values(cls):
    # Zero damping or drive, a negative stiffness (Duffing's double well) are physical.
    free = [f for f in _fields(cls) if f not in cls.positive]
    assert free, "every model has parameters that may vanish"
    for field in free:
        for value in (0.0, -0.5):
            assert float(getattr(cls(**{field: value}), field)) == value
    # `positive` names real fields (a misspelt name would check nothing).
    assert set(cls.positive) <= set(_fields(cls))
    assert "omega" in cls.positive


def test_a_batch_of_three_equals_three_single_runs():
    # The batch of the DOP853 test above (same shapes, so its compiled program is reused).
    # One model makes the claim: members are kept apart by the integration loop, the
    # same for every model (each model's own arithmetic on a batched parameter is checked
    # member by member against DOP853 above); the pendulum's chaotic members amplify any
    # cross-talk most. Each model's single run would be a program of its own.
    name = "pendulum"
    cls, _, parameter, values, periods, _, _ = MODEL_CASES[name]
    batch = cls(**{parameter: jnp.asarray(values)})
    ts, _, t1 = _save_times(batch, periods)
    together = jaxpend.simulate(batch, cls.initial_state, 0.0, t1, ts=ts)
    assert together.status.shape == (3,)
    for member, value in enumerate(values):
        # The parameter given per member, as in the batch (shared, a 0-d value's terms
        # are computed once, in scalar code, and may round otherwise: docs/design.md,
        # section 1): both batches are padded to the same loop code, so the same bits.
        alone = cls(**{parameter: jnp.asarray([value])})
        alone = jaxpend.simulate(alone, cls.initial_state, 0.0, t1, ts=ts)
        assert alone.ys.shape == (1, len(ts), 2)
        np.testing.assert_array_equal(together.ys[member], alone.ys[0], err_msg=f"{value}")


# ---------------------------------------------------------------------------------------
# A user's own model: nothing from jaxpend but the base class.
class ForcedLinearOscillator(jaxpend.DrivenModel):
    """x'' + c x' + k x = F cos(w t)."""

    c: jnp.ndarray = eqx.field(default=0.2, converter=as_parameter)
    k: jnp.ndarray = eqx.field(default=1.0, converter=as_parameter)
    F: jnp.ndarray = eqx.field(default=3.0, converter=as_parameter)
    w: jnp.ndarray = eqx.field(default=1.3, converter=as_parameter)

    state_names: ClassVar[tuple[str, ...]] = ("x", "v")
    initial_state: ClassVar[tuple[float, ...]] = (0.0, 0.0)
    positive: ClassVar[tuple[str, ...]] = ("k", "w")

    def __call__(self, t, y, args=None):
        x, v = y[0], y[1]
        dv_dt = self.F * jnp.cos(self.w * t) - self.c * v - self.k * x
        return jnp.stack(jnp.broadcast_arrays(v, dv_dt))

    @property
    def drive_period(self):
        return 2 * jnp.pi / self.w


def _steady_state(model, t):
    """x = Re(U e^{i w t}), U = F / (k - w^2 + i c w), and its velocity."""
    c, k, force, w = (np.asarray(getattr(model, f))[..., None] for f in ("c", "k", "F", "w"))
    amplitude = force / (k - w**2 + 1j * c * w)
    phasor = amplitude * np.exp(1j * w * t)
    return phasor.real, (1j * w * phasor).real


# The amplitudes |U| = 4.1, 2.2 and 6.5 exceed pi on purpose: x is not an angle (the
# model declares none), and nothing may wrap it. The transient decays like exp(-c t / 2):
# exp(-0.1 * 60 T) <= 3e-13 for these members (T >= 4.4 s).
USER_BATCH = {"w": np.array([1.3, 0.8, 1.1]), "F": np.array([3.0, 1.0, 1.5])}
TRANSIENT_PERIODS = 60


def test_user_model_is_checked_like_the_built_in_ones():
    with pytest.raises(ValueError, match=r"^k must be > 0, got 0.0"):
        ForcedLinearOscillator(k=0.0)
    with pytest.raises(ValueError, match=r"^F must be finite"):
        ForcedLinearOscillator(F=np.nan)


def test_user_model_simulates_to_its_analytic_steady_state():
    # A batched w means a drive period per member; each gets its own steps of T / 32
    # (diffeqsolve vmapped over the members, not the shared-step loop).
    model = ForcedLinearOscillator(**USER_BATCH)
    t_end = TRANSIENT_PERIODS * 2 * np.pi / 0.8
    ts = np.linspace(t_end - 10.0, t_end, 41)
    sol = jaxpend.simulate(model, model.initial_state, 0.0, t_end, ts=ts)
    x, v = _steady_state(model, ts)
    # Measured 9.8e-10 at most: these saves fall between steps, where diffrax's dense
    # output of Dopri8 is ~400x less accurate than the step ends (see the stroboscope
    # below); 64 steps per period give 1.5e-11. The transient left is below 3e-13.
    np.testing.assert_allclose(sol.ys[..., 0], x, rtol=0, atol=3e-9)
    np.testing.assert_allclose(sol.ys[..., 1], v, rtol=0, atol=3e-9)


def test_user_model_stroboscope_samples_the_steady_state_at_phase_zero():
    model = ForcedLinearOscillator(**USER_BATCH)
    section = jaxpend.stroboscope(model, transient=TRANSIENT_PERIODS, samples=4)
    x, v = _steady_state(model, np.zeros(1))  # t = k T: drive phase 0
    assert section.ys.shape == (3, 4, 2)
    # Step ends, no interpolation: measured 2.4e-12 at most.
    np.testing.assert_allclose(section.ys[..., 0], np.broadcast_to(x, (3, 4)), rtol=0, atol=1e-11)
    np.testing.assert_allclose(section.ys[..., 1], np.broadcast_to(v, (3, 4)), rtol=0, atol=1e-11)
