"""Whether a member has settled on a periodic orbit, from its latest samples.

The sweep's `Period` observable (`_engine/observables/period.py`) tests a fixed window
after a fixed transient: every one of the last `samples - max_period` samples must
repeat with lag p. A member that may stop as soon as it has settled needs the same test
on its own history at any age, so here the evidence asked for period p is the last
E_p = max(p, min_repeat) lag-p comparisons, x[t - i] = x[t - i - p] within `tol` for
i = 0 .. E_p - 1, which needs E_p + p samples: a period p is accepted once its cycle
has been seen twice (as `Period` asks) and, for short periods, repeated at least
`min_repeat` times. The smallest such p is the period, unless its cycle's points still
repeat within `match_tol` with a shorter lag (see `settled_period`).

Why that is enough: a settled orbit repeats to the integration error (< 1e-9, see
`_analysis/periods.py`), a transient approaching a cycle with multiplier mu repeats to
(1 - mu) times its distance from it, so `tol` = 1e-6 over 16 comparisons places the
member within tol / (1 - mu) of the cycle: inside the 1e-3 that identifies an attractor
(`label_attractors`) unless |mu| > 0.999, i.e. within a sliver of a bifurcation.

The cycle point is `Period`'s: the point of smallest first component among the last p
samples, the same whichever point of the cycle the member reached first, and the
winding the whole turns of the first angle over the last p periods.
"""

import jax
import jax.numpy as jnp

__all__ = [
    "settled_period",
    "cycle_point",
    "history_length",
    "settled_period_jit",
    "cycle_point_jit",
]


def history_length(max_period: int, min_repeat: int) -> int:
    """Samples of history the test needs: max(max_period, min_repeat) + max_period."""
    return max(max_period, min_repeat) + max_period


def _distance(a, b, angles):
    """Max-norm distance over the components (axis 1 of (rows, n, batch) or axis 0 of
    (n, batch)), angles compared modulo 2 pi."""
    axis = a.ndim - 2
    distance = None
    for c in range(a.shape[axis]):
        x, z = jnp.take(a, c, axis=axis), jnp.take(b, c, axis=axis)
        d = x - z
        if c in angles:
            d = jnp.mod(d + jnp.pi, 2 * jnp.pi) - jnp.pi
        d = jnp.abs(d)
        distance = d if distance is None else jnp.maximum(distance, d)
    return distance


def _search(history, age, tol, lowest, highest, evidence, min_repeat, angles, distinct):
    """(the smallest period in [lowest, highest] over the last `evidence` rows, 0 where
    none; whether it is refused), see `settled_period`."""
    rows = history.shape[0]
    now = history[rows - evidence :]
    # Row r of `now` is the sample evidence - 1 - r periods before the newest.
    back = jnp.arange(evidence - 1, -1, -1, dtype=jnp.int32)

    def lag_distance(p):
        then = jax.lax.dynamic_slice_in_dim(history, rows - evidence - p, evidence, axis=0)
        return _distance(now, then, angles)

    def body(k, period):
        # Descending, so that the smallest matching p is written last.
        p = jnp.asarray(highest - k, jnp.int32)
        repeats = lag_distance(p) <= tol
        need = jnp.maximum(p, min_repeat)
        counted = (back < need)[:, None]
        ok = jnp.all(repeats | ~counted, axis=0) & (age >= need + p)
        return jnp.where(ok, p, period)

    zero = jnp.zeros(history.shape[2:], jnp.int32)
    period = jax.lax.fori_loop(0, highest - lowest + 1, body, zero)

    def refuse(k, refused):
        q = jnp.asarray(k + 1, jnp.int32)
        close = lag_distance(q) <= distinct
        counted = (back[:, None] < period[None, :]) | (period[None, :] == 0)
        shorter = jnp.all(close | ~counted, axis=0)
        divides = (q < period) & (period % q == 0)
        return refused | (divides & shorter)

    # A proper divisor of a period <= highest is at most highest // 2. Only a member with
    # a period is ever refused, so a batch without one skips the loop.
    no = jnp.zeros(period.shape, jnp.bool_)
    refused = jax.lax.cond(
        jnp.any(period > 0),
        lambda: jax.lax.fori_loop(0, highest // 2, refuse, no),
        lambda: no,
    )
    return period, refused


def _may_repeat(history, age, tol, lowest, highest, min_repeat, angles, short):
    """Whether any member without a short period could pass `_search` for a period in
    [lowest, highest]: its newest sample repeats within `tol` with such a lag p (the
    first of the comparisons every p asks for) and it is old enough for p. Twice `tol`:
    a margin for rounding, which can only cost a search, never skip one."""
    rows = history.shape[0]
    newest = history[rows - 1 :]
    # Row k of `then` is the sample highest - k periods before the newest.
    then = history[rows - 1 - highest : rows - lowest]
    lag = jnp.arange(highest, lowest - 1, -1, dtype=jnp.int32)[:, None]
    old = age[None, :] >= jnp.maximum(lag, min_repeat) + lag
    close = (_distance(newest, then, angles) <= 2 * tol) & old
    return jnp.any(jnp.any(close, axis=0) & (short == 0))


def settled_period(
    history, age, tol, max_period: int, min_repeat: int, angles, distinct, long=True
):
    """The settled period of each member, 0 for none (module docstring).

    `history` (W, n, batch): the latest samples, oldest first (W >= `history_length`);
    `age` (batch,): samples recorded so far (rows before them are not read); `tol` the
    period tolerance (max-norm, angles modulo 2 pi); `distinct`: the distance within
    which a cycle's points count as one (the attractors' `match_tol`); `long` (a traced
    bool): whether to look for periods longer than `min_repeat` too (the short ones,
    read over `min_repeat` rows only, cost 1/16 of the long ones over `max_period`
    rows, so the queue looks for long periods every few segments).

    A member converging to a cycle with a multiplier near -1 (or e^(2 pi i / q)) repeats
    with lag q p sooner than with lag p: its lag-2 differences shrink by |1 - mu^2|
    while its lag-1 differences shrink only by |1 - mu|. So a period is refused while
    the last p samples repeat within `distinct` with a proper divisor q of p as lag:
    such a member is still converging to the shorter cycle and is tested again at the
    next segment (a true cycle whose points are that close, within a sliver of a
    period doubling, stays unsettled).
    """
    short_top = min(min_repeat, max_period)
    short, refused = _search(
        history, age, tol, 1, short_top, short_top, min_repeat, angles, distinct
    )
    if max_period > min_repeat:

        def long_periods(_):
            found, no = _search(
                history, age, tol, min_repeat + 1, max_period, max_period, min_repeat,
                angles, distinct,
            )  # fmt: skip
            return jnp.where(no, 0, found)

        # Most segments' batches hold no member whose newest sample repeats with a long
        # lag: their search would find nothing, and is skipped.
        wanted = jnp.asarray(long) & _may_repeat(
            history, age, tol, min_repeat + 1, max_period, min_repeat, angles, short
        )
        found = jax.lax.cond(wanted, long_periods, lambda _: jnp.zeros_like(short), None)
    else:
        found = jnp.zeros_like(short)
    # The smallest period wins: a short one found, even refused, hides the long ones.
    return jnp.where(short > 0, jnp.where(refused, 0, short), found)


def cycle_point(history, turns, period):
    """(point (n, batch), winding (batch,)): the cycle point of smallest first component
    among the last `period` samples (NaN for period 0) and the turns of the first angle
    over the last `period` periods (`turns` (W, batch): turns removed on reaching each
    row's sample)."""
    rows = history.shape[0]
    row = jnp.arange(rows, dtype=jnp.int32)[:, None]
    in_cycle = (row >= rows - period[None, :]) & (period > 0)[None, :]
    first = history[:, 0, :]
    where = jnp.argmin(jnp.where(in_cycle, first, jnp.inf), axis=0)
    point = jnp.take_along_axis(history, where[None, None, :], axis=0)[0]
    point = jnp.where((period > 0)[None, :], point, jnp.asarray(jnp.nan, history.dtype))
    winding = jnp.sum(jnp.where(in_cycle, turns, 0), axis=0).astype(jnp.int32)
    return point, winding


# For the host's tests of a few members' samples (`witnesses.py`,
# `representative_points.py`): one compiled program each, shared.
settled_period_jit = jax.jit(settled_period, static_argnums=(3, 4, 5))
cycle_point_jit = jax.jit(cycle_point)
