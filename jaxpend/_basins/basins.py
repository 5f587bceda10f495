"""Basins of attraction over initial states: each point labelled by its attractor.

An attractor is identified by its period p, its winding per cycle, and its stroboscopic
cycle up to phase: the cycle's point of smallest wrapped theta (`theta_c`, `v_c`,
computed on the device by the `Period` observable) is the same whichever point of the cycle an
orbit happened to reach at the first sample. Points are matched to within `match_tol`
in (theta mod 2 pi, v): settled cycles repeat to the period tolerance (1e-6), while
distinct attractors of the pendulum lie O(0.1) apart, so 1e-3 separates them with
margins of 1000 and 100. (Two cycle points with theta within 1e-6 of each other could
make the choice of `theta_c` ambiguous; that has measure zero.)
"""

import dataclasses

import numpy as np

from .._core.errors import InputError
from .._core.labelled import attach, field_attrs, schema_of, to_dataset, variable
from .._core.status import STATUS_OK
from .._engine.questions import AxisRule, SweepQuestion, ask, plan
from .._engine.result import Sweep

__all__ = ["Basins", "basins", "label_attractors", "BASINS"]

DEFAULT_MATCH_TOL = 1e-3
_MAX_ATTRACTORS = 1000


@dataclasses.dataclass(frozen=True)
class Basins:
    """Basins of attraction.

    - `orbits`: the underlying `Sweep` (period, winding, ... over the grid).
    - `labels` (*grid) int: 1..K the attractor (1 = the largest basin), 0 = no periodic
      attractor found (chaotic, quasi-periodic, unsettled, longer than max_period, or
      failed).
    - `attractor_period`, `attractor_winding` (K,): each attractor's period and winding.
    - `attractor_state` (K, n): its cycle point of smallest first component
      (`attractor_theta`, `attractor_v` for a 2-component state, as attributes).
    - `attractor_count` (K,): the number of grid points in its basin.
    """

    orbits: Sweep
    labels: np.ndarray
    attractor_period: np.ndarray
    attractor_winding: np.ndarray
    attractor_state: np.ndarray
    attractor_count: np.ndarray

    @property
    def sweep(self) -> Sweep:
        """The sweep the labels were read from (as every question's result has)."""
        return self.orbits

    @property
    def failed(self) -> int:
        return self.orbits.failed

    def failures(self, limit: int = 10) -> str:
        return self.orbits.failures(limit)

    @property
    def attractor_theta(self) -> np.ndarray:
        return self.attractor_state[:, 0]

    @property
    def attractor_v(self) -> np.ndarray:
        return self.attractor_state[:, 1]

    def describe(self) -> list[str]:
        """One line per attractor, e.g. 'attractor 1: period 1, winding +1, 51.0% of points'."""
        total = self.labels.size
        lines = []
        for k in range(len(self.attractor_period)):
            kind = (
                "oscillating"
                if self.attractor_winding[k] == 0
                else f"winding {int(self.attractor_winding[k]):+d}"
            )
            lines.append(
                f"attractor {k + 1}: period {int(self.attractor_period[k])}, {kind}, "
                f"{100 * self.attractor_count[k] / total:.1f}% of points"
            )
        none = int(np.sum(self.labels == 0))
        if none:
            lines.append(f"no periodic attractor found: {100 * none / total:.1f}% of points")
        return lines

    def arrays(self) -> dict:
        """The sweep's arrays (`Sweep.arrays`), the labels and the attractors, and the
        Dataset's description (`to_xarray`)."""
        out = self.orbits.arrays()
        schema = schema_of(out)
        out.update(
            label=self.labels,
            attractor_period=self.attractor_period,
            attractor_winding=self.attractor_winding,
            attractor_count=self.attractor_count,
        )
        out.update(
            {
                f"attractor_{name}": self.attractor_state[:, c]
                for c, name in enumerate(self.orbits.state_names)
            }
        )
        return attach(out, self._labels(schema))

    def _labels(self, schema: dict) -> dict:
        """The sweep's description, with the labels over the grid and the attractors
        along `attractor` (1..K, the label of each)."""
        grid = list(self.orbits.axes)
        units = self.orbits.units
        schema["result"] = "Basins"
        schema["variables"]["label"] = variable(
            grid, {"long_name": "attractor label (0: no periodic attractor found)"}
        )
        count = len(self.attractor_period)
        schema["coords"]["attractor"] = variable(
            ["attractor"], {"long_name": "attractor label"}, values=np.arange(1, count + 1)
        )
        along = ["attractor"]
        schema["variables"].update(
            attractor_period=variable(along, {"long_name": "period", "units": "drive periods"}),
            attractor_winding=variable(along, {"long_name": "whole turns per cycle", "units": "1"}),
            attractor_count=variable(along, {"long_name": "grid points in the basin"}),
        )
        for name in self.orbits.state_names:
            attrs = field_attrs(units, name)
            attrs["long_name"] += " at the attractor's canonical point"
            schema["variables"][f"attractor_{name}"] = variable(along, attrs)
        return schema

    def to_xarray(self):
        """The basins as an `xarray.Dataset`: the sweep's variables and `label` over the
        grid (`theta0`, `v0`), the attractors along `attractor`, with units and the
        settings as attributes (`Sweep.to_xarray`).

        **Raises:** `MissingExtraError` without the extra `jaxpend[xarray]`.
        """
        return to_dataset(self.arrays())


def label_attractors(
    period, winding, cycle, status=None, *, angles=(0,), match_tol: float = DEFAULT_MATCH_TOL
):
    """Label points by attractor: (labels, period, winding, state (K, n), count (K,)).

    `cycle` is the list of the cycle-point arrays, one per state component. Points with
    equal period and winding whose cycle points agree within `match_tol` (max-norm,
    components in `angles` mod 2 pi) share a label; labels are 1..K by decreasing basin
    size, 0 for points with period 0 or a failed status.
    """
    period = np.asarray(period)
    shape = period.shape
    period, winding = period.reshape(-1), np.asarray(winding).reshape(-1)
    cycle = [np.asarray(c).reshape(-1) for c in cycle]
    ok = period > 0
    if status is not None:
        ok &= np.asarray(status).reshape(-1) == STATUS_OK
    cluster = np.full(period.size, -1)
    reps = []
    unlabelled = ok.copy()
    while unlabelled.any():
        if len(reps) >= _MAX_ATTRACTORS:
            break  # the rest are left as 0: not settled onto a few attractors
        first = int(np.argmax(unlabelled))
        distance = np.zeros(period.size)
        for c, values in enumerate(cycle):
            d = values - values[first]
            if c in angles:
                d = np.mod(d + np.pi, 2 * np.pi) - np.pi
            distance = np.maximum(distance, np.abs(d))
        same = (
            unlabelled
            & (period == period[first])
            & (winding == winding[first])
            & (distance <= match_tol)
        )
        cluster[same] = len(reps)
        reps.append(first)
        unlabelled &= ~same
    counts = np.bincount(cluster[cluster >= 0], minlength=len(reps))
    # Largest basin first; ties by first appearance, so the labelling is deterministic.
    order = sorted(range(len(reps)), key=lambda k: (-counts[k], reps[k]))
    relabel = np.zeros(len(reps) + 1, dtype=np.int32)
    for new, old in enumerate(order):
        relabel[old] = new + 1
    labels = np.where(cluster >= 0, relabel[cluster], 0).astype(np.int32).reshape(shape)
    first = np.asarray([reps[k] for k in order], dtype=int)
    state = np.stack([values[first] for values in cycle], axis=-1).reshape(len(first), len(cycle))
    return (
        labels,
        period[first].astype(np.int32),
        winding[first].astype(np.int32),
        state,
        counts[order].astype(np.int64),
    )


def _check_match_tol(options) -> None:
    match_tol = options["match_tol"]
    if not (isinstance(match_tol, int | float) and np.isfinite(match_tol) and match_tol > 0):
        raise InputError(f"match_tol must be finite and > 0, got {match_tol!r}")


def _labelled(orbits: Sweep, grid, options) -> "Basins":
    from ..models._base import angles_of

    labels, a_period, a_winding, a_state, a_count = label_attractors(
        orbits.period,
        orbits.winding,
        [orbits.data[f"{name}_c"] for name in orbits.state_names],
        orbits.status,
        angles=angles_of(grid.model),
        match_tol=options["match_tol"],
    )
    return Basins(
        orbits=orbits,
        labels=labels,
        attractor_period=a_period,
        attractor_winding=a_winding,
        attractor_state=a_state,
        attractor_count=a_count,
    )


def _basins_observables(settings, options):
    from .._engine.observables import Period  # imports JAX: only once the question is asked

    return [Period(tol=settings.tol, max_period=settings.max_period)]


BASINS = SweepQuestion(
    name="basins",
    defaults={"transient": 300, "samples": 200},
    axes=AxisRule(2, "--theta0 -3.14:3.14:400 --v0 -3:3:400 --A 1.35", state=True),
    observables=_basins_observables,
    options={"match_tol": DEFAULT_MATCH_TOL},
    check_options=_check_match_tol,
    finish=_labelled,
    attrs=lambda options: {"result": "Basins", "match_tol": options["match_tol"]},
    # The labels are matched over the whole grid at once.
    streams=False,
)


def basins(model=None, *, match_tol: float = DEFAULT_MATCH_TOL, **keywords) -> Basins:
    """Basins of attraction over initial states, e.g.
    `basins(theta0=np.linspace(-3.14, 3.14, 400), v0=np.linspace(-3, 3, 400), A=1.35)`.

    **Arguments:** `model` and keywords as `bifurcation`, except that two components of
    the initial state (`theta0` and `v0` for the pendulum, `x0` and `v0` for Duffing)
    must be swept and every parameter is a number; `match_tol` (1e-3) matches cycles
    (module docstring).

    **Returns:** a `Basins`.

    **Raises:** `InputError` (a `ValueError`) unless exactly two initial-state
    components are swept, or for bad values.
    """
    grid, settings, rest = plan(model, keywords, BASINS)
    return ask(BASINS, grid, settings, match_tol=match_tol, **rest)
