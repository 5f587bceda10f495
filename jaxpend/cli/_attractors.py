"""`jaxpend attractors`: the attractors reached from a batch of initial states, found,
and their basin fractions; over a parameter range, the global continuation.

Initial states: a grid (`--x0 -1:1:400 --v0 -0.5:1:400`, START:STOP:NUM or comma
lists), or `--samples N` uniform random states in a box (`--x0 -1:1 --v0 -0.5:1`,
START:STOP, `--seed`), components not given at the model's default initial state.
A parameter given as a range or a list (`--gamma 0.1:0.4:100`; one or two) makes it a
continuation: the attractors at each value, matched across values (`--threshold`).
Everything is checked before JAX is imported; bad input exits with status 2 and one
line naming the flag.
"""

import math

import numpy as np

from .._basins.attractor_settings import AttractorSettings
from .._core.errors import InputError
from ._model_flags import IntervalOrValues, add_model_flags, model_from_args
from ._option_flags import add_option_flags, given_options, positive_int
from ._outputs import add_output_flags, check_out, check_writable, print_json, with_command
from ._run_time import add_force_flag, check_run_time
from ._usage_error import UsageError

__all__ = ["add_parser", "run", "Box"]

# The settings offered as flags, from `AttractorSettings` (help and defaults there).
_SETTINGS_FLAGS = (
    "steps_per_period",
    "tol",
    "max_period",
    "min_repeat",
    "match_tol",
    "segment",
    "home_tol",
    "consecutive",
    "max_periods",
    "recurrences",
    "locate",
    "chaotic_hits",
    "witnesses",
    "horizon",
    "batch",
    "lyapunov_periods",
)


class Box(tuple):
    """START:STOP of a flag: a box for random initial states."""


class _Values(IntervalOrValues):
    """A number, START:STOP:NUM, a comma list (as every model flag), or START:STOP: a box."""

    expected = "expected START:STOP with numbers"
    finite = "START:STOP must be finite"

    def take_interval(self, parser, namespace, interval, text, option_string):
        setattr(namespace, self.dest, Box(interval))
        order = [n for n in getattr(namespace, "_flag_order", []) if n != self.dest]
        namespace._flag_order = [*order, self.dest]


_HELP = "attractors found from many initial states, basin fractions, continuation"
# argparse folds the white space of a description, so it is written as the prose it is.
_DESCRIPTION = """The distinct attractors reached from a batch of initial states: periodic
ones by their cycle, chaotic or quasi-periodic ones by the cells of a coarse grid over the
section their samples visit (docs/attractors.md). Members stop as soon as they reach a known
attractor. Initial states: a grid (--x0 -1:1:400 --v0 -0.5:1:400) or --samples N uniform in
a box (--x0 -1:1 --v0 -0.5:1). A parameter range (--gamma 0.1:0.4:100) continues the
attractors over it, matched across values."""


def _add_count_flag(group, flag: str, help: str) -> None:
    """An optional count N >= 1: None when not given, the library then choosing."""
    group.add_argument(flag, type=positive_int(flag), default=None, metavar="N", help=help)


def add_parser(subparsers, model_name):
    parser = subparsers.add_parser("attractors", help=_HELP, description=_DESCRIPTION)
    add_model_flags(parser, model_name, action=_Values)
    group = parser.add_argument_group("attractors")
    _add_count_flag(
        group,
        "--samples",
        "N random initial states, uniform in the boxes START:STOP of the state flags",
    )
    group.add_argument(
        "--seed", type=positive_int("--seed", 0), default=0, help="of the random states (0)"
    )
    add_option_flags(group, _SETTINGS_FLAGS, record=AttractorSettings, given_only=True)
    _add_count_flag(
        group,
        "--cells",
        "cells per state component of the section grid (default 32 for a 2-D state)",
    )
    group.add_argument(
        "--box",
        action="append",
        default=[],
        metavar="NAME=LO:HI",
        help="the section grid's interval of a state component, e.g. v=-3:3 (repeatable; "
        "default: from the first segment)",
    )
    group.add_argument(
        "--lyapunov",
        action="store_true",
        help="lambda_1 of every attractor (default: of the non-periodic ones only)",
    )
    group.add_argument(
        "--threshold",
        type=float,
        default=math.inf,
        metavar="X",
        help="continuation: set distance below which attractors of neighbouring values "
        "are one (default inf)",
    )
    group.add_argument(
        "--measures",
        action="store_true",
        help="a grid over two initial-state components: also the basin measures of its "
        "labels (basin entropy, fractal test, uncertainty exponent, Wada; unsettled and "
        "diverged points count as basins)",
    )
    group.add_argument("--quiet", action="store_true", help="no progress output")
    group.add_argument("--plot", default=None, metavar="PNG", help="also draw the figure")
    add_force_flag(group)
    add_output_flags(parser, out_help="output (default: none): .npz, .nc or .zarr")
    parser.set_defaults(func=run)
    return parser


def _classify(args):
    """(state axes, state boxes, state numbers, parameter axes, parameter numbers), from
    the model flags in the order given. No JAX."""
    from ..models._catalog import model_info

    info = model_info(args.model)
    states = set(info.initial_state_names)
    axes, boxes, fixed, ranges, numbers = {}, {}, {}, {}, {}
    for name in getattr(args, "_flag_order", []):
        value = getattr(args, name)
        if name in states:
            if isinstance(value, Box):
                boxes[name] = value
            elif value.size > 1:
                axes[name] = value
            else:
                fixed[name] = float(value[0])
            continue
        if isinstance(value, Box):
            lower, upper = value
            raise UsageError(
                f"--{name}: got {lower:g}:{upper:g}, a box (START:STOP), which only initial "
                "states take; allowed for a parameter: a number, START:STOP:NUM or a comma list"
            )
        values = np.asarray(value, float)
        if name in info.positive and not np.all(values > 0):
            raise UsageError(f"--{name} must be > 0, got {float(values[values <= 0][0]):g}")
        if values.size > 1:
            ranges[name] = values
        else:
            numbers[name] = float(values[0])
    return info, axes, boxes, fixed, ranges, numbers


def _check(args, info, axes, boxes, ranges) -> dict:
    """Every combination refused before any work; the keywords of the settings."""
    if boxes and args.samples is None:
        raise UsageError(
            f"--{next(iter(boxes))} START:STOP is a box: give --samples N for N random "
            "initial states in it (or START:STOP:NUM for a grid)"
        )
    if args.samples is not None and not boxes:
        raise UsageError(
            f"--samples needs a box: give at least one of "
            f"{', '.join('--' + n for n in info.initial_state_names)} as START:STOP"
        )
    if boxes and axes:
        raise UsageError(
            f"give the initial states as a grid (--{next(iter(axes))} START:STOP:NUM) or as "
            f"random samples in a box (--{next(iter(boxes))} START:STOP), not both"
        )
    for name, (lower, upper) in boxes.items():
        if not upper > lower:
            raise UsageError(
                f"--{name} {lower:g}:{upper:g} is an empty box; give START:STOP with STOP > START"
            )
    if len(ranges) > 2:
        raise UsageError(
            f"a continuation takes one or two parameter ranges, got {len(ranges)}: "
            f"{', '.join('--' + n for n in ranges)}"
        )
    if not args.threshold > 0:
        raise UsageError(f"--threshold must be > 0 (inf allowed), got {args.threshold:g}")
    settings = given_options(args, _SETTINGS_FLAGS)
    settings.update(precision=args.precision, quiet=args.quiet)
    if args.cells is not None:
        settings["cells"] = args.cells
    if args.lyapunov:
        settings["lyapunov"] = True
    box = {}
    for text in args.box:
        name, _, bounds = text.partition("=")
        parts = bounds.split(":")
        try:
            lower, upper = (float(p) for p in parts)
        except ValueError:
            raise UsageError(f"--box: expected NAME=LO:HI, e.g. v=-3:3, got {text!r}") from None
        if name.strip() not in info.state_names:
            raise UsageError(
                f"--box: {name.strip()!r} is no state component of --model {args.model}; "
                f"components: {', '.join(info.state_names)}"
            )
        box[name.strip()] = (lower, upper)
    if box:
        settings["box"] = box
    try:
        AttractorSettings(**settings)
    except InputError as error:
        raise UsageError(f"--{str(error).replace('_', '-', 1)}") from None
    return settings


def run(args) -> int:
    info, axes, boxes, fixed, ranges, numbers = _classify(args)
    settings = _check(args, info, axes, boxes, ranges)
    if args.out is not None:
        check_out(args.out)
    if args.plot is not None:
        check_writable(args.plot, "--plot")
    if args.plot is not None and ranges and len(ranges) != 1:
        raise UsageError("--plot draws a continuation over one parameter; give one range")
    if args.plot is not None and not ranges and not boxes and len(axes) not in (0, 2):
        raise UsageError(
            "--plot draws basins over two initial-state components; give two grid axes "
            f"(got {', '.join('--' + n for n in axes)})"
        )
    if args.measures and (ranges or boxes or len(axes) != 2):
        raise UsageError(
            "--measures needs a grid over two initial-state components "
            "(e.g. --theta0 -3.14:3.14:256 --v0 -3:3:256) and no parameter range"
        )
    states = args.samples if boxes else int(np.prod([v.size for v in axes.values()] or [1]))
    values = int(np.prod([v.size for v in ranges.values()] or [1]))
    resolved = AttractorSettings(**settings)
    check_run_time(
        args,
        members=states * values,
        periods=resolved.max_periods,
        steps_per_period=resolved.steps_per_period,
        flags="--max-periods, --samples or the grid",
    )
    keywords = {**settings, **numbers, **fixed, **axes, **{k: tuple(v) for k, v in boxes.items()}}
    if boxes:
        keywords.update(samples=args.samples, seed=args.seed)
    model = model_from_args(args)
    if ranges:
        return _continuation(args, model, keywords, ranges)
    from .._basins.find_attractors import find_attractors

    result = find_attractors(model, **keywords)
    if args.out is not None:
        from .._engine.result_files import write_result

        write_result(args.out, with_command(result.arrays(), args))
    if args.plot is not None:
        from ..plot._attractors import plot_attractor_basins, plot_attractor_samples

        if result.kind == "grid" and len(result.axes) == 2:
            plot_attractor_basins(result, args.plot)
        else:
            plot_attractor_samples(result, args.plot)
    measures, lines = {}, []
    if args.measures:
        from ._sweep_command import basin_measures_report

        key, value, lines = basin_measures_report(result.labels)
        measures[key] = value
    if args.json:
        print_json(
            {
                "model": args.model,
                "parameters": {k: float(getattr(result.model, k)) for k in info.parameters},
                "initial_states": result.kind,
                "members": int(result.labels.size),
                **result.summary(),
                **measures,
                "cost": result.cost,
                "out": args.out,
                "plot": args.plot,
            }
        )
    else:
        print("\n".join(result.describe() + lines))
    return 0


def _continuation(args, model, keywords, ranges) -> int:
    from .._basins.continuation import global_continuation

    result = global_continuation(model, threshold=args.threshold, **keywords, **ranges)
    if args.out is not None:
        from .._engine.result_files import write_result

        write_result(args.out, with_command(result.arrays(), args))
    if args.plot is not None:
        from ..plot._attractors import plot_fractions

        plot_fractions(result, args.plot)
    if args.json:
        print_json(
            {
                "model": args.model,
                **result.summary(),
                "cost": result.cost,
                "out": args.out,
                "plot": args.plot,
            }
        )
    else:
        print("\n".join(result.describe()))
    return 0
