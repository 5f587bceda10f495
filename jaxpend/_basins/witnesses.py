"""Witnesses: a non-periodic attractor is confirmed by members that stay on it, and a
chaotic transient is undone.

The recurrence test (`queue_step.py`) cannot tell a chaotic attractor from a long
chaotic transient: a member that wanders for a few hundred periods near a crisis, then
falls onto a cycle, passes it all the same. Registered, such a set would send every
later member passing through its cells home on an "attractor" that does not exist, and
which members, and how many, would depend on the schedule (which member located the set
first, in which batch). So:

- **Witnesses.** The first `count` members (`AttractorSettings.witnesses`, 8) whose
  located sets register or join a non-periodic attractor do not stop: each runs on from
  where it is, with neither the recurrence test nor a non-periodic home, to
  `max_periods` (its `limit`). A witness that gets there off every periodic attractor
  confirms the attractor and keeps its label.
- **A witness that leaves** (it reaches a periodic attractor, settles on a cycle, or
  diverges) shows the set to be a chaotic transient: an orbit on an attractor never
  leaves it. The registry drops the attractor (`Registry.drop`: out of the tables, its
  cells the group's transient zone), and every member that had stopped on it resumes
  from the state it stopped in, with the periods it has left, and ends as its own
  trajectory decides: on a periodic attractor, on another non-periodic one, or
  unsettled at `max_periods`. The witness itself is labelled where it went.
- **In the transient zone** no non-periodic set is registered again: a member whose
  located set touches the zone resumes (recurrence test and all) and runs on.

Resuming is exact: a segment's arithmetic depends on the state alone (the phase time is
periodic, `advance_one_period`), so a resumed member's trajectory is the one it would
have followed without stopping; only its tests start again (history, cells).

What it costs: `count` members per non-periodic attractor run to `max_periods`, in the
tail of the queue (a small batch), and a chaotic transient costs what its members need.
What it cannot do: a transient whose witnesses all outlive `max_periods` (a mean
lifetime of the order of `max_periods` / ln(count) or more) stays an attractor: raise
`max_periods` to look further. A genuine chaotic attractor whose cells (32 per
component by default) touch those of a transient zone of its parameter value is not
registered: refine `cells`.
"""

import numpy as np

from .queue_step import (
    DIVERGED,
    HOME_APERIODIC,
    HOME_PERIODIC,
    NEW_APERIODIC,
    NEW_PERIODIC,
    RUNNING,
    UNSETTLED,
)

__all__ = ["Witnesses", "Resumed"]

# A witness that ends thus has left its attractor.
_LEFT = (HOME_PERIODIC, NEW_PERIODIC, DIVERGED)


class Resumed:
    """Members waiting to continue from a state: `member`, `state` (n,), `age` (periods
    run so far), `may_locate` (False for a witness)."""

    def __init__(self, n: int, dtype):
        self.n, self.dtype = n, dtype
        self.member = np.zeros(0, np.int64)
        self.state = np.zeros((0, n), dtype)
        self.age = np.zeros(0, np.int64)
        self.may_locate = np.zeros(0, bool)

    def __len__(self) -> int:
        return len(self.member)

    def push(self, member, state, age, may_locate) -> None:
        member = np.atleast_1d(np.asarray(member, np.int64))
        self.member = np.concatenate([self.member, member])
        self.state = np.concatenate([self.state, np.asarray(state, self.dtype).reshape(-1, self.n)])
        self.age = np.concatenate([self.age, np.broadcast_to(age, member.shape)])
        flags = np.broadcast_to(np.asarray(may_locate, bool), member.shape)
        self.may_locate = np.concatenate([self.may_locate, flags])

    def take(self, count: int):
        """The first `count` waiting members: (member, state (k, n), age, may_locate)."""
        out = (self.member[:count], self.state[:count], self.age[:count], self.may_locate[:count])
        self.member, self.state = self.member[count:], self.state[count:]
        self.age, self.may_locate = self.age[count:], self.may_locate[count:]
        return out


class Witnesses:
    """The witnesses of one queue run (module docstring): `count` per non-periodic
    attractor; `states` keeps where each member that stopped on one stopped."""

    def __init__(self, count: int, members: int, n: int, dtype, max_periods: int):
        self.count, self.max_periods = count, max_periods
        self.of: dict[int, int] = {}  # running witness -> the attractor it was launched for
        self.launched: dict[int, int] = {}  # attractor id (at launch) -> witnesses
        self.states = np.full((members, n), np.nan, dtype)
        self.resumed = Resumed(n, dtype)

    def _launched_for(self, registry, i: int) -> int:
        root = registry.root(i)
        return sum(k for a, k in self.launched.items() if registry.root(a) == root)

    def settle(self, queue, members, codes, states_of) -> int:
        """After a round: `members` stopped with `codes`; `states_of(mask)` reads the
        states (k, n) the members `members[mask]` stopped in. Launches witnesses,
        resumes members of the transient zone, resolves finished witnesses (dropping
        what they left and resuming its members). Returns the change in the count of
        finished members: len(members) less those resumed."""
        registry = queue.registry
        aperiodic = (codes == HOME_APERIODIC) | (codes == NEW_APERIODIC)
        if aperiodic.any():
            self.states[members[aperiodic]] = states_of(aperiodic)
        change = len(members)
        witness = np.isin(members, np.fromiter(self.of, np.int64, len(self.of)))
        for k in np.flatnonzero(witness | (codes == NEW_APERIODIC)):
            member = int(members[k])
            if witness[k]:
                change += self._witness_ends(queue, member, int(codes[k]))
                continue
            found = int(queue.attractor[member])
            if found >= 0 and self._launched_for(registry, found) >= self.count:
                continue
            # In the transient zone (found -1): run on. Else: a witness.
            if found >= 0:
                self.of[member] = found
                self.launched[found] = self.launched.get(found, 0) + 1
            change -= self._resume(queue, member, self.states[member], may_locate=found < 0)
        return change

    def _resume(self, queue, member, state, *, may_locate) -> int:
        """1 if `member` waits to continue from `state`, 0 if it has no periods left
        (then it is unsettled)."""
        age = int(queue.age[member])
        if age >= self.max_periods:
            self.of.pop(member, None)
            queue.code[member] = UNSETTLED
            queue.attractor[member] = -1
            return 0
        queue.code[member] = RUNNING
        self.resumed.push(member, state, age, may_locate)
        return 1

    def _witness_ends(self, queue, member: int, code: int) -> int:
        """A witness's end; returns the change in finished members beyond its own."""
        registry = queue.registry
        found = self.of.pop(member)
        if code == UNSETTLED:
            # It stayed off every periodic attractor for max_periods: it confirms the
            # attractor, unless another witness has shown it to be a transient.
            if registry.live(registry.root(found)):
                queue.code[member] = NEW_APERIODIC
                queue.attractor[member] = registry.root(found)
            else:
                queue.attractor[member] = -1
            return 0
        if code not in _LEFT:
            return 0
        root = registry.drop(found)
        # Every member that stopped on the transient resumes where it stopped.
        stopped = np.flatnonzero(
            np.isin(queue.code, (HOME_APERIODIC, NEW_APERIODIC)) & (queue.attractor >= 0)
        )
        table = np.asarray([registry.root(i) for i in range(len(registry.found))], np.int64)
        roots = table[queue.attractor[stopped]]
        resumed = 0
        for other in stopped[roots == root]:
            queue.attractor[other] = -1
            resumed += self._resume(queue, int(other), self.states[other], may_locate=True)
        return -resumed
