"""`Attractor` and `Attractors`: what `find_attractors` returns, per parameter value.

Labels: 1..K the attractors, 1 the largest share of the members (ties by the order in
which they were found); `UNSETTLED` (0) for a member that neither settled nor went
home within `max_periods`; `DIVERGED` (-1) for one whose state became non-finite or
went beyond the horizon. Both are classes of their own, counted in the denominator of
every fraction and reported beside the attractors, never merged into one.

Fractions are shares of the members, f = n_k / N, with the binomial standard error
sqrt(f (1 - f) / N) of independent samples (as bSTAB and pybasin report it). For
random initial states that is the error of the basin's share of the box; for a grid
it is nominal (the grid points are not independent draws).
"""

import dataclasses

import numpy as np

from .._core.labelled import attach, to_dataset
from .attractor_labels import attractors_labels
from .attractor_lyapunov import kind_of
from .queue_step import DIVERGED as CODE_DIVERGED
from .queue_step import HOME_APERIODIC, HOME_PERIODIC, NEW_APERIODIC, NEW_PERIODIC

__all__ = ["Attractor", "Attractors", "UNSETTLED", "DIVERGED", "group_result", "mean_point"]

UNSETTLED = 0
DIVERGED = -1


def standard_error(fraction: float, total: int) -> float:
    """sqrt(f (1 - f) / N), the binomial standard error of a share of N samples."""
    return float(np.sqrt(max(fraction * (1.0 - fraction), 0.0) / max(total, 1)))


def mean_point(points: np.ndarray, angles) -> np.ndarray:
    """The mean of section points (m, n), angles by their circular mean (wrapped)."""
    points = np.asarray(points, float)
    mean = points.mean(axis=0)
    for c in angles:
        mean[c] = np.arctan2(np.sin(points[:, c]).mean(), np.cos(points[:, c]).mean())
    return mean


@dataclasses.dataclass(frozen=True)
class Attractor:
    """One attractor at one parameter value.

    - `id`: its label (1 = the largest basin); `kind`: "periodic", "chaotic",
      "quasi-periodic", "long-periodic" or "aperiodic" (non-periodic, lambda_1 not
      computed); see `attractor_lyapunov.py`.
    - `period`: the period in drive periods (0 unless periodic); `winding`: net turns
      of the first angle per cycle (periodic; 0 otherwise); `rotation`: mean turns per
      drive period.
    - `points` (m, n): its section points: the cycle from its point of smallest first
      component (periodic), or 512 samples of the first member labelled with it
      (`representative_points.py`);
      `mean_point` (n,) their mean (angles: circular).
    - `count`, `fraction`, `fraction_error`: the members that reached it, their share
      and its binomial standard error.
    - `lambda_1`: in 1/s, or None when not computed; `cells`: the sorted cell ids of
      the section grid its points (its located sets) occupy.
    """

    id: int
    kind: str
    period: int
    winding: int
    rotation: float
    points: np.ndarray
    mean_point: np.ndarray
    count: int
    fraction: float
    fraction_error: float
    lambda_1: float | None
    cells: np.ndarray

    def summary(self, max_points: int = 64) -> dict:
        """A JSON-able dict: id, kind, period, winding, fraction, fraction_error, points
        (at most `max_points`), mean_point, rotation, lambda_1, count."""
        return {
            "id": self.id,
            "kind": self.kind,
            "period": self.period,
            "winding": self.winding,
            "fraction": self.fraction,
            "fraction_error": self.fraction_error,
            "points": np.asarray(self.points[:max_points]).tolist(),
            "mean_point": np.asarray(self.mean_point).tolist(),
            "rotation": self.rotation,
            "lambda_1": self.lambda_1,
            "count": self.count,
        }


@dataclasses.dataclass(frozen=True)
class Attractors:
    """The attractors reached from a batch of initial states at one parameter value.

    - `attractors`: a tuple of `Attractor`, by id (largest basin first).
    - `labels`: one per initial state, on the grid's shape (`shape`) for a grid, else
      (N,): 1..K, `UNSETTLED` (0), `DIVERGED` (-1).
    - `unsettled`, `diverged` and their `_error`: shares of the members.
    - `periods`: the drive periods each member ran before it stopped (same shape).
    - `initial_states` (N, n); `kind` "grid", "samples" or "states"; `axes`: a grid's
      {name: values}; `box`: random samples' {name: (lower, upper)}.
    - `model`: the model (every parameter a number); `state_names`, `angles`.
    - `settings`: the `AttractorSettings`; `cells`: the `SectionCells` used;
      `warnings`: what the search noticed (cells shared by periodic and non-periodic
      attractors); `cost`: member-periods and slot-periods integrated, segments, time.
    """

    attractors: tuple
    labels: np.ndarray
    unsettled: float
    unsettled_error: float
    diverged: float
    diverged_error: float
    periods: np.ndarray
    initial_states: np.ndarray
    kind: str
    axes: dict
    box: dict
    model: object
    state_names: tuple
    angles: tuple
    settings: object
    cells: object
    warnings: tuple
    cost: dict

    @property
    def fractions(self) -> dict:
        """{label: share}: every attractor's, and 0 (unsettled) and -1 (diverged) where
        any member is (Attractors.jl's `basins_fractions` convention)."""
        return self._by_label("fraction", self.unsettled, self.diverged)

    @property
    def fraction_errors(self) -> dict:
        """{label: binomial standard error} of `fractions`, on the same labels."""
        return self._by_label("fraction_error", self.unsettled_error, self.diverged_error)

    def _by_label(self, field: str, unsettled, diverged) -> dict:
        """Every attractor's `field`, then `unsettled` and `diverged` under 0 and -1 where
        any member is: the labels of `fractions`, in its order."""
        out = {a.id: getattr(a, field) for a in self.attractors}
        if self.unsettled:
            out[UNSETTLED] = unsettled
        if self.diverged:
            out[DIVERGED] = diverged
        return out

    def __len__(self) -> int:
        return len(self.attractors)

    def __getitem__(self, label: int) -> Attractor:
        """The attractor of label `label` (1-based, as in `labels`)."""
        for attractor in self.attractors:
            if attractor.id == label:
                return attractor
        raise KeyError(label)

    def summary(self) -> dict:
        """`{"attractors": [...], "unsettled": f, "diverged": f}` (JSON-able), with the
        errors of the two beside them and the warnings."""
        return {
            "attractors": [a.summary() for a in self.attractors],
            "unsettled": self.unsettled,
            "unsettled_error": self.unsettled_error,
            "diverged": self.diverged,
            "diverged_error": self.diverged_error,
            "members": int(self.labels.size),
            "warnings": list(self.warnings),
        }

    def describe(self) -> list[str]:
        """One line per attractor, e.g. 'attractor 1: periodic, period 1, winding +1,
        51.0% +- 0.5% of members'; then the unsettled and the diverged."""
        lines = []
        for a in self.attractors:
            what = a.kind
            if a.kind == "periodic":
                what += f", period {a.period}, winding {a.winding:+d}"
            if a.lambda_1 is not None:
                what += f", lambda_1 {a.lambda_1:.4g} 1/s"
            lines.append(
                f"attractor {a.id}: {what}, {100 * a.fraction:.2f}% +- "
                f"{100 * a.fraction_error:.2f}% of members"
            )
        for name, value in (("unsettled", self.unsettled), ("diverged", self.diverged)):
            if value:
                lines.append(f"{name}: {100 * value:.2f}% of members")
        return lines + [f"warning: {w}" for w in self.warnings]

    def arrays(self) -> dict:
        """Everything as numpy arrays, for `np.savez`, with the Dataset's description."""
        out = {"label": self.labels, "periods_run": self.periods}
        out.update({name: np.asarray(v) for name, v in self.axes.items()})
        out["axis_names"] = np.asarray(list(self.axes), dtype=str)
        out["initial_states"] = self.initial_states
        out["state_names"] = np.asarray(self.state_names, dtype=str)
        out["attractor_id"] = np.asarray([a.id for a in self.attractors], np.int32)
        out["attractor_kind"] = np.asarray([a.kind for a in self.attractors], dtype=str)
        out["attractor_period"] = np.asarray([a.period for a in self.attractors], np.int32)
        out["attractor_winding"] = np.asarray([a.winding for a in self.attractors], np.int32)
        out["attractor_fraction"] = np.asarray([a.fraction for a in self.attractors])
        out["attractor_fraction_error"] = np.asarray([a.fraction_error for a in self.attractors])
        out["attractor_lambda_1"] = np.asarray(
            [np.nan if a.lambda_1 is None else a.lambda_1 for a in self.attractors]
        )
        out["attractor_mean_point"] = np.asarray([a.mean_point for a in self.attractors]).reshape(
            -1, len(self.state_names)
        )
        # The first section point: for a periodic attractor its cycle point of smallest
        # first component, the point `jaxpend.basins` labels it by.
        out["attractor_point"] = np.asarray([a.points[0] for a in self.attractors]).reshape(
            -1, len(self.state_names)
        )
        out["unsettled"] = np.asarray(self.unsettled)
        out["diverged"] = np.asarray(self.diverged)
        return attach(out, attractors_labels(self))

    def to_xarray(self):
        """The result as an `xarray.Dataset`: `label` over the grid's axes (or over
        `member` for random or given initial states), the attractors along `attractor`,
        units and settings as attributes (`attractor_labels.py`).

        **Raises:** `MissingExtraError` without the extra `jaxpend[xarray]`.
        """
        return to_dataset(self.arrays())


def group_result(run, group: int, init) -> Attractors:
    """The `Attractors` of parameter value `group` of a `SearchRun`, its members'
    initial states given by `init` (`initial_states.InitialStates`)."""
    registry, queue = run.registry, run.queue
    groups = run.members.groups
    mine = np.arange(init.states.shape[0]) * groups + group
    code = queue.code[mine]
    found = queue.attractor[mine]
    total = len(mine)
    roots = np.asarray([registry.root(int(i)) if i >= 0 else -1 for i in found])
    settled = np.isin(code, (HOME_PERIODIC, HOME_APERIODIC, NEW_PERIODIC, NEW_APERIODIC))
    roots = np.where(settled, roots, -1)
    ids, counts = np.unique(roots[roots >= 0], return_counts=True)
    order = sorted(range(len(ids)), key=lambda k: (-counts[k], ids[k]))
    labels = np.full(total, UNSETTLED, np.int32)
    labels[code == CODE_DIVERGED] = DIVERGED
    model = run.members.model(np.asarray([group]))
    drive_period = float(np.asarray(model.drive_period).reshape(-1)[0])
    attractors = []
    for label, k in enumerate(order, start=1):
        i = int(ids[k])
        labels[roots == i] = label
        record = registry.found[i]
        fraction = counts[k] / total
        lam = run.lambdas.get(i)
        attractors.append(
            Attractor(
                id=label,
                kind=kind_of(record, lam, drive_period),
                period=record.period,
                winding=record.winding,
                rotation=record.rotation,
                points=record.points,
                mean_point=mean_point(record.points, run.angles),
                count=int(counts[k]),
                fraction=float(fraction),
                fraction_error=standard_error(fraction, total),
                lambda_1=lam,
                cells=record.cells,
            )
        )
    unsettled = float(np.mean(labels == UNSETTLED))
    diverged = float(np.mean(labels == DIVERGED))
    warnings = tuple(w for w in registry.warnings if w.startswith(f"group {group}:"))
    if groups == 1:
        warnings = tuple(w.split(": ", 1)[1] for w in warnings)
    return Attractors(
        attractors=tuple(attractors),
        labels=labels.reshape(init.shape),
        unsettled=unsettled,
        unsettled_error=standard_error(unsettled, total),
        diverged=diverged,
        diverged_error=standard_error(diverged, total),
        periods=queue.age[mine].reshape(init.shape),
        initial_states=init.states,
        kind=init.kind,
        axes=dict(init.axes),
        box=dict(init.box),
        model=_fixed_model(run.members, group),
        state_names=run.state_names,
        angles=run.angles,
        settings=run.settings,
        cells=run.cells,
        warnings=warnings,
        cost={
            "member_periods": int(queue.age[mine].sum()),
            "slot_periods": int(queue.slot_periods),
            "segments": int(queue.segments),
            "seconds": run.seconds,
        },
    )


def _fixed_model(members, group):
    """The model at parameter value `group`, every field a number."""
    from ..models._base import parameter_names

    fields = {}
    for name in parameter_names(members.template):
        if name in members.swept:
            fields[name] = float(np.asarray(members.swept[name])[group])
        else:
            fields[name] = float(np.asarray(getattr(members.template, name)).reshape(-1)[0])
    return type(members.template)(**fields)
