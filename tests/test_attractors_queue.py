"""The attractor queue's pieces: independence of members, the settled-period test, the
section grid and the registry. Everything but the first test runs without integrating.

Independence is the promise that stopping or replacing members changes nothing in
another's arithmetic: a member of the chaotic pendulum (A = 1.5, where any difference
in the last bit grows by e^(0.11 t)) must have the same bits after every segment
whether its neighbours are replaced each segment or never, in whichever slot, and the
same bits as the sweep's own integration pass (compiled: an eager pass rounds
differently).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import jaxpend
from jaxpend._basins.queue_step import (
    HOME_PERIODIC,
    RUNNING,
    UNSETTLED,
    QueuePlan,
    Tables,
    empty_carry,
    refill_jit,
    segment_jit,
)
from jaxpend._basins.registry import Registry
from jaxpend._basins.section_cells import (
    SectionCells,
    bits_of_cells,
    cells_of_bits,
    default_counts,
    dilate,
)
from jaxpend._basins.settled import settled_period
from jaxpend._core.errors import InputError
from jaxpend._integration.one_pass import integrate_pass
from jaxpend._integration.stepping import DEFAULT_SOLVER

PLAN = QueuePlan(
    angles=(0,),
    n=2,
    counts=(16, 16),
    segment=4,
    steps_per_period=32,
    solver=None,
    precision="float64",
    max_period=4,
    min_repeat=4,
    consecutive=2,
    recurrences=50,
    locate=16,
    chaotic_hits=8,
    periodic_entries=2,
    aperiodic_entries=1,
)
NUMBERS = {
    "tol": np.float64(1e-6),
    "home_tol": np.float64(1e-3),
    "match_tol": np.float64(1e-3),
    "horizon": np.float64(1e6),
    "lower": np.array([-np.pi, -4.0]),
    "upper": np.array([np.pi, 4.0]),
    "long": np.bool_(True),
}


def _tables(points=None):
    table = np.full((1, PLAN.max_period, PLAN.periodic_entries, 2), np.nan)
    if points is not None:
        table[0, : len(points), 0] = points
    return Tables(
        points=table,
        period_bound=np.int32(0 if points is None else len(points)),
        cells=np.zeros((1, PLAN.aperiodic_entries, PLAN.words), np.uint32),
    )


def _refill(carry, mask, y0, active):
    size = len(mask)
    return refill_jit(
        PLAN, carry, mask, y0, np.zeros(size, np.int32), active, np.full(size, 10**6, np.int32)
    )


def _run(size, slot, start, segments, *, churn):
    """The history of the member starting at `start` in slot `slot` of a batch of
    `size`, after each segment; with `churn`, every other slot gets a new member at
    every segment."""
    rng = np.random.default_rng(1)
    carry = empty_carry(PLAN, size, np.float64)
    y0 = rng.uniform(-2, 2, (2, size))
    y0[:, slot] = start
    every = np.ones(size, bool)
    carry = _refill(carry, every, y0, every)
    model = jaxpend.DampedDrivenPendulum(A=1.5)
    histories = []
    for _ in range(segments):
        carry, _ = segment_jit(PLAN, model, carry, _tables(), NUMBERS)
        histories.append(np.asarray(carry.history[:, :, slot]))
        if churn:
            mask = np.arange(size) != slot
            carry = _refill(carry, mask, rng.uniform(-2, 2, (2, size)), every)
    return histories, int(np.asarray(carry.age)[slot])


def test_a_member_is_the_same_bits_whatever_its_neighbours_do():
    start = np.array([0.3, -0.7])
    churned, age = _run(8, 5, start, 6, churn=True)
    alone, _ = _run(8, 2, start, 6, churn=False)
    for a, b in zip(churned, alone):
        np.testing.assert_array_equal(a, b)  # bit for bit
    # The sweep's pass at the same periods: samples after age - W + 1 .. age periods (a
    # batch of 8 copies, so that no member falls in a scalar remainder loop).
    w = PLAN.history
    record = jax.jit(
        lambda model, y0: integrate_pass(
            model,
            y0,
            angles=(0,),
            transient=age - w + 1,
            periods=w,
            samples=w,
            solver=DEFAULT_SOLVER,
            steps_per_period=32,
        )
    )(jaxpend.DampedDrivenPendulum(A=1.5), jnp.asarray(np.repeat(start[:, None], 8, axis=1)))
    np.testing.assert_array_equal(np.asarray(record.samples[:, :, 0]), churned[-1])


def test_a_resumed_member_goes_on_as_if_it_had_never_stopped():
    """Witnesses and the members of a chaotic transient resume from the state they
    stopped in (`witnesses.py`): 3 segments, then the state put into another slot of
    another batch for 3 more, is the same bits as 6 segments in one slot (A = 1.5,
    chaotic: any difference in the last bit would grow)."""
    start = np.array([0.3, -0.7])
    straight, _ = _run(8, 5, start, 6, churn=False)
    model = jaxpend.DampedDrivenPendulum(A=1.5)
    every = np.ones(8, bool)
    carry = _refill(empty_carry(PLAN, 8, np.float64), every, np.repeat(start[:, None], 8, 1), every)
    for _ in range(3):
        carry, _ = segment_jit(PLAN, model, carry, _tables(), NUMBERS)
    stopped = np.asarray(carry.y[:, 0])
    y0 = np.random.default_rng(2).uniform(-2, 2, (2, 8))
    y0[:, 6] = stopped
    carry = _refill(empty_carry(PLAN, 8, np.float64), every, y0, every)
    for _ in range(3):
        carry, _ = segment_jit(PLAN, model, carry, _tables(), NUMBERS)
    np.testing.assert_array_equal(np.asarray(carry.history[:, :, 6]), straight[-1])


def test_a_member_stops_unsettled_at_its_own_limit():
    """Each slot's limit (what `max_periods` leaves a resumed member) ends it."""
    model = jaxpend.DampedDrivenPendulum(A=1.5)
    every = np.ones(8, bool)
    y0 = np.repeat(np.array([[0.3], [-0.7]]), 8, 1)
    carry = refill_jit(
        PLAN,
        empty_carry(PLAN, 8, np.float64),
        every,
        y0,
        np.zeros(8, np.int32),
        every,
        np.where(np.arange(8) < 4, 8, 16).astype(np.int32),
    )
    codes = []
    for _ in range(4):
        carry, report = segment_jit(PLAN, model, carry, _tables(), NUMBERS)
        codes.append(np.asarray(report["code"]))
    codes = np.asarray(codes)  # (segments of 4 periods, slots)
    assert (codes[0] == RUNNING).all()
    assert (codes[1:, :4] == UNSETTLED).all() and (codes[1, 4:] == RUNNING).all()
    assert (codes[3:, 4:] == UNSETTLED).all()


def test_home_needs_consecutive_samples_near_a_known_cycle():
    """A member started on a known cycle point goes home at its first check; one far
    from it does not. (The cycle is the A = 1.35 rotation's, from a settled run.)"""
    model = jaxpend.DampedDrivenPendulum(A=1.35)
    size = 8
    carry = empty_carry(PLAN, size, np.float64)
    y0 = np.zeros((2, size))
    y0[:, 0] = (1.7064427386, -1.6468088921)  # the winding -1 cycle point (test_basins)
    y0[:, 1] = (0.0, 3.0)
    every = np.ones(size, bool)
    carry = _refill(carry, every, y0, every)
    carry, report = segment_jit(PLAN, model, carry, _tables(y0[:, :1].T), NUMBERS)
    code = np.asarray(report["code"])
    assert code[0] == HOME_PERIODIC and np.asarray(report["entry"])[0] == 0
    assert code[1] != HOME_PERIODIC


# One compile for every case: max_period 16, min_repeat 16, no angles.
_settled = jax.jit(lambda h, age, tol, distinct: settled_period(h, age, tol, 16, 16, (), distinct))


def _history(values, rows):
    """(rows, 1, 1) history whose last samples are `values`."""
    out = np.zeros((rows, 1, 1))
    out[rows - len(values) :, 0, 0] = values
    return jnp.asarray(out)


@pytest.mark.parametrize(
    "values, age, expected",
    [
        (np.full(20, 0.25), 20, 1),  # a fixed point, 16 comparisons at lag 1
        (np.full(20, 0.25), 16, 0),  # too young: 17 samples needed
        (np.tile([0.1, 0.9], 10), 20, 2),  # a 2-cycle
        (np.tile([0.1, 0.5, 0.9], 8), 24, 3),
        # Converging to a fixed point through alternation (multiplier -0.9): lag 2
        # repeats to 1e-6 (at most 0.76e-6) while lag 1 does not (6.2e-6), but the
        # "2-cycle" is within 1e-3 of one point: refused until lag 1 passes.
        (0.25 + 4e-6 * (-0.9) ** np.arange(20), 20, 0),
    ],
)
def test_settled_period(values, age, expected):
    period = _settled(_history(values, 32), jnp.asarray([age], jnp.int32), 1e-6, 1e-3)
    assert int(period[0]) == expected


def test_long_periods_are_looked_for_when_asked():
    """A 20-cycle (max_period 24, min_repeat 8: the long search over 24 rows) is found
    only by the long search, every few segments in the queue."""
    values = np.tile(np.linspace(0.0, 1.9, 20), 3)[-48:]
    history = _history(values, 48)
    age = jnp.asarray([60], jnp.int32)
    for long, expected in ((True, 20), (False, 0)):
        period = jax.jit(lambda h, a, flag: settled_period(h, a, 1e-6, 24, 8, (), 1e-3, flag))(
            history, age, jnp.asarray(long)
        )
        assert int(period[0]) == expected


def test_section_cells_and_bitsets():
    grid = SectionCells((4, 8), (0,), (-np.pi, -1.0), (np.pi, 1.0))
    cells = grid.index_np(np.array([[-np.pi, -1.0], [3.1, 0.99], [0.0, 5.0], [0.0, np.nan]]))
    assert cells.tolist() == [0, 3 * 8 + 7, 2 * 8 + 7, 2 * 8 + 0]
    bits = bits_of_cells([0, 5, 31, 17], grid.words)
    assert cells_of_bits(bits).tolist() == [0, 5, 17, 31]
    # Dilation wraps the angle's axis but not the other.
    assert dilate([0], grid).tolist() == sorted([0, 1, 8, 9, 24, 25])
    assert default_counts(2) == (32, 32) and default_counts(3) == (10, 10, 10)
    with pytest.raises(InputError, match="upper > lower"):
        SectionCells((4, 4), (), (0.0, 1.0), (1.0, 1.0))
    with pytest.raises(InputError, match="at most"):
        SectionCells((300, 300), (), (0.0, 0.0), (1.0, 1.0))


def test_registry_matches_cycles_and_joins_overlapping_sets():
    grid = SectionCells((8, 8), (0,), (-np.pi, -1.0), (np.pi, 1.0))
    registry = Registry(
        1, grid, match_tol=1e-3, max_period=4, periodic_entries=2, aperiodic_entries=2
    )
    a = registry.add_periodic(0, 1, 1, np.array([0.5, 0.2]), lambda: [[0.5, 0.2]])
    # The same cycle point modulo 2 pi, within match_tol: the same attractor.
    same = registry.add_periodic(0, 1, 1, np.array([0.5 + 2 * np.pi, 0.2005]), None)
    other = registry.add_periodic(0, 1, -1, np.array([0.5, 0.2]), lambda: [[0.5, 0.2]])
    assert same == a and other != a
    # Two disjoint sets, then one touching both: all three become one attractor.
    x = registry.add_aperiodic(0, [1, 2], np.zeros((2, 2)), 0.0)
    y = registry.add_aperiodic(0, [40, 41], np.ones((2, 2)), 0.0)
    assert x != y
    z = registry.add_aperiodic(0, [2, 40], np.ones((3, 2)), 0.0)
    assert registry.root(x) == registry.root(y) == z
    assert registry.found[z].cells.tolist() == [1, 2, 40, 41]
    tables = registry.tables(np.float64)
    assert tables["points"].shape == (1, 4, 2, 2)
    np.testing.assert_array_equal(tables["points"][0, 0, 0], [0.5, 0.2])
    assert int(tables["period_bound"]) == 1
    periodic, aperiodic = registry.entry_ids()
    assert periodic == [[a, other]] and aperiodic == [[z]]


def test_a_dropped_set_leaves_the_tables_and_marks_its_zone():
    grid = SectionCells((8, 8), (), (0.0, 0.0), (1.0, 1.0))
    registry = Registry(
        1, grid, match_tol=1e-3, max_period=4, periodic_entries=2, aperiodic_entries=2
    )
    x = registry.add_aperiodic(0, [1, 2], np.zeros((2, 2)), 0.0)
    y = registry.add_aperiodic(0, [40, 41], np.ones((2, 2)), 0.0)
    registry.tables(np.float64)
    assert registry.drop(x) == x and registry.live_roots() == [y]
    assert registry.changed
    tables = registry.tables(np.float64)
    assert registry.entry_ids()[1] == [[y]]
    assert tables["cells"][0, 1].sum() == 0  # one entry left, the other zero
    # A set touching the transient zone is not registered; one elsewhere joins y.
    assert registry.add_aperiodic(0, [2, 9], np.zeros((2, 2)), 0.0) == -1
    assert registry.add_aperiodic(0, [41, 50], np.zeros((2, 2)), 0.0) == y


def test_registry_warns_when_a_cycle_lies_in_a_chaotic_set():
    grid = SectionCells((8, 8), (), (0.0, 0.0), (1.0, 1.0))
    registry = Registry(
        1, grid, match_tol=1e-3, max_period=4, periodic_entries=2, aperiodic_entries=2
    )
    registry.add_aperiodic(0, grid.index_np(np.array([[0.5, 0.5]])), np.zeros((1, 2)), 0.0)
    registry.add_periodic(0, 1, 0, np.array([0.51, 0.51]), lambda: [[0.51, 0.51]])
    assert not registry.warnings  # judged once the attractors are final
    registry.check_inside()
    assert registry.warnings and "kept apart" in registry.warnings[0]


def test_long_runs_come_in_chunks_with_the_same_bits(monkeypatch):
    """The witnesses' and the points' pass holds at most `_CHUNK` members' samples at
    once (a 2-D continuation can bring tens of thousands of witnesses): 20 chaotic
    members in chunks of 8 give the bits of one pass of all 20."""
    import jaxpend._basins.long_runs as long_runs
    from jaxpend._basins.work_queue import Members

    rng = np.random.default_rng(4)
    states = rng.uniform(-2, 2, (20, 2))
    members = Members(jaxpend.DampedDrivenPendulum(A=1.5), {}, states, 1)
    groups = np.zeros(20, np.int64)

    def run():
        chunks = list(long_runs.long_samples(members, states, groups, PLAN, 40))
        return [start for start, _, _ in chunks], np.concatenate([ys for _, ys, _ in chunks])

    starts, whole = run()
    assert starts == [0]
    monkeypatch.setattr(long_runs, "_CHUNK", 8)
    starts, chunked = run()
    assert starts == [0, 8, 16] and chunked.shape == (20, 41, 2)
    np.testing.assert_array_equal(chunked, whole)
