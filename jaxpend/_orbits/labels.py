"""The labels of the orbit results' Datasets: `Branch`, `Cascade`, `DoublingCurves`,
`OrbitSearch` (`_core/labelled.py` says what a description is).

Each result carries `provenance`, made here by `provenance(...)` when it is computed:
the model's class name, its units and state names, its fixed parameters, the solver,
the steps per period and the settings of the computation. The units label the
coordinates; the rest become the Dataset's attributes. Dimensions: `point` along a
branch, `event` for its bifurcations, `doubling` for a cascade's, `level` for doubling
curves (with the second parameter's own axis), `orbit` for a search; `component`,
`phase` (the p points of a period-p orbit) and `multiplier` within them. No JAX here.
"""

import numpy as np

from .._core.labelled import component_coord, describe, field_attrs, variable

__all__ = ["provenance", "branch_labels", "cascade_labels", "curves_labels", "search_labels"]

_MULTIPLIERS = {"long_name": "Floquet multipliers, by decreasing modulus", "units": "1"}


def provenance(model, *, solver, steps_per_period, **settings) -> dict:
    """What an orbit result records of its computation (module docstring)."""
    from ..models._base import fixed_parameters, state_names_of

    fixed = fixed_parameters(model)
    name = getattr(solver, "__name__", None) or type(solver).__name__
    return {
        "model": type(model).__name__,
        "units": dict(getattr(model, "units", {}) or {}),
        "state_names": list(state_names_of(model)),
        "fixed": fixed,
        "solver": "Dopri8" if name in ("Dopri8", "_Dopri8") else name,
        "steps_per_period": int(steps_per_period),
        "precision": "float64",
        **settings,
    }


def _split(provenance: dict, *, drop=()):
    """(units, state names, attributes) of a result's provenance."""
    p = dict(provenance)
    units = p.pop("units", {})
    names = p.pop("state_names", [])
    fixed = {k: v for k, v in p.pop("fixed", {}).items() if k not in drop}
    return units, names, {**fixed, **p}


def branch_labels(branch) -> dict:
    units, names, attrs = _split(branch.provenance, drop=(branch.parameter,))
    p = branch.parameter
    at = field_attrs(units, p)
    coords = {p: variable(["point"], at, key="values")}
    if names:
        coords["component"] = component_coord(names, units)
    kinds = {
        "long_name": "kind of bifurcation",
        "flag_values": [0, 1, 2],
        "flag_meanings": "doubling fold neimark_sacker",
    }
    return describe(
        result="Branch",
        coords=coords,
        variables={
            "states": variable(["point", "component"], {"long_name": "orbit's state at t0"}),
            "points": variable(["point", "phase", "component"], {"long_name": "orbit's points"}),
            "multipliers": variable(["point", "multiplier"], _MULTIPLIERS),
            "stable": variable(["point"], {"long_name": "stable orbit"}),
            "event_kind": variable(["event"], kinds),
            "event_value": variable(["event"], {**at, "long_name": f"{p} at the bifurcation"}),
            "event_state": variable(["event", "component"], {"long_name": "state there"}),
            "event_located": variable(["event"], {"long_name": "located by Newton's method"}),
        },
        attrs={
            "parameter": p,
            "period": int(branch.period),
            "complete": branch.complete,
            "message": branch.message,
            "reason": branch.reason,
            **attrs,
        },
    )


def cascade_labels(cascade) -> dict:
    units, names, attrs = _split(cascade.provenance, drop=(cascade.parameter,))
    p = cascade.parameter
    at = field_attrs(units, p)
    return describe(
        result="Cascade",
        coords={"component": component_coord(names, units)} if names else {},
        variables={
            "period": variable(["doubling"], {"long_name": "period before it doubles"}),
            "value": variable(["doubling"], {**at, "long_name": f"{p} at the doubling"}),
            "state": variable(["doubling", "component"], {"long_name": "orbit's state there"}),
            "multipliers": variable(["doubling", "multiplier"], _MULTIPLIERS),
            "delta": variable(["ratio"], {"long_name": "Feigenbaum ratio delta_n", "units": "1"}),
        },
        attrs={
            "parameter": p,
            "feigenbaum": cascade.feigenbaum,
            "complete": cascade.complete,
            "message": cascade.message,
            "reason": cascade.reason,
            **attrs,
        },
    )


def curves_labels(curves) -> dict:
    units, _, attrs = _split(curves.provenance, drop=(curves.parameter, curves.over))
    at = field_attrs(units, curves.parameter)
    grid = ["level", curves.over]
    return describe(
        result="DoublingCurves",
        coords={
            curves.over: variable([curves.over], field_attrs(units, curves.over)),
            "level": variable(
                ["level"], {"long_name": "doubling"}, values=np.arange(1, len(curves.curves) + 1)
            ),
        },
        variables={
            "curves": variable(grid, {**at, "long_name": f"{curves.parameter} of the doubling"}),
            "periods": variable(grid, {"long_name": "period that doubles there"}),
            "located": variable(grid, {"long_name": "located by Newton's method"}),
        },
        attrs={
            "parameter": curves.parameter,
            "over": curves.over,
            "message": curves.message,
            **attrs,
        },
    )


def search_labels(search) -> dict:
    units, names, attrs = _split(search.provenance)
    return describe(
        result="OrbitSearch",
        coords={"component": component_coord(names, units)} if names else {},
        variables={
            "period": variable(
                ["orbit"], {"long_name": "minimal period", "units": "drive periods"}
            ),
            "winding": variable(["orbit", "angle"], {"long_name": "whole turns per period"}),
            "state": variable(["orbit", "component"], {"long_name": "canonical point at t0"}),
            "multipliers": variable(["orbit", "multiplier"], _MULTIPLIERS),
            "stable": variable(["orbit"], {"long_name": "stable orbit"}),
        },
        attrs={
            "message": search.message,
            "complete": search.complete,
            "seeds": search.seeds,
            **attrs,
        },
    )
