"""One attractor search: every member through the queue, then lambda_1 of what was found.

`search(members, settings)` is the core shared by `find_attractors` (one parameter
value) and `global_continuation` (many, in one queue): it builds the segment's plan,
the section grid and the registry from the settings, runs the queue, takes each
attractor's points from its first member (`representative_points.py`),
and measures lambda_1 of the attractors that the settings ask for. What it returns, a `SearchRun`,
holds everything the results are read from.
"""

import dataclasses
import time

import numpy as np

from .._core.errors import InputError
from ..models._base import angles_of, state_names_of
from .attractor_lyapunov import lambda_1_of
from .attractor_settings import AttractorSettings
from .queue_step import QueuePlan
from .registry import Registry
from .representative_points import settle_points
from .section_cells import SectionCells
from .work_queue import Members, QueueResult, run_queue

__all__ = ["SearchRun", "search", "PERIODIC_ENTRIES", "APERIODIC_ENTRIES"]

# Known attractors per parameter value that members are tested against on the device.
# More may be found (they are registered and labelled all the same); members of the
# ones beyond these settle by themselves instead of going home early.
PERIODIC_ENTRIES = 8
APERIODIC_ENTRIES = 4


@dataclasses.dataclass(frozen=True)
class SearchRun:
    """A finished search: the `members`, `settings`, `registry` (the attractors),
    `queue` (per-member verdicts), `cells` (the section grid used), `lambdas` {id:
    lambda_1}, `seconds` of wall time."""

    members: Members
    settings: AttractorSettings
    registry: Registry
    queue: QueueResult
    cells: SectionCells
    lambdas: dict
    seconds: float
    state_names: tuple
    angles: tuple


# The settings that a segment's program is compiled for, taken by its plan as they are.
_PLANNED_SETTINGS = (
    "segment",
    "steps_per_period",
    "solver",
    "precision",
    "max_period",
    "min_repeat",
    "consecutive",
    "recurrences",
    "locate",
    "chaotic_hits",
)


def _plan(model, settings: AttractorSettings) -> QueuePlan:
    n = len(state_names_of(model))
    return QueuePlan(
        angles=angles_of(model),
        n=n,
        counts=settings.counts(n),
        periodic_entries=PERIODIC_ENTRIES,
        aperiodic_entries=APERIODIC_ENTRIES,
        **{name: getattr(settings, name) for name in _PLANNED_SETTINGS},
    )


def _box(model, settings, counts):
    """(SectionCells with the given box or a provisional one, whether the box is given
    for every non-angle component)."""
    names = state_names_of(model)
    angles = angles_of(model)
    given = dict(settings.box or ())
    unknown = sorted(set(given) - set(names))
    if unknown:
        raise InputError(
            f"box names {unknown[0]!r}, which is no state component of "
            f"{type(model).__name__}; components: {', '.join(names)}"
        )
    lower, upper = [], []
    for c, name in enumerate(names):
        lo, hi = given.get(name, (-np.pi, np.pi) if c in angles else (-1.0, 1.0))
        lower.append(lo)
        upper.append(hi)
    complete = all(name in given for c, name in enumerate(names) if c not in angles)
    return SectionCells(counts, angles, tuple(lower), tuple(upper)), complete, given


def search(members: Members, settings: AttractorSettings, *, desc: str = "attractors"):
    """Every member of `members` through the queue (module docstring) -> `SearchRun`."""
    from .._engine.progress import Progress

    model = members.template
    plan = _plan(model, settings)
    cells, complete, given = _box(model, settings, plan.counts)
    registry = Registry(
        members.groups,
        cells,
        match_tol=settings.match_tol,
        max_period=settings.max_period,
        periodic_entries=PERIODIC_ENTRIES,
        aperiodic_entries=APERIODIC_ENTRIES,
    )
    dtype = np.dtype(settings.precision)
    lower, upper = cells.bounds()
    numbers = {
        "tol": np.asarray(settings.tol, dtype),
        "home_tol": np.asarray(settings.home_tol, dtype),
        "match_tol": np.asarray(settings.match_tol, dtype),
        "horizon": np.asarray(settings.horizon, dtype),
        "max_periods": np.int32(-(-settings.max_periods // settings.segment) * settings.segment),
        "lower": lower.astype(dtype) if complete else None,
        "upper": upper.astype(dtype) if complete else None,
        "given": {names_index: bounds for names_index, bounds in _indexed(model, given)},
    }
    progress = Progress(members.count, desc, settings.quiet)
    start = time.perf_counter()
    try:
        queue = run_queue(
            members,
            plan,
            numbers,
            registry,
            batch=settings.batch,
            progress=progress,
            witnesses=settings.witnesses,
        )
    finally:
        progress.close()
    settle_points(members, registry, queue, plan, numbers)
    registry.check_inside()
    wanted = [
        i
        for i in registry.live_roots()
        if settings.lyapunov or (settings.lyapunov is None and registry.found[i].kind != "periodic")
    ]
    lambdas = lambda_1_of(members, registry, wanted, settings) if wanted else {}
    return SearchRun(
        members=members,
        settings=settings,
        registry=registry,
        queue=queue,
        cells=registry.cells,
        lambdas=lambdas,
        seconds=time.perf_counter() - start,
        state_names=state_names_of(model),
        angles=angles_of(model),
    )


def _indexed(model, given):
    names = state_names_of(model)
    return [(names.index(name), bounds) for name, bounds in given.items()]
