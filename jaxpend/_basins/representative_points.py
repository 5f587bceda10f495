"""The section points of each non-periodic attractor, whatever the schedule.

During the queue's run a non-periodic attractor's points are the samples of the
members that located it, and its cells the union of their sets: which members those
were depends on the schedule (the batch size, the device count, the order in which
members reached the section). Its labels do not (the witnesses see to that,
`witnesses.py`), so after the run its points are taken from a member chosen by the
labels alone: the first member in queue order labelled with it, integrated from its
initial state for `max_periods` periods (by then on the attractor: its witnesses stayed
on it that long) and sampled `MAX_POINTS` times. Its cells, rotation and first point
follow from those samples. Those points are what results report, what lambda_1 starts
from and what `global_continuation` matches attractors by, so all three are the same
bits on one device or two, for any batch.

The cost is one member per non-periodic attractor for `max_periods` + `MAX_POINTS`
periods, all attractors of a run in one pass (`long_runs.py`).
"""

import numpy as np

from .long_runs import long_samples
from .queue_step import HOME_APERIODIC, NEW_APERIODIC
from .registry import MAX_POINTS

__all__ = ["settle_points"]


def settle_points(members, registry, queue, plan, max_periods: int) -> None:
    """Replace the points, first point, rotation and cells of every live non-periodic
    attractor of `registry` by those of its first member's samples (module docstring).
    `queue`: the run's `QueueResult`; `plan` its `QueuePlan`; `max_periods` the
    queue's (rounded up to whole segments)."""
    ids = [i for i in registry.live_roots() if registry.found[i].kind == "aperiodic"]
    roots = np.asarray([registry.root(i) for i in range(len(registry.found))], np.int64)
    stopped = np.flatnonzero(
        np.isin(queue.code, (HOME_APERIODIC, NEW_APERIODIC)) & (queue.attractor >= 0)
    )
    owner = roots[queue.attractor[stopped]] if len(stopped) else stopped
    first = {i: int(stopped[owner == i].min()) for i in ids if (owner == i).any()}
    if not first:
        return
    ids = sorted(first)
    chosen = np.asarray([first[i] for i in ids], np.int64)
    groups = chosen % members.groups
    states = members.states[chosen // members.groups]
    ys, turns = long_samples(members, states, groups, plan, max_periods + MAX_POINTS)
    for k, i in enumerate(ids):
        found = registry.found[i]
        found.points = ys[k, max_periods : max_periods + MAX_POINTS]
        found.point = found.points[0]
        found.rotation = float(np.mean(turns[k, max_periods:]))
        found.cells = np.unique(registry.cells.index_np(found.points))
