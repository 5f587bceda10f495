"""The section points of each attractor, whatever the schedule.

During the queue's run an attractor's points are those of the member that registered
it (a cycle) or of the members that located it (a non-periodic set, its cells the union
of their sets), and which members those were depends on the schedule: the batch size,
the device count, the order in which members reached the section. Its labels do not
(the witnesses see to that, `witnesses.py`). So after the run every attractor's points
are taken from a member chosen by the labels alone, the first member in queue order
labelled with it, integrated from its initial state for `max_periods` periods (by then
on its attractor) and then sampled (`long_runs.long_periods`):

- a non-periodic attractor: its next `MAX_POINTS` samples are its points; its cells,
  rotation and first point follow from them;
- a periodic one of period p: the cycle of the last p of its next `plan.history`
  samples, from its point of smallest first component, if those samples pass the
  queue's settled test with period p (a member that went home within `home_tol` of a
  cycle whose basin is thinner than that would not: the cycle then stays as
  registered).

Those points are what results report, what lambda_1 starts from and what
`global_continuation` matches attractors by, so all three are the same bits on one
device or two, for any batch. The cost is one member per attractor for `max_periods` +
`MAX_POINTS` periods, every attractor of a run in one pass (`long_runs.py`).
"""

import numpy as np

from .long_runs import long_periods, long_samples, settled_periods
from .queue_step import HOME_APERIODIC, HOME_PERIODIC, NEW_APERIODIC, NEW_PERIODIC
from .registry import MAX_POINTS

__all__ = ["settle_points"]


def _first_members(registry, queue) -> dict:
    """{live attractor id: the first member in queue order labelled with it}."""
    roots = np.asarray([registry.root(i) for i in range(len(registry.found))], np.int64)
    labelled = np.isin(queue.code, (HOME_PERIODIC, NEW_PERIODIC, HOME_APERIODIC, NEW_APERIODIC))
    stopped = np.flatnonzero(labelled & (queue.attractor >= 0))
    owner = roots[queue.attractor[stopped]]
    ids, first = np.unique(owner, return_index=True)  # `stopped` is in queue order
    return {int(i): int(stopped[k]) for i, k in zip(ids, first) if registry.live(int(i))}


def settle_points(members, registry, queue, plan, numbers) -> None:
    """Replace the points of every live attractor of `registry` by those of its first
    member (module docstring). `queue`: the run's `QueueResult`; `plan` its
    `QueuePlan`; `numbers` its settings (`max_periods` rounded up to whole segments,
    `tol`, `match_tol`)."""
    first = _first_members(registry, queue)
    if not first:
        return
    max_periods = int(numbers["max_periods"])
    ids = sorted(first)
    chosen = np.asarray([first[i] for i in ids], np.int64)
    groups = chosen % members.groups
    states = members.states[chosen // members.groups]
    rows = plan.history
    after, rotation = [], []  # each member's samples from max_periods on, mean turns
    for _, ys, turns in long_samples(
        members, states, groups, plan, long_periods(max_periods, plan)
    ):
        after.append(ys[:, max_periods:])
        rotation.append(np.mean(turns[:, max_periods : max_periods + MAX_POINTS - 1], axis=1))
    after, rotation = np.concatenate(after), np.concatenate(rotation)
    history = np.moveaxis(after[:, :rows], 0, -1)
    period = settled_periods(history, np.full(len(ids), rows), plan, numbers)
    for k, i in enumerate(ids):
        found = registry.found[i]
        if found.kind == "periodic":
            if period[k] != found.period:
                continue
            cycle = history[rows - found.period :, :, k]
            found.points = np.roll(cycle, -int(np.argmin(cycle[:, 0])), axis=0)
            found.point = found.points[0]
        else:
            found.points = after[k, :MAX_POINTS]
            found.point = found.points[0]
            found.rotation = float(rotation[k])
        found.cells = np.unique(registry.cells.index_np(found.points))
