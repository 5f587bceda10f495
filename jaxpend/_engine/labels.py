"""The labels of a sweep's Dataset: dimensions, coordinates and attributes of every output.

A sweep's outputs have the grid's shape, then the observable's own trailing axes: the
stroboscopic samples (`sample`), the Lyapunov spectrum (`exponent`); an observable this
table does not know gets `<name>_0`, `<name>_1`, ... The coordinates are the grid's axes
with the model's `long_name` and `units`; the attributes are the model, its fixed
values, the settings that determine the results (`SweepSettings.describe()`) and what
the caller adds (the command line). `Sweep.arrays()` attaches this description to the
npz's arrays, and a sweep streamed into a Zarr store is created from it before its first
chunk, so both give the same Dataset. No JAX here.
"""

from collections.abc import Mapping

from .._core.labelled import axis_attrs, describe, field_attrs, variable
from .._core.status import STATUS_ATTRS

__all__ = ["sweep_labels", "output_dims", "axis_attrs"]

_SCALARS = {
    "period": {"long_name": "stroboscopic period (0: none found)", "units": "drive periods"},
    "winding": {"long_name": "whole turns per cycle", "units": "1"},
    "rotating": {"long_name": "rotating orbit (period > 0 and winding != 0)"},
    "lambda_max": {"long_name": "largest Lyapunov exponent", "units": "1/s"},
    "lambda_2": {"long_name": "second Lyapunov exponent", "units": "1/s"},
    "status": STATUS_ATTRS,
}


def output_dims(name: str, trailing: int, state_names) -> tuple[str, ...]:
    """The trailing dimensions of output `name` (after the grid's)."""
    if not trailing:
        return ()
    if name in state_names and trailing == 1:
        return ("sample",)
    if name == "spectrum" and trailing == 1:
        return ("exponent",)
    return tuple(f"{name}_{i}" for i in range(trailing))


def _output_attrs(name: str, units: Mapping, state_names) -> dict:
    if name in _SCALARS:
        return dict(_SCALARS[name])
    if name in state_names:
        attrs = field_attrs(units, name)
        return {**attrs, "long_name": f"{attrs['long_name']}, stroboscopic samples"}
    if name.endswith("_c") and name[:-2] in state_names:
        attrs = field_attrs(units, name[:-2])
        return {**attrs, "long_name": f"{attrs['long_name']} at the cycle's canonical point"}
    if name == "spectrum":
        return {"long_name": "Lyapunov spectrum, descending", "units": "1/s"}
    return {}


def sweep_labels(
    *,
    model: str,
    units: Mapping,
    axes,
    fixed: Mapping,
    state_names,
    settings: Mapping,
    trailing: Mapping,
    attrs: Mapping | None = None,
    result: str = "Sweep",
) -> dict:
    """The description (`_core.labelled.describe`) of a sweep's Dataset.

    **Arguments:** `model` the class name and `units` its `units`; `axes` the axis names
    in order and `fixed` {name: value} for the rest; `state_names`; `settings` the
    settings that determine the results; `trailing` {output: number of trailing axes};
    `attrs` more attributes (the command line); `result` the result's kind.
    """
    axes = list(axes)
    coords = {name: variable([name], axis_attrs(name, units, state_names)) for name in axes}
    variables = {
        name: variable(
            [*axes, *output_dims(name, count, state_names)],
            _output_attrs(name, units, state_names),
        )
        for name, count in trailing.items()
    }
    return describe(
        result=result,
        variables=variables,
        coords=coords,
        attrs={
            "model": model,
            "state_names": list(state_names),
            **dict(fixed),
            **dict(settings),
            **dict(attrs or {}),
        },
    )
