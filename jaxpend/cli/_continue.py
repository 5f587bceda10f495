"""`jaxpend continue`: a periodic orbit continued in one parameter, its bifurcations located."""

import argparse
import math

import numpy as np

from .._core.errors import ConvergenceError
from .._orbits.options import OrbitOptions, signature_defaults
from ._failures import report_partial
from ._grid_spec import GridSpec
from ._model_flags import IntervalOrValues, add_model_flags
from ._option_flags import add_option_flags, flag_values
from ._orbits import model_at, require_float64_flag
from ._outputs import add_output_flags, check_out, check_writable, print_json, with_command
from ._usage_error import UsageError

__all__ = [
    "add_parser",
    "run",
    "add_range_model_flags",
    "add_zoom_flag",
    "checked_range",
    "continued_range",
]


class _RangeOrValues(IntervalOrValues):
    """A model flag that also takes `START:STOP` (two numbers): the continued range."""

    expected = "expected START:STOP with two numbers"
    finite = "START and STOP must be finite"

    def take_interval(self, parser, namespace, interval, text, option_string):
        start, stop = interval
        if start == stop:
            parser.error(f"{option_string}: START and STOP must differ, got {text!r}")
        ranges = dict(getattr(namespace, "_ranges", {}))
        ranges[self.dest] = (start, stop)
        namespace._ranges = ranges
        # Recorded in flag order like any value; GridSpec sees the two ends.
        super().take_values(parser, namespace, f"{start!r},{stop!r}", option_string)

    def take_values(self, parser, namespace, text, option_string):
        ranges = dict(getattr(namespace, "_ranges", {}))
        ranges.pop(self.dest, None)
        namespace._ranges = ranges
        super().take_values(parser, namespace, text, option_string)


def _zoom(text: str):
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 4 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected X0,X1,Y0,Y1 (four numbers), got {text!r}")
    if values[0] >= values[1] or values[2] >= values[3]:
        raise argparse.ArgumentTypeError(f"expected X0 < X1 and Y0 < Y1, got {text!r}")
    return values


def add_zoom_flag(parser):
    parser.add_argument(
        "--zoom",
        type=_zoom,
        default=None,
        metavar="X0,X1,Y0,Y1",
        help="--plot: add a panel with this window of (parameter, first state component)",
    )


def add_range_model_flags(parser, model_name):
    """The model flags, each also accepting START:STOP (the parameter to continue)."""
    add_model_flags(parser, model_name, action=_RangeOrValues)


def continued_range(args, command: str, *, grid_allowed: int = 0):
    """(name, start, stop, spec without that flag) from the one START:STOP flag.

    **Raises:** `UsageError` unless exactly one flag is START:STOP, it is a parameter
    (not an initial state), and at most `grid_allowed` other flags have several values.
    """
    ranges = dict(getattr(args, "_ranges", {}))
    spec = GridSpec(args)
    if not ranges:
        raise UsageError(
            f"{command}: one parameter flag must be given as START:STOP (the one continued, "
            "e.g. --A 1.30:1.48), got none"
        )
    if len(ranges) > 1:
        order = [n for n in getattr(args, "_flag_order", []) if n in ranges]
        first, later = order[0], order[-1]
        (a0, a1), (b0, b1) = ranges[first], ranges[later]
        raise UsageError(
            f"--{later} {b0:g}:{b1:g}: only one flag is allowed as START:STOP (the parameter "
            f"continued), and --{first} {a0:g}:{a1:g} is one already"
        )
    ((name, (start, stop)),) = ranges.items()
    if name not in spec.info.parameters:
        raise UsageError(
            f"--{name} {start:g}:{stop:g}: only a model parameter can be continued "
            f"({', '.join('--' + p for p in spec.info.parameters)}); initial states must be one "
            "value"
        )
    if name in spec.info.positive and min(start, stop) <= 0:
        raise UsageError(f"--{name} must be > 0, got {min(start, stop):g}")
    spec.axes.pop(name, None)
    grids = dict(spec.axes)
    if len(grids) > grid_allowed:
        extra = ", ".join(f"--{n}" for n in grids)
        allowed = "one value each" if not grid_allowed else f"at most {grid_allowed} grid flag"
        raise UsageError(
            f"{extra}: {command} has {allowed} allowed besides the START:STOP flag, got "
            "several values"
        )
    for other in grids:
        if other in spec.info.initial_state_names:
            raise UsageError(f"--{other}: initial states must be one value in {command}")
    return name, start, stop, spec


def add_parser(subparsers, model_name):
    parser = subparsers.add_parser(
        "continue",
        epilog="Exit status: 0 done; 3 a partial result (what was found is written, printed "
        "and plotted, marked complete: false with its reason, and a warning line says why); "
        "1 nothing found (a failed computation); 2 bad input.",
        help="continue a periodic orbit in one parameter; locate doublings, folds, Neimark-Sacker",
        description="Pseudo-arclength continuation of a period-P orbit in the one parameter "
        "given as START:STOP (e.g. --A 1.30:1.48), from the attractor reached from the "
        "initial-state flags at START (or, if that is not of period P, an orbit of period P "
        "found by Newton's method), with its Floquet multipliers along the branch and its "
        "bifurcations located to 1e-10 in the parameter (docs/orbits.md). Float64 only.",
    )
    add_range_model_flags(parser, model_name)
    # The library's `period=None` means "the orbit's own"; this command starts from an
    # orbit of the period asked, so its default is the record's (1).
    defaults = signature_defaults("continuation", "continue_orbit")
    add_option_flags(
        parser,
        ["period", "max_points", "ds", "ds_max", "transient", "diagram_points"],
        {name: value for name, value in defaults.items() if name != "period"},
        record=OrbitOptions,
    )
    add_option_flags(parser, ["steps_per_period"])
    parser.add_argument("--plot", metavar="PNG", default=None, help="draw the branch here")
    add_zoom_flag(parser)
    add_output_flags(
        parser, out_help="npz file of the branch (values, states, multipliers, events)"
    )
    parser.set_defaults(func=run)


def start_orbit(model, y0, period, transient, steps):
    """A period-`period` orbit at the model's values: the attractor from y0 if it has
    that period, else one found by `find_orbits` (stable first). (state, message)."""
    from .._integration.stepping import DEFAULT_SOLVER
    from .._orbits.cascade import attractor_orbit
    from .._orbits.search import find_orbits

    y, found = attractor_orbit(model, y0, transient, DEFAULT_SOLVER, steps, 0.0)
    if found == period:
        return y, ""
    search = find_orbits(model, period, seeds=256, steps_per_period=steps)
    candidates = sorted(
        (o for o in search.orbits if o.period == period), key=lambda o: not o.stable
    )
    if not candidates:
        return None, f"no period-{period} orbit found ({search.message})"
    return candidates[0].state, ""


def sampled_diagram(model, name, start, stop, points, y0, steps):
    """(values, samples of the first component) of the engine's orbit diagram."""
    from .._engine.drivers import bifurcation
    from ..models._base import initial_state_names, parameter_names, state_names_of

    values = np.linspace(min(start, stop), max(start, stop), points)
    keywords = {p: float(getattr(model, p)) for p in parameter_names(model) if p != name}
    keywords.update(dict(zip(initial_state_names(model), (float(v) for v in y0))))
    result = bifurcation(
        type(model)(),
        **keywords,
        **{name: values},
        transient=1000,
        samples=64,
        steps_per_period=steps,
    )
    return result.axes[name], result.data[state_names_of(model)[0]]


def checked_range(args, command: str, *, grid_allowed: int = 0):
    """`continued_range`, then the checks of a command on a range before any work:
    float64 only, and --out and --plot writable."""
    name, start, stop, spec = continued_range(args, command, grid_allowed=grid_allowed)
    require_float64_flag(args, command)
    if args.out is not None:
        check_out(args.out)
    if args.plot is not None:
        check_writable(args.plot, "--plot")
    return name, start, stop, spec


def run(args) -> int:
    name, start, stop, spec = checked_range(args, "continue")
    from .._engine.result_files import write_result
    from .._orbits.continuation import continue_orbit

    model, y0 = model_at(args, spec, **{name: start})
    where = f"--{name} {start:g}"
    y, problem = start_orbit(model, y0, args.period, args.transient, args.steps_per_period)
    if y is None:
        raise ConvergenceError(f"at {where}: {problem}")
    branch = continue_orbit(
        model,
        y,
        name,
        stop,
        **flag_values(args, ("period", "ds", "ds_max", "max_points", "steps_per_period")),
    )
    if args.out is not None:
        write_result(args.out, with_command(branch.arrays(), args))
    _print_branch(args, branch, name)
    if args.plot is not None:
        from ..plot._branch import plot_branch

        diagram = None
        if args.diagram_points:
            diagram = sampled_diagram(
                model, name, start, stop, args.diagram_points, y0, args.steps_per_period
            )
        plot_branch(branch, args.plot, diagram=diagram, zoom=args.zoom)
    if not branch.complete:
        kept = f"; the {len(branch.values)} points found are kept" + (
            f" in {args.out}" if args.out else ""
        )
        return report_partial("continue", branch.message + kept)
    return 0


def _print_branch(args, branch, name) -> None:
    if args.json:
        summary = branch.to_json()
        if args.out is not None:
            summary["out"] = args.out
        print_json(summary)
    else:
        print(branch.message)
        for event in branch.events:
            mu = ", ".join(f"{m.real:+.6f}{m.imag:+.6f}j" for m in event.multipliers)
            print(
                f"{event.kind} of the period-{event.period} orbit at {name} = "
                f"{event.value:.12f} (multipliers {mu})"
            )
