"""A sweep streamed into a Zarr store: the result, and its own checkpoint.

`OUT.zarr/` (Zarr format 3) holds

- the Dataset itself: the grid's axes as coordinates, one array per output of the
  grid's shape and its trailing axes, each with its `dimension_names` and attributes,
  and the Dataset's attributes on the root group (all from the sweep's description,
  `labels.py`), so `xarray.open_zarr` reads it as it is. Every chunk of the sweep is one
  Zarr chunk of every output (`layout.AlignedLayout`); missing chunks read as NaN (and
  status -1) until they are written;
- `_jaxpend/`, a group of its own that xarray does not read: its attributes hold the
  manifest (format version, the sweep's fingerprint, its description, the grid's shape
  and the chunk layout); `done/chunk-NNNNNN`, a marker per finished chunk; `complete`,
  once every chunk is done and the question's finish has added its arrays (the basins'
  labels); `lock`.

How several writers stay safe, whether they are workers (`worker=(i, n)`, `--worker
i/n`: any number of independent processes, on any hosts that see the store) or the
processes of one `jax.distributed` run:

- **Creation.** The store's skeleton (metadata, coordinates, empty outputs) is made in
  a temporary directory beside it and renamed into place, which is atomic: of several
  processes that start at once, one store wins, and the others delete only their own
  temporary directory and use it.
- **Fingerprint.** Every process checks the manifest's fingerprint (grid, outputs and
  kernel settings) against its own sweep before it writes anything, and is refused,
  naming what differs, when it is another sweep's store.
- **Disjoint chunks.** A chunk is written whole, into Zarr chunk files that no other
  chunk touches, so two writers never write into one file.
- **Done markers.** A chunk counts as finished only once its marker exists, written
  atomically (a temporary file, fsynced, renamed) after its data. A chunk half written
  by a killed worker has no marker and is computed again, overwriting it whole. Data
  written by a process that is killed stays in the operating system's page cache, so a
  marker is never ahead of its data; a host that crashes may need the chunks of its last
  seconds recomputed, which deleting their markers does.
- **Nothing is deleted.** No process removes anything from a store but its own
  temporary files; the finish's arrays are each written beside it and renamed in.
- **The lock.** A run that is not a worker holds `_jaxpend/lock` exclusively (one such
  run per store, as for an npz checkpoint); workers hold it shared, so they run side by
  side but never beside a plain run.
"""

import datetime
import json
import os
import shutil
import socket

import numpy as np

from .._core.errors import CheckpointBusyError, CheckpointError
from .._core.file_lock import FileLock
from .._core.files import write_text_atomic
from .._core.labelled import require
from .checkpoint import CheckpointMismatchError, differing
from .layout import AlignedLayout

__all__ = ["ZarrStore", "is_store", "META"]

META = "_jaxpend"
_FORMAT_VERSION = 1
_STATUS_MISSING = -1  # the status of a member whose chunk is not written yet


def is_store(path: str) -> bool:
    """Whether `path` is a sweep store of jaxpend's (a Zarr store with its manifest)."""
    return os.path.exists(os.path.join(path, META, "zarr.json"))


def _fill(name: str, dtype: np.dtype):
    if name == "status":
        return _STATUS_MISSING
    if dtype.kind in "fc":
        return np.nan
    return False if dtype.kind == "b" else 0


def _token() -> str:
    """A name no other writer (process, thread, host) picks."""
    import secrets

    return f"{socket.gethostname()}-{os.getpid()}-{secrets.token_hex(4)}"


def _stamp() -> str:
    started = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
    return f"process {os.getpid()} on {socket.gethostname()}, {started}\n"


class ZarrStore:
    """The Zarr store of one sweep (module docstring): `open` creates or checks it,
    `save(index, arrays)` writes a finished chunk and its marker, `arrays()` opens the
    outputs, `add_arrays` and `mark_complete` finish it."""

    def __init__(self, path: str):
        self.path = str(path)
        self.meta = os.path.join(self.path, META)
        self._lock = FileLock(os.path.join(self.meta, "lock"))
        self._group = None
        self.layout = None

    # ------------------------------------------------------------------ state

    def manifest(self) -> dict | None:
        path = os.path.join(self.meta, "zarr.json")
        if not os.path.exists(path):
            return None
        try:
            with open(path) as file:
                manifest = json.load(file)["attributes"]["manifest"]
            manifest["fingerprint"], tuple(manifest["shape"])  # noqa: B018 (must be there)
        except (OSError, ValueError, KeyError, TypeError) as error:
            raise CheckpointError(
                f"the manifest of store {self.path!r} is damaged ({type(error).__name__}: "
                f"{error}); delete the store to start the sweep again"
            ) from None
        return manifest

    def finished(self) -> set:
        try:
            names = os.listdir(os.path.join(self.meta, "done"))
        except FileNotFoundError:
            return set()
        return {int(n[len("chunk-") :]) for n in names if n.startswith("chunk-")}

    def complete(self) -> bool:
        return os.path.exists(os.path.join(self.meta, "complete"))

    def n_chunks(self) -> int:
        manifest = self.manifest()
        return AlignedLayout(tuple(manifest["shape"]), **manifest["layout"]).n_chunks

    def done(self, index: int) -> bool:
        return os.path.exists(self._marker(index))

    def _marker(self, index: int) -> str:
        return os.path.join(self.meta, "done", f"chunk-{index:06d}")

    # ------------------------------------------------------------------ the lock

    def lock(self, *, shared: bool) -> None:
        """Hold the store's lock, exclusively (a plain run) or shared (a worker).

        **Raises:** `CheckpointBusyError` while a run that excludes this one holds it.
        """
        owner = self._lock.acquire(_stamp(), shared=shared)
        if owner is not None:
            lines = owner.strip().splitlines()
            who = lines[-1] if lines else "another process"
            raise CheckpointBusyError(
                f"store {self.path!r} is in use by {who}: "
                + (
                    "a plain run excludes workers; wait for it to finish"
                    if shared
                    else "workers or another run are writing it; wait for them to finish, or "
                    "run this as one of them (--worker I/N)"
                )
            )

    def close(self) -> None:
        self._lock.release()

    # ------------------------------------------------------------------ opening

    def open(self, *, sweep, layout, labels, coords, spec, resume, worker, process=0):
        """Create the store (or find it), check that it is this sweep's, and return the
        indices of its finished chunks; `self.layout` is then the store's own.

        - `sweep`: {"description", "digest"} of the sweep; `layout`: the
          `AlignedLayout` a new store gets; `labels`: the Dataset's description;
          `coords` {name: values}; `spec` {output: (trailing, dtype)}.
        - `resume`: continue a store that exists; `worker`: a worker finds the store
          others made, and runs beside them (a shared lock). `process`: this process's
          index in a `jax.distributed` run: process 0 makes the store and holds the
          lock, the others find it made.

        **Raises:** `CheckpointMismatchError` for another sweep's store, or one that
        exists when neither `resume` nor `worker` is given; `CheckpointBusyError` (see
        `lock`); `CheckpointError` for a damaged manifest.
        """
        made = False
        if self.manifest() is None:
            if os.path.exists(self.path) and os.listdir(self.path):
                raise CheckpointMismatchError(
                    f"{self.path!r} exists and is not a jaxpend sweep store; choose another "
                    "--out or delete it"
                )
            if process:
                raise CheckpointError(f"store {self.path!r} was not created by process 0")
            made = self._create(sweep, layout, labels, coords, spec)
        manifest = self.manifest()
        if manifest["fingerprint"] != sweep["digest"]:
            raise CheckpointMismatchError(
                f"store {self.path!r} holds a sweep with different parameters (differing: "
                f"{differing(manifest.get('description', {}), sweep['description'])}); rerun "
                "with the original parameters, or write to another store"
            )
        if not process:
            self.lock(shared=worker)
        finished = self.finished()
        if not made and not (resume or worker or process):
            total = AlignedLayout(tuple(manifest["shape"]), **manifest["layout"]).n_chunks
            state = "every chunk" if self.complete() else f"{len(finished)} of {total} chunks"
            self.close()
            raise CheckpointMismatchError(
                f"store {self.path!r} already holds this sweep ({state} done); pass resume=True "
                "(--resume) to continue it, or write to another store"
            )
        self.layout = AlignedLayout(tuple(manifest["shape"]), **manifest["layout"])
        return finished

    def _create(self, sweep, layout, labels, coords, spec) -> bool:
        """Make the skeleton beside the store and rename it into place; False when
        another process's skeleton got there first."""
        zarr = require("zarr")
        temporary = f"{self.path}.tmp-{_token()}"
        try:
            root = zarr.open_group(temporary, mode="w-", zarr_format=3, attributes=labels["attrs"])
            for name, entry in labels["coords"].items():
                values = np.asarray(coords[name])
                array = root.create_array(
                    name,
                    shape=values.shape,
                    dtype=values.dtype,
                    chunks=values.shape or None,
                    dimension_names=entry["dims"],
                    attributes=entry["attrs"],
                    fill_value=np.nan,
                )
                array[...] = values
            for name, (trailing, dtype) in spec.items():
                entry = labels["variables"][name]
                root.create_array(
                    name,
                    shape=(*layout.shape, *trailing),
                    dtype=dtype,
                    chunks=layout.zarr_chunks(trailing),
                    dimension_names=entry["dims"],
                    attributes=entry["attrs"],
                    fill_value=_fill(name, np.dtype(dtype)),
                )
            manifest = {
                "version": _FORMAT_VERSION,
                "fingerprint": sweep["digest"],
                "description": sweep["description"],
                "shape": list(layout.shape),
                "layout": layout.describe(),
            }
            root.create_group(META, attributes={"manifest": manifest})
            os.makedirs(os.path.join(temporary, META, "done"))
            os.rename(temporary, self.path)
            return True
        except OSError:
            if self.manifest() is None:
                raise
            return False  # another process made the store first
        finally:
            shutil.rmtree(temporary, ignore_errors=True)

    # ------------------------------------------------------------------ the chunks

    def _output(self, name):
        if self._group is None:
            self._group = require("zarr").open_group(self.path, mode="r+", zarr_format=3)
        return self._group[name]

    def save(self, index: int, arrays: dict) -> None:
        """Write chunk `index` (flat arrays of its members) into its region, then its
        marker."""
        region = self.layout.region(index)
        lead = tuple(s.stop - s.start for s in region) + self.layout.shape[len(region) :]
        for name, values in arrays.items():
            self._output(name)[region] = values.reshape(lead + values.shape[1:])
        write_text_atomic(self._marker(index), _stamp())

    def arrays(self, names) -> dict:
        """The outputs `names`, as Zarr arrays (read from disk when indexed)."""
        group = require("zarr").open_group(self.path, mode="r", zarr_format=3)
        return {name: group[name] for name in names}

    # ------------------------------------------------------------------ finishing

    def add_arrays(self, arrays: dict, labels: dict) -> None:
        """Add the finish's arrays (coordinates and variables of `labels` not in the
        store yet), each written beside the store and renamed in, so that a reader sees
        it whole or not at all and two finishers write it once."""
        zarr = require("zarr")
        for name, entry in (*labels["coords"].items(), *labels["variables"].items()):
            target = os.path.join(self.path, name)
            if os.path.exists(os.path.join(target, "zarr.json")):
                continue
            values = np.asarray(
                entry["values"] if "values" in entry else arrays[entry.get("key", name)]
            )
            temporary = os.path.join(self.meta, f"tmp-{name}-{_token()}")
            try:
                array = zarr.create_array(
                    temporary,
                    shape=values.shape,
                    dtype=values.dtype,
                    chunks=tuple(max(1, n) for n in values.shape) or None,
                    dimension_names=entry["dims"],
                    attributes=entry["attrs"],
                    fill_value=_fill(name, values.dtype),
                    zarr_format=3,
                )
                array[...] = values
                os.rename(temporary, target)
            except OSError:
                if not os.path.exists(os.path.join(target, "zarr.json")):
                    raise
            finally:
                shutil.rmtree(temporary, ignore_errors=True)

    def mark_complete(self) -> None:
        write_text_atomic(os.path.join(self.meta, "complete"), _stamp())
