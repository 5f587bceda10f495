"""`jaxpend lyapunov-map`: lambda_1, lambda_2 and the period over an (A, omega) grid."""

import time

import numpy as np

from ._common import (
    UsageError,
    add_output_flags,
    add_parameter_flags,
    add_steps_per_period_flag,
    grid_from_args,
    positive_int,
    print_json,
)
from ._sweep_flags import (
    add_sweep_flags,
    check_sweep_paths,
    finish_sweep,
    init_distributed,
    is_main_process,
)


def add_parser(subparsers):
    parser = subparsers.add_parser(
        "lyapunov-map",
        help="tangent-space Lyapunov exponents over an (A, omega) grid",
        description="The Lyapunov spectrum of every point of a grid (typically --A a:b:n "
        "--omega c:d:m) in one batched, chunked, resumable pass of the sweep engine, with "
        "the stroboscopic period detected from the same integration. Writes an npz with "
        "the axes, lambda_max, lambda_2 and period, each of shape (len A, len omega).",
    )
    add_parameter_flags(parser)
    parser.add_argument(
        "--periods",
        type=positive_int("--periods", 2),
        default=500,
        help="drive periods averaged over (default 500)",
    )
    parser.add_argument(
        "--transient",
        type=positive_int("--transient", 0),
        default=200,
        help="drive periods discarded first (default 200)",
    )
    add_steps_per_period_flag(parser)
    parser.add_argument(
        "--plot",
        default=None,
        metavar="PNG",
        help="also draw the heat map (needs range flags --A and --omega)",
    )
    # --samples: the last N periods of the same integration used to detect the period
    # (at most --periods); --chunk-size, --quiet, --resume, --checkpoint as elsewhere.
    add_sweep_flags(parser, transient=200, samples=128)
    add_output_flags(
        parser, out_default="lyapunov_map.npz", out_help="npz file (default lyapunov_map.npz)"
    )
    parser.set_defaults(func=run)


def run(args) -> int:
    init_distributed()
    import jaxpend  # noqa: F401  (x64 switch)

    from .._lyapunov import LyapunovMapKernel
    from .._orbit import describe_failures
    from .._status import STATUS_NONFINITE, STATUS_OK
    from .._sweep import run_sweep

    grid = grid_from_args(args)
    if args.plot is not None:
        if sorted(grid.axes) != ["A", "omega"]:
            raise UsageError(
                f"--plot draws an (A, omega) map: it needs range flags for "
                f"exactly --A and --omega, got axes {list(grid.axes) or 'none'}"
            )
    if args.precision != "float64":
        raise UsageError(
            f"--precision {args.precision}: lyapunov-map computes in float64 only; allowed: float64"
        )
    checkpoint = check_sweep_paths(args)
    try:
        kernel = LyapunovMapKernel(
            periods=args.periods,
            transient=args.transient,
            samples=min(args.samples, args.periods),
            steps_per_period=args.steps_per_period,
        )
    except ValueError as error:
        raise UsageError(str(error)) from None
    start = time.perf_counter()
    results = run_sweep(
        grid,
        kernel,
        outputs=kernel.outputs,
        chunk_size=args.chunk_size,
        checkpoint=checkpoint,
        resume=args.resume,
        quiet=args.quiet,
        fingerprint={
            "kernel": "lyapunov-map",
            "periods": args.periods,
            "transient": args.transient,
            "steps_per_period": args.steps_per_period,
            "samples": kernel.n_samples,
        },
        desc="lyapunov-map",
    )
    seconds = time.perf_counter() - start
    if not is_main_process():
        return 0
    names = list(grid.axes)
    if names == ["omega", "A"]:  # documented layout: (len A, len omega)
        results = {name: np.swapaxes(values, 0, 1) for name, values in results.items()}
        names = ["A", "omega"]
    arrays = {name: grid.axes[name] for name in names}
    arrays.update({name: np.asarray(value) for name, value in grid.fixed.items()})
    arrays.update(results)
    arrays.update(
        {
            "periods": np.asarray(args.periods),
            "transient": np.asarray(args.transient),
            "samples": np.asarray(kernel.n_samples),
            "steps_per_period": np.asarray(args.steps_per_period),
            "axes": np.asarray(names),
        }
    )
    lam = results["lambda_max"]
    chaotic = int(np.sum(lam > 0))
    failures = describe_failures(
        np.where(np.isfinite(lam), STATUS_OK, STATUS_NONFINITE),
        {name: grid.axes[name] for name in names},
    )

    def plot(path):
        from ..plot._lyapunov import plot_map

        plot_map(path, grid.axes["A"], grid.axes["omega"], lam)

    finish_sweep(args, "lyapunov-map", arrays, checkpoint, plot=plot, failures=failures)
    summary = {
        "out": args.out,
        "plot": args.plot,
        "grid_shape": list(lam.shape),
        "axes": {k: [float(v[0]), float(v[-1]), int(v.size)] for k, v in grid.axes.items()},
        "periods": args.periods,
        "transient": args.transient,
        "points": grid.size,
        "chaotic_points": chaotic,
        "nan_points": int(np.sum(~np.isfinite(lam))),
        "seconds": round(seconds, 3),
        "seconds_per_point": seconds / grid.size,
    }
    if args.json:
        print_json(summary)
    else:
        print(
            f"wrote {args.out}: lambda_max {lam.shape}, {chaotic} of {grid.size} points "
            f"with lambda_1 > 0, {seconds:.1f} s ({1e3 * seconds / grid.size:.2f} ms/point)"
            + (f"; figure {args.plot}" if args.plot else "")
        )
    return 0
