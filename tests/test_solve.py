"""`simulate` against scipy's DOP853, its convergence order, and batch independence."""

import diffrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import DENSE_SAVES, dop853, pendulum_rhs

import jaxpend

AMPLITUDES = np.array([1.0, 1.2, 1.35, 1.45, 1.5])
# One span and one batch shape for most tests here, so that they share one compile.
TS = np.linspace(0.0, 50.0, 201)


def _five(g=np.full(5, 10.0), **parameters):
    # g is always a numpy array here, so that the g = 1e300 case below reuses the
    # compile (a jnp.full of a Python float is weakly typed: another program).
    model = jaxpend.DampedDrivenPendulum(A=jnp.asarray(AMPLITUDES), g=g, **parameters)
    return jaxpend.simulate(model, ts=TS, t1=50.0)


@pytest.fixture(scope="module")
def five():
    return _five()


def test_agrees_with_dop853_over_fifty_seconds(five):
    for i, amplitude in enumerate(AMPLITUDES):
        reference = dop853(pendulum_rhs(A=amplitude), (0.5, 0.0), TS)
        # Measured: at step ends 0.6-4.6e-9 for the regular members and 1.8e-8 at
        # A = 1.5, whose chaos amplifies the method's error; the saves between steps
        # come from Dopri8's 7th-order dense output, which adds up to ~2e-8
        # (max 3.2e-8 over these 201 times). A save taken from the wrong step, or a
        # step at the wrong time, is off by 1e-3 or more.
        np.testing.assert_allclose(five.ys[i], reference, rtol=0, atol=5e-8)


def test_batch_equals_loop_of_single_solves(five):
    for i, amplitude in enumerate(AMPLITUDES):
        # A given per member, as in the batch (a shared A makes the drive term one scalar
        # per stage, which rounds otherwise): the same arithmetic in the same loop code
        # (both batches padded to 16 members), so the same bits. (Unpadded, XLA's code
        # for a short batch rounded a multiply-add otherwise: 2.2e-16 here by t = 50.)
        model = jaxpend.DampedDrivenPendulum(A=np.array([amplitude]))
        single = jaxpend.simulate(model, ts=TS, t1=50.0)
        np.testing.assert_array_equal(five.ys[i], single.ys[0])


def test_failed_member_is_isolated(five):
    # g = 1e300 overflows the gravity term: that member becomes non-finite, the others not.
    mixed = _five(g=np.array([10.0, 10.0, 10.0, 10.0, 1e300]))
    assert mixed.status.tolist() == [0, 0, 0, 0, jaxpend._core.status.STATUS_NONFINITE]
    assert np.all(np.isnan(mixed.ys[4]))
    np.testing.assert_array_equal(mixed.ys[:4], five.ys[:4])


def test_second_call_does_not_recompile(five):
    compiles = []
    jax.monitoring.register_event_duration_secs_listener(
        lambda event, duration, **kwargs: (
            compiles.append(event)
            if event == "/jax/core/compile/backend_compile_duration"
            else None
        )
    )
    _five(beta=0.4).ys.block_until_ready()
    assert compiles == []


@pytest.mark.parametrize("solver,order", [(diffrax.Dopri8(), 8), (diffrax.Tsit5(), 5)])
def test_observed_convergence_order(solver, order):
    reference = dop853(pendulum_rhs(A=1.2), (0.5, 0.0), [0.0, 30.0], rtol=1e-13, atol=1e-13)[-1]
    steps = np.array([6, 8, 12, 16]) if order == 8 else np.array([12, 16, 24, 32])
    errors = []
    for n in steps:
        sol = jaxpend.simulate(
            jaxpend.DampedDrivenPendulum(A=1.2),
            t1=30.0,
            ts=[30.0],
            solver=solver,
            steps_per_period=int(n),
        )
        errors.append(np.max(np.abs(np.asarray(sol.ys[-1]) - reference)))
    slope = -np.polyfit(np.log(steps), np.log(errors), 1)[0]
    # The asymptotic regime is reached within half an order at these step counts.
    assert order - 0.5 < slope < order + 1.0, (slope, errors)


def test_default_accuracy_at_t200_is_the_documented_one():
    # (Three members, 23 saves over [0, 200], the last at t = 200, the end of the short
    # last step: the program of the constant-step case of the batch-mates test below and
    # of test_runge_kutta's dense case, which differ from this one in t1 only.)
    # The documented error of the defaults (Dopri8, 32 steps per period) at t = 200 on
    # the period-1 window is 7.3e-10 (docs/design.md, benchmarks/solver_choice.py), 500x
    # below scipy odeint's defaults (~4e-7). Measured here: 5.8e-11, 4.0e-10, 3.6e-10;
    # the reference's own error (rtol 1e-13 against 1e-14) is <= 5e-13. 24 steps per
    # period would give 1.1e-8, so 1e-9 also pins the step count.
    amplitudes = np.linspace(1.30, 1.40, 3)
    sol = jaxpend.simulate(
        jaxpend.DampedDrivenPendulum(A=jnp.asarray(amplitudes)), t1=200.0, n_save=DENSE_SAVES
    )
    assert float(sol.ts[-1]) == 200.0
    for i, amplitude in enumerate(amplitudes):
        reference = dop853(
            pendulum_rhs(A=amplitude), (0.5, 0.0), [0.0, 200.0], rtol=1e-13, atol=1e-13
        )
        assert np.max(np.abs(np.asarray(sol.ys[i, -1]) - reference[-1])) < 1e-9


@pytest.mark.parametrize(
    "controller", [diffrax.ConstantStepSize(), diffrax.PIDController(rtol=1e-8, atol=1e-8)]
)
def test_a_member_does_not_depend_on_its_batch_mates(controller):
    def chaotic_member(amplitudes, index):
        sol = jaxpend.simulate(
            jaxpend.DampedDrivenPendulum(A=jnp.asarray(amplitudes)),
            t1=200.0,
            n_save=DENSE_SAVES,
            stepsize_controller=controller,
        )
        return np.asarray(sol.ys[index, -1])

    # Three members, 23 saves up to t = 200, as in the default-accuracy test above: with
    # constant steps, the same compiled program; with adaptive steps, the program of
    # test_unrolled_step's adaptive run of the default solver (three members, 23 saves,
    # the same controller; only t1 differs).
    first = chaotic_member([1.5, 1.1, 1.2], 0)
    second = chaotic_member([1.0, 1.47, 1.5], 2)
    # A shared adaptive step (one diffeqsolve over the batched state) moves this chaotic
    # member by 14 rad at t = 200 between these two batches (measured); independent
    # members agree bit for bit in the same code path.
    np.testing.assert_array_equal(first, second)
    if not isinstance(controller, diffrax.ConstantStepSize):
        # And alone (constant steps: test_batch_equals_loop_of_single_solves). A lone
        # member compiled to other code, which moved it by 9.8e-5 at t = 200, before it ran
        # with a copy of itself (`_integration/lanes.py`).
        np.testing.assert_array_equal(chaotic_member([1.5], 0), first)


def test_float32_is_an_option_and_is_reported():
    # The members and saves of test_runge_kutta's float32 dense case (only t1 differs):
    # its compiled program, not one more.
    amplitudes = (1.2, 1.35, 1.5)
    model = jaxpend.DampedDrivenPendulum(A=jnp.asarray(amplitudes))
    sol = jaxpend.simulate(model, t1=20.0, n_save=DENSE_SAVES, precision="float32")
    assert sol.precision == "float32"
    assert sol.ys.dtype == jnp.float32
    for i, amplitude in enumerate(amplitudes):
        reference = dop853(pendulum_rhs(A=amplitude), (0.5, 0.0), np.asarray(sol.ts, dtype=float))
        # float32 rounding (6e-8 relative) over ~700 steps.
        np.testing.assert_allclose(sol.ys[i], reference, atol=1e-4)


def test_float64_is_the_default():
    # The single member (A per member), span and saves of
    # test_batch_equals_loop_of_single_solves: its program, not one more.
    sol = jaxpend.simulate(jaxpend.DampedDrivenPendulum(A=np.array([1.2])), ts=TS, t1=50.0)
    assert sol.precision == "float64" and sol.ys.dtype == jnp.float64


@pytest.mark.parametrize(
    "kwargs,match",
    [
        ({"n_save": 1}, "n_save"),
        ({"t1": -1.0}, "t1"),
        ({"precision": "float16"}, "precision"),
        ({"steps_per_period": 0}, "steps_per_period"),
    ],
)
def test_bad_arguments_are_refused(kwargs, match):
    with pytest.raises(ValueError, match=match):
        jaxpend.simulate(jaxpend.DampedDrivenPendulum(), **kwargs)


# An implicit solver with adaptive steps (`implicit` below): Kvaerno5 (ESDIRK, with a
# Newton root finder) is not an explicit Runge-Kutta method, so it takes diffeqsolve's
# path, each member with its own step sizes. Over 20 s at rtol = atol = 1e-10 the members
# take (measured) 3116, 2912 and 3478 steps: max_steps = 3300 stops only the third,
# with margins of ~180 steps either side. One compile serves both tests.
IMPLICIT_A = (1.0, 1.2, 1.35)
IMPLICIT_MAX_STEPS = 3300


@pytest.fixture(scope="module")
def implicit():
    ts = np.linspace(0.0, 20.0, 5)
    sol = jaxpend.simulate(
        jaxpend.DampedDrivenPendulum(A=jnp.asarray(IMPLICIT_A)),
        t1=20.0,
        ts=ts,
        solver=diffrax.Kvaerno5(),
        stepsize_controller=diffrax.PIDController(rtol=1e-10, atol=1e-10),
        max_steps=IMPLICIT_MAX_STEPS,
    )
    return ts, sol


def test_an_implicit_solver_with_adaptive_steps_agrees_with_dop853(implicit):
    ts, sol = implicit
    assert sol.status[:2].tolist() == [0, 0]
    # Adaptive steps, thousands of them: not the 68 constant steps of the default.
    assert np.all(np.asarray(sol.stats["num_steps"][:2]) > 2000)
    for i in (0, 1):
        reference = dop853(pendulum_rhs(A=IMPLICIT_A[i]), (0.5, 0.0), ts)
        # A local tolerance of 1e-10 over ~3000 steps: measured 4.3e-10 and 1.3e-9.
        np.testing.assert_allclose(sol.ys[i], reference, rtol=0, atol=3e-9)


def test_max_steps_fails_only_the_member_that_reaches_it(implicit):
    ts, sol = implicit
    assert sol.status.tolist() == [0, 0, jaxpend._core.status.STATUS_MAX_STEPS]
    assert int(sol.stats["num_steps"][2]) == IMPLICIT_MAX_STEPS
    assert np.all(np.isnan(sol.ys[2]))
    # The members that finished are untouched: the test above compares them with DOP853.
    assert np.all(np.isfinite(sol.ys[:2]))


def test_simulate_splits_the_batch_over_local_devices_bit_for_bit():
    """On the two host devices of every test process (conftest.py) a batch of 32 is
    computed half on each device, and every member is the same to the last bit as in a
    batch of three on one device. Unpadded, a batch of under 16 members (and the last
    few of one whose length is not a multiple of the vector width) ran other loop code
    and differed by ~1e-14 after 30 s; a device holding 8 of 16 members did too."""
    amplitudes = np.linspace(1.3, 1.5, 32)
    split = jaxpend.simulate(jaxpend.DampedDrivenPendulum(A=amplitudes), t1=30.0, n_save=11)
    assert len(split.ys.sharding.device_set) == 2
    picked = [0, 17, 31]
    alone = jaxpend.simulate(jaxpend.DampedDrivenPendulum(A=amplitudes[picked]), t1=30.0, n_save=11)
    assert len(alone.ys.sharding.device_set) == 1
    np.testing.assert_array_equal(np.asarray(split.ys)[picked], np.asarray(alone.ys))


def test_the_batch_is_padded_to_whole_vectors_and_split_only_into_full_shares():
    from jaxpend._integration.lanes import lane_layout

    # (padded length, split?) on the two host devices: at least 16 members a device,
    # each share a multiple of 8.
    layouts = {n: lane_layout(n) for n in (1, 15, 16, 31, 32, 33, 48)}
    assert {n: (padded, spread is not None) for n, (padded, spread) in layouts.items()} == {
        1: (16, False),
        15: (16, False),
        16: (16, False),
        31: (32, False),
        32: (32, True),
        33: (48, True),
        48: (48, True),
    }
