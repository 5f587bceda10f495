"""A sweep's checkpoint: its finished chunks on disk, and the lock of the process running it.

The directory holds

- `manifest.json`: the sweep's fingerprint (a SHA-256 of its grid, outputs and kernel
  settings), its description and its chunk size, written before the first chunk;
- `chunk-NNNNNN.npz`: every finished chunk's outputs, each written atomically (a
  temporary file, fsynced, then renamed), so a chunk file is absent or complete;
- `lock`: an advisory lock (`fcntl.flock`) held for the length of the sweep by the
  process that writes the manifest, with its process id, host and start time inside.

A second process on the same checkpoint is refused while the first holds the lock
(`CheckpointBusyError`, naming it), whether or not it asks to resume, before it reads
or writes anything; so two runs never interleave their chunks. The operating system
drops the lock when its process ends, however it ends (kill -9 included), so a crashed
sweep can always be resumed. A checkpoint written by a different sweep, or one left
unfinished when `resume` was not asked for, is refused (`CheckpointMismatchError`, the
command's fault, not the disk's); a damaged manifest or chunk is a `CheckpointError`
naming the file.
"""

import datetime
import hashlib
import json
import os
import socket
import zipfile

import numpy as np

from .._core.errors import CheckpointBusyError, CheckpointError, InputError
from .._core.file_lock import FileLock
from .._core.files import save_npz_atomic, write_text_atomic

__all__ = [
    "CheckpointStore",
    "CheckpointMismatchError",
    "differing",
    "discard_checkpoint",
    "fingerprint_of",
]

_MANIFEST = "manifest.json"
_LOCK = "lock"
_FORMAT_VERSION = 1


class CheckpointMismatchError(CheckpointError, InputError):
    """A checkpoint that the command does not match: another sweep's, or an unfinished
    one met without `resume` (bad input: the command is to change, not the disk)."""


def fingerprint_of(description) -> str:
    """A SHA-256 of a JSON-able description (sorted keys): equal iff the same sweep."""
    text = json.dumps(description, sort_keys=True, default=_json_default)
    return hashlib.sha256(text.encode()).hexdigest()


def _json_default(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    return repr(value)


def differing(old: dict, new: dict) -> str:
    """The keys of two sweep descriptions whose values differ, as 'a, b' (or
    'unknown')."""
    keys = sorted(
        k
        for k in set(old) | set(new)
        if json.dumps(old.get(k), sort_keys=True, default=_json_default)
        != json.dumps(new.get(k), sort_keys=True, default=_json_default)
    )
    return ", ".join(keys) or "unknown"


def _is_engine_file(name: str) -> bool:
    return name in (_MANIFEST, _LOCK) or (
        name.startswith(("chunk-", ".tmp-")) and name.endswith((".npz", ".txt"))
    )


def discard_checkpoint(path: str | None) -> None:
    """Delete a checkpoint directory once its sweep's result has been saved."""
    if not (path and os.path.isdir(path) and os.path.exists(os.path.join(path, _MANIFEST))):
        return
    # Only the engine's own files: a --checkpoint DIR may hold the user's files too.
    for name in os.listdir(path):
        if _is_engine_file(name):
            try:
                os.remove(os.path.join(path, name))
            except FileNotFoundError:
                pass
    try:
        os.rmdir(path)
    except OSError:  # not empty: leave the user's files where they are
        pass


class CheckpointStore:
    """The checkpoint directory of one sweep (module docstring).

    `open` takes the lock (the writer only) and creates or checks the manifest; `save`
    and `load` write and read chunks; `close` releases the lock.
    """

    def __init__(self, directory: str):
        self.directory = directory
        self._lock = FileLock(os.path.join(directory, _LOCK))

    def chunk_path(self, index: int) -> str:
        return os.path.join(self.directory, f"chunk-{index:06d}.npz")

    # ------------------------------------------------------------------ the lock

    def lock(self) -> None:
        """Hold the sweep's lock, or refuse with the owner's description.

        **Raises:** `CheckpointBusyError` while another process holds it.
        """
        os.makedirs(self.directory, exist_ok=True)
        started = datetime.datetime.now().astimezone().isoformat(timespec="seconds")
        stamp = f"process {os.getpid()} on {socket.gethostname()}, started {started}\n"
        owner = self._lock.acquire(stamp)
        if owner is not None:
            who = owner.strip() or "another process"
            raise CheckpointBusyError(
                f"checkpoint {self.directory!r} is in use by {who}: "
                "a second run would interleave with it; wait for that run to finish (or stop "
                "it), then rerun with --resume if it did not finish"
            )

    def close(self) -> None:
        """Release the lock (the operating system also drops it when the process ends)."""
        self._lock.release()

    # ------------------------------------------------------------------ the manifest

    def _manifest(self):
        path = os.path.join(self.directory, _MANIFEST)
        if not os.path.exists(path):
            return None
        try:
            with open(path) as file:
                manifest = json.load(file)
            int(manifest["chunk_size"])
            manifest["fingerprint"]  # noqa: B018 (must be there)
        except (OSError, ValueError, KeyError, TypeError) as error:
            raise CheckpointError(
                f"checkpoint manifest {path!r} is damaged ({type(error).__name__}: {error}); "
                "delete the directory to start the sweep again"
            ) from None
        return manifest

    def open(
        self, *, description, digest, chunk_size, n_points, n_chunks, resume, writer
    ) -> tuple[int, set]:
        """Create the manifest (a new sweep) or check it (a resumed one); return the
        chunk size to use and the indices of the finished chunks.

        **Raises:** `CheckpointMismatchError` for an unfinished sweep without `resume`
        or a different sweep; `CheckpointError` for a damaged manifest.
        """
        manifest = self._manifest() if os.path.isdir(self.directory) else None
        if manifest is not None and not resume:
            raise CheckpointMismatchError(
                f"checkpoint {self.directory!r} holds an unfinished sweep; pass resume=True "
                "(--resume) to continue it, or delete it to start again"
            )
        if manifest is not None:
            if manifest.get("fingerprint") != digest:
                differ = differing(manifest.get("description", {}), description)
                raise CheckpointMismatchError(
                    f"cannot resume {self.directory!r}: it was written by a sweep with "
                    f"different parameters (differing: {differ}); "
                    "rerun with the original parameters or delete it"
                )
            chunk_size = int(manifest["chunk_size"])
            n_chunks = -(-n_points // chunk_size)
            finished = {i for i in range(n_chunks) if os.path.exists(self.chunk_path(i))}
            return chunk_size, finished
        if writer:
            os.makedirs(self.directory, exist_ok=True)
            write_text_atomic(
                os.path.join(self.directory, _MANIFEST),
                json.dumps(
                    {
                        "version": _FORMAT_VERSION,
                        "fingerprint": digest,
                        "chunk_size": chunk_size,
                        "n_points": n_points,
                        "n_chunks": n_chunks,
                        "description": description,
                    },
                    sort_keys=True,
                    indent=1,
                    default=_json_default,
                ),
            )
        return chunk_size, set()

    # ------------------------------------------------------------------ the chunks

    def save(self, index: int, arrays: dict) -> None:
        save_npz_atomic(self.chunk_path(index), arrays)

    def load(self, index: int, names) -> dict:
        """The arrays `names` of chunk `index`.

        **Raises:** `CheckpointError` naming the file when it cannot be read.
        """
        path = self.chunk_path(index)
        try:
            with np.load(path) as data:
                return {name: data[name] for name in names}
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as error:
            raise CheckpointError(
                f"checkpoint chunk {path!r} is damaged ({type(error).__name__}: {error}); "
                "delete that file and rerun with --resume to compute it again"
            ) from None
