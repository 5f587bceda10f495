"""The attractors found so far, per group (parameter value), and the device's tables.

The queue (`work_queue.py`) hands the registry each member that settled by itself:

- a **periodic** member brings its period, winding, cycle point (the point of smallest
  first component) and cycle. It is the same attractor as a known one of its group with
  the same period and winding whose cycle point lies within `match_tol` (max-norm,
  angles modulo 2 pi): exactly `label_attractors`' rule, so labels agree with
  `jaxpend.basins` wherever both settle. Otherwise it is a new attractor.
- a **non-periodic** member brings the cells of its locate phase, some section points
  and its mean turns per period. Cell sets that overlap (one common cell is enough)
  belong to one attractor: the registry keeps a union-find over attractors and joins
  every known set the new one touches, so that partial sets of one chaotic attractor,
  located by different members, end up as one.

A non-periodic attractor that one of its witnesses left (`witnesses.py`) was a
chaotic transient: `drop` takes it out of the tables and keeps its cells as the
group's transient zone, where no member registers a non-periodic set again (such a
member runs on instead). Its id stays in `found`, with no member labelled by it.

Periodic and non-periodic attractors are never joined by their cells; where a cycle's
cells fall inside a non-periodic set, `check_inside` (once the search is done) records
a warning (a periodic window inside a chaotic band, or a grid too coarse to tell them
apart).

`tables()` writes the attractors of every group into the arrays the device tests
members against (`queue_step.Tables`): each group's first `periodic_entries` periodic
attractors' cycles, and its first `aperiodic_entries` non-periodic sets dilated by one
cell, so that a set located from a finite run still holds the cells its attractor's
other samples fall in. `entry_ids()` says which attractor each entry of the current
tables is, for the members that went home against them.
"""

import dataclasses

import numpy as np

from .section_cells import SectionCells, dilate

__all__ = ["Found", "Registry", "max_distance"]

# Section points kept per non-periodic attractor (from the members that located it).
MAX_POINTS = 512


@dataclasses.dataclass
class Found:
    """One attractor as registered.

    - `group`: its parameter value's index; `kind`: "periodic" or "aperiodic".
    - `period` (0 for a non-periodic one), `winding` (turns per cycle; 0 when
      non-periodic), `rotation`: mean turns of the first angle per drive period.
    - `point` (n,): the cycle point of smallest first component (periodic), else the
      first section point; `points` (m, n): the cycle in time order from `point`, or up
      to `MAX_POINTS` section points.
    - `cells`: sorted cell ids of the section grid its points visit (the joined locate
      sets of a non-periodic one).
    """

    group: int
    kind: str
    period: int
    winding: int
    rotation: float
    point: np.ndarray
    points: np.ndarray
    cells: np.ndarray


def max_distance(a: np.ndarray, b: np.ndarray, angles) -> np.ndarray:
    """Max-norm distance between points a (..., n) and b (n,), angles modulo 2 pi."""
    d = np.asarray(a, float) - np.asarray(b, float)
    for c in angles:
        d[..., c] = np.mod(d[..., c] + np.pi, 2 * np.pi) - np.pi
    return np.max(np.abs(d), axis=-1)


class Registry:
    """Attractors of `groups` parameter values on the section grid `cells` (module
    docstring). `periodic_entries`, `aperiodic_entries`: the table capacity per group."""

    def __init__(
        self,
        groups: int,
        cells: SectionCells,
        *,
        match_tol: float,
        max_period: int,
        periodic_entries: int,
        aperiodic_entries: int,
    ):
        self.groups, self.cells, self.match_tol = groups, cells, match_tol
        self.max_period = max_period
        self.periodic_entries, self.aperiodic_entries = periodic_entries, aperiodic_entries
        self.angles = cells.angles
        self.found: list[Found] = []
        self.parent: list[int] = []
        self.periodic = [[] for _ in range(groups)]  # ids, in order of registration
        self.aperiodic = [[] for _ in range(groups)]
        self.dropped: set[int] = set()  # roots of chaotic transients (`drop`)
        self.transient = [np.zeros(0, np.int64) for _ in range(groups)]  # their cells
        self.warnings: list[str] = []
        self.changed = True
        self._entries = self._current_entries()

    # -- union-find -----------------------------------------------------------------
    def root(self, i: int) -> int:
        while self.parent[i] != i:
            self.parent[i] = self.parent[self.parent[i]]
            i = self.parent[i]
        return i

    def live(self, i: int) -> bool:
        """Whether attractor `i` is a root that was not dropped."""
        return self.root(i) == i and i not in self.dropped

    def live_roots(self) -> list[int]:
        return [i for i in range(len(self.found)) if self.live(i)]

    def drop(self, i: int) -> int:
        """Attractor `i`'s root found to be a chaotic transient (module docstring); its
        root is returned."""
        r = self.root(i)
        if r not in self.dropped:
            self.dropped.add(r)
            found = self.found[r]
            self.transient[found.group] = np.union1d(self.transient[found.group], found.cells)
            self.changed = True
        return r

    def _new(self, found: Found) -> int:
        self.found.append(found)
        self.parent.append(len(self.parent))
        self.changed = True
        return len(self.found) - 1

    # -- registration ---------------------------------------------------------------
    def add_periodic(self, group, period, winding, point, cycle) -> int:
        """The attractor of a member settled on a cycle: `point` (n,) its cycle point,
        `cycle()` a callable returning its last `period` samples (period, n) in time
        order (read from the device only for a new attractor)."""
        point = np.asarray(point, float)
        for i in self.periodic[group]:
            found = self.found[i]
            if (
                found.period == period
                and found.winding == winding
                and max_distance(found.point, point, self.angles) <= self.match_tol
            ):
                return i
        samples = np.asarray(cycle(), float).reshape(period, -1)
        start = int(np.argmin(samples[:, 0]))
        points = np.roll(samples, -start, axis=0)
        found = Found(
            group=group,
            kind="periodic",
            period=int(period),
            winding=int(winding),
            rotation=float(winding) / float(period),
            point=point,
            points=points,
            cells=np.unique(self.cells.index_np(points)),
        )
        i = self._new(found)
        self.periodic[group].append(i)
        return i

    def add_aperiodic(self, group, cells, points, rotation) -> int:
        """The attractor of a member whose recurrence test located a non-periodic set:
        `cells` its locate phase's cells, `points` (m, n) section points, `rotation`
        mean turns per drive period. -1 for a set inside the group's transient zone."""
        cells = np.asarray(cells, np.int64)
        points = np.asarray(points, float)
        if np.intersect1d(self.transient[group], cells).size:
            return -1
        touching = sorted(
            {
                self.root(i)
                for i in self.aperiodic[group]
                if self.live(i) and np.intersect1d(self.found[i].cells, cells).size
            }
        )
        if not touching:
            found = Found(
                group=group,
                kind="aperiodic",
                period=0,
                winding=0,
                rotation=float(rotation),
                point=points[0],
                points=points[:MAX_POINTS],
                cells=np.unique(cells),
            )
            i = self._new(found)
            self.aperiodic[group].append(i)
            return i
        keep = touching[0]
        kept = self.found[keep]
        joined = [cells, kept.cells]
        every = [kept.points, points]
        for other in touching[1:]:
            joined.append(self.found[other].cells)
            every.append(self.found[other].points)
            self.parent[other] = keep
        kept.cells = np.unique(np.concatenate(joined))
        kept.points = np.concatenate(every)[:MAX_POINTS]
        kept.rotation = 0.5 * (kept.rotation + float(rotation))
        self.changed = True
        return keep

    def check_inside(self) -> None:
        """Warn of every live periodic attractor whose cells lie in a live non-periodic
        one's (once the attractors are final: a dropped transient warns of nothing)."""
        for group in range(self.groups):
            self._check_inside(group)

    def _check_inside(self, group) -> None:
        for i in self.periodic[group]:
            for j in self.aperiodic[group]:
                if not self.live(j):
                    continue
                if np.intersect1d(self.found[i].cells, self.found[j].cells).size:
                    message = (
                        f"group {group}: the cells of a period-{self.found[i].period} "
                        "attractor lie inside a non-periodic attractor's cell set (a "
                        "periodic window in a chaotic band, or cells too coarse); they "
                        "are kept apart"
                    )
                    if message not in self.warnings:
                        self.warnings.append(message)

    # -- the device's tables --------------------------------------------------------
    def _current_entries(self):
        periodic = [ids[: self.periodic_entries] for ids in self.periodic]
        aperiodic = [
            [i for i in ids if self.live(i)][: self.aperiodic_entries] for ids in self.aperiodic
        ]
        return periodic, aperiodic

    def entry_ids(self):
        """(periodic, aperiodic): per group, the attractor of each entry of the tables
        last written by `tables()`."""
        return self._entries

    def tables(self, dtype) -> dict:
        """The arrays of `queue_step.Tables` (numpy), for every group; resets `changed`."""
        n = len(self.cells.counts)
        periodic, aperiodic = self._current_entries()
        points = np.full(
            (self.groups, self.max_period, self.periodic_entries, n), np.nan, dtype=dtype
        )
        bound = 0
        for g, ids in enumerate(periodic):
            for e, i in enumerate(ids):
                cycle = self.found[i].points
                points[g, : len(cycle), e, :] = cycle
                bound = max(bound, len(cycle))
        words = self.cells.words
        cells = np.zeros((self.groups, self.aperiodic_entries, words), np.uint32)
        for g, ids in enumerate(aperiodic):
            for e, i in enumerate(ids):
                grown = dilate(self.found[i].cells, self.cells)
                bits = np.zeros(words * 32, np.uint8)
                bits[grown] = 1
                cells[g, e] = np.packbits(bits, bitorder="little").view(np.uint32)
        self._entries = (periodic, aperiodic)
        self.changed = False
        return {"points": points, "period_bound": np.int32(bound), "cells": cells}
