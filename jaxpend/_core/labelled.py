"""Results as labelled data: arrays, their dimensions and attributes, and xarray.

Every result's `arrays()` (what its npz file holds) carries one entry more than its
numbers, `LABELS_KEY`: a JSON description of the Dataset those arrays make. It says
which arrays are coordinates and which are variables, their dimensions (named after the
grid's axes, `A`, `omega`, `theta0`, ..., and `sample`, `time`, `component`, `exponent`
where they apply) and attributes (`long_name`, `units`, from the model's own `units`),
and the result's attributes: model, fixed parameters, precision, solver, steps per
period, transient, jaxpend's version and, from the command line, the command.

`to_dataset(arrays)` builds the xarray Dataset from the arrays and their description.
One function serves a result's `to_xarray()` in memory and `open_result` on an npz
file, so both give the same Dataset by construction; the netCDF and Zarr files are that
Dataset written by xarray. No JAX here, and xarray is imported only when a Dataset is
built: it is the optional extra `jaxpend[xarray]`, and without it the error
(`MissingExtraError`) names the extra.

**Adding a result type** (the attractor results of `_basins`, say): give it an
`arrays()` that ends with `attach(arrays, describe(result=..., variables=...,
coords=..., attrs=...))`, and a `to_xarray()` that returns `to_dataset(self.arrays())`.
Its npz, netCDF and Zarr outputs and `jaxpend.open_result` then follow with no change
elsewhere (`Basins` in `_basins/basins.py` is the example to copy).
"""

import functools
import importlib
import json
from collections.abc import Mapping

import numpy as np

from .errors import InputError, MissingExtraError

__all__ = [
    "LABELS_KEY",
    "EXTRA",
    "require",
    "variable",
    "describe",
    "attach",
    "schema_of",
    "to_dataset",
    "clean_attrs",
    "field_attrs",
    "axis_attrs",
    "component_coord",
    "version",
]

LABELS_KEY = "jaxpend_labels"
EXTRA = "jaxpend[xarray]"
_FORMAT = 1
# What each format needs: xarray itself, and the engine that writes it. zarr 3 is the
# first with the Zarr v3 format a store of workers is written in (it needs Python 3.11).
_MODULES = {"xarray": "xarray", "netcdf": "h5netcdf", "zarr": "zarr"}


def require(what: str = "xarray"):
    """The module `what` needs ("xarray", "netcdf" or "zarr"), imported.

    **Raises:** `MissingExtraError` naming the extra when it is not installed.
    """
    name = _MODULES[what]
    try:
        module = importlib.import_module(name)
        if what == "netcdf":
            importlib.import_module("h5py")
        if what != "xarray":
            importlib.import_module("xarray")
    except ImportError as error:
        raise MissingExtraError(
            f"{_purpose(what)} needs the optional extra {EXTRA} ({error.name or name} is not "
            f"installed): pip install '{EXTRA}'; .npz needs nothing more"
        ) from None
    if what == "zarr" and int(module.__version__.split(".")[0]) < 3:
        raise MissingExtraError(
            f"{_purpose(what)} needs zarr >= 3 (Python >= 3.11), found zarr "
            f"{module.__version__}: pip install '{EXTRA}' on Python 3.11 or later; .npz needs "
            "nothing more"
        )
    return module


_PURPOSES = {
    "xarray": "a labelled Dataset",
    "netcdf": "netCDF (.nc) output",
    "zarr": "Zarr (.zarr) output",
}


def _purpose(what: str) -> str:
    return _PURPOSES[what]


def variable(dims, attrs=None, *, key: str | None = None, values=None) -> dict:
    """One coordinate or variable of a description: its `dims`, `attrs`, and where its
    data is: the array `key` of the result's arrays (default: its own name), or
    `values` given here (a short list, e.g. the state components' names)."""
    entry = {"dims": list(dims), "attrs": clean_attrs(attrs or {})}
    if values is not None:
        entry["values"] = np.asarray(values).tolist()
    elif key is not None:
        entry["key"] = key
    return entry


def describe(*, result: str, variables: Mapping, coords: Mapping | None = None, attrs=None):
    """The description of a result's Dataset (module docstring): `result` its kind
    ("Sweep", "Basins", ...), `variables` and `coords` {name: `variable(...)`}, and the
    Dataset's attributes (cleaned: see `clean_attrs`)."""
    return {
        "format": _FORMAT,
        "result": result,
        "coords": dict(coords or {}),
        "variables": dict(variables),
        "attrs": clean_attrs({"result": result, **(attrs or {}), "jaxpend_version": version()}),
    }


def attach(arrays: dict, schema: Mapping) -> dict:
    """`arrays` with the description stored under `LABELS_KEY` (as a 0-d string)."""
    arrays[LABELS_KEY] = np.asarray(json.dumps(schema))
    return arrays


def schema_of(arrays: Mapping) -> dict | None:
    """The description carried by `arrays` (a result's, or an npz file's), or None."""
    if LABELS_KEY not in arrays:
        return None
    return json.loads(str(np.asarray(arrays[LABELS_KEY])))


def _as_array(value) -> np.ndarray:
    if hasattr(value, "blocks"):  # `files.Blocks`: a result left split over devices
        joined = np.concatenate([block.reshape(-1) for block in value.blocks])
        return joined.reshape(value.shape)
    return np.asarray(value)


def to_dataset(arrays: Mapping, schema: Mapping | None = None):
    """The xarray Dataset of a result's arrays (and their description, by default the
    one they carry).

    **Raises:** `MissingExtraError` without xarray; `InputError` for arrays that carry
    no description (an npz written by another program, or by jaxpend before 0.2).
    """
    xr = require("xarray")
    schema = schema_of(arrays) if schema is None else schema
    if schema is None:
        raise InputError(
            f"these arrays carry no {LABELS_KEY!r} entry, so their dimensions are unknown: "
            "write them again with this jaxpend"
        )

    def data(name, entry):
        if "values" in entry:
            return np.asarray(entry["values"])
        key = entry.get("key", name)
        if key not in arrays:
            raise InputError(f"the arrays have no {key!r}, which their description names")
        return _as_array(arrays[key])

    coords = {n: (e["dims"], data(n, e), e["attrs"]) for n, e in schema["coords"].items()}
    variables = {n: (e["dims"], data(n, e), e["attrs"]) for n, e in schema["variables"].items()}
    return xr.Dataset(variables, coords=coords, attrs=dict(schema["attrs"]))


def clean_attrs(attrs: Mapping) -> dict:
    """Attributes every format stores alike: str, int, float, or a non-empty list of one
    of them; numpy scalars become Python's, booleans 0 or 1, and None or an empty list
    is left out (netCDF has neither)."""
    out = {}
    for name, value in attrs.items():
        value = _plain(value)
        if value is None or value == []:
            continue
        out[str(name)] = value
    return out


def _plain(value):
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, list | tuple):
        items = [_plain(v) for v in value]
        return [v for v in items if v is not None]
    if isinstance(value, bool):
        return int(value)
    if value is None or isinstance(value, int | float | str):
        return value
    return str(value)


def field_attrs(units: Mapping, name: str, *, initial: bool = False) -> dict:
    """`long_name` and `units` of a model field or state component from the model's
    `units` entry ("drive amplitude, rad/s^2": the text after the last comma is the
    unit; an entry without one is dimensionless, CF's "1"); `initial` for the grid name
    of an initial state (`theta0`: "initial angle")."""
    text = units.get(name, name)
    long_name, _, unit = text.rpartition(", ")
    if not long_name:
        long_name, unit = text, "1"
    if initial:
        long_name = f"initial {long_name}"
    return {"long_name": long_name, "units": unit}


def axis_attrs(name: str, units: Mapping, state_names) -> dict:
    """`long_name` and `units` of a grid axis: a model field, or an initial state
    (`theta0`: "initial angle", rad)."""
    if name.endswith("0") and name[:-1] in state_names:
        return field_attrs(units, name[:-1], initial=True)
    return field_attrs(units, name)


def component_coord(names, units: Mapping) -> dict:
    """The `component` coordinate: the state components' names, each one's unit."""
    return variable(
        ["component"], {"units": [field_attrs(units, n)["units"] for n in names]}, values=names
    )


@functools.cache
def version() -> str:
    """jaxpend's installed version (importlib.metadata, looked up once)."""
    import importlib.metadata

    try:
        return importlib.metadata.version("jaxpend")
    except importlib.metadata.PackageNotFoundError:  # running from a source tree
        return "0.0.0"
