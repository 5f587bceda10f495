"""The chunk executor: a sweep's chunks queued on the devices and collected in turn.

Each chunk is sharded along the batch over a 1-D `jax.sharding.Mesh` of the local
devices (`NamedSharding`, spec `P(..., "batch")`); fixed parameters (0-d) go to every
device whole. Members are independent, so no device waits for another and the
partitioner inserts no communication.

While chunk i runs, the host copies chunk i - 1 back, checkpoints it and prepares chunk
i + 1 (dispatch is asynchronous), so checkpointing costs no device time.

**Segments.** A chunk guessed to take long (over `SEGMENTED_FROM_SECONDS` at the
reference machine's speed) runs as the kernel's steps (`SweepKernel.start`, `advance`,
`finish`), each loop cut into segments of about `_SEGMENT_SECONDS` with the carry left on
the device, so that progress moves within it; a short chunk, the usual case, is one
program. Whether a sweep is segmented depends on its kernel and chunk size only (never
on whether anyone watches), so the library and the command line run the same programs,
and the results are the same bits either way (`_integration/one_pass.py`, "Segments").
The host queues segment s + 1 before it waits for segment s, and collects the previous
chunk once the next one's first segment is queued. A host callback inside the loop
would report progress too, but JAX never writes a program holding one to the persistent
compilation cache (docs/robustness.md, "Progress").
"""

import collections
import math
import time

import jax
import numpy as np

from .layout import UniformLayout

__all__ = ["ChunkExecutor", "SEGMENTED_FROM_SECONDS"]

# The speed guessed for a chunk before any of it has run: Dopri8 trajectory-steps per
# second on the 2-core reference CPU (benchmarks/results/scaling.md), one step of one
# vector-field evaluation per stage; a tangent vector counts as one more evaluation.
_REFERENCE_STEPS_PER_SECOND = 2.5e7
# Device time each segment of a long chunk aims at: long enough that the few dispatches
# and the wait on a small array per segment are lost in the noise, short enough for a
# live bar. The first segment is sized from the guess above, the later ones from the
# measured time of the segments before.
_SEGMENT_SECONDS = 1.0
# A chunk guessed at more than this runs in segments; a shorter one stays one program
# (no extra programs to compile).
SEGMENTED_FROM_SECONDS = 4.0
# A segment is at most this many times longer than the one before, so that one short
# measurement (a segment that waited behind another chunk, say) cannot stall the bar.
_SEGMENT_GROWTH = 4.0
# Segments queued behind the one running: the device never waits for the host, and the
# host learns of each segment as it completes.
_QUEUED = 1


def _apply(kernel, model, y0):
    return kernel(model, y0)


# One jitted entry point: `kernel` is static (hashed), so equal kernels share compiles.
_apply_jit = jax.jit(_apply, static_argnums=0)


def _batch_sharding(mesh, ndim: int):
    """Arrays with the batch last, split along it over the mesh."""
    spec = jax.sharding.PartitionSpec(*([None] * (ndim - 1)), "batch")
    return jax.sharding.NamedSharding(mesh, spec)


def _replicated(mesh):
    """Arrays held whole by every device of the mesh."""
    return jax.sharding.NamedSharding(mesh, jax.sharding.PartitionSpec())


def _batch_sharded(tree, mesh):
    # The buffers a segment hands on are made inside `start`, from no input: pinning
    # every carry array to the batch sharding keeps each segment's inputs sharded like
    # the last one's outputs, so one compiled program serves them all.
    return jax.tree_util.tree_map(
        lambda leaf: jax.lax.with_sharding_constraint(leaf, _batch_sharding(mesh, leaf.ndim)),
        tree,
    )


def _start(kernel, mesh, model, y0):
    return _batch_sharded(kernel.start(model, y0), mesh)


def _advance(kernel, loop, mesh, model, carry, start, stop):
    carry = _batch_sharded(kernel.advance(loop, model, carry, start, stop), mesh)
    # The carry is donated to the next segment before the host waits for this one, so
    # the host waits on this small piece of the state instead.
    return carry, carry.y[0, :1]


def _finish(kernel, model, carry):
    return kernel.finish(model, carry)


# The steps of a segmented chunk; the bounds `start`, `stop` are traced, so a sweep
# compiles each step once, whatever its segments.
_start_jit = jax.jit(_start, static_argnums=(0, 1))
_advance_jit = jax.jit(_advance, static_argnums=(0, 1, 2), donate_argnums=4)
_finish_jit = jax.jit(_finish, static_argnums=0)


def _segmentable(kernel) -> bool:
    return all(hasattr(kernel, name) for name in ("loops", "start", "advance", "finish"))


def _guessed_seconds(kernel, chunk: int) -> float:
    """A chunk's time at the reference machine's speed, from the kernel's `loops`."""
    steps = sum(periods * cost for periods, cost in kernel.loops)
    return chunk * steps / _REFERENCE_STEPS_PER_SECOND


class _SegmentClock:
    """Segment lengths of about `_SEGMENT_SECONDS`, from the latest measured speed.

    Work is counted in the kernel's cost units (a period of a loop costs that loop's
    `cost`, for the whole chunk); `seconds_per_unit` starts at the reference guess.
    """

    def __init__(self, seconds_per_unit: float):
        self.seconds_per_unit = seconds_per_unit
        self.units = math.inf  # the last segment's work: no cap on the first
        self.last_done = -math.inf

    def periods(self, cost: int) -> int:
        units = min(_SEGMENT_SECONDS / self.seconds_per_unit, _SEGMENT_GROWTH * self.units)
        periods = max(1, int(units // cost))
        self.units = periods * cost
        return periods

    def observe(self, units: int, queued_at: float) -> None:
        """A segment of `units`, queued at `queued_at`, has just completed."""
        now = time.perf_counter()
        # It ran from when it was queued, or from when the one before it completed.
        seconds = now - max(queued_at, self.last_done)
        self.last_done = now
        if seconds > 0:
            self.seconds_per_unit = seconds / units


def _pad(array: np.ndarray, size: int) -> np.ndarray:
    """Pad the last (batch) axis to `size` by repeating the last member."""
    missing = size - array.shape[-1]
    if missing == 0:
        return array
    return np.concatenate([array, np.repeat(array[..., -1:], missing, axis=-1)], axis=-1)


class ChunkExecutor:
    """Runs chunks of `chunk` members of `grid` through `kernel` on `devices`.

    `spec` is the outputs' `{name: (trailing, dtype)}`. `run(indices, results, store,
    progress)` computes the chunks `indices` in turn, writes each into `results` (flat
    arrays over the whole grid; None for a sweep streamed into a store) and, with a
    store (`CheckpointStore`, `ZarrStore`), to disk. `layout` says which members each
    chunk holds (`layout.py`; default: runs of `chunk`); `chunk` is the size every chunk
    is computed at (padded), a multiple of 8 x the device count.
    """

    def __init__(self, grid, kernel, spec, chunk: int, devices, layout=None):
        self.grid, self.kernel, self.spec, self.chunk = grid, kernel, spec, chunk
        self.layout = UniformLayout(grid.size, chunk) if layout is None else layout
        self.mesh = jax.sharding.Mesh(np.asarray(devices), ("batch",))
        self.clock = None
        if _segmentable(kernel):
            guess = _guessed_seconds(kernel, chunk)
            if guess > SEGMENTED_FROM_SECONDS:
                self.clock = _SegmentClock(guess / sum(p * c for p, c in kernel.loops))

    @property
    def segmented(self) -> bool:
        return self.clock is not None

    def bounds(self, index: int) -> tuple[int, int]:
        return self.layout.bounds(index)

    def inputs(self, start: int, stop: int):
        """The chunk's model and initial state, padded and placed on the devices."""
        model, y0 = self.grid.model_and_state(start, stop)
        mesh, chunk = self.mesh, self.chunk
        # Axis parameters are split over the devices with the batch; fixed ones (0-d)
        # go to every device.
        model = jax.tree_util.tree_map(
            lambda leaf: (
                jax.device_put(_pad(np.asarray(leaf), chunk), _batch_sharding(mesh, leaf.ndim))
                if np.ndim(leaf)
                else jax.device_put(leaf, _replicated(mesh))
            ),
            model,
        )
        return model, jax.device_put(_pad(y0, chunk), _batch_sharding(mesh, y0.ndim))

    def _in_segments(self, model, y0, members, on_queued, progress):
        """Queue the chunk's steps, segment by segment, moving the bar as they complete."""
        kernel, mesh, clock = self.kernel, self.mesh, self.clock
        loops = [(loop, p, cost) for loop, (p, cost) in enumerate(kernel.loops) if p > 0]
        total = sum(p * cost for _, p, cost in loops)
        carry = _start_jit(kernel, mesh, model, y0)
        queued = collections.deque()
        done = 0
        for loop, periods, cost in loops:
            position = 0
            while position < periods:
                stop = min(periods, position + clock.periods(cost))
                carry, marker = _advance_jit(kernel, loop, mesh, model, carry, position, stop)
                queued.append((marker, (stop - position) * cost, time.perf_counter()))
                position = stop
                on_queued()
                while len(queued) > _QUEUED:
                    marker, units, queued_at = queued.popleft()
                    marker.block_until_ready()
                    clock.observe(units, queued_at)
                    done += units
                    progress.partial(members * done / total)
        # The last segment is waited for by `collect`, with the outputs.
        return _finish_jit(kernel, model, carry)

    def dispatch(self, index: int, on_queued, progress):
        """Queue chunk `index`; `on_queued()` runs once its first work is queued."""
        start, stop = self.bounds(index)
        model, y0 = self.inputs(start, stop)
        if self.clock is None:
            out = _apply_jit(self.kernel, model, y0)
            on_queued()
        else:
            out = self._in_segments(model, y0, stop - start, on_queued, progress)
        return index, out

    def collect(self, pending, results, store) -> int:
        """Copy a dispatched chunk's outputs into `results` (and the store); return its
        number of members.

        **Raises:** `RuntimeError` when the kernel broke its promise of `outputs` (a
        bug in the kernel, not in the input).
        """
        index, out = pending
        start, stop = self.bounds(index)
        missing = set(self.spec) - set(out)
        if missing:
            raise RuntimeError(f"kernel did not return the outputs {sorted(missing)}")
        arrays = {}
        for name, (trailing, dtype) in self.spec.items():
            array = np.asarray(out[name])
            if array.shape != (self.chunk, *trailing):
                raise RuntimeError(
                    f"kernel output {name!r} has shape {array.shape}, expected "
                    f"{(self.chunk, *trailing)}"
                )
            arrays[name] = array[: stop - start].astype(dtype, copy=False)
            if results is not None:
                results[name][start:stop] = arrays[name]
        if store is not None:
            store.save(index, arrays)
        return stop - start

    def run(self, indices, results, store, progress) -> None:
        """Compute the chunks `indices`, one queued while the one before is collected."""
        pending = []

        def collect_pending():
            # The device computes the chunk just queued while the host copies,
            # checkpoints and builds the next inputs.
            while pending:
                progress.finished(self.collect(pending.pop(), results, store))

        for index in indices:
            current = self.dispatch(index, collect_pending, progress)
            collect_pending()
            pending.append(current)
        collect_pending()
