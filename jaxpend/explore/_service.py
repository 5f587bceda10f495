"""The explorer's compute service: one computation at a time, the latest view wins.

A window (an orbit diagram or a map) runs as a sequence of library calls of one fixed
chunk each. Between chunks the service checks a generation counter that every new view
request increments, so a newer zoom cancels the running one after at most one chunk
(`Superseded`). Every chunk has the same number of points whatever the window, padded
with copies of the window's last value and trimmed after, so a second window of the same
resolution (and transient, samples) runs on the programs the first one compiled. A click
on a point is not a view: it waits for the chunk in progress, never cancels it.

An attractor view (basins, fractions: `_attractors.py`) is one library call, not
chunks: it supersedes the running window when it is asked for, waits for the chunk in
progress, and is itself superseded only before it starts or once it ends (its result
is remembered then, so the page's retry of a superseded request is answered at once).
"""

import io
import threading

import numpy as np

from . import _engine
from ._requests import MapRequest, OrbitRequest, PointRequest

__all__ = ["Service", "Superseded", "ORBIT_CHUNK", "MAP_CHUNK"]

# Points per library call. A superseded window stops after at most one chunk, so chunks
# are small; each must still fill every device (docs/explore.md has the times). Multiples
# of 16, so that the engine's rounding (8 x devices, for 1 or 2 devices) pads nothing.
ORBIT_CHUNK = 256
MAP_CHUNK = 2048


class Superseded(Exception):
    """A newer view request arrived while this one was computing."""


class Service:
    """Runs the page's requests on the library, one chunk at a time (thread-safe)."""

    def __init__(self, *, orbit_chunk: int = ORBIT_CHUNK, map_chunk: int = MAP_CHUNK):
        self.orbit_chunk = orbit_chunk
        self.map_chunk = map_chunk
        self._lock = threading.Lock()  # held for one library call at a time
        self._state = threading.Lock()  # guards the fields below
        self._generation = 0
        self._progress = {"generation": 0, "done": 0, "total": 0, "busy": False, "view": None}
        self._results = {}  # the last few windows, by request key, for downloads

    # -- progress and cancellation ---------------------------------------------------

    def progress(self) -> dict:
        with self._state:
            return dict(self._progress)

    def _begin(self, view: str, total: int) -> int:
        with self._state:
            self._generation += 1
            self._progress = {
                "generation": self._generation,
                "done": 0,
                "total": total,
                "busy": True,
                "view": view,
            }
            return self._generation

    def _step(self, generation: int, done: int) -> None:
        with self._state:
            if generation != self._generation:
                raise Superseded()
            self._progress["done"] = done

    def _end(self, generation: int) -> None:
        with self._state:
            if generation == self._generation:
                self._progress["busy"] = False

    def _call(self, generation, function, *args, **kwargs):
        with self._lock:
            with self._state:
                if generation != self._generation:
                    raise Superseded()
            return function(*args, **kwargs)

    # -- views ------------------------------------------------------------------------

    def orbit(self, request: OrbitRequest) -> dict:
        """The orbit diagram's arrays (CLI keys), computed chunk by chunk."""
        n_state = len(_engine.catalog()[request.model]["state_names"])
        _engine.check_window_fits(request.n, request.samples, n_state, keep_samples=True)
        values = request.values()
        # A window smaller than a chunk is one chunk of its own size (rounded up to 16),
        # not padded to a whole one: windows of one size share one program either way.
        chunks = _chunks(values, min(self.orbit_chunk, -(-request.n // 16) * 16))
        return self._in_chunks(
            "orbit",
            request,
            chunks,
            lambda part: (_engine.orbit_chunk, request.model, request.axis, part, request.fixed),
            total=request.n,
            members_per_value=1,
            assemble=lambda parts, counts: _assemble(parts, counts, len(parts[0][request.axis])),
        )

    def map(self, request: MapRequest) -> dict:
        """The map's arrays (CLI keys, rows = axis_y), computed a block of rows at a time."""
        _engine.check_window_fits(request.nx * request.ny, request.samples, 0, keep_samples=False)
        ys, xs = request.ys(), request.xs()
        rows = min(max(1, -(-self.map_chunk // request.nx)), request.ny)
        return self._in_chunks(
            "map",
            request,
            _chunks(ys, rows),
            lambda part: (
                _engine.map_chunk,
                request.model,
                request.axis_y,
                part,
                request.axis_x,
                xs,
                request.fixed,
            ),
            total=request.members,
            members_per_value=request.nx,
            assemble=lambda parts, counts: _assemble(parts, counts, rows, keep={request.axis_x}),
        )

    def _in_chunks(self, view, request, chunks, call, *, total, members_per_value, assemble):
        """A window's arrays: the library call `call(part)` (function, then positional
        arguments) with the request's sweep options, for each (part, used) of `chunks`,
        progress counted up to `total` (`members_per_value` a value) and a newer view
        checked for between chunks; the parts joined by `assemble(parts, counts)` and
        remembered."""
        generation = self._begin(view, total)
        try:
            parts, counts, done = [], [], 0
            for part, used in chunks:
                self._step(generation, done)
                parts.append(
                    self._call(
                        generation,
                        *call(part),
                        transient=request.transient,
                        samples=request.samples,
                        lyapunov=request.lyapunov,
                    )
                )
                counts.append(used)
                done += used * members_per_value
                self._step(generation, done)
            arrays = assemble(parts, counts)
        finally:
            self._end(generation)
        self._remember(request.key(), arrays)
        return arrays

    def point(self, request: PointRequest) -> dict:
        """A clicked point's orbit (waits for the chunk in progress, cancels nothing)."""
        with self._lock:
            return _engine.point_orbit(
                request.model, request.values, transient=request.transient, samples=request.samples
            )

    def whole(self, view: str, request, compute, *, total: int):
        """An attractor view: `compute(request)` as one library call (module docstring);
        a result remembered for the same request is returned without computing.

        **Raises:** `Superseded` when a newer view was asked for before it started or
        while it ran (its result is remembered all the same).
        """
        generation = self._begin(view, total)
        try:
            with self._state:
                result = self._results.get(request.key())
            if result is None:
                result = self._call(generation, compute, request)
                self._remember(request.key(), result)
            self._step(generation, total)
        finally:
            self._end(generation)
        return result

    def warm_up(self, model: str, values: dict, *, transient: int, samples: int) -> None:
        """Compile the click's programs for these settings (run in the background by
        `jaxpend explore`, so that the first click answers at once). It takes no lock:
        it is compilation, mostly, and the page's first window compiles meanwhile."""
        _engine.point_orbit(model, values, transient=transient, samples=samples)

    # -- downloads --------------------------------------------------------------------

    def _remember(self, key, arrays) -> None:
        with self._state:
            self._results[key] = arrays
            while len(self._results) > 4:
                self._results.pop(next(iter(self._results)))

    def arrays_for(self, request) -> dict:
        """The window's arrays: remembered from the page's last requests, else computed."""
        with self._state:
            arrays = self._results.get(request.key())
        if arrays is not None:
            return arrays
        return self.orbit(request) if isinstance(request, OrbitRequest) else self.map(request)


def npz_bytes(arrays: dict) -> bytes:
    """`np.savez` into memory: a download never touches the server's disk."""
    buffer = io.BytesIO()
    np.savez(buffer, **arrays)
    return buffer.getvalue()


def _chunks(values: np.ndarray, size: int):
    """Pieces of exactly `size` values (the last padded with its last value), and how
    many of each are real."""
    for start in range(0, len(values), size):
        part = values[start : start + size]
        used = len(part)
        if used < size:
            part = np.concatenate([part, np.full(size - used, part[-1])])
        yield part, used


def _assemble(parts: list, used: list, padded: int, keep=frozenset()) -> dict:
    """The chunks' arrays as one window: every per-point array (first axis of the
    chunk's padded length) trimmed and concatenated; names in `keep` (the other axis of
    a map), fixed values and metadata taken from the first chunk."""
    out = {}
    for key, first in parts[0].items():
        first = np.asarray(first)
        if key not in keep and first.ndim >= 1 and first.shape[0] == padded:
            out[key] = np.concatenate([np.asarray(p[key])[:n] for p, n in zip(parts, used)])
        else:
            out[key] = first
    return out
