"""Long runs of a few members outside the queue, in one stroboscopic pass.

The witnesses of the non-periodic attractors (`witnesses.py`) and each such attractor's
first member (`representative_points.py`) are a handful of members that need up to
`max_periods` + `MAX_POINTS` periods each. In the queue's tail that would be hundreds
of segments of a whole chunk of slots for them; one batched pass of `stroboscope`
integrates them at once, with the queue's method and steps (`QueuePlan`), and keeps
every period's sample (a few members x a few thousand periods).

Both callers ask for the same number of periods (`long_periods`), and the members are
padded to a power of two (at least 8, at most `_CHUNK` per pass) with copies of the
last: one compile serves every long run of a search. A member's samples are the same
bits whatever its batch-mates and its chunk (the pass's members are independent to the
last bit, `_integration/lanes.py`).
"""

import numpy as np

__all__ = ["long_samples", "long_periods", "settled_periods"]

# Members per pass: a chunk holds (members x periods) samples, 1024 x 2640 x 2
# components in float64 = 43 MB at the defaults; a 2-D continuation can bring tens of
# thousands of witnesses. Every chunk has this many members (the last padded), or, for
# fewer members in all, their count rounded up to a power of two: one compile.
_CHUNK = 1024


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
    """Yields `(start, ys, turns)` for consecutive chunks of the K members started from
    `states` (K, n) at parameter values `groups` (K,) of `members`
    (`work_queue.Members`): `ys` (k, periods + 1, n) their states after 0..`periods`
    drive periods (angles wrapped) and `turns` (k, periods) the whole turns of the
    first angle between consecutive samples, for members `start` .. `start + k - 1`.
    `plan`: the queue's `QueuePlan`. Callers keep what they need of each chunk: at
    most `_CHUNK` members' samples are held at once."""
    from .._analysis.section import stroboscope

    states = np.asarray(states, float).reshape(len(groups), -1)
    groups = np.asarray(groups)
    count = len(groups)
    size = min(_CHUNK, max(8, 1 << (count - 1).bit_length()))
    for start in range(0, count, size):
        stop = min(start + size, count)
        index = np.concatenate([np.arange(start, stop), np.full(size - (stop - start), stop - 1)])
        section = stroboscope(
            members.model(groups[index]),
            states[index].T,
            transient=0,
            samples=periods + 1,
            solver=plan.stepper,
            steps_per_period=plan.steps_per_period,
            precision=plan.precision,
        )
        k = stop - start
        yield start, np.asarray(section.ys)[:k], np.asarray(section.turns)[:k]
