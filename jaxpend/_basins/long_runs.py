"""Long runs of a few members outside the queue, in one stroboscopic pass.

The witnesses of the non-periodic attractors (`witnesses.py`) and each such attractor's
first member (`representative_points.py`) are a handful of members that need up to
`max_periods` + `MAX_POINTS` periods each. In the queue's tail that would be hundreds
of segments of a whole chunk of slots for them; one batched pass of `stroboscope`
integrates them at once, with the queue's method and steps (`QueuePlan`), and keeps
every period's sample (a few members x a few thousand periods).

Both callers ask for the same number of periods (`long_periods`), and the members are
padded to a power of two (at least 8) with copies of the last: one compile serves every
long run of a search. A member's samples are the same bits whatever its batch-mates (the pass's
members are independent to the last bit, `_integration/lanes.py`).
"""

import numpy as np

__all__ = ["long_samples", "long_periods", "settled_periods"]


def long_periods(max_periods: int, plan) -> int:
    """The periods of every long run of a search: `max_periods`, then enough samples
    for `MAX_POINTS` points and for the settled test's history (`plan.history`)."""
    from .registry import MAX_POINTS

    return max_periods + max(MAX_POINTS, plan.history)


def settled_periods(history, age, plan, numbers) -> np.ndarray:
    """The queue's settled test (`settled.settled_period`, long periods included) on
    a long run's samples `history` (W, n, K) of which the last `age` (K,) are valid,
    with the queue's `plan` and `numbers` (`tol`, `match_tol`): the period of each, 0
    for none."""
    from .settled import settled_period_jit

    period = settled_period_jit(
        history,
        np.asarray(age, np.int32),
        numbers["tol"],
        plan.max_period,
        plan.min_repeat,
        plan.angles,
        numbers["match_tol"],
        True,
    )
    return np.asarray(period)


def long_samples(members, states, groups, plan, periods: int):
    """(ys (K, periods + 1, n), turns (K, periods)): the states after 0..`periods` drive
    periods of the K members started from `states` (K, n) at parameter values `groups`
    (K,) of `members` (`work_queue.Members`), angles wrapped, and the whole turns of the
    first angle between consecutive samples. `plan`: the queue's `QueuePlan`."""
    from .._analysis.section import stroboscope

    states = np.asarray(states, float).reshape(len(groups), -1)
    count = len(groups)
    size = max(8, 1 << (count - 1).bit_length())
    index = np.concatenate([np.arange(count), np.full(size - count, count - 1)])
    section = stroboscope(
        members.model(np.asarray(groups)[index]),
        states[index].T,
        transient=0,
        samples=periods + 1,
        solver=plan.stepper,
        steps_per_period=plan.steps_per_period,
        precision=plan.precision,
    )
    return np.asarray(section.ys)[:count], np.asarray(section.turns)[:count]
