"""A physical property of each built-in model, one that fails if its equation is wrong.

- Duffing: energy conservation without damping and drive; the linear (and second-order)
  response about a well bottom to a weak drive.
- Van der Pol: the undriven limit cycle's amplitude against its Lindstedt-Poincare
  series; 1:1 entrainment inside the Arnold tongue, none outside.
- Parametric pendulum: Kapitza's stable inverted position, with its threshold from the
  averaged theory and, at larger a/L, from Mathieu's stability chart.

The damped driven pendulum's own checks (exact period, energy, small-angle limit) are in
test_models.py.
"""

import jax.numpy as jnp
import numpy as np
import pytest

import jaxpend

# ---------------------------------------------------------------------------------------
# Duffing


def test_duffing_without_damping_or_drive_conserves_its_energy():
    # H = v^2/2 + alpha x^2/2 + beta x^4/4: a hardening spring, an orbit inside the right
    # well of the double well (H < 0), and one above its barrier (H > 0, visits both).
    alpha = np.array([1.0, -1.0, -1.0])
    beta = np.array([1.0, 1.0, 1.0])
    x0 = np.array([1.5, 1.2, 1.8])
    model = jaxpend.Duffing(
        delta=0.0, gamma=0.0, alpha=jnp.asarray(alpha), beta=jnp.asarray(beta), omega=1.2
    )
    period = 2 * np.pi / 1.2  # sets only the step, T / 32 = 0.16 s
    ts = np.arange(20 * 8 + 1) * (period / 8)  # step ends over 20 periods, 105 s

    def drift(steps_per_period):
        sol = jaxpend.simulate(
            model,
            (jnp.asarray(x0), 0.0),
            0.0,
            20 * period,
            ts=ts,
            steps_per_period=steps_per_period,
        )
        x, v = np.asarray(sol.ys[..., 0]), np.asarray(sol.ys[..., 1])
        energy = v**2 / 2 + alpha[:, None] * x**2 / 2 + beta[:, None] * x**4 / 4
        return np.max(np.abs(energy - energy[:, :1]), axis=1), x

    drift32, x = drift(32)
    assert np.all(x[1] > 0) and np.min(x[2]) < -1.0  # the orbits are the ones described
    # Measured 8.8e-8, 7.7e-12, 4.3e-8: Dopri8's truncation error at T/32 steps.
    np.testing.assert_array_less(drift32, [3e-7, 3e-11, 1.5e-7])
    # Twice the steps shrink it like an order-8 method (measured 490x, 530x, 490x; >= 2^7
    # asked, to allow for the pre-asymptotic regime) down to rounding (~1e-14 over 1280
    # steps): truncation error, not a leak in the equation.
    drift64, _ = drift(64)
    np.testing.assert_array_less(drift64, np.maximum(drift32 / 2**7, 1e-13))


def test_weakly_forced_duffing_about_a_well_bottom_has_the_linear_response():
    # alpha = -1, beta = 1: the wells are at x = +-1, where u = x - 1 obeys
    #   u'' + delta u' + 2 u + 3 u^2 + u^3 = gamma cos(omega t),
    # so the linear frequency is sqrt(2) and the steady state u1 = Re(U e^{i omega t}),
    # U = gamma / (2 - omega^2 + i delta omega), |U| = gamma / sqrt((2 - omega^2)^2 +
    # (delta omega)^2). The quadratic term adds, at second order, a mean shift
    # -3/4 |U|^2 and a second harmonic Re(W e^{2 i omega t}),
    # W = -3/2 U^2 / (2 - 4 omega^2 + 2 i delta omega).
    delta, gamma = 0.3, 1e-4
    omega = np.array([0.8, 1.2, 1.4, 1.6, 2.0])  # both sides of the resonance
    model = jaxpend.Duffing(
        delta=delta, alpha=-1.0, beta=1.0, gamma=gamma, omega=jnp.asarray(omega)
    )
    # The transient decays like exp(-delta t / 2): by exp(-28) after 60 periods of the
    # fastest drive. Samples at t = k T, drive phase 0, where u1 = Re U, u1' = Re(i omega U).
    section = jaxpend.stroboscope(model, (1.0, 0.0), transient=60, samples=2)
    x, v = np.asarray(section.x[:, -1]), np.asarray(section.v[:, -1])
    U = gamma / (2 - omega**2 + 1j * delta * omega)
    W = -1.5 * U**2 / (2 - 4 * omega**2 + 2j * delta * omega)
    x1, v1 = 1 + U.real, (1j * omega * U).real
    x2, v2 = x1 - 0.75 * np.abs(U) ** 2 + W.real, v1 + (2j * omega * W).real
    first = np.maximum(np.abs(x - x1), np.abs(v - v1)) / np.abs(U)
    second = np.maximum(np.abs(x - x2), np.abs(v - v2)) / np.abs(U)
    # Relative to |U| (4.8e-5 to 2.4e-4): the linear theory misses the second-order terms,
    # ~|U| relatively (measured 2.4e-4 at most); with them the miss is third order,
    # ~|U|^2 times a resonance factor below 10 (measured 4.0e-7 at omega = 1.4, nearest
    # sqrt(2)). The integration error (< 1e-12) plays no part.
    np.testing.assert_array_less(first, 3e-4)
    np.testing.assert_array_less(second, 1e-6)


# ---------------------------------------------------------------------------------------
# Van der Pol


def _peak(x):
    """The maximum of a smooth sampled curve: the vertex of the parabola through the
    largest sample and its two neighbours."""
    j = int(np.argmax(x))
    left, top, right = x[j - 1], x[j], x[j + 1]
    return top + (left - right) ** 2 / (8 * (2 * top - left - right))


def test_van_der_pol_limit_cycle_amplitude():
    # Undriven (A = 0; omega only sets the step, T / 32 with T = 2 pi). The Lindstedt-
    # Poincare series of the amplitude is 2 + mu^2/96 - 1033 mu^4/552960 + O(mu^6): 2 by
    # averaging, as mu -> 0. At mu = 1 the known amplitude is 2.00861986 (scipy's DOP853
    # at rtol 1e-13, with events on v = 0, gives the same 9 digits, and the period
    # 6.66328686). Started at (2, 0), off the cycle by ~mu^2/96; it relaxes like
    # exp(-mu t), by exp(-25) over these 40 periods at mu = 0.1.
    mu = np.array([0.1, 0.2, 1.0])
    model = jaxpend.VanDerPol(mu=jnp.asarray(mu), A=0.0, omega=1.0)
    period = 2 * np.pi
    ts = np.linspace(39 * period, 40 * period, 4097)  # the last cycle, finely
    sol = jaxpend.simulate(model, (2.0, 0.0), 0.0, 40 * period, ts=ts)
    amplitude = np.array([_peak(x) for x in np.asarray(sol.ys[..., 0])])
    expected = np.array([2 + m**2 / 96 - 1033 * m**4 / 552960 for m in mu[:2]] + [2.00861986])
    # Measured misses 5.8e-10, 1.2e-9, 3.4e-8. They are the series' O(mu^6) remainder
    # (1.9e-11 and 1.3e-9, from scipy's amplitudes) and the error of the dense output
    # between steps (5.7e-10 and 3.5e-8 at T/32, 7e-11 and 1.4e-9 at T/64); the
    # parabola's own error is below 1e-10 with samples 0.0015 apart (1.2e-8 at 0.006).
    # The mu^4 term is 1.9e-7 and 3.0e-6 here, so even it is checked.
    np.testing.assert_array_less(np.abs(amplitude - expected), [2e-9, 4e-9, 1e-7])


def test_van_der_pol_locks_one_to_one_inside_the_tongue_and_not_outside():
    # mu = 1: the free limit cycle has angular frequency 2 pi / 6.663 = 0.943. A drive of
    # A = 0.5 at omega = 1.0 or 0.9 entrains it 1:1 (the stroboscopic map has a fixed
    # point); A = 0.05 at omega = 1.3 or 0.7 is far outside any wide tongue, and the motion
    # is quasi-periodic: no period up to 16. Without the drive term, nothing would lock;
    # with the sign of mu flipped (a damped oscillator), everything would.
    A = np.array([0.5, 0.5, 0.05, 0.05])
    omega = np.array([1.0, 0.9, 1.3, 0.7])
    model = jaxpend.VanDerPol(mu=1.0, A=jnp.asarray(A), omega=jnp.asarray(omega))
    section = jaxpend.stroboscope(model, (1.0, 0.0), transient=100, samples=48)
    x, v = section.x, section.v
    host_x = np.asarray(x)  # the checks on the samples in numpy, not as eager XLA programs
    # detect_period compares its first argument modulo 2 pi; |x| < 2.3 keeps any two
    # samples less than 2 pi - tol apart, so that changes nothing here.
    assert np.max(np.abs(host_x)) < np.pi - 0.5
    period = jaxpend.detect_period(x, v, max_period=16)
    np.testing.assert_array_equal(period, [1, 1, 0, 0])
    # Outside, the samples wander over the whole cycle (x spans ~4), not a small loop.
    assert np.min(np.ptp(host_x[2:], axis=-1)) > 3.0


# ---------------------------------------------------------------------------------------
# Parametric pendulum (Kapitza)
#
# Linearised about theta = pi, phi = theta - pi obeys the damped Mathieu equation
#   phi'' + beta phi' - (g - a omega^2 cos(omega t)) / L phi = 0,
# i.e. with tau = omega t / 2: phi'' + (a_M - 2 q cos 2 tau) phi = 0 (damping aside),
# a_M = -4 g / (L omega^2), q = 2 a / L. It is stable above Mathieu's first transition
# curve a_0(q) = -q^2/2 + 7 q^4/128 - 29 q^6/2304 + ... (Abramowitz & Stegun 20.2.25).
# With r = (a omega)^2 / (2 g L), a_M = -q^2 / (2 r), so stability is
#   r > r_c = 1 / (1 - 7 q^2/64 + 29 q^4/1152 - ...),
# and Kapitza's averaged theory is the leading term, r_c = 1 (a^2 omega^2 > 2 g L).
# Damping beta = 0.1 1/s moves r_c by ~beta^2 L / g ~ 1e-4, negligible below.


def _kapitza_threshold(a_over_L):
    q = 2 * a_over_L
    return 1 / (1 - 7 * q**2 / 64 + 29 * q**4 / 1152)


# (a / L, r, stays inverted?) for g = 9.81, L = 0.2, beta = 0.1.
KAPITZA_CASES = [
    # Far from the threshold.
    (0.05, 0.25, False),
    (0.05, 4.0, True),
    # a/L = 0.05: r_c = 1.0011, the averaged theory's 1 to 0.11%. The pair is 1% either
    # side, 9x that correction and 100x the damping's shift.
    (0.05, 0.99, False),
    (0.05, 1.01, True),
    # a/L = 0.2: r_c = 1.0171, beyond the averaged theory. r = 1.01 is above Kapitza's
    # a^2 omega^2 > 2 g L yet falls, as Mathieu's chart says; 1.025 stays. Margins 0.7%
    # and 0.8%, against 0.003% for the series' next term and 0.01% for the damping.
    (0.2, 1.01, False),
    (0.2, 1.025, True),
]


@pytest.fixture(scope="module")
def kapitza_deviation():
    """max over 400 drive periods of |theta - pi| (stroboscopic), one per case."""
    g, L = 9.81, 0.2
    a = np.array([case[0] for case in KAPITZA_CASES]) * L
    r = np.array([case[1] for case in KAPITZA_CASES])
    omega = np.sqrt(2 * g * L * r) / a
    model = jaxpend.ParametricPendulum(
        g=g, L=L, beta=0.1, a=jnp.asarray(a), omega=jnp.asarray(omega)
    )
    # Started 0.05 rad from the top, at rest. 400 periods is 6 to 50 s: the unstable
    # cases left within 110 periods (measured), the stable ones made 1 to 12 slow swings
    # (their slow period is 2 pi / sqrt((g/L)(r/r_c - 1)), ~10 s near the threshold).
    # Within r/r_c - 1 >= 0.0077 of it the effective well is still wider than the start
    # (its rim at phi ~ sqrt(2 (r/r_c - 1)) >= 0.12 rad).
    section = jaxpend.stroboscope(model, (np.pi - 0.05, 0.0), transient=0, samples=400)
    assert np.all(np.asarray(section.status) == 0)
    return np.max(np.abs(jaxpend.wrap_angle(section.theta - np.pi)), axis=-1)


def test_kapitza_thresholds_are_as_stated():
    assert _kapitza_threshold(0.05) == pytest.approx(1.0011, abs=1e-4)
    assert _kapitza_threshold(0.2) == pytest.approx(1.0171, abs=1e-4)
    for a_over_L, r, stays in KAPITZA_CASES:
        assert stays == (r > _kapitza_threshold(a_over_L))


@pytest.mark.parametrize("case", range(len(KAPITZA_CASES)))
def test_kapitza_inverted_pendulum_stays_up_exactly_when_stable(kapitza_deviation, case):
    a_over_L, r, stays = KAPITZA_CASES[case]
    deviation = float(kapitza_deviation[case])
    if stays:
        # The slow motion swings back and forth within its start (damping only shrinks
        # it; measured max 0.0500 to 0.0502, the excess the micromotion ~ (a/L) 0.05 at
        # drive phase 0).
        assert deviation < 0.06, (a_over_L, r, deviation)
    else:
        # Fallen: it swings through the bottom, theta ~ 0 (measured > 3.12).
        assert deviation > 3.0, (a_over_L, r, deviation)
