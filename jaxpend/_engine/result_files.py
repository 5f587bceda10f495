"""Result files by extension: `.npz` (the default), `.nc` (netCDF-4), `.zarr` (a Zarr store).

- `.npz` (or any other name, as before): the result's arrays with `np.savez`'s layout,
  written atomically; it needs nothing beyond numpy, and carries the description of its
  Dataset (`_core/labelled.py`) so that `open_result` can label it.
- `.nc`: the result's Dataset as netCDF-4, written by xarray through h5netcdf (h5py
  underneath). h5netcdf rather than netCDF4: its wheels are pure Python over h5py's,
  and it writes into memory as well as to files (the explorer's downloads never touch
  the disk). Written to a temporary file beside the target and renamed.
- `.zarr`: a sweep streams its chunks into the store as they finish
  (`zarr_store.py`); any other result's Dataset is written whole by xarray, into a
  temporary directory renamed into place. An existing store is never overwritten.

Both `.nc` and `.zarr` need the optional extra `jaxpend[xarray]`; `check_output`
refuses them without it before any work (`MissingExtraError`, naming the extra).
`open_result(path)` reads any of the three back into the same Dataset.
"""

import os

import numpy as np

from .._core.errors import InputError
from .._core.labelled import require, schema_of, to_dataset

__all__ = ["output_format", "check_output", "write_result", "open_result", "netcdf_bytes"]

_EXTENSIONS = {".nc": "netcdf", ".zarr": "zarr"}


def output_format(path: str) -> str:
    """ "npz", "netcdf" or "zarr", from the path's extension (npz for any other)."""
    extension = os.path.splitext(str(path).rstrip("/"))[1].lower()
    return _EXTENSIONS.get(extension, "npz")


def check_output(path: str, *, streamed: bool = False) -> str:
    """The format of `path`, checked before any work: its extra is installed, and a
    `.zarr` that a sweep does not stream into (`streamed`) does not exist yet.

    **Raises:** `MissingExtraError` naming the extra; `InputError` for an existing
    store.
    """
    kind = output_format(path)
    if kind != "npz":
        require(kind)
    if kind == "zarr" and not streamed and os.path.exists(path):
        raise InputError(
            f"{path!r} exists; a Zarr store is never overwritten: delete it or choose another name"
        )
    return kind


def write_result(path: str, arrays: dict) -> None:
    """Write a result's arrays (with their description) to `path` in its format."""
    # Imported here: the command line reads this module (output_format, check_output)
    # on every start, before any result exists.
    import shutil
    import tempfile

    from .._core.files import save_npz_atomic

    kind = check_output(path)
    if kind == "npz":
        save_npz_atomic(path, arrays)
        return
    dataset = to_dataset(arrays)
    directory = os.path.dirname(os.path.abspath(path))
    if kind == "netcdf":
        handle, temporary = tempfile.mkstemp(dir=directory, prefix=".tmp-", suffix=".nc")
        os.close(handle)
        try:
            dataset.to_netcdf(temporary, engine="h5netcdf")
            os.replace(temporary, path)
        finally:
            if os.path.exists(temporary):
                os.remove(temporary)
        return
    # Text (the state components' names) as Zarr's variable-length strings: its
    # fixed-length ones have no Zarr v3 specification yet.
    for name, values in dataset.variables.items():
        if values.dtype.kind == "U":
            dataset[name] = values.astype(object)
    temporary = tempfile.mkdtemp(dir=directory, prefix=".tmp-", suffix=".zarr")
    try:
        dataset.to_zarr(temporary, mode="w", zarr_format=3, consolidated=False)
        os.rename(temporary, path)
    finally:
        shutil.rmtree(temporary, ignore_errors=True)


def netcdf_bytes(arrays: dict) -> bytes:
    """A result's Dataset as netCDF-4 bytes, in memory."""
    import io

    require("netcdf")
    buffer = io.BytesIO()
    to_dataset(arrays).to_netcdf(buffer, engine="h5netcdf")
    return buffer.getvalue()


def open_result(path: str, *, chunks=None, incomplete: bool = False):
    """Any result file jaxpend writes, as its `xarray.Dataset`: an `.npz` (read into
    memory), a `.nc`, or a `.zarr` store (both read lazily).

    **Arguments:**

    - `path`: the file or store.
    - `chunks`: for `.nc` and `.zarr`, xarray's `chunks` (None: no dask; `{}`: dask
      arrays of the file's own chunks, for a result larger than memory).
    - `incomplete`: open a sweep's store whose chunks are not all written (a worker's
      share may finish before the others'); missing chunks read as NaN, status -1.

    **Raises:** `MissingExtraError` without the extra `jaxpend[xarray]`;
    `InputError` for a missing file, an npz without jaxpend's description, or an
    incomplete store without `incomplete=True`.
    """
    path = str(path)
    if not os.path.exists(path):
        raise InputError(f"no such result: {path!r}")
    kind = "zarr" if os.path.isdir(path) else output_format(path)
    if kind == "npz":
        require("xarray")
        with np.load(path, allow_pickle=False) as data:
            arrays = {name: data[name] for name in data.files}
        if schema_of(arrays) is None:
            raise InputError(
                f"{path!r} carries no description of its dimensions: it was not written by "
                "this jaxpend (rerun the command to write it again)"
            )
        return to_dataset(arrays)
    require(kind)
    xr = require("xarray")
    if kind == "netcdf":
        return xr.open_dataset(path, engine="h5netcdf", chunks=chunks)
    from .zarr_store import ZarrStore, is_store

    store = ZarrStore(path)
    if is_store(path) and not incomplete and not store.complete():
        raise InputError(
            f"store {path!r} is incomplete ({len(store.finished())} of {store.n_chunks()} "
            "chunks written): finish it (rerun with --resume, or let the other workers "
            "finish), or pass incomplete=True to read what is there"
        )
    return xr.open_dataset(path, engine="zarr", consolidated=False, chunks=chunks)
