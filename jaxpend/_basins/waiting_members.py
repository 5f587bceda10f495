"""The members not yet admitted to the queue's batch, and the order they come in.

The queue's order interleaves the groups (member q is initial state q // G at parameter
value q % G); `take` hands out the next members round-robin over the groups, a group at
most twice its share of the batch while others wait, and the members the pilot sent
back (`send_back`) first.
"""

import numpy as np

from .._core.defaults import LANES

__all__ = ["WaitingMembers"]


class WaitingMembers:
    """The members of `groups` parameter values x `states` initial states not yet
    admitted, and those sent back to start again."""

    def __init__(self, groups: int, states: int):
        self.groups, self.states = groups, states
        self.taken = np.zeros(groups, np.int64)  # states admitted, per group
        self.turn = 0  # the group the round-robin starts at
        self.returned = np.zeros(0, np.int64)  # members sent back (the pilot)

    def __len__(self) -> int:
        return int(self.groups * self.states - self.taken.sum()) + len(self.returned)

    def send_back(self, members: np.ndarray) -> None:
        """`members` start again from their initial states, before any new member."""
        self.returned = np.sort(np.concatenate([np.asarray(members, np.int64), self.returned]))

    def take(self, free: int, busy: np.ndarray, size: int) -> np.ndarray:
        """The next `free` members (or fewer, at the end), round-robin over the groups;
        `busy` the members in the batch's `size` slots now.

        A group holds at most `cap` slots (twice its share of the batch) while others
        have members waiting: a parameter value whose first members search for a
        chaotic attractor (hundreds of periods) would otherwise fill the batch with its
        own members, all searching, before the first has located it."""
        groups, states = self.groups, self.states
        # Members sent back by the pilot first: their attractors are known by now.
        again, self.returned = self.returned[:free], self.returned[free:]
        free -= len(again)
        waiting = states - self.taken
        if free <= 0 or not waiting.any():
            return np.sort(again)
        in_flight = np.bincount(busy % groups, minlength=groups)
        cap = max(2 * -(-size // groups), LANES)  # slots one group may hold
        allowed = np.minimum(waiting, np.maximum(cap - in_flight, 0))
        take = self._round_robin(allowed, free)
        if take.sum() < free:
            take += self._round_robin(waiting - take, free - int(take.sum()))
        rows, cols = [], []
        for g in np.flatnonzero(take):
            rows.append(np.arange(self.taken[g], self.taken[g] + take[g]))
            cols.append(np.full(take[g], g))
        self.taken += take
        self.turn = (self.turn + 1) % groups
        order = np.concatenate(rows) * groups + np.concatenate(cols)
        return np.sort(np.concatenate([again, order]))

    def _round_robin(self, allowed: np.ndarray, count: int) -> np.ndarray:
        """How many of `count` members each group gives, one per group in turn from
        `self.turn`, none beyond `allowed`."""
        take = np.zeros_like(allowed)
        if count <= 0 or allowed.sum() == 0:
            return take
        if allowed.sum() <= count:
            return allowed.copy()
        # Full rounds first (every group still allowed gives one), then the last,
        # partial round from `self.turn` on.
        remaining = count
        while remaining:
            live = np.flatnonzero(allowed - take > 0)
            if remaining >= len(live):
                level = min(remaining // len(live), int((allowed - take)[live].min()))
                take[live] += level
                remaining -= level * len(live)
                continue
            start = np.searchsorted(live, self.turn)
            live = np.roll(live, -start)[:remaining]
            take[live] += 1
            remaining = 0
        return take
