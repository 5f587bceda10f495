"""The sweep engine: a grid of independent members, in chunks, on every local device.

A `Grid` is flattened (C order) into one batch of `grid.size` members and processed in
chunks of a fixed size `chunk_size`. `run_sweep` puts the parts together:

- **Fixed shapes.** The last chunk is padded (by repeating its last member), so every
  chunk has the same shape and the kernel compiles once per sweep, and once per process
  for equal kernels (a hashable kernel is a static argument of one jitted function).
- **Devices** (`executor.py`). Each chunk is sharded along the batch over the local
  devices; the chunk size is a multiple of 8 x the device count.
- **Processes.** Under `jax.distributed` (several hosts), chunk i is computed by process
  i mod process_count on its own local devices, and written to the checkpoint
  directory, which must be on a filesystem every process sees; after a barrier every
  process assembles the result from the chunk files. A process that fails or stops
  answering ends the others' sweep with a `DistributedError`.
- **Memory.** The result, `grid.size x sum(trailing sizes)`, is checked against the
  available host memory before any work starts, and refused with the numbers if it
  does not fit (`TooLargeError`). The chunk size is sized to `memory_fraction` of the
  available device memory (host memory for CPU devices) unless given.
- **Checkpoints** (`checkpoint.py`). With `checkpoint=DIR`, every finished chunk is
  written to DIR atomically after a manifest recording the sweep's fingerprint; the
  process running the sweep holds DIR's lock. Killing the process loses at most the
  chunks in flight; `resume=True` loads the finished chunks and computes the rest with
  the recorded chunk size, so the result is bit-identical to an uninterrupted run on the
  same machine.
- **Stores** (`zarr_store.py`). With `store=OUT.zarr` the result is never held in
  memory: each finished chunk is written into the Zarr store, which is its own
  checkpoint (`resume=True` continues from the chunks present), chunks laid out so that
  each is one Zarr chunk of every output (`layout.py`). Memory holds a few chunks, and
  that is what the up-front check counts (`whole_in_memory` for a question whose finish
  reads every output at once). `worker=(i, n)` computes only the chunks c with
  c mod n == i, beside other workers and with no lockstep between them (with `resume`,
  then every chunk still missing); the processes of a `jax.distributed` run share one
  store the same way.
- **Progress** (`progress.py`). A tqdm bar counts members; without a TTY on stderr,
  plain lines with the time left; `quiet=True` for none. Long chunks move it from
  within (`executor.py`, "Segments").
"""

import itertools
import math
from collections.abc import Callable, Mapping

import jax
import numpy as np

from .._core.defaults import LANES
from .._core.errors import DistributedError, InputError
from .._core.memory import available_device_memory, check_fits_in_memory, format_bytes
from .checkpoint import CheckpointStore, discard_checkpoint, fingerprint_of
from .executor import ChunkExecutor
from .grid import Grid
from .layout import aligned_layout, round_up
from .progress import Progress

__all__ = [
    "run_sweep",
    "plan_chunk_size",
    "result_bytes",
    "discard_checkpoint",
    "fingerprint_of",
]

# Device memory per member beyond its outputs: the solver's stages (13 for Dopri8) of a
# 2-component state in float64, plus the parameters, ~ 1 KiB; rounded up.
_WORK_BYTES_PER_MEMBER = 4096
# The outputs are held several times on the device while a chunk is computed (the
# scanned samples, the unwrapped and wrapped angles, the differences for the period test).
_OUTPUT_COPIES = 4
# Chunks of a streamed sweep held on the host at once: the one computing (its outputs
# come back here), the one being written, the one being prepared.
_IN_FLIGHT = 3
# Largest default chunk per device: beyond ~8192 members a batch is no faster per member
# on CPU (docs/explorer.md), and smaller chunks checkpoint and report progress more often.
_MAX_DEFAULT_CHUNK = 16384


def _normalise_outputs(outputs: Mapping) -> dict:
    spec = {}
    for name, (trailing, dtype) in outputs.items():
        spec[name] = (tuple(int(n) for n in trailing), np.dtype(dtype))
    if not spec:
        raise InputError("outputs must name at least one output")
    return spec


def result_bytes(n_points: int, outputs: Mapping) -> int:
    """Bytes of the result of a sweep of `n_points` members with these outputs."""
    spec = _normalise_outputs(outputs)
    per_member = sum(math.prod(trailing) * dtype.itemsize for trailing, dtype in spec.values())
    return int(n_points) * per_member


def plan_chunk_size(
    n_points: int,
    outputs: Mapping,
    *,
    chunk_size: int | None = None,
    memory_fraction: float = 0.25,
    devices=None,
) -> int:
    """The chunk size: `chunk_size` (or one sized to `memory_fraction` of the device
    memory), at most the grid, rounded up to a multiple of 8 x the device count."""
    devices = list(jax.local_devices() if devices is None else devices)
    n_devices = len(devices)
    if chunk_size is not None:
        if isinstance(chunk_size, bool) or int(chunk_size) != chunk_size or chunk_size < 1:
            raise InputError(f"chunk_size must be an integer >= 1, got {chunk_size!r}")
        chunk = int(chunk_size)
    else:
        if not 0 < memory_fraction <= 1:
            raise InputError(f"memory_fraction must be in (0, 1], got {memory_fraction!r}")
        per_member = _OUTPUT_COPIES * result_bytes(1, outputs) + _WORK_BYTES_PER_MEMBER
        budget = memory_fraction * available_device_memory(devices) * n_devices
        chunk = max(1, min(int(budget // per_member), _MAX_DEFAULT_CHUNK * n_devices))
    chunk = min(chunk, n_points)
    quantum = n_devices * LANES  # no member in a scalar remainder loop
    return -(-chunk // quantum) * quantum


def _sync(name: str) -> None:
    """A barrier of every process of a `jax.distributed` run."""
    from jax.experimental import multihost_utils

    multihost_utils.sync_global_devices(name)


def run_sweep(
    grid: Grid,
    kernel: Callable,
    *,
    outputs: Mapping,
    chunk_size: int | None = None,
    memory_fraction: float = 0.25,
    checkpoint: str | None = None,
    resume: bool = False,
    fingerprint=None,
    quiet: bool = False,
    desc: str = "sweep",
    store: str | None = None,
    worker: tuple[int, int] | None = None,
    labels: Mapping | None = None,
    whole_in_memory: bool = False,
) -> dict:
    """Evaluate `kernel` on every point of `grid`, chunk by chunk, on all local devices.

    **Arguments:**

    - `grid`: the `Grid` of parameters and initial states.
    - `kernel`: `kernel(model, y0) -> {name: array (n, *trailing)}`, a pure jit-able
      function of one chunk (`model` of the grid's model class with 1-D parameters of
      length n, `y0` of shape (n_state, n)); a `SweepKernel`, typically. Members
      must be independent. Make it hashable by value (a frozen dataclass) so that
      equal kernels share one compile.
    - `outputs`: `{name: (trailing_shape, dtype)}` of the kernel's outputs.
    - `chunk_size`: members per chunk (default: sized to `memory_fraction` of the
      device memory, at most 16384 per device); rounded up to a multiple of 8 x the
      number of local devices (no member falls in a scalar remainder loop).
    - `memory_fraction`: share of the available device memory a chunk may use (0.25).
    - `checkpoint`: directory for per-chunk checkpoints (default None: none).
    - `resume`: continue the sweep recorded in `checkpoint` (default False).
    - `fingerprint`: JSON-able description of everything else that determines the
      results (kernel options); with the grid and the outputs it identifies the sweep.
    - `quiet`: no progress output (default False). `desc`: the progress label.
    - `store`: a Zarr store (`OUT.zarr`) to stream the result into instead of memory
      (module docstring); `labels` its Dataset's description (`labels.py`), and
      `whole_in_memory` when the caller will read every output at once afterwards.
    - `worker`: `(i, n)`, compute only this worker's share of the store's chunks.

    **Returns:** `{name: np.ndarray of shape (*grid.shape, *trailing)}`; with a store,
    the store's arrays of that shape (Zarr arrays, read when indexed).

    **Raises:** `TooLargeError` if the result would not fit in the available host memory
    (before any work); `InputError` for a bad chunk size; `CheckpointMismatchError` if
    `checkpoint` holds an unfinished sweep and `resume` is False, or a different sweep;
    `CheckpointBusyError` while another process runs the sweep of `checkpoint`;
    `CheckpointError` for a damaged checkpoint; `DistributedError` when a process of a
    `jax.distributed` run fails.
    """
    if not isinstance(grid, Grid):
        raise InputError(f"grid must be a jaxpend.Grid, got {type(grid).__name__}")
    spec = _normalise_outputs(outputs)
    n_points = grid.size
    if store is None and worker is not None:
        raise InputError("worker=(i, n) needs a store (store='OUT.zarr') the workers share")
    if store is None or whole_in_memory:
        check_fits_in_memory(
            result_bytes(n_points, spec),
            f"{n_points} points x {format_bytes(result_bytes(1, spec))} each",
            advice="use fewer points or fewer samples"
            + ("" if store is not None else ", or stream it into a .zarr store"),
        )
    devices = jax.local_devices()
    chunk = plan_chunk_size(
        n_points, spec, chunk_size=chunk_size, memory_fraction=memory_fraction, devices=devices
    )
    description = {
        "grid": grid.describe(),
        "outputs": {k: [list(t), d.str] for k, (t, d) in spec.items()},
        "kernel": fingerprint,
    }
    if store is not None:
        if checkpoint is not None:
            raise InputError("a store is its own checkpoint: give store or checkpoint, not both")
        if labels is None:
            raise InputError("a store needs its Dataset's description (labels=)")
        sweep = {"description": description, "digest": fingerprint_of(description)}
        return _streamed(
            grid, kernel, spec, store, sweep, labels, chunk, devices, resume, worker, quiet, desc
        )
    n_processes, process = jax.process_count(), jax.process_index()
    if n_processes > 1 and checkpoint is None:
        raise InputError(
            "a sweep over several processes (jax.distributed) needs a checkpoint "
            "directory on a shared filesystem"
        )
    store = CheckpointStore(checkpoint) if checkpoint is not None else None
    try:
        if store is not None and process == 0:
            store.lock()  # before anything is read or written
        chunk, finished = _open_checkpoint(
            store, description, chunk, n_points, resume, n_processes, process
        )
        if chunk % len(devices):
            raise InputError(
                f"chunk_size {chunk} (from the checkpoint) is not a multiple of the "
                f"{len(devices)} local devices; resume with the original device count"
            )
        results = _computed(grid, kernel, spec, chunk, devices, store, finished, quiet, desc)
    finally:
        if store is not None:
            store.close()
    # A tuple, not *args: numpy refuses reshape() of a scalar grid without output axes.
    return {name: array.reshape((*grid.shape, *spec[name][0])) for name, array in results.items()}


def _open_checkpoint(store, description, chunk, n_points, resume, n_processes, process):
    """(chunk size, finished chunk indices): from the checkpoint when there is one."""
    if store is None:
        return chunk, set()
    settings = dict(
        description=description,
        digest=fingerprint_of(description),
        chunk_size=chunk,
        n_points=n_points,
        n_chunks=-(-n_points // chunk),
    )
    finished = set()
    if process == 0:
        chunk, finished = store.open(resume=resume, writer=True, **settings)
    if n_processes > 1:
        # Process 0 alone creates (or refuses) the manifest; the others read it once
        # it is there, as a resume would.
        _in_step(_sync, "jaxpend-sweep-manifest")
        if process != 0:
            chunk, finished = store.open(resume=True, writer=False, **settings)
    return chunk, finished


def _in_step(function, *args):
    """`function(*args)` in a distributed run, a failed peer reported as such."""
    try:
        return function(*args)
    except jax.errors.JaxRuntimeError as error:
        raise DistributedError(
            f"a process of the distributed run failed or stopped answering ({error}); "
            "restart every process"
        ) from error


def _computed(grid, kernel, spec, chunk, devices, store, finished, quiet, desc) -> dict:
    """The flat result arrays: finished chunks loaded, this process's others computed,
    and (several processes) the other processes' chunks read back."""
    n_points = grid.size
    n_chunks = -(-n_points // chunk)
    n_processes, process = jax.process_count(), jax.process_index()
    results = {
        name: np.empty((n_points, *trailing), dtype) for name, (trailing, dtype) in spec.items()
    }
    executor = ChunkExecutor(grid, kernel, spec, chunk, devices)

    def load(index):
        start, stop = executor.bounds(index)
        for name, array in store.load(index, spec).items():
            results[name][start:stop] = array

    for index in sorted(finished):
        load(index)
    mine = [i for i in range(n_chunks) if i % n_processes == process]
    todo = [i for i in mine if i not in finished]

    # Progress counts this process's share of the grid.
    _run_chunks(executor, todo, results, store, mine, finished, desc, quiet)
    if n_processes > 1:
        _in_step(_sync, "jaxpend-sweep-done")
        for index in range(n_chunks):
            if index % n_processes != process and index not in finished:
                load(index)
        # Every process has read every chunk before any returns: process 0 then writes
        # the result and deletes the checkpoint, which must not happen under a reader.
        _in_step(_sync, "jaxpend-sweep-assembled")
    return results


def _run_chunks(executor, todo, results, store, counted, finished, desc, quiet) -> None:
    """`executor.run` over the chunks `todo`, under a progress bar over the points of the
    chunks `counted`, those of the `finished` ones among them counted from the start."""

    def points(indices):
        return sum(stop - start for start, stop in map(executor.bounds, indices))

    progress = Progress(
        points(counted), desc, quiet, initial=points(i for i in counted if i in finished)
    )
    try:
        executor.run(todo, results, store, progress)
    finally:
        progress.close()


def _check_streamed_memory(layout, spec, quantum) -> None:
    """The up-front check of a streamed sweep: the chunks held at once, not the result."""
    members = round_up(layout.members, quantum)
    check_fits_in_memory(
        _IN_FLIGHT * result_bytes(members, spec),
        f"{_IN_FLIGHT} chunks of {members} points x {format_bytes(result_bytes(1, spec))} "
        "held at once",
        advice="use a smaller chunk_size (--chunk-size) or fewer samples",
    )


def _streamed(grid, kernel, spec, path, sweep, labels, chunk, devices, resume, worker, quiet, desc):
    """A sweep into the Zarr store `path` (module docstring): this process's share of
    its missing chunks, written as they finish; the store's arrays."""
    from .zarr_store import ZarrStore

    n_processes, process = jax.process_count(), jax.process_index()
    if worker is not None and n_processes > 1:
        raise InputError("worker=(i, n) and jax.distributed are two ways to share a sweep; use one")
    quantum = len(devices) * LANES
    store = ZarrStore(path)
    opening = dict(
        sweep=sweep,
        layout=aligned_layout(grid.shape, chunk),
        labels=labels,
        coords=dict(grid.axes),
        spec=spec,
        resume=resume,
        worker=worker is not None,
    )
    _check_streamed_memory(opening["layout"], spec, quantum)
    try:
        if process == 0:
            finished = store.open(**opening)
        if n_processes > 1:
            _in_step(_sync, "jaxpend-store-made")  # process 0 made it, or refused
            if process:
                finished = store.open(**opening, process=process)
        layout = store.layout
        _check_streamed_memory(layout, spec, quantum)
        executor = ChunkExecutor(
            grid, kernel, spec, round_up(layout.members, quantum), devices, layout
        )
        share, shares = worker if worker is not None else (process, n_processes)
        mine = [i for i in range(layout.n_chunks) if i % shares == share]
        others = [i for i in range(layout.n_chunks) if i % shares != share and i not in finished]
        if not (resume and worker is not None):
            others = []
        # The others' chunks last, each only if no one has finished it meanwhile.
        todo = itertools.chain(
            (i for i in mine if i not in finished), (i for i in others if not store.done(i))
        )
        _run_chunks(executor, todo, None, store, (*mine, *others), finished, desc, quiet)
        if n_processes > 1:
            _in_step(_sync, "jaxpend-store-done")
    finally:
        store.close()
    return store.arrays(spec)
