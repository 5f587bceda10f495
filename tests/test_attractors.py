"""`find_attractors` and `basins_fractions` against independent references.

- Labels of a 12 x 12 basin grid of the paper's pendulum at A = 1.35 (two rotating
  period-1 attractors) against scipy's DOP853: each initial state integrated for 30
  drive periods (members settle within 10 there, to 1e-3, and then contract by ~0.1 per
  period) and labelled by the cycle point its state then sits on.
- The pendulum at A = 1.5 (the paper's chaos): one chaotic attractor from every initial
  state, fraction 1, with lambda_1 near the converged 0.112 1/s (README; 0.09-0.13
  allows the 1-3% spread of 500-period estimates and the 4 starts' mean).
- Divergence: a softening Duffing well (x'' + 0.3 x' + x - x^3 = 0.1 cos t) from which
  states beyond the barrier escape to infinity in finite time: their own class, -1.
- Five coexisting attractors of x'' + 0.08 x' + x^3 = 0.2 cos t (periods 1, 1, 2, 2,
  3), fractions against bSTAB's ground truth as pybasin ships it
  (tests/integration/duffing/main_duffing_supervised.json, N = 4000, uniform on
  [-1, 1] x [-0.5, 1]): 0.1955, 0.4945, 0.0275 + 0.02625, 0.25625.
- Attractors.jl's double-well Duffing test (x'' + 0.15 x' - x + x^3 = 0.2 cos t,
  [-2.2, 2.2]^2, 1000 random states): fractions 0.512 / 0.488.
- A chaotic transient is no attractor: the same well driven at gamma = 0.318, where
  many states wander chaotically for hundreds of periods before they settle onto the
  one period-1 orbit: every label against the sweep's own pass after 2000 periods, and
  the same labels with the states in another order.
The fractions are compared within 4 combined standard errors sqrt(f (1 - f) / N).

Every call shares one batch size (64 slots) and the settings of the section grid
(16 x 16 cells, 50 recurrences), so each model compiles its segment once.
"""

import numpy as np
import pytest
from helpers import dop853, pendulum_rhs, round_trip_every_format

import jaxpend
from jaxpend._basins.find_attractors import basins_fractions, find_attractors
from jaxpend._core.errors import InputError

COMMON = {"batch": 64, "cells": 16, "recurrences": 50, "quiet": True}
T = 2 * np.pi / (2 / 3)


def _wrap(x):
    return np.mod(x + np.pi, 2 * np.pi) - np.pi


@pytest.fixture(scope="module")
def pendulum_grid():
    return find_attractors(
        A=1.35, theta0=np.linspace(-3.0, 3.0, 12), v0=np.linspace(-2.5, 2.5, 12), **COMMON
    )


def test_two_rotating_attractors_labelled_as_dop853_settles(pendulum_grid):
    result = pendulum_grid
    assert result.labels.shape == (12, 12)
    assert [a.period for a in result.attractors] == [1, 1]
    assert sorted(a.winding for a in result.attractors) == [-1, 1]
    assert result.unsettled == 0 and result.diverged == 0
    theta0, v0 = np.meshgrid(result.axes["theta0"], result.axes["v0"], indexing="ij")
    states = np.stack([theta0.ravel(), v0.ravel()])
    n = states.shape[1]

    def rhs(t, y):  # all 144 pendulums as one system: one DOP853 run
        theta, v = y[:n], y[n:]
        return np.concatenate([v, -np.sin(theta) - 0.5 * v + 1.35 * np.sin(2 / 3 * t)])

    final = dop853(rhs, states.reshape(-1), [30 * T], rtol=1e-10, atol=1e-10)[-1]
    theta, v = _wrap(final[:n]), final[n:]
    reference = np.zeros(n, int)
    for a in result.attractors:
        point = a.points[0]
        near = (np.abs(_wrap(theta - point[0])) < 1e-3) & (np.abs(v - point[1]) < 1e-3)
        reference[near] = a.id
    assert (reference > 0).all()  # every DOP853 state sits on one of the two cycles
    np.testing.assert_array_equal(result.labels.reshape(-1), reference)
    # Each cycle point returns to itself after one period with one turn (tol 1e-6, the
    # period tolerance it satisfies).
    for a in result.attractors:
        ref = dop853(pendulum_rhs(A=1.35), a.points[0], [T])
        assert np.round((ref[-1, 0] - a.points[0][0]) / (2 * np.pi)) == a.winding
        np.testing.assert_allclose(_wrap(ref[-1, 0] - a.points[0][0]), 0, atol=1e-6)
        np.testing.assert_allclose(ref[-1, 1], a.points[0][1], atol=1e-6)


def test_the_paper_chaos_is_one_chaotic_attractor():
    result = find_attractors(
        A=1.5, theta0=(-np.pi, np.pi), v0=(-3.0, 3.0), samples=64, seed=3, **COMMON
    )
    assert len(result) == 1
    chaos = result.attractors[0]
    assert chaos.kind == "chaotic" and chaos.period == 0
    assert chaos.fraction == 1.0 and chaos.fraction_error == 0.0
    assert 0.09 < chaos.lambda_1 < 0.13
    assert chaos.points.shape[0] == 512 and len(chaos.cells) > 10
    assert (result.periods > 0).all()
    # Its points (what lambda_1 starts from and continuation matches by) come from the
    # first member in queue order, not from whichever members located it first: that
    # first member with another batch-mate gives the same bits (`representative_points.py`).
    first = result.initial_states[0]
    again = find_attractors(A=1.5, y0=np.stack([first, first + 0.5]), **COMMON)
    np.testing.assert_array_equal(again.attractors[0].points, chaos.points)
    assert again.attractors[0].lambda_1 == chaos.lambda_1


def test_diverging_members_are_their_own_class():
    well = jaxpend.Duffing(delta=0.3, alpha=1.0, beta=-1.0, gamma=0.1, omega=1.0)
    result = find_attractors(
        well, x0=np.linspace(-2.0, 2.0, 8), v0=np.linspace(-1.0, 1.0, 8), **COMMON
    )
    labels = result.labels
    assert result.diverged == pytest.approx(np.mean(labels == -1)) and result.diverged > 0.2
    # (2, 1): beyond the barrier at x = 1 and moving out: escapes; (0, 0): in the well.
    assert labels[-1, -1] == -1
    assert set(np.unique(labels)) == {-1, 1}
    assert result.attractors[0].kind == "periodic" and result.attractors[0].period == 1
    total = sum(a.fraction for a in result.attractors) + result.unsettled + result.diverged
    assert total == pytest.approx(1.0)


@pytest.fixture(scope="module")
def five():
    duffing = jaxpend.Duffing(delta=0.08, alpha=0.0, beta=1.0, gamma=0.2, omega=1.0)
    return find_attractors(duffing, x0=(-1.0, 1.0), v0=(-0.5, 1.0), samples=400, **COMMON)


def _close(ours, theirs, n_ours, n_theirs=4000):
    error = np.hypot(np.sqrt(ours * (1 - ours) / n_ours), np.sqrt(theirs * (1 - theirs) / n_theirs))
    return abs(ours - theirs) <= 4 * error


def test_five_duffing_attractors_against_bstab(five):
    assert sorted(a.period for a in five.attractors) == [1, 1, 2, 2, 3]
    assert five.unsettled == 0 and five.diverged == 0
    p1 = sorted((a for a in five.attractors if a.period == 1), key=lambda a: a.points[0][0])
    small, large = p1
    p2 = sum(a.fraction for a in five.attractors if a.period == 2)
    (p3,) = (a for a in five.attractors if a.period == 3)
    n = five.labels.size
    assert _close(small.fraction, 0.1955, n)
    assert _close(large.fraction, 0.4945, n)
    assert _close(p2, 0.0275 + 0.02625, n)
    assert _close(p3.fraction, 0.25625, n)
    # bSTAB's templates: the large orbit reaches max x ~ 1.05 (its section point too).
    assert large.points[0][0] > 0.9


def test_fractions_add_up_and_errors_are_binomial(five):
    n = five.labels.size
    fractions = five.fractions
    assert sum(fractions.values()) == pytest.approx(1.0)
    for a in five.attractors:
        assert a.fraction == np.mean(five.labels == a.id)
        assert a.fraction_error == pytest.approx(np.sqrt(a.fraction * (1 - a.fraction) / n))
    assert [a.id for a in five.attractors] == [1, 2, 3, 4, 5]
    assert all(x.count >= y.count for x, y in zip(five.attractors, five.attractors[1:]))
    summary = five.summary()
    assert set(summary["attractors"][0]) >= {
        "id",
        "kind",
        "period",
        "winding",
        "fraction",
        "fraction_error",
        "points",
    }
    assert summary["unsettled"] == 0.0 and summary["diverged"] == 0.0


def test_the_double_well_fractions_of_attractorsjl():
    duffing = jaxpend.Duffing(delta=0.15, alpha=-1.0, beta=1.0, gamma=0.2, omega=1.0)
    fractions = basins_fractions(
        duffing, x0=(-2.2, 2.2), v0=(-2.2, 2.2), samples=1000, seed=1234, **COMMON
    )
    assert set(fractions) == {1, 2}
    assert _close(max(fractions.values()), 0.512, 1000, 1000)
    assert _close(min(fractions.values()), 0.488, 1000, 1000)


def test_a_chaotic_transient_is_no_attractor_whatever_the_schedule():
    """The code before the witnesses (`witnesses.py`) registered this transient as a
    chaotic attractor of about 40% of these 200 states, and its share depended on the
    schedule: with the same states in another order 33 labels changed (and 500 states
    gave 3-23% on three batch sizes)."""
    duffing = jaxpend.Duffing(delta=0.15, alpha=-1.0, beta=1.0, gamma=0.318, omega=1.0)
    result = find_attractors(duffing, x0=(-2.2, 2.2), v0=(-2.2, 2.2), samples=200, seed=1, **COMMON)
    assert [(a.kind, a.period) for a in result.attractors] == [("periodic", 1)]
    assert result.unsettled == 0 and result.diverged == 0
    # The transients ran their course: a tenth of the members needed 200+ periods.
    assert np.percentile(result.periods, 90) > 200
    # Another order: other members run side by side and reach the section first.
    order = np.random.default_rng(0).permutation(200)
    other = find_attractors(duffing, y0=result.initial_states[order], **COMMON)
    np.testing.assert_array_equal(other.labels, result.labels[order])
    # The cycle's points come from the first member: the same bits beside another mate.
    again = find_attractors(duffing, y0=result.initial_states[[0, 5]], **COMMON)
    np.testing.assert_array_equal(again.attractors[0].points, result.attractors[0].points)
    # After 2000 periods each one sits on the cycle point, which comes from a member
    # after 2000 periods too: to rounding. Every member settled within home_tol by 1744
    # periods, and the 256 periods since contract them to 1.5e-14 (measured); 1e-12
    # leaves room for the rounding of other machines, 1e6 times below the 1e-6 that
    # would tell a neighbouring cycle point.
    states = result.initial_states.T
    last = jaxpend.stroboscope(duffing, (states[0], states[1]), transient=2000, samples=1)
    point = result.attractors[0].points[0]
    np.testing.assert_allclose(np.asarray(last.ys)[:, 0], np.tile(point, (200, 1)), atol=1e-12)


@pytest.mark.parametrize(
    "keywords, message",
    [
        ({"theta0": (1.0, 1.0), "samples": 10}, "empty box"),
        ({"theta0": (2.0, 1.0), "samples": 10}, "empty box"),
        ({"samples": 10}, "needs a box"),
        ({"theta0": (0.0, 1.0, 2.0), "samples": 10}, "must be a box"),
        ({"samples": 0, "v0": (0, 1)}, "samples must be an integer >= 1"),
        ({"y0": np.zeros((4, 3))}, r"y0 must have shape \(N, 2\)"),
        ({"y0": np.zeros((4, 2)), "v0": 1.0}, "not both"),
        ({"A": np.linspace(1, 2, 3)}, "global_continuation"),
        ({"Q": 1.0}, "unknown keyword 'Q'"),
        ({"tol": -1.0}, "tol must be"),
        ({"cells": (4, 4, 4)}, "cells must be"),
        ({"box": {"w": (0, 1)}}, "no state component"),
        ({"box": {"v": (1, 0)}}, "box must be"),
        ({"recurrences": 4}, "recurrences must be > segment"),
        ({"omega": -1.0}, "omega must be > 0"),
    ],
)
def test_bad_input_is_refused_naming_the_argument(keywords, message):
    with pytest.raises(InputError, match=message):
        find_attractors(**keywords)


def test_the_grid_round_trips_as_labelled_data(pendulum_grid, tmp_path):
    pytest.importorskip("xarray")  # the test extra installs jaxpend[xarray]
    ds = round_trip_every_format(pendulum_grid, tmp_path, "attractors")
    assert ds.label.dims == ("theta0", "v0") and ds.theta0.attrs["long_name"] == "initial angle"
    np.testing.assert_array_equal(ds.theta0.values, np.linspace(-3.0, 3.0, 12))
    np.testing.assert_array_equal(ds.label.values, pendulum_grid.labels)
    attractors = pendulum_grid.attractors
    assert ds.attractor.values.tolist() == [a.id for a in attractors]
    assert ds.attractor_period.values.tolist() == [a.period for a in attractors]
    assert ds.attractor_kind.values.tolist() == [a.kind for a in attractors]
    assert ds.attrs["result"] == "Attractors" and ds.attrs["initial_states"] == "grid"
    assert ds.attrs["A"] == 1.35 and ds.attrs["precision"] == "float64"
