"""`jaxpend period-map`: the detected period and rotation over two swept parameters."""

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
        "period-map",
        help="detected period and rotation over two parameters (npz, png)",
        description="The stroboscopic period (1..64, 0 = none) and the winding per cycle "
        "for every point of a two-parameter grid (e.g. --A 1:1.5:200 --omega 0.5:0.8:200). "
        "Writes the axes by name, period, rotating, winding, status (n1, n2) and the fixed "
        "parameters.",
    )
    add_parameter_flags(parser)
    add_sweep_flags(parser)
    add_output_flags(
        parser, out_default="period_map.npz", out_help="npz file (default period_map.npz)"
    )
    parser.set_defaults(func=run)


def run(args) -> int:
    init_distributed()
    import jaxpend  # noqa: F401  (x64 switch)

    from .._period_map import period_map

    grid = grid_from_args(args)
    if len(grid.axes) != 2:
        raise UsageError(
            "period-map needs exactly two range or list flags (e.g. --A 1:1.5:200 "
            f"--omega 0.5:0.8:200), got {len(grid.axes)}: "
            f"{', '.join('--' + n for n in grid.axes) or 'none'}"
        )
    checkpoint = check_sweep_paths(args)
    result = period_map(**sweep_keywords(args, checkpoint), **grid_keywords(grid))
    if not is_main_process():
        return 0

    def plot(path):
        from ..plot._maps import plot_period_map

        plot_period_map(result, path)

    failures = result.failures() if result.failed else ""
    finish_sweep(args, "period-map", result.arrays(), checkpoint, plot=plot, failures=failures)
    if args.json:
        print_json(
            {
                "out": args.out,
                "plot": args.plot,
                "devices": local_device_count(),
                "axes": list(grid.axes),
                "grid_shape": list(grid.shape),
                "failed": result.failed,
                "period": result.period,
                "winding": result.winding,
            }
        )
    else:
        print(
            f"wrote {args.out}: period {result.period.shape} over "
            f"({', '.join(grid.axes)}); {period_summary(result.period, result.rotating)}"
            + (f"; figure {args.plot}" if args.plot else "")
        )
    return 0
