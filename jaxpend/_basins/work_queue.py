"""Members stop when they are home: a work queue over a fixed-size batch of slots.

The members (every initial state at every parameter value, `Members`) wait in a queue;
a batch of `batch` slots runs on the devices, sharded along the batch as the sweep
engine's chunks are. Each round:

1. the device integrates every slot for one segment of K drive periods and gives each
   its verdict (`queue_step`: home, settled, located, diverged, unsettled, running),
   one call per chunk of the batch (`slot_chunks.py`: one chunk size, so one compile,
   serves every batch size of the run);
2. the host reads the verdicts (a few small arrays), registers the attractors that
   settled members found (`Registry`), records every finished member, and puts the
   next members of the queue into the freed slots (`refill`); when the registry
   changed, it writes the device's tables anew.

So a member costs the periods it needs, not a fixed transient: a basin grid costs what
its members need, its slowest only for themselves. Two adjustments of the batch keep
the slots busy with useful work:

- the pilot (`_PILOT`): a large batch starts 1/16 as large, until as many members have
  finished as it holds; by then the first attractors are known, the full batch comes
  and its members go home, rather than all searching at once for attractors nobody
  has found yet (a chaotic one, or an invariant circle, takes its first members
  hundreds of periods to locate). A full batch that stalls all the same (after 48
  periods, fewer than 1% of its slots finished in the last 24 while more than half
  are busy) sends all but 1/16 of its members back to the queue, to start again from
  their initial states later, and shrinks to the pilot;
- the tail (`_COMPACT`): when the queue is empty and few slots are still busy, the busy
  ones are gathered into a batch 4 times smaller, so that the tail of slow members does
  not keep a whole batch running.

Members resumed from a state (the witnesses of a non-periodic attractor, the members of
a chaotic transient: `witnesses.py`) take free slots before the queue's next members;
when more of them wait than a tail's batch holds, it grows again (up to the full one).

Independence: stopping or replacing a member changes nothing in another's arithmetic.
Every operation of a segment is elementwise over the batch, each device's share of the
batch is a multiple of 8 members (no scalar remainder loop, `_core.defaults.LANES`),
so a member's state after k periods is the same bits whatever its neighbours do, in
whichever slot and whichever batch size it runs (`tests/test_attractors_queue.py`).

The order of the queue interleaves the groups (member q is initial state q // G at
parameter value q % G), so that every parameter value has members in the first batch,
and its first attractors are found early.
"""

import dataclasses

import jax
import numpy as np

from .._core.defaults import LANES
from .queue_step import (
    HOME_APERIODIC,
    HOME_PERIODIC,
    NEW_APERIODIC,
    NEW_PERIODIC,
    RUNNING,
    QueuePlan,
    Tables,
    batch_last,
)
from .registry import Registry
from .section_cells import cells_of_bits
from .slot_chunks import SlotChunks, chunk_size
from .waiting_members import WaitingMembers
from .witnesses import Witnesses

__all__ = ["Members", "QueueResult", "run_queue", "default_batch"]

# The tail: once the queue is empty and at most 1/_COMPACT of the slots are busy, the
# busy ones move to a batch that fits them (whole chunks of `slot_chunks.py`: no
# compile, a copy of the busy slots through the host), so sizes step by 4.
_COMPACT = 4
# ... and only once the queue has been empty for this many rounds (128 periods: a tail
# that long is a slow one), and only a batch of at least this many slots per device
# (its chunks then a quarter of it, at least 256 slots per device).
_TAIL_ROUNDS = 16
# Segments between two searches for periods longer than `min_repeat` (16 .. 64): such a
# search costs 16 times a short one, a few periods' integration of every slot; a member
# settled on a long cycle is found at most 3 segments later.
_LONG_EVERY = 4
_COMPACT_FROM = 1024
# The pilot (module docstring): a batch of at least _PILOT_FROM slots per device, for at
# least 4 pilots' worth of members, starts _PILOT times smaller (the pilot is one chunk
# of `slot_chunks.py`, the full batch _PILOT of them: no compile of its own), rather
# than up to 15/16 of the first batch searching for attractors nobody has found yet. A
# full batch stalls when, from _PILOT_ROUNDS segments on, the last _STALL_ROUNDS saw
# fewer than 1% of its slots finish while more than half are busy.
_PILOT = 16
_PILOT_FROM = 2048
_PILOT_ROUNDS = 6
_STALL_ROUNDS = 3
# Slots per device by default: a CPU core runs 4096 members' segment of 8 periods in
# about 0.2 s, long enough that the host's round (a few ms) is lost in it; a GPU needs
# tens of thousands of members in flight to be busy (not measured here: no GPU was lent).
_DEFAULT_SLOTS_PER_DEVICE = {"cpu": 4096}
_DEFAULT_SLOTS_ACCELERATOR = 65536


def default_batch(members: int, devices: int, platform: str = "cpu") -> int:
    """Slots: 4096 per CPU device (65536 per GPU or TPU), at most the members, a
    multiple of 8 x devices."""
    per_device = _DEFAULT_SLOTS_PER_DEVICE.get(platform, _DEFAULT_SLOTS_ACCELERATOR)
    return _round_up(min(members, per_device * devices), LANES * devices)


def _round_up(n: int, quantum: int) -> int:
    return max(quantum, -(-n // quantum) * quantum)


@dataclasses.dataclass(frozen=True)
class Members:
    """Every member of a run: `states` (S, n) initial states at each of G parameter
    values. `template`: the model (its fields the fixed parameters); `swept`: {name:
    (G,) values} of the parameters that vary (empty for one parameter value).

    Member q is state q // G at parameter value q % G (the groups interleaved)."""

    template: object
    swept: dict
    states: np.ndarray
    groups: int

    @property
    def count(self) -> int:
        return self.groups * self.states.shape[0]

    def model(self, group: np.ndarray):
        """The model of slots whose groups are `group` (B,): swept fields per slot,
        fixed ones 0-d (shared, as the sweep engine's grids have them)."""
        from ..models._base import parameter_names

        fields = {}
        for name in parameter_names(self.template):
            if name in self.swept:
                fields[name] = np.asarray(self.swept[name], float)[group]
            else:
                fields[name] = np.asarray(getattr(self.template, name))
        return type(self.template)(**fields)


@dataclasses.dataclass(frozen=True)
class QueueResult:
    """Per member (in queue order, q): `code` the final verdict (`queue_step.CODES`),
    `attractor` the registry's id (-1: none), `age` the periods it ran."""

    code: np.ndarray
    attractor: np.ndarray
    age: np.ndarray
    segments: int
    slot_periods: int


def _shardings(mesh):
    def batch(leaf):
        return jax.sharding.NamedSharding(mesh, batch_last(leaf))

    return batch, jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec())


def _put(tree, batch):
    # One call for the whole tree: a round places a few small arrays per chunk.
    return jax.device_put(tree, jax.tree_util.tree_map(batch, tree))


class _Queue:
    """The host's side of one run (module docstring)."""

    def __init__(self, members, plan, numbers, registry, batch, devices, progress, witnesses):
        self.members, self.registry, self.progress = members, registry, progress
        mesh = jax.sharding.Mesh(np.asarray(devices), ("batch",))
        self.plan = dataclasses.replace(plan, mesh=mesh)
        self.dtype = np.dtype(plan.precision)
        self.batch_of, self.replicated = _shardings(mesh)
        self.quantum = LANES * len(devices)
        self.numbers = dict(numbers)
        self.box_given = dict(self.numbers.pop("given", None) or {})
        self.max_periods = int(self.numbers.pop("max_periods"))
        self.horizon = float(numbers["horizon"])
        n = members.count
        self.witnesses = Witnesses(witnesses, n, plan.n, self.dtype, self.max_periods)
        self.code = np.full(n, RUNNING, np.int8)
        self.attractor = np.full(n, -1, np.int32)
        self.age = np.zeros(n, np.int32)
        self.waiting_members = WaitingMembers(members.groups, members.states.shape[0])
        self.finished = 0  # members done so far
        self.segments = 0
        self.slot_periods = 0
        chunk = chunk_size(batch, self.quantum, (_PILOT, _PILOT_FROM), (_COMPACT, _COMPACT_FROM))
        self.chunks = SlotChunks(
            self.plan, self.dtype, chunk, self._put, lambda g: self._put(members.model(g))
        )
        self.resize(batch, None)
        self.tables = None

    def _put(self, tree):
        return _put(tree, self.batch_of)

    def resize(self, size: int, keep):
        """A batch of `size` slots: empty, or the slots `keep` of the current one."""
        if keep is None or len(keep) == 0:
            self.chunks.empty(size)
            self.member = np.full(size, -1, np.int64)
            self.start = np.zeros(size, np.int64)
            self.base = np.zeros(size, np.int64)  # periods run before the slot took it
        else:
            index = np.concatenate([keep, np.full(size - len(keep), keep[0])])
            self.member = np.where(np.arange(size) < len(keep), self.member[index], -1)
            self.start, self.base = self.start[index], self.base[index]
            self.chunks.gather(index, self.member >= 0)
        self.size = size
        self.group = np.zeros(size, np.int32)
        busy = self.member >= 0
        self.group[busy] = self.member[busy] % self.members.groups

    def fill(self, free: np.ndarray) -> None:
        """Put the next members into the slots `free` (bool per slot): members resumed
        from a state first (`witnesses.py`), then the queue's."""
        count = int(free.sum())
        resumed, states, ages = self.witnesses.resumed.take(count)
        busy = self.member[self.member >= 0]
        new = self.waiting_members.take(count - len(resumed), busy, self.size)
        slots = np.flatnonzero(free)[: len(resumed) + len(new)]
        mask = np.zeros(self.size, bool)
        mask[slots] = True
        self.member[free] = -1
        self.member[slots] = np.concatenate([resumed, new])
        self.start[slots] = self.segments
        self.base[slots] = np.concatenate([ages, np.zeros(len(new), np.int64)])
        y0 = np.zeros((self.plan.n, self.size), self.dtype)
        groups = self.members.groups
        y0[:, slots] = np.concatenate([states, self.members.states[new // groups]]).T
        self.group[slots] = self.member[slots] % groups
        limit = (self.max_periods - self.base).astype(np.int32)
        self.chunks.refill(mask, y0, self.group.astype(np.int32), self.member >= 0, limit)

    def write_tables(self) -> None:
        # Every slot may read any entry of its group: the tables are whole on every
        # device (sharded along their last axis, each segment would gather them).
        before = self.registry.entry_ids()[1]
        arrays = self.registry.tables(self.dtype)
        self.tables = jax.device_put(Tables(**arrays), self.replicated)
        # A slot's streak in a non-periodic entry counts for the attractor at that
        # index: where entries were joined or dropped (not only appended), it restarts.
        after = self.registry.entry_ids()[1]
        if any(new[: len(old)] != old for old, new in zip(before, after)):
            self.chunks.forget_homes()

    def round(self) -> None:
        """One segment of every slot, then the host's reading of it."""
        if self.tables is None or self.registry.changed:
            self.write_tables()
        # Periods longer than `min_repeat` are looked for every _LONG_EVERY segments.
        numbers = dict(self.numbers, long=np.bool_(self.segments % _LONG_EVERY == 0))
        numbers = jax.device_put(numbers, self.replicated)
        report = self.chunks.segment(self.group, self.tables, numbers)
        self.segments += 1
        self.slot_periods += self.size * self.plan.segment
        code = report["code"]
        done = (code != RUNNING) & (self.member >= 0)
        if not done.any():
            return
        slots = np.flatnonzero(done)
        members = self.member[slots]
        self.code[members] = code[slots]
        ran = (self.segments - self.start[slots]) * self.plan.segment
        self.age[members] = self.base[slots] + ran
        codes = code[slots]
        entry = report["entry"][slots]
        if (codes == NEW_PERIODIC).any():
            for name in ("period", "winding", "point"):
                report[name] = self.chunks.report(name, self.size)
        periodic_ids, aperiodic_ids = self.registry.entry_ids()
        groups = self.group[slots]
        read = self.chunks.read

        home = codes == HOME_PERIODIC
        if home.any():
            table = _entry_table(periodic_ids, self.registry.periodic_entries)
            self.attractor[members[home]] = table[groups[home], entry[home]]
        home = codes == HOME_APERIODIC
        if home.any():
            table = _entry_table(aperiodic_ids, self.registry.aperiodic_entries)
            found = table[groups[home], entry[home]]
            self.attractor[members[home]] = [self.registry.root(int(i)) for i in found]
        for k in np.flatnonzero((codes == NEW_PERIODIC) | (codes == NEW_APERIODIC)):
            slot, member, g = slots[k], members[k], int(groups[k])
            if codes[k] == NEW_PERIODIC:
                self.attractor[member] = self._periodic(report, slot, g, read)
            else:
                self.attractor[member] = self._aperiodic(slot, g, read)

        def states_of(mask):
            return self.chunks.field("y", self.size)[:, slots[mask]].T

        self.count_finished(self.witnesses.settle(self, members, codes, states_of))
        self.fill(done | (self.member < 0))

    def count_finished(self, change: int) -> None:
        """`change` more members finished (fewer where members resumed)."""
        self.progress.finished(change)
        self.finished += change

    def _periodic(self, report, slot, group, read) -> int:
        period = int(report["period"][slot])
        rows = self.plan.history

        def cycle():
            return read("history", slot)[rows - period :, :]

        return self.registry.add_periodic(
            group, period, int(report["winding"][slot]), report["point"][:, slot], cycle
        )

    def _aperiodic(self, slot, group, read) -> int:
        cells = cells_of_bits(read("located", slot))
        points = read("history", slot)
        rotation = float(np.mean(read("turns", slot)))
        return self.registry.add_aperiodic(group, cells, points[::-1], rotation)

    def pilot_box(self) -> None:
        """The default cell box: the range of the first segment's samples of the first
        batch, widened by 10% on each side (angles: the whole circle). The first
        segment runs with a provisional box; its cells are then forgotten (no member
        can have located anything in one segment, `recurrences` > `segment`)."""
        n = self.plan.n
        self.numbers["lower"] = np.full(n, -1.0, self.dtype)
        self.numbers["upper"] = np.full(n, 1.0, self.dtype)
        self.round()
        busy = self.member >= 0
        samples = self.chunks.field("history", self.size)[-self.plan.segment :][:, :, busy]
        lower, upper = self.numbers["lower"].copy(), self.numbers["upper"].copy()
        for c in range(n):
            values = samples[:, c].reshape(-1)
            values = values[np.isfinite(values) & (np.abs(values) <= self.horizon)]
            if c in self.plan.angles or values.size == 0:
                lower[c], upper[c] = -np.pi, np.pi
                continue
            lo, hi = float(values.min()), float(values.max())
            pad = 0.1 * (hi - lo) if hi > lo else max(1e-3, 1e-3 * abs(lo))
            lower[c], upper[c] = lo - pad, hi + pad
        for c, (lo, hi) in self.box_given.items():
            lower[c], upper[c] = lo, hi
        self.numbers["lower"], self.numbers["upper"] = lower, upper
        self.registry.cells = dataclasses.replace(
            self.registry.cells, lower=tuple(lower), upper=tuple(upper)
        )
        self.chunks.forget_cells()

    def waiting(self) -> int:
        """Members not yet in a slot (none: 0)."""
        return len(self.waiting_members) + len(self.witnesses.resumed)

    def pilot(self) -> None:
        """Keep 1/16 of the busy members (the first), send the others back to the queue
        to start again later (module docstring)."""
        busy = np.flatnonzero(self.member >= 0)
        size = _round_up(self.size // _PILOT, self.quantum)
        keep, back = busy[:size], busy[size:]
        # Members resumed from a state go on from where they are.
        going_on = back[self.base[back] > 0]
        if len(going_on):
            states = self.chunks.field("y", self.size)[:, going_on].T
            ran = (self.segments - self.start[going_on]) * self.plan.segment
            self.witnesses.resumed.push(self.member[going_on], states, self.base[going_on] + ran)
        back = np.setdiff1d(back, going_on)
        self.waiting_members.send_back(self.member[back])
        self.resize(size, keep)
        self.pilot_from = self.finished

    def make_room(self, full: int) -> None:
        """A batch that holds the busy slots and the members waiting to resume, up to
        `full` slots (a tail's batch may be too small for them)."""
        size = min(full, _round_up(self.busy() + len(self.witnesses.resumed), self.quantum))
        if size > self.size:
            self.resize(size, np.flatnonzero(self.member >= 0))

    def busy(self) -> int:
        return int(np.sum(self.member >= 0))

    def run(self) -> QueueResult:
        full = self.size
        large = full >= _PILOT_FROM * self.quantum // LANES
        piloting = piloted = False
        if large and self.members.count >= 4 * (full // _PILOT):
            # Start with the pilot: its members find the attractors, the full batch's
            # then go home (module docstring).
            self.resize(_round_up(full // _PILOT, self.quantum), None)
            self.pilot_from = 0
            piloting = piloted = True
        self.fill(np.ones(self.size, bool))
        if self.numbers["lower"] is None:
            self.pilot_box()
        drained = 0  # rounds since the queue emptied
        history = []  # members finished after each round
        while True:
            if not self.waiting() and self.witnesses.pending:
                # Every member has had a slot: the witnesses' runs decide now
                # (`witnesses.py`), and the members of a transient they find resume
                # beside the tail.
                self.count_finished(self.witnesses.resolve(self))
                self.make_room(full)
                self.fill(self.member < 0)
            if not self.busy():
                break
            self.round()
            history.append(self.finished)
            if (
                large
                and not piloted
                and len(history) > _PILOT_ROUNDS
                and history[-1] - history[-1 - _STALL_ROUNDS] < self.size // 100
                and self.busy() > self.size // 2
            ):
                self.pilot()
                piloting = piloted = True
            elif piloting and self.finished - self.pilot_from >= self.size:
                self.resize(full, np.flatnonzero(self.member >= 0))
                self.fill(self.member < 0)
                piloting = False
            elif not piloting and len(self.witnesses.resumed) > 0:
                self.make_room(full)
                self.fill(self.member < 0)
            busy = self.busy()
            drained = 0 if self.waiting() else drained + 1
            # A short tail (members admitted last, settling within a few segments) ends
            # before it is worth a compile; a slow one is moved to a smaller batch.
            large = self.size >= _COMPACT_FROM * self.quantum // LANES
            if large and drained >= _TAIL_ROUNDS and 0 < busy <= self.size // _COMPACT:
                size = _round_up(busy, self.quantum)
                if size < self.size:
                    self.resize(size, np.flatnonzero(self.member >= 0))
        # Members never finished (none: every slot ends by max_periods) stay running.
        # The queue keeps each field of its result under the field's name.
        fields = dataclasses.fields(QueueResult)
        return QueueResult(**{field.name: getattr(self, field.name) for field in fields})


def run_queue(
    members: Members,
    plan: QueuePlan,
    numbers: dict,
    registry: Registry,
    *,
    batch: int | None = None,
    progress=None,
    witnesses: int = 8,
) -> QueueResult:
    """Every member through the queue (module docstring).

    `numbers`: the traced settings of a segment (`tol`, `home_tol`, `horizon`,
    `max_periods`, `lower`, `upper`, numpy scalars and arrays in the working precision).
    `batch`: slots (default `default_batch`: 4096 per CPU device, 65536 per GPU), rounded
    up to a multiple of 8 x the local device count. `progress`: an object with
    `finished(n)` (members done), or None. `witnesses`: members per non-periodic
    attractor that run on to `max_periods` to confirm it (`witnesses.py`).
    """
    devices = jax.local_devices()
    quantum = LANES * len(devices)
    platform = devices[0].platform
    size = default_batch(members.count, len(devices), platform) if batch is None else batch
    size = _round_up(min(size, _round_up(members.count, quantum)), quantum)
    if progress is None:
        progress = _Silent()
    queue = _Queue(members, plan, numbers, registry, size, devices, progress, witnesses)
    return queue.run()


def _entry_table(ids, entries: int) -> np.ndarray:
    """(groups, entries) attractor ids of the table entries, -1 where unused."""
    table = np.full((len(ids), entries), -1, np.int64)
    for g, row in enumerate(ids):
        table[g, : len(row)] = row
    return table


class _Silent:
    def finished(self, n):
        pass
