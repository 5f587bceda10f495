"""The device side of the attractor queue: K drive periods of a batch of slots, then
each slot's verdict.

A slot holds one member: its state, its age (periods integrated), its latest
stroboscopic samples (`history`), and the two cell sets of the recurrence test. One
`segment` integrates `plan.segment` drive periods of every slot exactly as the sweep's
pass does (`advance_one_period`, then the angles wrapped: the same arithmetic, so a
member's state after k periods is the same bits whatever its neighbours do), and then
says for each slot one of `CODES`:

- `home-periodic`: its last `consecutive` samples lie within `home_tol` of the cycle
  points of one known periodic attractor (`Tables.points`);
- `new-periodic`: it has settled on a cycle by itself (`settled.settled_period`);
- `home-aperiodic`: its last `chaotic_hits` samples lay in the (dilated) cell set of
  one known non-periodic attractor (`Tables.cells`);
- `new-aperiodic`: the recurrence test has located a non-periodic attractor: after
  `recurrences` consecutive samples in cells it had already visited, the cells of its
  next `locate` samples are its attractor's set (Attractors.jl's
  `consecutive_recurrences` and `attractor_locate_steps`);
- `diverged`: its state is not finite or beyond the `horizon`;
- `unsettled`: none of these by its `limit` (the periods left of `max_periods`);
- `running`: none yet.

Everything is elementwise over the batch (the tables are gathered by each slot's
group), so slots are independent and a batch sharded over devices needs no
communication. The host (`work_queue.py`) reads the verdicts, registers new
attractors in the tables and puts new members into finished slots (`refill`).
"""

import dataclasses
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp

from .._integration.one_pass import wrap_angles
from .._integration.stepping import DEFAULT_SOLVER, PhaseTime, advance_one_period
from .._numerics.runge_kutta import VectorFieldTerm
from ..models._base import cast_model
from .section_cells import cell_index, has_bit, set_bit
from .settled import cycle_point, history_length, settled_period

__all__ = [
    "QueuePlan",
    "QueueCarry",
    "Tables",
    "CODES",
    "RUNNING",
    "HOME_PERIODIC",
    "HOME_APERIODIC",
    "NEW_PERIODIC",
    "NEW_APERIODIC",
    "DIVERGED",
    "UNSETTLED",
    "segment_jit",
    "refill_jit",
    "forget_cells_jit",
    "forget_homes_jit",
    "empty_carry",
    "batch_last",
]

RUNNING, HOME_PERIODIC, HOME_APERIODIC, NEW_PERIODIC, NEW_APERIODIC, DIVERGED, UNSETTLED = range(7)
CODES = (
    "running",
    "home-periodic",
    "home-aperiodic",
    "new-periodic",
    "new-aperiodic",
    "diverged",
    "unsettled",
)


@dataclasses.dataclass(frozen=True)
class QueuePlan:
    """What a segment's program is compiled for (static, hashable).

    - `angles`, `n`: the model's angle components and state dimension.
    - `counts`: cells per component of the section grid (`SectionCells.counts`).
    - `segment`: drive periods per segment; `steps_per_period`, `solver` (None:
      Dopri8), `precision`: the integration, as the sweep's `PassSettings`.
    - `max_period`, `min_repeat`: the settled-period test (`settled.py`).
    - `consecutive`: samples near a known cycle that bring a member home.
    - `recurrences`, `locate`, `chaotic_hits`: the recurrence test and the samples in a
      known cell set that bring a member home.
    - `periodic_entries`, `aperiodic_entries`: table capacity per group.
    - `mesh`: the devices' 1-D mesh ("batch") the slots are sharded over, or None: every
      array a step returns is pinned to it, batch last, so that the next step's inputs
      are sharded as this one's and one compiled program serves every segment.
    """

    angles: tuple[int, ...]
    n: int
    counts: tuple[int, ...]
    segment: int
    steps_per_period: int
    solver: Any
    precision: str
    max_period: int
    min_repeat: int
    consecutive: int
    recurrences: int
    locate: int
    chaotic_hits: int
    periodic_entries: int
    aperiodic_entries: int
    mesh: Any = None

    @property
    def history(self) -> int:
        return history_length(self.max_period, self.min_repeat)

    @property
    def words(self) -> int:
        total = 1
        for count in self.counts:
            total *= count
        return -(-total // 32)

    @property
    def stepper(self):
        return DEFAULT_SOLVER if self.solver is None else self.solver


class QueueCarry(eqx.Module):
    """Every slot's state between segments, batch last (module docstring)."""

    y: jax.Array  # (n, B) state, angles wrapped
    age: jax.Array  # (B,) int32 periods integrated
    history: jax.Array  # (W, n, B) latest samples, oldest first
    turns: jax.Array  # (W, B) int32 turns of the first angle on reaching each sample
    seen: jax.Array  # (words, B) uint32 cells visited
    located: jax.Array  # (words, B) uint32 cells of the locate phase
    streak: jax.Array  # (B,) int32 consecutive samples in visited cells
    locating: jax.Array  # (B,) int32 -1 searching, else samples of the locate phase
    home: jax.Array  # (B,) int32 aperiodic entry of the last sample, -1 none
    home_streak: jax.Array  # (B,) int32 consecutive samples in that entry
    group: jax.Array  # (B,) int32 the slot's parameter value
    active: jax.Array  # (B,) bool whether the slot holds a member
    limit: jax.Array  # (B,) int32 the age at which the member is unsettled


class Tables(eqx.Module):
    """The known attractors, per group (parameter value).

    - `points` (G, max_period, periodic_entries, n): cycle points, NaN where unused.
    - `period_bound` () int32: the longest registered period (points read up to it).
    - `cells` (G, aperiodic_entries, words) uint32: dilated cell sets, zero if unused.
    """

    points: jax.Array
    period_bound: jax.Array
    cells: jax.Array


def batch_last(leaf) -> jax.sharding.PartitionSpec:
    """How the queue splits an array over its mesh ("batch"): along its last axis, the
    slots; a scalar whole on every device."""
    ndim = jnp.ndim(leaf)
    spec = jax.sharding.PartitionSpec
    return spec(*([None] * (ndim - 1)), "batch") if ndim else spec()


def _pinned(plan: QueuePlan, tree):
    """Every array of `tree` constrained to the batch sharding of `plan.mesh`."""
    if plan.mesh is None:
        return tree

    def pin(leaf):
        sharding = jax.sharding.NamedSharding(plan.mesh, batch_last(leaf))
        return jax.lax.with_sharding_constraint(leaf, sharding)

    return jax.tree_util.tree_map(pin, tree)


def empty_carry(plan: QueuePlan, size: int, dtype) -> QueueCarry:
    """A batch of `size` empty slots (numpy, on the host)."""
    import numpy as np

    w, n = plan.history, plan.n
    return QueueCarry(
        y=np.zeros((n, size), dtype),
        age=np.zeros(size, np.int32),
        history=np.zeros((w, n, size), dtype),
        turns=np.zeros((w, size), np.int32),
        seen=np.zeros((plan.words, size), np.uint32),
        located=np.zeros((plan.words, size), np.uint32),
        streak=np.zeros(size, np.int32),
        locating=np.full(size, -1, np.int32),
        home=np.full(size, -1, np.int32),
        home_streak=np.zeros(size, np.int32),
        group=np.zeros(size, np.int32),
        active=np.zeros(size, bool),
        limit=np.zeros(size, np.int32),
    )


def _periodic_home(plan, latest, tables, group, home_tol):
    """The periodic entry each slot's `latest` samples (C, n, B) are all near, or -1.
    The witnesses' end (`witnesses.Witnesses._home`) asks the same on the host: change
    both."""
    entries = plan.periodic_entries
    far = jnp.full((latest.shape[0], latest.shape[2], entries), jnp.inf, latest.dtype)

    def body(j, nearest):
        points = tables.points[group, j]  # (B, entries, n)
        distance = None
        for c in range(plan.n):
            d = latest[:, c, :, None] - points[None, :, :, c]  # (C, B, entries)
            if c in plan.angles:
                d = jnp.mod(d + jnp.pi, 2 * jnp.pi) - jnp.pi
            d = jnp.abs(d)
            distance = d if distance is None else jnp.maximum(distance, d)
        # NaN (an unused entry or point) compares false: never near.
        return jnp.where(distance < nearest, distance, nearest)

    nearest = jax.lax.fori_loop(0, tables.period_bound, body, far)
    near = jnp.all(nearest <= home_tol, axis=0)  # (B, entries)
    return jnp.where(jnp.any(near, axis=1), jnp.argmax(near, axis=1), -1).astype(jnp.int32)


def _segment(plan: QueuePlan, model, carry: QueueCarry, tables: Tables, numbers: dict):
    dtype = carry.y.dtype
    model = cast_model(model, dtype)
    lower, upper = numbers["lower"], numbers["upper"]
    period = jnp.broadcast_to(jnp.asarray(model.drive_period, dtype), carry.y.shape[1:])
    term = VectorFieldTerm(PhaseTime(model, period))
    size = carry.y.shape[1]
    # The aperiodic sets of each slot's group, (entries, words, B), read once a segment.
    sets = jnp.moveaxis(tables.cells[carry.group], 0, -1)
    recurrences, locate = plan.recurrences, plan.locate

    # The integration alone in the loop over periods (the cells are read afterwards: a
    # loop body holding the bitsets as well ran 1.5-2x slower on XLA's CPU backend).
    def one_period(j, state):
        y, samples, turns = state
        y = advance_one_period(term, plan.stepper, plan.steps_per_period, y, j)
        y, turn = wrap_angles(y, plan.angles)
        samples = jax.lax.dynamic_update_index_in_dim(samples, y, j, 0)
        turns = jax.lax.dynamic_update_index_in_dim(turns, turn, j, 0)
        return y, samples, turns

    def one_sample(j, state):
        seen, located, streak, locating, home, home_streak = state
        y = jax.lax.dynamic_index_in_dim(samples, j, 0, keepdims=False)
        cell = cell_index(y, plan.counts, lower, upper)
        # Recurrences: consecutive samples in cells this member has visited before.
        streak = jnp.where(has_bit(seen, cell), streak + 1, 0)
        seen = set_bit(seen, cell, jnp.ones_like(streak, bool))
        searching = locating < 0
        located = set_bit(located, cell, ~searching)
        locating = jnp.where(
            searching, jnp.where(streak >= recurrences, 0, -1), jnp.minimum(locating + 1, locate)
        )
        # Home in a known non-periodic attractor: the first entry holding this cell.
        entry = jnp.full((size,), -1, jnp.int32)
        for a in range(plan.aperiodic_entries - 1, -1, -1):
            entry = jnp.where(has_bit(sets[a], cell), a, entry)
        home_streak = jnp.where(entry >= 0, jnp.where(entry == home, home_streak + 1, 1), 0).astype(
            jnp.int32
        )
        return seen, located, streak, locating, entry, home_streak

    k = plan.segment
    samples = jnp.zeros((k, *carry.y.shape), dtype)
    turns = jnp.zeros((k, size), jnp.int32)
    y, samples, turns = jax.lax.fori_loop(0, k, one_period, (carry.y, samples, turns))
    state = (
        carry.seen,
        carry.located,
        carry.streak,
        carry.locating,
        carry.home,
        carry.home_streak,
    )
    seen, located, streak, locating, home, home_streak = jax.lax.fori_loop(0, k, one_sample, state)
    history = jnp.concatenate([carry.history[k:], samples], axis=0)
    turn_history = jnp.concatenate([carry.turns[k:], turns], axis=0)
    age = carry.age + k

    finite = jnp.all(jnp.isfinite(y), axis=0)
    for c in range(plan.n):
        if c not in plan.angles:
            finite &= jnp.abs(y[c]) <= numbers["horizon"]
    found = settled_period(
        history,
        age,
        numbers["tol"],
        plan.max_period,
        plan.min_repeat,
        plan.angles,
        numbers["match_tol"],
        numbers["long"],
    )
    point, winding = cycle_point(history, turn_history, found)
    latest = history[history.shape[0] - plan.consecutive :]
    near = _periodic_home(plan, latest, tables, carry.group, numbers["home_tol"])
    near = jnp.where(age >= plan.consecutive, near, -1)

    code = jnp.full((size,), RUNNING, jnp.int32)
    code = jnp.where(age >= carry.limit, UNSETTLED, code)
    code = jnp.where(locating >= locate, NEW_APERIODIC, code)
    code = jnp.where(home_streak >= plan.chaotic_hits, HOME_APERIODIC, code)
    code = jnp.where(found > 0, NEW_PERIODIC, code)
    code = jnp.where(near >= 0, HOME_PERIODIC, code)
    code = jnp.where(finite, code, DIVERGED)
    code = jnp.where(carry.active, code, RUNNING)
    entry = jnp.where(code == HOME_PERIODIC, near, jnp.where(code == HOME_APERIODIC, home, -1))
    carry = QueueCarry(
        y=y,
        age=age,
        history=history,
        turns=turn_history,
        seen=seen,
        located=located,
        streak=streak,
        locating=locating,
        home=home,
        home_streak=home_streak,
        group=carry.group,
        active=carry.active,
        limit=carry.limit,
    )
    report = {"code": code, "entry": entry, "period": found, "winding": winding, "point": point}
    return _pinned(plan, carry), _pinned(plan, report)


def _refill(plan: QueuePlan, carry: QueueCarry, mask, y0, group, active, limit) -> QueueCarry:
    """Slots `mask` (B,) emptied and given the members of state `y0` (n, B), `group`
    and `limit` (B,): the age at which each is unsettled; `active` (B,) is every slot's
    new flag."""
    y0 = wrap_angles(jnp.asarray(y0, carry.y.dtype), plan.angles)[0]

    def reset(old, new):
        return jnp.where(mask.reshape((1,) * (old.ndim - 1) + (-1,)), new, old)

    return _pinned(
        plan,
        QueueCarry(
            y=reset(carry.y, y0),
            age=reset(carry.age, 0),
            history=reset(carry.history, jnp.zeros((), carry.history.dtype)),
            turns=reset(carry.turns, 0),
            seen=reset(carry.seen, jnp.uint32(0)),
            located=reset(carry.located, jnp.uint32(0)),
            streak=reset(carry.streak, 0),
            locating=reset(carry.locating, -1),
            home=reset(carry.home, -1),
            home_streak=reset(carry.home_streak, 0),
            group=reset(carry.group, group),
            active=active,
            limit=reset(carry.limit, limit),
        ),
    )


def _forget_cells(plan: QueuePlan, carry: QueueCarry) -> QueueCarry:
    """Every slot's cells visited forgotten (after the first segment set the box)."""
    return _pinned(
        plan,
        dataclasses.replace(
            carry, seen=jnp.zeros_like(carry.seen), streak=jnp.zeros_like(carry.streak)
        ),
    )


def _forget_homes(plan: QueuePlan, carry: QueueCarry) -> QueueCarry:
    """Every slot's streak in a non-periodic entry forgotten (the entries changed)."""
    return _pinned(
        plan,
        dataclasses.replace(
            carry, home=jnp.full_like(carry.home, -1), home_streak=jnp.zeros_like(carry.home_streak)
        ),
    )


def _whole(tree):
    """Every leaf of `tree` whole on every device."""
    return jax.tree_util.tree_map(lambda _: jax.sharding.PartitionSpec(), tree)


def _segment_per_device(plan: QueuePlan, model, carry: QueueCarry, tables: Tables, numbers):
    """`_segment` run by each device on its own slots (`shard_map`), with no
    communication between the devices (docs/design.md, "No device waits for another").

    Partitioned by XLA instead, the batch-wide tests that skip work nobody needs (the
    `jnp.any` before `settled_period`'s searches) are all-reduces across the devices,
    and XLA's CPU backend aborts once enough executions holding one are queued. Per
    device, each test covers that device's slots: what a member computes is unchanged
    (a search is skipped only where it would find nothing for any slot it covers)."""
    if plan.mesh is None or plan.mesh.size == 1:
        return _segment(plan, model, carry, tables, numbers)
    local = dataclasses.replace(plan, mesh=None)  # within a device: nothing to pin
    spec = jax.sharding.PartitionSpec
    carry_specs = jax.tree_util.tree_map(batch_last, carry)
    # `_segment`'s report: one value per slot, and `point` (n, slots).
    report_specs = {name: spec("batch") for name in ("code", "entry", "period", "winding")}
    report_specs["point"] = spec(None, "batch")
    run = jax.shard_map(
        lambda *args: _segment(local, *args),
        mesh=plan.mesh,
        in_specs=(
            jax.tree_util.tree_map(batch_last, model),
            carry_specs,
            _whole(tables),
            _whole(numbers),
        ),
        out_specs=(carry_specs, report_specs),
        # Every output is per slot (batch-sharded), none claimed replicated: the check
        # of varying values would only ask for casts of the loops' zero-filled starts.
        check_vma=False,
    )
    return run(model, carry, tables, numbers)


segment_jit = jax.jit(_segment_per_device, static_argnums=0, donate_argnums=2)
refill_jit = jax.jit(_refill, static_argnums=0, donate_argnums=1)
forget_cells_jit = jax.jit(_forget_cells, static_argnums=0, donate_argnums=1)
forget_homes_jit = jax.jit(_forget_homes, static_argnums=0, donate_argnums=1)
