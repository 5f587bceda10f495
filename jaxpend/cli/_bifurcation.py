"""`jaxpend bifurcation`: the orbit diagram over one swept parameter."""

from ._common import UsageError, add_output_flags, add_parameter_flags, grid_from_args, print_json
from ._sweep_flags import (
    add_sweep_flags,
    check_sweep_paths,
    finish_sweep,
    grid_keywords,
    init_distributed,
    is_main_process,
    local_device_count,
    period_summary,
    sweep_keywords,
)


def add_parser(subparsers):
    parser = subparsers.add_parser(
        "bifurcation",
        help="orbit diagram over one swept parameter (npz, png)",
        description="Stroboscopic samples after a transient for every value of one swept "
        "parameter (e.g. --A 1.3:1.5:2000), with the detected period and rotation. Writes "
        "the swept values by name, theta and v (n, samples), period, rotating, winding, "
        "status and the fixed parameters.",
    )
    add_parameter_flags(parser)
    add_sweep_flags(parser)
    add_output_flags(
        parser, out_default="bifurcation.npz", out_help="npz file (default bifurcation.npz)"
    )
    parser.set_defaults(func=run)


def run(args) -> int:
    init_distributed()
    import jaxpend  # noqa: F401  (x64 switch)

    from .._bifurcation import bifurcation

    grid = grid_from_args(args)
    if len(grid.axes) != 1:
        raise UsageError(
            "bifurcation needs exactly one range or list flag (e.g. --A "
            f"1.3:1.5:2000), got {len(grid.axes)}: "
            f"{', '.join('--' + n for n in grid.axes) or 'none'}"
        )
    checkpoint = check_sweep_paths(args)
    result = bifurcation(**sweep_keywords(args, checkpoint), **grid_keywords(grid))
    if not is_main_process():
        return 0

    def plot(path):
        from ..plot._orbit_diagram import plot_orbit_diagram

        plot_orbit_diagram(result, path)

    failures = result.failures() if result.failed else ""
    finish_sweep(args, "bifurcation", result.arrays(), checkpoint, plot=plot, failures=failures)
    name = next(iter(grid.axes))
    if args.json:
        print_json(
            {
                "out": args.out,
                "plot": args.plot,
                "devices": local_device_count(),
                "axis": name,
                "grid_shape": list(grid.shape),
                "samples": args.samples,
                "transient": args.transient,
                "precision": args.precision,
                "failed": result.failed,
                "period": result.period,
                "winding": result.winding,
            }
        )
    else:
        print(
            f"wrote {args.out}: theta {result.theta.shape} over {name}; "
            f"{period_summary(result.period, result.rotating)}"
            + (f"; figure {args.plot}" if args.plot else "")
        )
    return 0
