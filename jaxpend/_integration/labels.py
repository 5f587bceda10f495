"""Naming a batch's axes, for the Datasets of `Simulation` and `LyapunovSpectrum`.

A batch comes from parameters (and initial states) that broadcast together, so its
axes have no names of their own. Given the grid's axes (`axes={"A": ..., "omega": ...}`,
what the command line and the sweep grids hold) they are those; given the model, an
axis along which exactly one parameter varies, the same way at every index of the other
axes, is named after it and gets its values (`DampedDrivenPendulum(A=np.linspace(...))`
gives `A`); a parameter varying any other way is a coordinate over the whole batch;
the rest are `member` (one axis) or `member_0`, `member_1`, ... No JAX here.
"""

import math
from collections.abc import Mapping

import numpy as np

from .._core.errors import InputError
from .._core.labelled import attach, axis_attrs, describe, field_attrs, variable
from .._core.status import STATUS_ATTRS

__all__ = ["BatchAxes", "batch_axes", "simulation_arrays", "trajectory_labels"]


class BatchAxes:
    """The batch's `dims` (names, in order), its `shape`, its `coords` {name: (dims,
    values, attrs)} and the `fixed` parameters {name: value}."""

    def __init__(self, dims, shape, coords, fixed):
        self.dims, self.shape, self.coords, self.fixed = tuple(dims), tuple(shape), coords, fixed

    def labels(self) -> dict:
        """{name: `variable(...)`} of the coordinates (their data under their name)."""
        return {name: variable(dims, attrs) for name, (dims, _, attrs) in self.coords.items()}

    def arrays(self) -> dict:
        return {name: np.asarray(values) for name, (_, values, _) in self.coords.items()}


def _generic(shape) -> list[str]:
    return ["member"] if len(shape) == 1 else [f"member_{k}" for k in range(len(shape))]


def batch_axes(shape, *, model=None, axes: Mapping | None = None) -> BatchAxes:
    """Names for a batch of `shape` (module docstring).

    **Raises:** `InputError` when `axes` do not make a batch of this size.
    """
    shape = tuple(int(n) for n in shape)
    units = dict(getattr(model, "units", {}) or {}) if model is not None else {}
    states = tuple(getattr(model, "state_names", ()) or ()) if model is not None else ()

    def attrs(name):
        return axis_attrs(name, units, states)

    fixed = {}
    if model is not None:
        from ..models._base import fixed_parameters

        fixed = fixed_parameters(model)
    if axes is not None:
        axes = {name: np.asarray(values).reshape(-1) for name, values in axes.items()}
        grid = tuple(len(v) for v in axes.values())
        if math.prod(grid) != math.prod(shape):
            raise InputError(
                f"axes of lengths {grid} do not make the batch of shape {shape}; give the "
                "batch's own axes"
            )
        coords = {name: ([name], values, attrs(name)) for name, values in axes.items()}
        return BatchAxes(axes, grid, coords, {k: v for k, v in fixed.items() if k not in axes})
    dims = _generic(shape)
    coords = {}
    if model is not None:
        from ..models._base import parameter_names

        for name in parameter_names(model):
            value = np.asarray(getattr(model, name), float)
            if value.size == 1:
                continue
            full = np.broadcast_to(
                value.reshape((1,) * (len(shape) - value.ndim) + value.shape), shape
            )
            along = [k for k in range(len(shape)) if np.ptp(full, axis=k).any()]
            if len(along) == 1 and dims[along[0]].startswith("member"):
                k = along[0]
                line = np.moveaxis(full, k, 0).reshape(shape[k], -1)
                if np.all(line == line[:, :1]):
                    dims[k] = name
                    coords[name] = ([name], line[:, 0].copy(), attrs(name))
                    continue
            coords[name] = (None, full.copy(), attrs(name))
        coords = {
            name: (list(dims) if d is None else d, values, a)
            for name, (d, values, a) in coords.items()
        }
    return BatchAxes(dims, shape, coords, fixed)


def trajectory_labels(batch: BatchAxes, *, state_names, units, attrs) -> dict:
    """The description of a trajectories' Dataset: `ys` over (*batch, time,
    component), `status` over the batch, `time` in s (the key `ts`)."""
    dims = list(batch.dims)
    return describe(
        result="Simulation",
        variables={
            "ys": variable([*dims, "time", "component"], {"long_name": "state"}),
            "status": variable(dims, STATUS_ATTRS),
        },
        coords={
            **batch.labels(),
            "time": variable(["time"], {"long_name": "time", "units": "s"}, key="ts"),
            "component": variable(
                ["component"],
                {"units": [field_attrs(units, n)["units"] for n in state_names]},
                values=list(state_names),
            ),
        },
        attrs={**batch.fixed, **dict(attrs)},
    )


def simulation_arrays(simulation, model=None, *, axes=None) -> dict:
    """A `Simulation`'s arrays (the layout of `jaxpend simulate`'s npz: `ts`, `ys`,
    `status`, the axes and fixed values by name, `precision`) with their description."""
    status = np.asarray(simulation.status)
    batch = batch_axes(status.shape, model=model, axes=axes)
    ys = np.asarray(simulation.ys)
    n = ys.shape[-1]
    names = tuple(getattr(model, "state_names", ()) or ()) if model is not None else ()
    names = names if len(names) == n else tuple(f"y{i + 1}" for i in range(n))
    units = dict(getattr(model, "units", {}) or {}) if model is not None else {}
    arrays = {
        "ts": np.asarray(simulation.ts),
        "ys": ys.reshape((*batch.shape, *ys.shape[-2:])),
        "status": status.reshape(batch.shape),
        "precision": np.asarray(simulation.precision),
        **batch.arrays(),
        **{name: np.asarray(value) for name, value in batch.fixed.items()},
    }
    attrs = {
        "model": type(model).__name__ if model is not None else None,
        "precision": simulation.precision,
        **dict(simulation.provenance),
    }
    labels = trajectory_labels(batch, state_names=names, units=units, attrs=attrs)
    return attach(arrays, labels)
