"""`jaxpend basins`: basins of attraction over initial states (theta0, v0)."""

from ._common import UsageError, add_output_flags, add_parameter_flags, grid_from_args, print_json
from ._sweep_flags import (
    add_sweep_flags,
    check_sweep_paths,
    finish_sweep,
    grid_keywords,
    init_distributed,
    is_main_process,
    local_device_count,
    sweep_keywords,
)


def add_parser(subparsers):
    parser = subparsers.add_parser(
        "basins",
        help="basins of attraction over initial states (npz, png)",
        description="Label every initial state of a (theta0, v0) grid (e.g. --theta0 "
        "-3.14:3.14:400 --v0 -3:3:400 --A 1.35) by the attractor it settles on: its period, "
        "winding and stroboscopic cycle, matched across points up to phase. Writes theta0, "
        "v0, label (0 = none found), period, winding, status, and per attractor its period, "
        "winding, cycle point and basin size.",
    )
    add_parameter_flags(parser)
    add_sweep_flags(parser)
    add_output_flags(parser, out_default="basins.npz", out_help="npz file (default basins.npz)")
    parser.set_defaults(func=run)


def run(args) -> int:
    init_distributed()
    import jaxpend  # noqa: F401  (x64 switch)

    from .._basins import basins

    grid = grid_from_args(args)
    if set(grid.axes) != {"theta0", "v0"}:
        raise UsageError(
            "basins needs range flags for --theta0 and --v0 and single values for "
            f"the rest, got axes {', '.join('--' + n for n in grid.axes) or 'none'}"
        )
    checkpoint = check_sweep_paths(args)
    result = basins(**sweep_keywords(args, checkpoint), **grid_keywords(grid))
    if not is_main_process():
        return 0

    def plot(path):
        from ..plot._maps import plot_basins

        plot_basins(result, path)

    failures = result.orbits.failures() if result.orbits.failed else ""
    finish_sweep(args, "basins", result.arrays(), checkpoint, plot=plot, failures=failures)
    if args.json:
        print_json(
            {
                "out": args.out,
                "plot": args.plot,
                "devices": local_device_count(),
                "grid_shape": list(grid.shape),
                "failed": result.orbits.failed,
                "attractors": result.describe(),
                "attractor_period": result.attractor_period,
                "attractor_winding": result.attractor_winding,
                "attractor_count": result.attractor_count,
            }
        )
    else:
        print(
            f"wrote {args.out}: label {result.labels.shape}"
            + (f"; figure {args.plot}" if args.plot else "")
        )
        for line in result.describe():
            print("  " + line)
    return 0
