"""`jaxpend cascade`: the period doublings of a cascade, or doubling curves over a grid."""

import numpy as np

from .._core.errors import ConvergenceError
from .._orbits.options import (
    CASCADE_DIAGRAM_POINTS,
    CURVES_DIAGRAM_POINTS,
    OrbitOptions,
    signature_defaults,
)
from ._continue import add_range_model_flags, add_zoom_flag, checked_range, sampled_diagram
from ._failures import report_partial
from ._option_flags import add_option_flags, flag_values, positive_int
from ._orbits import model_at
from ._outputs import add_output_flags, print_json, with_command

__all__ = ["add_parser", "run"]


def add_parser(subparsers, model_name):
    parser = subparsers.add_parser(
        "cascade",
        epilog="Exit status: 0 done; 3 a partial result (what was found is written, printed "
        "and plotted, marked complete: false with its reason, and a warning line says why); "
        "1 nothing found (a failed computation); 2 bad input.",
        help="locate a period-doubling cascade and Feigenbaum's ratios (or doubling curves)",
        description="From the attractor reached from the initial-state flags at START of the "
        "parameter given as START:STOP (e.g. --A 1.40:1.48): continue its orbit to its "
        "period doubling, locate it, switch to the doubled branch, and repeat for "
        "--levels levels; prints the doubling points and delta_n = (p_n - p_(n-1)) / "
        "(p_(n+1) - p_n) beside Feigenbaum's 4.669201609. With one more flag given as a "
        "range START:STOP:NUM (e.g. --omega 0.62:0.672:27), the first --levels doublings "
        "for each of its values instead, in batched solves (docs/orbits.md). Float64 only.",
    )
    add_range_model_flags(parser, model_name)
    cascade_defaults = signature_defaults("cascade", "cascade")
    curves_defaults = signature_defaults("doubling_curves", "doubling_curves")
    add_option_flags(
        parser,
        ["levels", "diagram_points"],
        {"levels": None, "diagram_points": None},
        record=OrbitOptions,
        help_suffix={
            "levels": f" (default {cascade_defaults['levels']}; {curves_defaults['levels']} "
            "for doubling curves)",
            "diagram_points": f" (default {CASCADE_DIAGRAM_POINTS} for a cascade, "
            f"{CURVES_DIAGRAM_POINTS} for curves)",
        },
    )
    add_option_flags(parser, ["transient"], cascade_defaults, record=OrbitOptions)
    add_option_flags(parser, ["steps_per_period"])
    parser.add_argument(
        "--period",
        type=positive_int("--period"),
        default=None,
        help="doubling curves: follow only the values whose attractor at START has this "
        "period (default: whatever period <= 8 it has)",
    )
    parser.add_argument("--plot", metavar="PNG", default=None, help="draw the result here")
    add_zoom_flag(parser)
    add_output_flags(parser, out_help="npz file: the doubling points (or curves)")
    parser.set_defaults(func=run)


def run(args) -> int:
    name, start, stop, spec = checked_range(args, "cascade", grid_allowed=1)
    model, y0 = model_at(args, spec, **{name: start})
    if spec.axes:
        return _curves(args, model, y0, name, start, stop, spec)
    return _cascade(args, model, y0, name, start, stop)


def _levels(args, function: str) -> int:
    """--levels, or else the default of `function` (cascade and doubling_curves, each in
    its module of that name, differ)."""
    return args.levels or signature_defaults(function, function)["levels"]


def _cascade(args, model, y0, name, start, stop) -> int:
    from .._engine.result_files import write_result
    from .._orbits.cascade import cascade, extended_branches

    result = cascade(
        model,
        name,
        start,
        stop,
        y0=y0,
        levels=_levels(args, "cascade"),
        **flag_values(args, ("transient", "steps_per_period")),
    )
    if args.out is not None:
        write_result(args.out, with_command(result.arrays(), args))
    _print_cascade(args, result, name, start, stop)
    if args.plot is not None and result.branches:
        from ..plot._branch import plot_branch

        branches = extended_branches(model, result, stop, steps_per_period=args.steps_per_period)
        diagram = None
        points = CASCADE_DIAGRAM_POINTS if args.diagram_points is None else args.diagram_points
        if points:
            diagram = sampled_diagram(model, name, start, stop, points, y0, args.steps_per_period)
        plot_branch(branches, args.plot, diagram=diagram, zoom=args.zoom)
    if result.complete:
        return 0
    if not result.points:
        raise ConvergenceError(result.message)
    found = f"; the {len(result.points)} doublings located are kept" + (
        f" in {args.out}" if args.out else ""
    )
    return report_partial("cascade", result.message + found)


def _print_cascade(args, result, name, start, stop) -> None:
    if args.json:
        print_json(result.to_json())
        return
    print(f"{result.message} ({name} from {start:g} to {stop:g})")
    print(f"{'period':>8}  {name + '_n':>16}  {'delta_n':>10}")
    for k, event in enumerate(result.points):
        delta = f"{result.delta[k - 1]:10.5f}" if 1 <= k <= len(result.delta) else " " * 10
        print(f"{event.period:>4} -> {2 * event.period:<4} {event.value:16.12f}  {delta}")
    print(f"Feigenbaum's delta = {result.feigenbaum:.9f}")


def _curves(args, model, y0, name, start, stop, spec) -> int:
    from .._engine.result_files import write_result
    from .._orbits.doubling_curves import doubling_curves

    ((over, values),) = spec.axes.items()
    levels = _levels(args, "doubling_curves")
    curves = doubling_curves(
        model,
        name,
        start,
        stop,
        over,
        values,
        levels=levels,
        y0=y0,
        **flag_values(args, ("period", "transient", "steps_per_period")),
    )
    if args.out is not None:
        write_result(args.out, with_command(curves.arrays(), args))
    if args.plot is not None:
        from ..plot._branch import plot_doubling_curves

        background = None
        if args.diagram_points != 0:
            from .._engine.drivers import period_map
            from ..models._base import initial_state_names, parameter_names

            keywords = {
                p: float(getattr(model, p)) for p in parameter_names(model) if p not in (name, over)
            }
            keywords.update(dict(zip(initial_state_names(model), (float(v) for v in y0))))
            points = CURVES_DIAGRAM_POINTS if args.diagram_points is None else args.diagram_points
            axis = np.linspace(min(start, stop), max(start, stop), points)
            sampled = period_map(
                type(model)(),
                **keywords,
                **{name: axis, over: values},
                transient=1000,
                samples=128,
                steps_per_period=args.steps_per_period,
            )
            background = (sampled.axes[name], sampled.axes[over], sampled.period)
        plot_doubling_curves(curves, args.plot, period_map=background)
    if args.json:
        print_json(
            {
                "parameter": name,
                "over": over,
                "values": values,
                "curves": np.where(np.isfinite(curves.curves), curves.curves, None).tolist(),
                "periods": curves.periods,
                "message": curves.message,
            }
        )
    else:
        print(curves.message)
        print("  ".join([f"{over:>10}"] + [f"{name}_{k + 1:<14}" for k in range(levels)]))
        for j, value in enumerate(values):
            row = [f"{value:10.6g}"] + [f"{curves.curves[k, j]:16.10f}" for k in range(levels)]
            print("  ".join(row))
    if not curves.located.any():
        raise ConvergenceError(f"no doubling located ({curves.message})")
    return 0
