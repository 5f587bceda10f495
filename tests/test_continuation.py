"""Continuation of periodic orbits, located bifurcations, and the doubling cascade.

References: an independent root of det(M(A) + I) by Brent's method on orbits solved at
fixed A (the augmented Newton must agree with it to 1e-10), the sampled orbit diagram
(each located doubling bracketed by the periods it shows), and the multipliers that
define each event (-1, +1, a complex pair on the unit circle).
"""

import json

import diffrax
import numpy as np
import pytest
from helpers import PNG_SIGNATURE, drawn_figures, line_data
from scipy.optimize import brentq

import jaxpend
from jaxpend._core.errors import ConvergenceError
from jaxpend._integration.stepping import DEFAULT_SOLVER
from jaxpend._orbits.cascade import cascade, feigenbaum_ratios
from jaxpend._orbits.continuation import continue_orbit
from jaxpend._orbits.corrector import _e_last, _Setup, _solve
from jaxpend._orbits.doubling_curves import doubling_curves
from jaxpend._orbits.search import find_orbits

# The stable rotating period-1 orbit of the paper's pendulum at A = 1.40 (from find_orbits).
ORBIT_140 = (1.57279572, -1.78014806)


@pytest.fixture(scope="module")
def branch_140():
    model = jaxpend.DampedDrivenPendulum(A=1.40)
    return continue_orbit(model, np.array(ORBIT_140), "A", 1.44, period=1, max_points=60)


def test_branch_passes_a_located_doubling(branch_140):
    assert branch_140.complete and branch_140.values[-1] == 1.44
    (event,) = branch_140.events
    assert event.kind == "doubling" and event.located and event.period == 1
    # A multiplier at -1: the augmented system solved it to rounding (~1e-13 after the
    # last Newton step; 1e-9 leaves room for the eigenvalue's own rounding).
    assert abs(event.multipliers[0] + 1) < 1e-9
    # Stable before, unstable after.
    k = event.index
    assert branch_140.stable[k - 1] and not branch_140.stable[k]
    assert branch_140.values[k - 1] < event.value < branch_140.values[k]


def _independent_doubling(solver, state, near):
    """The root of det(M(A) + I) within 2e-3 of `near` for the paper's pendulum, each M
    from Newton's method at fixed A from `state` (the natural-parameter corrector, never
    the augmented system), by Brent's method to xtol 1e-14."""
    from jaxpend._orbits.shooting import _check_scalar_model

    model = _check_scalar_model(jaxpend.DampedDrivenPendulum(A=1.40), "test")
    setup = _Setup(model, "A", 1, 1e-12, solver, 32, 0.0)
    y = np.array(state)

    def g(a):
        x, ok, _, dg, _ = _solve(setup, np.append(y, a), _e_last(2), 20)
        assert ok
        return np.linalg.det(dg[:, :2] + 2 * np.eye(2))  # M + I = D_y G + 2 I

    return brentq(g, near - 2e-3, near + 2e-3, xtol=1e-14)


def test_doubling_agrees_with_an_independent_root(branch_140):
    # det(M(A) + I) along the branch and its root by Brent's method: the augmented
    # Newton locates the same discrete-map root, to the 1e-10 asked (both sides
    # converge to ~1e-13).
    (event,) = branch_140.events
    root = _independent_doubling(DEFAULT_SOLVER, event.state, event.value)
    assert abs(root - event.value) < 1e-10


def _sampled_periods(values, transient=3000):
    model = jaxpend.DampedDrivenPendulum(A=np.asarray(values))
    section = jaxpend.stroboscope(model, (0.5, 0.0), transient=transient, samples=80)
    return np.asarray(jaxpend.detect_period(section.theta, section.v, max_period=16))


def test_cascade_levels_bracketed_by_the_sampled_diagram():
    # Three levels from the attractor at A = 1.40; each located doubling must sit
    # between sampled points showing period 2^(k-1) just below and 2^k just above.
    # Offsets: a quarter of the distance to the neighbouring doubling, far enough for
    # the transient (|mu| = 1 - O(offset) per cycle) to decay below detect_period's
    # 1e-6 within 3000 periods.
    result = cascade(jaxpend.DampedDrivenPendulum(), "A", 1.40, 1.48, levels=3, transient=300)
    assert result.complete, result.message
    values = [e.value for e in result.points]
    assert [e.period for e in result.points] == [1, 2, 4]
    # The sampled diagram of docs/explorer.md: 1.4247, 1.45975, 1.4764 (to its grid).
    np.testing.assert_allclose(values, [1.4247, 1.45975, 1.4764], atol=5e-4)
    gaps = np.diff([1.40, *values, 1.4775])
    below = [v - g / 4 for v, g in zip(values, gaps[:-1])]
    above = [v + g / 4 for v, g in zip(values, gaps[1:])]
    periods = _sampled_periods(np.array(below + above))
    assert list(periods[:3]) == [1, 2, 4] and list(periods[3:]) == [2, 4, 8]
    # delta_1 from its definition.
    np.testing.assert_allclose(
        result.delta, [(values[1] - values[0]) / (values[2] - values[1])], rtol=1e-12
    )
    assert result.to_json()["points"][0]["period"] == 1


def test_feigenbaum_ratios_definition():
    # A geometric sequence with ratio 4 has delta_n = 4 exactly.
    p = 1.0 - 4.0 ** -np.arange(6)
    np.testing.assert_allclose(feigenbaum_ratios(p), 4.0, rtol=1e-12)
    assert feigenbaum_ratios([1.0, 2.0]).size == 0


# Folds and Neimark-Sacker on the other models. The test of the event logic does not
# depend on the integrator, so a 7-stage Tsit5 at 32 steps (compiles 2x faster than
# Dopri8; its error, ~1e-8, moves the events but not their defining multipliers).
# The Duffing orbits that start the branches are searched with the default solver: the
# search's programs for this model are then test_orbits.py's
# (test_model_without_angles_duffing, one compiled size of seeds and orbits), compiled
# once in a session instead of once more for Tsit5; the continuation's first Newton
# solve moves each start onto Tsit5's map (~1e-8 away).
TSIT5 = diffrax.Tsit5()


def test_folds_of_the_duffing_resonance():
    # A hardening Duffing oscillator's resonance curve bends over: continued in omega,
    # the branch of period-1 orbits passes two folds (a multiplier through +1), turning
    # back in omega between them; arclength continuation follows it through both.
    model = jaxpend.Duffing(alpha=1.0, beta=1.0, delta=0.2, gamma=1.0, omega=1.0)
    (orbit,) = find_orbits(model, 1, seeds=np.array([[1.09, 0.32]])).orbits
    branch = continue_orbit(model, orbit, "omega", 2.6, max_points=300, solver=TSIT5)
    assert branch.complete, branch.message
    folds = [e for e in branch.events if e.kind == "fold"]
    assert len(folds) == 2 and all(e.located for e in folds)
    for event in folds:
        assert np.min(np.abs(event.multipliers - 1.0)) < 1e-9
    upper, lower = folds[0].value, folds[1].value
    assert 2.1 < upper < 2.3 and 1.55 < lower < 1.7  # hardening: the fold is above 1
    assert np.max(branch.values) > upper - 1e-9 and np.any(np.diff(branch.values) < 0)


def test_turning_back_is_reported():
    # The middle (unstable) Duffing orbit at omega = 2.0, continued upwards, turns back
    # at the upper fold onto the large-amplitude branch and leaves the range at the
    # start: an incomplete branch with a message that says so, the part found kept.
    model = jaxpend.Duffing(alpha=1.0, beta=1.0, delta=0.2, gamma=1.0, omega=2.0)
    # Eight seeds on a grid find all three orbits (small, middle, large); eight, like the
    # one seed above (and test_orbits.py's four), is one compiled size of the search
    # (`shooting.bucket`), so the tests share its programs.
    seeds = np.stack(np.meshgrid([-1.0, 0.0, 1.0, 2.0], [0.0, 3.0], indexing="ij"), -1)
    search = find_orbits(model, 1, seeds=seeds.reshape(8, 2))
    assert len(search.orbits) == 3
    middle = [o for o in search.orbits if not o.stable]
    assert len(middle) == 1
    branch = continue_orbit(model, middle[0], "omega", 2.5, max_points=300, solver=TSIT5)
    assert not branch.complete
    assert "turned back" in branch.message and "fold" in branch.message
    assert len(branch.values) > 3 and branch.values[-1] < 2.0


def test_neimark_sacker_of_the_forced_van_der_pol():
    # Forced off resonance (omega = 1.5), the van der Pol oscillator's entrained orbit
    # loses stability as A decreases through a complex pair of multipliers crossing
    # the unit circle: det(M) - 1 changes sign with the pair complex.
    # The start: the stable period-1 orbit at A = 3 (the only one that
    # find_orbits(model, 1, seeds=16, solver=TSIT5) finds), given as a state, as ORBIT_140
    # is: the search's programs for this model would be compiled for this test alone.
    model = jaxpend.VanDerPol(mu=1.0, A=3.0, omega=1.5)
    start = np.array([-0.1433969021, -3.577327464])
    branch = continue_orbit(model, start, "A", 1.5, period=1, max_points=100, solver=TSIT5)
    assert branch.stable[0]  # the entrained orbit, stable before the event
    (event,) = [e for e in branch.events if e.kind == "neimark-sacker"]
    assert event.located
    np.testing.assert_allclose(np.abs(event.multipliers), 1.0, atol=1e-9)
    assert abs(event.multipliers[0].imag) > 0.1
    assert 1.9 < event.value < 2.3


def test_max_points_gives_a_partial_branch():
    model = jaxpend.DampedDrivenPendulum(A=1.40)
    branch = continue_orbit(model, np.array(ORBIT_140), "A", 1.44, period=1, max_points=3)
    assert not branch.complete and len(branch.values) == 3
    assert "max_points" in branch.message and "A=" in branch.message


@pytest.mark.slow  # four batched programs to compile (~20 s on 2 cores with Tsit5)
def test_doubling_curves_batched_and_independent(branch_140):
    # One batched solve over omega; the member at omega = 2/3 must give the root of
    # det(M(A) + I) of the same discrete map that Brent's method finds (as the single
    # continuation's doubling does, test_doubling_agrees_with_an_independent_root; both
    # to ~1e-13), and a member's result must not depend on its neighbours (reversed
    # grid: bit-equal). Tsit5, as for the folds above: these claims do not depend on the
    # integrator, and the batched programs compile in half the time of Dopri8's.
    # Brent's method needs only the corrector at Tsit5, not a single continuation's
    # augmented system (one more program to compile).
    omegas = np.array([2.0 / 3.0, 0.67])
    model = jaxpend.DampedDrivenPendulum()
    curves = doubling_curves(model, "A", 1.40, 1.48, "omega", omegas, levels=2, solver=TSIT5)
    assert curves.located.all(), curves.message
    # Newton at fixed A starts from Dopri8's orbit at its doubling, ~1e-7 from Tsit5's.
    (event,) = branch_140.events
    root = _independent_doubling(TSIT5, event.state, curves.curves[0, 0])
    assert abs(curves.curves[0, 0] - root) < 1e-10
    assert list(curves.periods[:, 0]) == [1, 2]
    # The first two doublings of the cascade (docs/orbits.md, Dopri8 at 64 steps per
    # period, to 1e-10): Tsit5 at 32 steps moves them by its own error (2.6e-7, 2.2e-7).
    np.testing.assert_allclose(curves.curves[:, 0], [1.424873247, 1.459824604], atol=1e-6)
    reverse = doubling_curves(model, "A", 1.40, 1.48, "omega", omegas[::-1], levels=2, solver=TSIT5)
    np.testing.assert_array_equal(reverse.curves[:, ::-1], curves.curves)


def test_float32_refused():
    with pytest.raises(ValueError, match="float64"):
        continue_orbit(
            jaxpend.DampedDrivenPendulum(), np.zeros(2), "A", 1.5, period=1, precision="float32"
        )
    with pytest.raises(ValueError, match="float64"):
        cascade(jaxpend.DampedDrivenPendulum(), "A", 1.4, 1.48, precision="float32")


@pytest.mark.parametrize(
    "args, kwargs, match",
    [
        (("Q", 1.5), {"period": 1}, "parameter must be one of"),
        (("A", 1.0), {"period": 1}, "stop must be"),
        (("A", 1.5), {}, "period is required"),
        (("A", 1.5), {"period": 1, "max_points": 1}, "max_points"),
        (("A", 1.5), {"period": 1, "halt_on": ("hopf",)}, "halt_on"),
    ],
)
def test_bad_arguments(args, kwargs, match):
    with pytest.raises(ValueError, match=match):
        continue_orbit(jaxpend.DampedDrivenPendulum(A=1.0), np.zeros(2), *args, **kwargs)


def test_not_an_orbit_is_refused():
    # A tolerance below rounding cannot be met: Newton's method at the start does not
    # converge: a ConvergenceError says so (the CLI reports it as a failed computation,
    # status 1), not a bad input.
    with pytest.raises(ConvergenceError, match="not on a period-1 orbit at A=1.4"):
        continue_orbit(
            jaxpend.DampedDrivenPendulum(A=1.40),
            np.array(ORBIT_140),
            "A",
            1.44,
            period=1,
            tol=1e-30,
        )


# ----------------------------------------------------------------------------- CLI


def test_cli_continue_writes_and_draws_the_branch(tmp_path, branch_140, cli):
    out, png = tmp_path / "branch.npz", tmp_path / "branch.png"
    argv = ["continue", "--A", "1.40:1.44", "--period", "1", "--max-points", "60"]
    with drawn_figures() as figures:
        ran = cli([*argv, "--out", out, "--plot", png, "--diagram-points", "0", "--json"])
    assert ran.status == 0, ran.err
    summary = json.loads(ran.out)
    (event,) = summary["events"]
    # The CLI starts from the attractor at A = 1.40 and must find the same doubling.
    assert event["kind"] == "doubling"
    assert abs(event["value"] - branch_140.events[0].value) < 1e-10
    saved = np.load(out)
    assert saved["values"][0] == 1.40 and saved["values"][-1] == 1.44
    assert saved["event_value"].tolist() == [event["value"]]
    # The figure draws the saved branch: theta of its point against A, solid where
    # stable and dashed where not (one point wider, so that they join), the doubling
    # marked at its value.
    assert png.read_bytes()[:8] == PNG_SIGNATURE
    ax = figures["branch.png"].axes[0]
    solid, dashed, marker = line_data(ax)[:3]
    theta, stable = saved["points"][:, 0, 0], saved["stable"]
    assert stable[0] and not stable[-1]  # it passes the doubling
    for line, drawn in ((solid, stable), (dashed, ~stable | np.append(~stable[1:], False))):
        np.testing.assert_array_equal(line[:, 0], saved["values"])
        np.testing.assert_array_equal(line[drawn, 1], theta[drawn])
        assert np.isnan(line[~drawn, 1]).all()
    np.testing.assert_array_equal(marker[:, 0], saved["event_value"])


def test_cli_continue_partial_branch_is_kept_and_marked(tmp_path, cli):
    out = tmp_path / "branch.npz"
    ran = cli(["continue", "--A", "1.40:1.44", "--max-points", "3", "--out", out, "--json"])
    assert ran.status == 3  # a partial result (the help text says so)
    assert len(ran.lines) == 1 and "partial" in ran.err and "max_points" in ran.err
    summary = json.loads(ran.out)
    assert summary["complete"] is False and "max_points" in summary["reason"]
    with np.load(out) as data:  # the part found is written, marked
        assert data["values"].shape == (3,) and not data["complete"]
        assert "max_points" in str(data["reason"])


def test_cli_cascade_json(branch_140, cli):
    ran = cli(["cascade", "--A", "1.40:1.48", "--levels", "2", "--json"])
    assert ran.status == 0, ran.err
    summary = json.loads(ran.out)
    assert summary["parameter"] == "A"
    assert [p["period"] for p in summary["points"]] == [1, 2]
    assert abs(summary["points"][0]["value"] - branch_140.events[0].value) < 1e-10
    assert summary["delta"] == [] and summary["feigenbaum"] == pytest.approx(4.669201609)


def test_cli_cascade_without_doubling_is_a_failure(cli):
    ran = cli(["cascade", "--A", "1.40:1.41", "--levels", "2"])
    assert ran.status == 1  # nothing found: a failed computation, not a partial result
    assert len(ran.lines) == 1 and "no doubling" in ran.err
