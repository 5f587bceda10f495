"""Witnesses: a non-periodic attractor is confirmed by members that stay on it, and a
chaotic transient is undone.

The recurrence test (`queue_step.py`) cannot tell a chaotic attractor from a long
chaotic transient: a member that wanders for a few hundred periods near a crisis, then
falls onto a cycle, passes it all the same. Registered, such a set would send every
later member passing through its cells home on an "attractor" that does not exist, and
which members, and how many, would depend on the schedule (which member located the set
first, in which batch). So:

- **Witnesses.** The first `count` members (`AttractorSettings.witnesses`, 8) whose
  located sets register or join a non-periodic attractor do not stop there: once the
  queue has nothing else to run, they run on from where they are to `max_periods`, all
  in one pass (`long_runs.py`). A witness that ends off every periodic attractor (not
  within `home_tol` of a known cycle for its last `consecutive` samples, not settled on
  a cycle by the queue's own test, not diverged) confirms the attractor.
- **A witness that left** shows the set to be a chaotic transient: an orbit on an
  attractor never leaves it. The registry drops the attractor (`Registry.drop`: out of
  the tables, its cells the group's transient zone), the witness is labelled where it
  went, and every member that had stopped on the transient resumes from the state it
  stopped in, with the periods it has left, to end as its own trajectory decides: on a
  periodic attractor, on another non-periodic one, or unsettled at `max_periods`.
- **In the transient zone** no non-periodic set is registered again: a member whose
  located set touches the zone resumes (recurrence test and all) and runs on.

Resuming is exact: a segment's arithmetic depends on the state alone (the phase time is
periodic, `advance_one_period`), so a resumed member's trajectory is the one it would
have followed without stopping; only its tests start again (history, cells).

What it costs: `count` members per non-periodic attractor for up to `max_periods`
periods, in one batched pass at the end of the queue, and a chaotic transient what its
members need. What it cannot do: a transient whose witnesses all outlive `max_periods`
(a mean lifetime of the order of `max_periods` / ln(count) or more) stays an attractor:
raise `max_periods` to look further. A genuine chaotic attractor whose cells (32 per
component by default) touch those of a transient zone of its parameter value is not
registered: refine `cells`.
"""

import numpy as np

from .long_runs import long_periods, long_samples, settled_periods
from .queue_step import (
    DIVERGED,
    HOME_APERIODIC,
    HOME_PERIODIC,
    NEW_APERIODIC,
    NEW_PERIODIC,
    RUNNING,
    UNSETTLED,
)
from .registry import max_distance
from .settled import cycle_point_jit

__all__ = ["Witnesses", "Resumed"]


class Resumed:
    """Members waiting to continue from a state: `member`, `state` (n,), `age` (periods
    run so far)."""

    def __init__(self, n: int, dtype):
        self.n, self.dtype = n, dtype
        self.member = np.zeros(0, np.int64)
        self.state = np.zeros((0, n), dtype)
        self.age = np.zeros(0, np.int64)

    def __len__(self) -> int:
        return len(self.member)

    def push(self, member, state, age) -> None:
        member = np.atleast_1d(np.asarray(member, np.int64))
        self.member = np.concatenate([self.member, member])
        self.state = np.concatenate([self.state, np.asarray(state, self.dtype).reshape(-1, self.n)])
        self.age = np.concatenate([self.age, np.broadcast_to(age, member.shape)])

    def take(self, count: int):
        """The first `count` waiting members: (member, state (k, n), age)."""
        out = (self.member[:count], self.state[:count], self.age[:count])
        self.member, self.state, self.age = (
            self.member[count:],
            self.state[count:],
            self.age[count:],
        )
        return out


class Witnesses:
    """The witnesses of one queue run (module docstring): `count` per non-periodic
    attractor; `states` keeps where each member that stopped on one stopped."""

    def __init__(self, count: int, members: int, n: int, dtype, max_periods: int):
        self.count, self.max_periods = count, max_periods
        self.pending: dict[int, int] = {}  # witness -> the attractor it was launched for
        self.launched: dict[int, int] = {}  # attractor id (at launch) -> witnesses
        self.states = np.full((members, n), np.nan, dtype)
        self.resumed = Resumed(n, dtype)

    def _launched_for(self, registry, i: int) -> int:
        root = registry.root(i)
        return sum(k for a, k in self.launched.items() if registry.root(a) == root)

    def settle(self, queue, members, codes, states_of) -> int:
        """After a round: `members` stopped with `codes`; `states_of(mask)` reads the
        states (k, n) the members `members[mask]` stopped in. Keeps those states,
        launches witnesses and resumes members of the transient zone. Returns the
        change in the count of finished members: len(members) less those that go on."""
        aperiodic = (codes == HOME_APERIODIC) | (codes == NEW_APERIODIC)
        if aperiodic.any():
            self.states[members[aperiodic]] = states_of(aperiodic)
        change = len(members)
        for k in np.flatnonzero(codes == NEW_APERIODIC):
            member = int(members[k])
            found = int(queue.attractor[member])
            if found < 0:  # in the transient zone: it runs on
                change -= self._resume(queue, member)
            elif self._launched_for(queue.registry, found) < self.count:
                if queue.age[member] < self.max_periods:
                    self.pending[member] = found
                    self.launched[found] = self.launched.get(found, 0) + 1
                    queue.code[member] = RUNNING
                    change -= 1
        return change

    def _resume(self, queue, members) -> int:
        """The members `members` wait to continue from where they stopped, but those
        with no periods left, which are unsettled; returns how many wait."""
        members = np.atleast_1d(np.asarray(members, np.int64))
        queue.attractor[members] = -1
        ages = queue.age[members]
        spent = ages >= self.max_periods
        queue.code[members[spent]] = UNSETTLED
        going = members[~spent]
        queue.code[going] = RUNNING
        self.resumed.push(going, self.states[going], ages[~spent])
        return len(going)

    def resolve(self, queue) -> int:
        """Run the pending witnesses to `max_periods` and act on their ends (module
        docstring). Returns the change in the count of finished members: the witnesses
        less the members resumed (0 when none was pending)."""
        if not self.pending:
            return 0
        registry = queue.registry
        members = np.fromiter(self.pending, np.int64, len(self.pending))
        found = np.asarray([self.pending[m] for m in members], np.int64)
        self.pending = {}
        groups = members % queue.members.groups
        left = self.max_periods - queue.age[members]
        ends = self._ends(queue, self._windows(queue, members, groups, left), left, groups)
        queue.age[members] = self.max_periods
        resumed = 0
        for member, i, (code, attractor) in zip(members, found, ends):
            if code is not None:  # it left: a chaotic transient
                queue.code[member], queue.attractor[member] = code, attractor
                resumed += self._drop(queue, int(i))
        for member, i, (code, _) in zip(members, found, ends):
            if code is None:
                root = registry.root(int(i))
                live = registry.live(root)
                queue.code[member] = NEW_APERIODIC if live else UNSETTLED
                queue.attractor[member] = root if live else -1
        return len(members) - resumed

    def _windows(self, queue, members, groups, left):
        """(history (W, n, K), turn history (W, K), bounded (K,)): each witness's last
        W = `plan.history` samples when its `left` periods are run (NaN before its own
        start), the turns on reaching them, and whether it stayed finite and within
        the horizon; read chunk by chunk from the long pass."""
        plan, rows = queue.plan, queue.plan.history
        count, n = len(members), queue.plan.n
        history = np.full((rows, n, count), np.nan, self.states.dtype)
        turn_history = np.zeros((rows, count), np.int32)
        bounded = np.zeros(count, bool)
        horizon = float(queue.numbers["horizon"])
        periods = long_periods(self.max_periods, plan)
        states = self.states[members]
        for start, ys, turns in long_samples(queue.members, states, groups, plan, periods):
            for j in range(len(ys)):
                k, r = start + j, int(left[start + j])
                lo = max(0, r + 1 - rows)
                history[rows - (r + 1 - lo) :, :, k] = ys[j, lo : r + 1]
                # The turns on reaching sample i are turns[i - 1] (sample 0: its start).
                got = turns[j, max(lo - 1, 0) : r]
                turn_history[rows - len(got) :, k] = got
                run = ys[j, 1 : r + 1]
                far = [np.abs(run[:, c]) > horizon for c in range(n) if c not in plan.angles]
                bounded[k] = np.isfinite(run).all() and not any(f.any() for f in far)
        return history, turn_history, bounded

    def _ends(self, queue, windows, left, groups):
        """Per witness, (code, attractor) where it left its set (diverged, home on a
        known cycle, or settled on a cycle of its own), else (None, -1)."""
        registry, plan, numbers = queue.registry, queue.plan, queue.numbers
        history, turn_history, bounded = windows
        rows, count = plan.history, len(left)
        period = settled_periods(history, np.minimum(left + 1, rows), plan, numbers)
        point, winding = (np.asarray(a) for a in cycle_point_jit(history, turn_history, period))
        ends = []
        for k in range(count):
            g = int(groups[k])
            if not bounded[k]:
                ends.append((DIVERGED, -1))
                continue
            home = self._home(registry, g, history[rows - plan.consecutive :, :, k], numbers)
            if home >= 0:
                ends.append((HOME_PERIODIC, home))
            elif period[k] > 0:
                p = int(period[k])
                cycle = history[rows - p :, :, k]
                i = registry.add_periodic(g, p, int(winding[k]), point[:, k], lambda c=cycle: c)
                ends.append((NEW_PERIODIC, i))
            else:
                ends.append((None, -1))
        return ends

    @staticmethod
    def _home(registry, group, latest, numbers) -> int:
        """The known periodic attractor of `group` whose cycle points the samples
        `latest` (c, n) all lie within `home_tol` of, or -1: the queue's home test
        (`queue_step._periodic_home`, on the device) on the host; change both."""
        tol = float(numbers["home_tol"])
        for i in registry.periodic[group]:
            cycle = registry.found[i].points
            nearest = np.min([max_distance(latest, p, registry.angles) for p in cycle], axis=0)
            if (nearest <= tol).all():
                return i
        return -1

    def _drop(self, queue, found: int) -> int:
        """Attractor `found` was a transient: dropped, and every member that stopped on
        it resumed. Returns how many resumed."""
        registry = queue.registry
        if registry.root(found) in registry.dropped:  # another witness of it left first
            return 0
        root = registry.drop(found)
        stopped = np.flatnonzero(
            np.isin(queue.code, (HOME_APERIODIC, NEW_APERIODIC)) & (queue.attractor >= 0)
        )
        table = np.asarray([registry.root(i) for i in range(len(registry.found))], np.int64)
        return self._resume(queue, stopped[table[queue.attractor[stopped]] == root])
