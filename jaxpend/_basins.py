"""Basins of attraction over initial states: each point labelled by its attractor.

An attractor is identified by its period p, its winding per cycle, and its stroboscopic
cycle up to phase: the cycle's point of smallest wrapped theta (`theta_c`, `v_c`,
computed on the device by `OrbitKernel`) is the same whichever point of the cycle an
orbit happened to reach at the first sample. Points are matched to within `match_tol`
in (theta mod 2 pi, v): settled cycles repeat to the period tolerance (1e-6), while
distinct attractors of the pendulum lie O(0.1) apart, so 1e-3 separates them with
margins of 1000 and 100. (Two cycle points with theta within 1e-6 of each other could
make the choice of `theta_c` ambiguous; that has measure zero.)
"""

import dataclasses

import diffrax
import numpy as np

from ._orbit import OrbitSweep, split_parameters, sweep_orbits
from ._periods import MAX_PERIOD
from ._status import STATUS_OK
from ._stepping import DEFAULT_SOLVER, DEFAULT_STEPS_PER_PERIOD

__all__ = ["Basins", "basins", "label_attractors"]

DEFAULT_MATCH_TOL = 1e-3
_MAX_ATTRACTORS = 1000


@dataclasses.dataclass(frozen=True)
class Basins:
    """Basins of attraction.

    - `orbits`: the underlying `OrbitSweep` (period, winding, ... over the grid).
    - `labels` (*grid) int: 1..K the attractor (1 = the largest basin), 0 = no periodic
      attractor found (chaotic, quasi-periodic, unsettled, longer than max_period, or
      failed).
    - `attractor_period`, `attractor_winding` (K,): each attractor's period and winding.
    - `attractor_theta`, `attractor_v` (K,): its cycle point of smallest theta.
    - `attractor_count` (K,): the number of grid points in its basin.
    """

    orbits: OrbitSweep
    labels: np.ndarray
    attractor_period: np.ndarray
    attractor_winding: np.ndarray
    attractor_theta: np.ndarray
    attractor_v: np.ndarray
    attractor_count: np.ndarray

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
        out = self.orbits.arrays()
        out.update(
            label=self.labels,
            attractor_period=self.attractor_period,
            attractor_winding=self.attractor_winding,
            attractor_theta=self.attractor_theta,
            attractor_v=self.attractor_v,
            attractor_count=self.attractor_count,
        )
        return out


def label_attractors(
    period, winding, theta_c, v_c, status=None, *, match_tol: float = DEFAULT_MATCH_TOL
):
    """Label points by attractor: (labels, period, winding, theta, v, count per attractor).

    Points with equal period and winding whose cycle points (`theta_c`, `v_c`) agree
    within `match_tol` (max-norm, theta mod 2 pi) share a label; labels are 1..K by
    decreasing basin size, 0 for points with period 0 or a failed status.
    """
    period = np.asarray(period)
    shape = period.shape
    period, winding = period.reshape(-1), np.asarray(winding).reshape(-1)
    theta_c, v_c = np.asarray(theta_c).reshape(-1), np.asarray(v_c).reshape(-1)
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
        d_theta = np.abs(np.mod(theta_c - theta_c[first] + np.pi, 2 * np.pi) - np.pi)
        same = (
            unlabelled
            & (period == period[first])
            & (winding == winding[first])
            & (np.maximum(d_theta, np.abs(v_c - v_c[first])) <= match_tol)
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
    return (
        labels,
        period[first].astype(np.int32),
        winding[first].astype(np.int32),
        theta_c[first],
        v_c[first],
        counts[order].astype(np.int64),
    )


def basins(
    *,
    transient: int = 300,
    samples: int = 200,
    chunk_size: int | None = None,
    precision: str = "float64",
    solver: diffrax.AbstractSolver = DEFAULT_SOLVER,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
    tol: float | None = None,
    max_period: int = MAX_PERIOD,
    match_tol: float = DEFAULT_MATCH_TOL,
    memory_fraction: float = 0.25,
    checkpoint: str | None = None,
    resume: bool = False,
    quiet: bool = True,
    **parameters,
) -> Basins:
    """Basins of attraction over initial states, e.g.
    `basins(theta0=np.linspace(-3.14, 3.14, 400), v0=np.linspace(-3, 3, 400), A=1.35)`.

    **Arguments:** as `bifurcation`, except that `theta0` and `v0` must both be swept
    (arrays of several values; the first given is the grid's first axis) and every
    other parameter is a number; `match_tol` (1e-3) matches cycles (module docstring).

    **Returns:** a `Basins`.

    **Raises:** `ValueError` unless exactly theta0 and v0 are swept, or for bad values.
    """
    grid = split_parameters(parameters)
    if set(grid.axes) != {"theta0", "v0"}:
        raise ValueError(
            "basins needs theta0 and v0 swept (arrays of several values) and "
            f"every other parameter fixed, got axes {list(grid.axes) or 'none'}"
        )
    if not (np.isfinite(match_tol) and match_tol > 0):
        raise ValueError(f"match_tol must be finite and > 0, got {match_tol!r}")
    orbits = sweep_orbits(
        grid,
        transient=transient,
        samples=samples,
        keep_samples=False,
        solver=solver,
        steps_per_period=steps_per_period,
        precision=precision,
        tol=tol,
        max_period=max_period,
        chunk_size=chunk_size,
        memory_fraction=memory_fraction,
        checkpoint=checkpoint,
        resume=resume,
        quiet=quiet,
        desc="basins",
    )
    labels, a_period, a_winding, a_theta, a_v, a_count = label_attractors(
        orbits.period,
        orbits.winding,
        orbits.theta_c,
        orbits.v_c,
        orbits.status,
        match_tol=match_tol,
    )
    return Basins(
        orbits=orbits,
        labels=labels,
        attractor_period=a_period,
        attractor_winding=a_winding,
        attractor_theta=a_theta,
        attractor_v=a_v,
        attractor_count=a_count,
    )
