"""lambda_1 of each attractor found, and the kind it gives a non-periodic one.

The members of the queue stop as soon as they are home, after tens of periods: too
short, and mostly transient, to average a Lyapunov exponent over. So lambda_1 comes
from a tangent-space pass of its own (`tangent_lyapunov`, Benettin et al. 1980, the
same integrator and steps as the search) started on the attractor itself: from its
cycle point for a periodic attractor (one member: every start on the cycle gives the
same orbit), from four of its section points for a non-periodic one (their mean is
reported). A section point is a state at t = k T, so starting it at t = 0 continues
the same orbit. Its cost is a handful of members for `lyapunov_periods` periods.

Kinds of a non-periodic attractor, from lambda_1 T (the exponent per drive period),
beyond the finite-time noise of 500 periods (about 1 / 500): > 0.01 "chaotic",
< -0.01 "long-periodic" (a stable cycle longer than `max_period`, or one the test did
not catch), otherwise "quasi-periodic" (lambda_1 = 0: an invariant circle). Without
lambda_1 it is "aperiodic".
"""

import numpy as np

from .._core.defaults import LANES

__all__ = ["lambda_1_of", "kind_of", "KIND_MARGIN"]

# |lambda_1 T| below this is a zero exponent (module docstring).
KIND_MARGIN = 0.01
# Starts per non-periodic attractor.
_STARTS = 4


def kind_of(found, lambda_1, drive_period) -> str:
    """The kind of a registered attractor given its lambda_1 (1/s, or None)."""
    if found.kind == "periodic":
        return "periodic"
    if lambda_1 is None or not np.isfinite(lambda_1):
        return "aperiodic"
    per_period = lambda_1 * drive_period
    if per_period > KIND_MARGIN:
        return "chaotic"
    if per_period < -KIND_MARGIN:
        return "long-periodic"
    return "quasi-periodic"


def lambda_1_of(members, registry, ids, settings) -> dict:
    """{attractor id: lambda_1 in 1/s} of the registered attractors `ids`, from one
    batched tangent pass (module docstring)."""
    from .._analysis.tangent_lyapunov import tangent_lyapunov

    ids = list(ids)
    if not ids:
        return {}
    starts, owner = [], []
    for i in ids:
        found = registry.found[i]
        if found.kind == "periodic":
            chosen = found.points[:1]
        else:
            pick = np.linspace(0, len(found.points) - 1, min(_STARTS, len(found.points)))
            chosen = found.points[np.round(pick).astype(int)]
        starts.extend(chosen)
        owner.extend([i] * len(chosen))
    count = len(starts)
    # A power of two (at least 8 members): one compile serves runs of similar size.
    size = max(LANES, 1 << (count - 1).bit_length())
    index = np.concatenate([np.arange(count), np.full(size - count, count - 1)])
    y0 = np.asarray(starts, float)[index].T
    groups = np.asarray([registry.found[i].group for i in owner])[index]
    model = members.model(groups)
    result = tangent_lyapunov(
        model,
        y0,
        periods=settings.lyapunov_periods,
        transient=0,
        k=1,
        solver=settings.solver if settings.solver is not None else _default_solver(),
        steps_per_period=settings.steps_per_period,
        precision=settings.precision,
    )
    values = np.asarray(result.exponents)[..., 0].reshape(-1)[:count]
    out = {}
    owner = np.asarray(owner)
    for i in ids:
        mine = values[owner == i]
        mine = mine[np.isfinite(mine)]
        out[i] = float(np.mean(mine)) if mine.size else float("nan")
    return out


def _default_solver():
    from .._integration.stepping import DEFAULT_SOLVER

    return DEFAULT_SOLVER
