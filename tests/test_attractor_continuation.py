"""`global_continuation`: the matching (Attractors.jl's analytic cases), the events, and
a real continuation through a tipping point.

The matching cases are test/continuation/matching_attractors.jl of Attractors.jl:
before {1: (0, 0), 2: (1, 1)}, after {2: (0, 0), 1: (2, 2)}; with threshold inf the
after-keys map {1: 2, 2: 1}; with threshold 0.1 the far set gets a new id, {1: 3, 2: 1}.

The tipping point: the double-well Duffing oscillator x'' + 0.15 x' - x + x^3 =
gamma cos t. At gamma = 0.15 and 0.2 two period-1 orbits, one in each well, share the
box about equally (0.512 / 0.488 at 0.2 in Attractors.jl's test); by gamma = 0.34 both
are gone and a single large period-1 orbit across both wells attracts every state.
"""

import numpy as np
import pytest
from helpers import round_trip_every_format

import jaxpend
from jaxpend._basins.continuation import global_continuation
from jaxpend._basins.matching import events, match_grid, match_sequentially, match_sets
from jaxpend._basins.set_distance import centroid, hausdorff
from jaxpend._core.errors import InputError


def test_greedy_matching_of_attractorsjl():
    before = {1: np.array([[0.0, 0.0]]), 2: np.array([[1.0, 1.0]])}
    after = {2: np.array([[0.0, 0.0]]), 1: np.array([[2.0, 2.0]])}
    mapping, _ = match_sets(after, before, centroid, np.inf, 3)
    assert mapping == {1: 2, 2: 1}
    mapping, next_id = match_sets(after, before, centroid, 0.1, 3)
    assert mapping == {1: 3, 2: 1} and next_id == 4


def test_sequential_matching_keeps_ids_while_sets_move_slowly():
    # {origin, (j, j)} for j = 0.1 .. 1, the keys swapped at every other value.
    slices = []
    for i, j in enumerate(np.arange(1, 11) / 10):
        a, b = np.array([[0.0, 0.0]]), np.array([[j, j]])
        slices.append({1: a, 2: b} if i % 2 == 0 else {2: a, 1: b})
    ids = match_sequentially(slices, hausdorff, 100.0)
    for i, mapping in enumerate(ids):
        origin_key = 1 if i % 2 == 0 else 2
        assert mapping[origin_key] == 1 and mapping[3 - origin_key] == 2
    # A threshold below each step (0.1 sqrt 2): a new id for the moving set each time.
    ids = match_sequentially(slices, hausdorff, 0.1)
    moving = [m[2 if i % 2 == 0 else 1] for i, m in enumerate(ids)]
    assert moving == list(range(2, 12))


def test_a_vanished_attractor_gets_its_id_back():
    a, b = np.array([[0.0, 0.0]]), np.array([[5.0, 5.0]])
    slices = [{1: a, 2: b}, {1: a}, {1: b, 2: a}]
    ids = match_sequentially(slices, hausdorff, 1.0)  # finite: use_vanished by default
    assert ids[2] == {1: 2, 2: 1}
    ids = match_sequentially(slices, hausdorff, 1.0, use_vanished=False)
    assert ids[2] == {1: 3, 2: 1}


def test_angles_are_compared_modulo_two_pi():
    a, b = np.array([[np.pi - 0.01, 0.0]]), np.array([[-np.pi + 0.01, 0.0]])
    assert hausdorff(a, b, angles=(0,)) == pytest.approx(0.02)
    assert hausdorff(a, b) == pytest.approx(2 * np.pi - 0.02)


def test_grid_matching_follows_neighbours():
    point = {1: np.array([[0.0, 0.0]])}
    ids = match_grid([point] * 6, (2, 3), hausdorff, 0.5)
    assert all(m == {1: 1} for m in ids)


def test_events_births_deaths_merges():
    ids = [{1, 2}, {1, 2}, {1}, {1, 3}]
    cells = [
        {1: np.array([1, 2]), 2: np.array([5, 6])},
        {1: np.array([1, 2]), 2: np.array([5, 6])},
        {1: np.array([1, 2, 5, 6])},  # 2's cells now inside 1's: a merge
        {1: np.array([1, 2]), 3: np.array([40])},
    ]
    found = events(ids, cells, np.array([0.0, 1.0, 2.0, 3.0]), "p")
    assert found == [
        {"kind": "merge", "id": 2, "into": 1, "index": 2, "p": 2.0},
        {"kind": "birth", "id": 3, "index": 3, "p": 3.0},
    ]


@pytest.fixture(scope="module")
def tipping():
    duffing = jaxpend.Duffing(delta=0.15, alpha=-1.0, beta=1.0, gamma=0.2, omega=1.0)
    return global_continuation(
        duffing,
        gamma=np.array([0.15, 0.2, 0.34]),
        x0=(-2.2, 2.2),
        v0=(-2.2, 2.2),
        samples=64,
        threshold=0.5,
        batch=64,
        cells=16,
        recurrences=50,
        quiet=True,
    )


def test_the_two_wells_tip_over_into_one_large_orbit(tipping):
    c = tipping
    assert c.shape == (3,) and c.fractions.shape == (3, len(c.attractor_ids))
    assert set(c.ids[0]) == set(c.ids[1]) and len(c.ids[0]) == 2  # the wells' orbits go on
    assert len(c.ids[2]) == 1 and c.ids[2][0] not in c.ids[0]  # a new one, alone
    kinds = sorted((e["kind"], e["id"]) for e in c.events)
    assert kinds == sorted([("death", c.ids[0][0]), ("death", c.ids[0][1]), ("birth", c.ids[2][0])])
    assert all(e["index"] == 2 and e["gamma"] == pytest.approx(0.34) for e in c.events)
    np.testing.assert_allclose(c.fractions.sum(axis=-1) + c.unsettled + c.diverged, 1.0)
    assert np.all(c.period[np.isfinite(c.period)] == 1)
    # The large orbit spans both wells: its section point's |x| is beyond the wells'.
    large = c.attractor_ids.index(c.ids[2][0])
    assert np.abs(c.mean_point[2, large, 0]) > 0.3
    summary = c.summary()
    assert [len(e["attractors"]) for e in summary["continuation"]] == [2, 2, 1]
    assert summary["continuation"][2]["parameter"] == {"gamma": pytest.approx(0.34)}


@pytest.mark.parametrize(
    "keywords, message",
    [
        ({}, "one or two parameters"),
        ({"A": np.linspace(1, 2, 3), "omega": [0.5, 0.6], "beta": [0.1, 0.2]}, "one or two"),
        ({"A": np.linspace(1, 2, 3), "threshold": 0.0}, "threshold"),
        ({"omega": np.array([-1.0, 1.0])}, "omega must be > 0"),
    ],
)
def test_bad_continuations_are_refused(keywords, message):
    with pytest.raises(InputError, match=message):
        global_continuation(theta0=(-1, 1), samples=4, **keywords)


def test_the_curves_round_trip_as_labelled_data(tipping, tmp_path):
    pytest.importorskip("xarray")  # the test extra installs jaxpend[xarray]
    ds = round_trip_every_format(tipping, tmp_path, "continuation")
    assert ds.fractions.dims == ("gamma", "attractor") and ds.mean_point.dims[-1] == "component"
    np.testing.assert_array_equal(ds.gamma.values, [0.15, 0.2, 0.34])
    np.testing.assert_array_equal(ds.fractions.values, tipping.fractions)
    assert ds.attractor.values.tolist() == list(tipping.attractor_ids)
    assert ds.attrs["threshold"] == 0.5 and "gamma" not in ds.attrs
    samples = tipping.results[0].to_xarray()  # random states: the labels over `member`
    assert samples.label.dims == ("member",) and samples.attrs["box_x0"] == [-2.2, 2.2]
