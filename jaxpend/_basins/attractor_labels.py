"""The labels of the attractor results' Datasets: `Attractors` (`find_attractors`) and
`Continuation` (`global_continuation`); `_core/labelled.py` says what a description is.

`Attractors`: `label` over the grid's axes (`theta0`, `v0`, ...: initial states, with
the model's units) or, for random samples or given states, over `member`, beside each
member's `initial_states` (`member`, `component`) and `periods_run`; the attractors
along `attractor` (their ids 1..K), their section point and mean point over
`component`. `Continuation`: every per-id curve over the swept parameters and
`attractor` (the global ids). Attributes: the model, its fixed parameters, the
precision, solver and steps per period, and the search's settings. No JAX here.
"""

import dataclasses

from .._core.labelled import axis_attrs, component_coord, describe, field_attrs, variable

__all__ = ["attractors_labels", "continuation_labels"]

_FRACTION = {"long_name": "share of the initial states", "units": "1"}
_KIND_NOTE = "periodic, chaotic, quasi-periodic, long-periodic or aperiodic"


def _settings_attrs(model, settings) -> dict:
    """The model, its fixed parameters and the search's settings, as attributes."""
    from ..models._base import fixed_parameters

    attrs = {"model": type(model).__name__, **fixed_parameters(model)}
    for field in dataclasses.fields(settings):
        if field.name == "quiet":  # how it ran, not what it computed
            continue
        value = getattr(settings, field.name)
        if field.name == "solver":
            value = "Dopri8" if value is None else type(value).__name__
        elif isinstance(value, dict):
            value = str(value) if value else None
        attrs[field.name] = value
    return attrs


def attractors_labels(result) -> dict:
    """The description of an `Attractors`' arrays (`Attractors.arrays`)."""
    units = dict(getattr(result.model, "units", {}) or {})
    names = list(result.state_names)
    grid = list(result.axes) if result.kind == "grid" else ["member"]
    coords = {"component": component_coord(names, units)}
    for name in result.axes if result.kind == "grid" else ():
        coords[name] = variable([name], axis_attrs(name, units, names))
    count = len(result.attractors)
    coords["attractor"] = variable(["attractor"], {"long_name": "attractor id"}, key="attractor_id")
    along = ["attractor"]
    # A coordinate, not a variable: Zarr reads strings back as numpy's StringDType.
    coords["attractor_kind"] = variable(along, {"long_name": f"kind ({_KIND_NOTE})"})
    labels = {
        "long_name": "attractor id (0: unsettled, -1: diverged)",
        "flag_values": [-1, 0],
        "flag_meanings": "diverged unsettled",
    }
    variables = {
        "label": variable(grid, labels),
        "periods_run": variable(grid, {"long_name": "drive periods integrated", "units": "1"}),
        "initial_states": variable(["member", "component"], {"long_name": "initial state"}),
        "attractor_period": variable(along, {"long_name": "period", "units": "drive periods"}),
        "attractor_winding": variable(along, {"long_name": "whole turns per cycle", "units": "1"}),
        "attractor_fraction": variable(along, _FRACTION),
        "attractor_fraction_error": variable(
            along, {"long_name": "binomial standard error of the share", "units": "1"}
        ),
        "attractor_lambda_1": variable(
            along, {"long_name": "largest Lyapunov exponent (NaN: not computed)", "units": "1/s"}
        ),
        "attractor_point": variable(
            [*along, "component"], {"long_name": "first section point of the attractor"}
        ),
        "attractor_mean_point": variable(
            [*along, "component"], {"long_name": "mean section point of the attractor"}
        ),
        "unsettled": variable([], {"long_name": "share unsettled", "units": "1"}),
        "diverged": variable([], {"long_name": "share diverged", "units": "1"}),
    }
    attrs = _settings_attrs(result.model, result.settings)
    attrs.update(initial_states=result.kind, attractors=count)
    for name, (lower, upper) in result.box.items():
        attrs[f"box_{name}"] = [float(lower), float(upper)]
    return describe(result="Attractors", coords=coords, variables=variables, attrs=attrs)


def continuation_labels(continuation) -> dict:
    """The description of a `Continuation`'s arrays (`Continuation.arrays`)."""
    first = continuation.results[0]
    units = dict(getattr(first.model, "units", {}) or {})
    names = list(continuation.state_names)
    axes = list(continuation.parameters)
    coords = {name: variable([name], field_attrs(units, name)) for name in axes}
    coords["attractor"] = variable(
        ["attractor"], {"long_name": "attractor id, matched across values"}, key="attractor_ids"
    )
    coords["component"] = component_coord(names, units)
    per_id = [*axes, "attractor"]
    variables = {
        "fractions": variable(per_id, _FRACTION),
        "fraction_errors": variable(
            per_id, {"long_name": "binomial standard error of the share", "units": "1"}
        ),
        "unsettled": variable(axes, {"long_name": "share unsettled", "units": "1"}),
        "diverged": variable(axes, {"long_name": "share diverged", "units": "1"}),
        "period": variable(per_id, {"long_name": "period (NaN: absent)", "units": "drive periods"}),
        "lambda_1": variable(
            per_id, {"long_name": "largest Lyapunov exponent (NaN: absent)", "units": "1/s"}
        ),
        "mean_point": variable([*per_id, "component"], {"long_name": "mean section point"}),
    }
    attrs = _settings_attrs(first.model, first.settings)
    for name in axes:
        attrs.pop(name, None)
    attrs.update(threshold=continuation.threshold, distance=continuation.distance)
    return describe(result="Continuation", coords=coords, variables=variables, attrs=attrs)
