"""`global_continuation`: basin fractions over one or two parameters, attractors matched
across neighbouring values (Attractors.jl's `global_continuation` with
`RecurrencesFindAndMatch`).

## Description

Every parameter value gets the same initial states (random samples in a box, a grid,
or explicit states: common random numbers, so that the curves are smooth while each
value's fractions are still an unbiased estimate with the binomial standard error).
All values run in one work queue, their members interleaved (`work_queue.py`), so the
whole continuation costs what its members need, and every value has members in the
first batch. At each value the attractors are found as by `find_attractors`; then
they are matched across values by the distance between their section sets
(`set_distance.hausdorff` by default; `threshold` strict, Attractors.jl's greedy rule,
`matching.py`), so that an attractor keeps its id while it exists. Births, deaths,
merges and splits are read off the ids along a 1-D range (`matching.events`).

Unlike Attractors.jl, no seeds are carried from one value to the next (the values run
at once): an attractor whose basin holds less than about 1 / N of the box may be
missed at some values. Nothing is counted twice: the fractions are shares of the N
initial states of that value.

## Failure modes

Those of `find_attractors`, and: a threshold below the distance an attractor moves
between neighbouring values gives it a new id at every step (refine the range or raise
the threshold); `threshold = inf` (the default, as Attractors.jl's) matches greedily
while old ids last, so an attractor born where another dies takes the dead one's id.
"""

import dataclasses

import numpy as np

from .._core.errors import InputError
from .._core.labelled import attach, to_dataset
from .attractor_labels import continuation_labels
from .attractor_result import group_result
from .attractor_settings import AttractorSettings
from .initial_states import initial_states, model_with, split_names
from .matching import events, match_grid, match_sequentially
from .search import search
from .set_distance import hausdorff
from .work_queue import Members

__all__ = ["Continuation", "global_continuation"]

_SETTINGS = tuple(AttractorSettings.__dataclass_fields__)


@dataclasses.dataclass(frozen=True)
class Continuation:
    """Attractors over one or two parameters, matched.

    - `parameters`: {name: values} of the swept parameters (axis order); `shape`.
    - `results`: one `Attractors` per parameter value, in C order.
    - `ids`: per value, the global id of each of its attractors (by local label).
    - `attractor_ids`: every global id, ascending; `fractions`, `fraction_errors`
      (*shape, K) per id (0 where absent); `unsettled`, `diverged` (*shape).
    - `period`, `lambda_1` (*shape, K) and `mean_point` (*shape, K, n) per id: NaN
      where absent (lambda_1: also where not computed); `kinds` {id: set of kinds}.
    - `events`: births, deaths, merges and splits along a 1-D range (empty over 2-D).
    - `threshold`, `distance`: the matching's; `cost`: member- and slot-periods, time.
    """

    parameters: dict
    shape: tuple
    results: tuple
    ids: tuple
    attractor_ids: tuple
    fractions: np.ndarray
    fraction_errors: np.ndarray
    unsettled: np.ndarray
    diverged: np.ndarray
    period: np.ndarray
    lambda_1: np.ndarray
    mean_point: np.ndarray
    kinds: dict
    events: tuple
    threshold: float
    distance: str
    state_names: tuple
    cost: dict

    def fraction_of(self, attractor_id: int) -> np.ndarray:
        """The fraction curve (*shape) of one global id."""
        return self.fractions[..., self.attractor_ids.index(attractor_id)]

    def summary(self) -> dict:
        """JSON-able: {"parameters", "continuation": [one entry per value: "parameter",
        "attractors" (ids global, "label" the value's own), "unsettled", "diverged"],
        "events", "threshold"}."""
        names = list(self.parameters)
        grids = np.meshgrid(*self.parameters.values(), indexing="ij")
        entries = []
        for flat, result in enumerate(self.results):
            index = np.unravel_index(flat, self.shape)
            entry = result.summary()
            for attractor, global_id in zip(entry["attractors"], self.ids[flat]):
                attractor["label"] = attractor["id"]
                attractor["id"] = global_id
            entry["parameter"] = {n: float(grids[k][index]) for k, n in enumerate(names)}
            entries.append(entry)
        return {
            "parameters": {k: np.asarray(v).tolist() for k, v in self.parameters.items()},
            "continuation": entries,
            "events": list(self.events),
            "threshold": self.threshold,
            "distance": self.distance,
            "attractor_ids": list(self.attractor_ids),
        }

    def describe(self) -> list[str]:
        """One line per global id (its range of values, kinds, largest fraction) and one
        per event."""
        lines = []
        for k, i in enumerate(self.attractor_ids):
            present = self.fractions[..., k] > 0
            kinds = "/".join(sorted(self.kinds[i]))
            lines.append(
                f"attractor {i}: {kinds}, at {int(present.sum())} of {present.size} values, "
                f"largest fraction {float(self.fractions[..., k].max()):.3f}"
            )
        name = next(iter(self.parameters))
        for event in self.events:
            extra = f" into {event['into']}" if "into" in event else ""
            extra += f" from {event['from']}" if "from" in event else ""
            lines.append(f"{event['kind']} of {event['id']}{extra} at {name} = {event[name]:.6g}")
        return lines

    def arrays(self) -> dict:
        out = {name: np.asarray(v) for name, v in self.parameters.items()}
        out["axis_names"] = np.asarray(list(self.parameters), dtype=str)
        out["attractor_ids"] = np.asarray(self.attractor_ids, np.int32)
        out.update(
            fractions=self.fractions,
            fraction_errors=self.fraction_errors,
            unsettled=self.unsettled,
            diverged=self.diverged,
            period=self.period,
            lambda_1=self.lambda_1,
            mean_point=self.mean_point,
            state_names=np.asarray(self.state_names, dtype=str),
        )
        return attach(out, continuation_labels(self))

    def to_xarray(self):
        """The curves as an `xarray.Dataset` over the swept parameters and `attractor`
        (the matched ids), units and settings as attributes (`attractor_labels.py`).

        **Raises:** `MissingExtraError` without the extra `jaxpend[xarray]`.
        """
        return to_dataset(self.arrays())


def global_continuation(
    model=None,
    *,
    y0=None,
    samples=None,
    seed=0,
    threshold: float = np.inf,
    distance=hausdorff,
    use_vanished: bool | None = None,
    **keywords,
) -> Continuation:
    """Attractors and their basin fractions over one or two parameters (module
    docstring), e.g. `global_continuation(Duffing(...), gamma=np.linspace(0.1, 0.4,
    100), x0=(-2, 2), v0=(-2, 2), samples=10000)`.

    **Arguments:**

    - `model`, `y0`, `samples`, `seed`, and the settings: as `find_attractors`.
    - one or two of the model's parameters as 1-D arrays of several values (the
      continuation's axes, in the order given); the others numbers.
    - `threshold`: set distance below which two attractors of neighbouring values are
      one (default inf: matched while old ids last, as Attractors.jl's).
    - `distance`: `f(a, b, angles) -> float` between two attractors' section points
      (default `hausdorff`; `jaxpend._basins.set_distance.centroid` is the other one).
    - `use_vanished`: along a 1-D range, match against every id seen so far, not only
      the previous value's (default: when the threshold is finite).

    **Returns:** a `Continuation`.

    **Raises:** `InputError` unless one or two parameters are swept, for a threshold
    that is not > 0, and as `find_attractors`.
    """
    from ..models import DampedDrivenPendulum

    model = DampedDrivenPendulum() if model is None else model
    settings_kw, state_kw, param_kw = split_names(model, keywords, _SETTINGS)
    settings = AttractorSettings(**settings_kw)
    axes, fixed = {}, {}
    for name, value in param_kw.items():
        array = np.asarray(value, dtype=float)
        if array.ndim > 1:
            raise InputError(f"{name} must be a number or a 1-D array, got shape {array.shape}")
        if array.size > 1:
            if not np.all(np.isfinite(array)):
                raise InputError(f"{name} must be finite, got {value!r}")
            axes[name] = array.reshape(-1)
        else:
            fixed[name] = value
    if not 1 <= len(axes) <= 2:
        raise InputError(
            "global_continuation needs one or two parameters as ranges (arrays of several "
            f"values), e.g. A=np.linspace(1.0, 1.5, 100); got {len(axes)}: "
            f"{', '.join(axes) or 'none'}"
        )
    if not (isinstance(threshold, int | float) and threshold > 0):
        raise InputError(f"threshold must be a number > 0 (inf allowed), got {threshold!r}")
    template = model_with(model, fixed)
    for name, values in axes.items():  # every value checked by the model itself
        model_with(template, {name: float(values.min())})
        model_with(template, {name: float(values.max())})
    init = initial_states(template, state_kw, samples=samples, seed=seed, y0=y0)
    shape = tuple(len(v) for v in axes.values())
    grids = np.meshgrid(*axes.values(), indexing="ij")
    swept = {name: grids[k].reshape(-1) for k, name in enumerate(axes)}
    members = Members(template, swept, init.states, int(np.prod(shape)))
    run = search(members, settings, desc="continuation")
    results = tuple(group_result(run, g, init) for g in range(members.groups))
    return _matched(results, axes, shape, threshold, distance, use_vanished, run)


def _matched(results, axes, shape, threshold, distance, use_vanished, run) -> Continuation:
    angles = run.angles
    slices = [{a.id: a.points for a in r.attractors} for r in results]
    if len(shape) == 1:
        maps = match_sequentially(
            slices, distance, threshold, use_vanished=use_vanished, angles=angles
        )
    else:
        maps = match_grid(slices, shape, distance, threshold, angles=angles)
    ids = tuple(tuple(m[a.id] for a in r.attractors) for m, r in zip(maps, results))
    every = tuple(sorted({i for row in ids for i in row}))
    column = {i: k for k, i in enumerate(every)}
    n = len(run.state_names)
    size, count = len(results), len(every)
    fractions = np.zeros((size, count))
    errors = np.zeros((size, count))
    period = np.full((size, count), np.nan)
    lam = np.full((size, count), np.nan)
    mean = np.full((size, count, n), np.nan)
    kinds = {i: set() for i in every}
    for flat, (result, row) in enumerate(zip(results, ids)):
        for attractor, i in zip(result.attractors, row):
            k = column[i]
            fractions[flat, k] = attractor.fraction
            errors[flat, k] = attractor.fraction_error
            period[flat, k] = attractor.period
            lam[flat, k] = np.nan if attractor.lambda_1 is None else attractor.lambda_1
            mean[flat, k] = attractor.mean_point
            kinds[i].add(attractor.kind)
    found = ()
    if len(shape) == 1:
        name, values = next(iter(axes.items()))
        cells = [{i: a.cells for a, i in zip(r.attractors, row)} for r, row in zip(results, ids)]
        found = tuple(events([set(row) for row in ids], cells, values, name))
    queue = run.queue
    return Continuation(
        parameters=dict(axes),
        shape=shape,
        results=results,
        ids=ids,
        attractor_ids=every,
        fractions=fractions.reshape(*shape, count),
        fraction_errors=errors.reshape(*shape, count),
        unsettled=np.asarray([r.unsettled for r in results]).reshape(shape),
        diverged=np.asarray([r.diverged for r in results]).reshape(shape),
        period=period.reshape(*shape, count),
        lambda_1=lam.reshape(*shape, count),
        mean_point=mean.reshape(*shape, count, n),
        kinds=kinds,
        events=found,
        threshold=float(threshold),
        distance=getattr(distance, "__name__", type(distance).__name__),
        state_names=run.state_names,
        cost={
            "member_periods": int(queue.age.sum()),
            "slot_periods": int(queue.slot_periods),
            "segments": int(queue.segments),
            "seconds": run.seconds,
        },
    )
