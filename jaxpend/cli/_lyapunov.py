"""`jaxpend lyapunov`: Lyapunov exponents of one point by three estimators, or of a grid.

At one point (single values only) it runs the chosen estimator: the tangent-space
spectrum, the renormalised pair, or the paper's own fit. Over a grid (range or list
flags) it is the Lyapunov-map question of the sweep engine with this command's defaults
(`--periods 2000 --transient 200 --steps-per-period 32`): the same chunks, memory check,
checkpoint, `--resume` and npz layout as `jaxpend lyapunov-map`, a table on stdout
without `--out`. Only the tangent estimator runs over a grid.
"""

import sys

import numpy as np

from .._core.errors import InputError
from ._grid_spec import GridSpec
from ._model_flags import add_model_flags
from ._option_flags import add_option_flags, flag_values, given_options
from ._outputs import add_output_flags, check_out, command_attrs, print_json
from ._run_time import add_force_flag, check_run_time
from ._usage_error import UsageError

METHODS = ("tangent", "two-trajectory", "paper")


_HELP = "Lyapunov exponents (tangent space, two-trajectory, or the paper's fit)"
# argparse folds the white space of a description, so it is written as the prose it is.
_DESCRIPTION = """Lyapunov exponents of the model (--model, default the pendulum), one value
per grid point. tangent: the spectrum from the variational equations (Benettin et al. 1980);
two-trajectory: lambda_max from a renormalised pair (ChaosTools' lyapunov); paper (pendulum
only): the paper's literal eps = 2.22e-16 pair and a straight-line fit. Range flags
(START:STOP:NUM) print a table, or write an npz with --out."""


def add_parser(subparsers, model_name):
    parser = subparsers.add_parser("lyapunov", help=_HELP, description=_DESCRIPTION)
    add_model_flags(parser, model_name)
    add_option_flags(parser, ["periods", "transient"], {"periods": 2000, "transient": 200})
    parser.add_argument(
        "--method", choices=METHODS, default="tangent", help="estimator (default tangent)"
    )
    add_option_flags(parser, ["steps_per_period"])
    parser.add_argument(
        "--d0",
        type=float,
        default=1e-9,
        help="two-trajectory separation, norm of (rad, rad/s) (default 1e-9)",
    )
    parser.add_argument(
        "--t1",
        type=float,
        default=200.0,
        help="--method paper only: end of the pair's integration and of the "
        "fit window, s (default 200, the paper's); --periods and "
        "--transient do not apply to it",
    )
    add_output_flags(parser, out_help="npz file for a grid (default: print a table)")
    add_option_flags(parser, ["chunk_size", "checkpoint", "resume"], given_only=True)
    parser.add_argument("--quiet", action="store_true", help="no progress output (a grid)")
    add_force_flag(parser)
    parser.set_defaults(func=run)


def _grid_settings(args, spec):
    """The Lyapunov-map settings of a grid run, from this command's flags (no JAX)."""
    from .._engine.drivers import LYAPUNOV_MAP
    from .._engine.settings import SweepSettings

    given = {
        "periods": args.periods,
        "transient": args.transient,
        "steps_per_period": args.steps_per_period,
        "precision": args.precision,
        "quiet": args.quiet,
        **given_options(args, ["chunk_size", "resume"]),
    }
    if args.out is not None:
        from ._sweep_outputs import checkpoint_dir, stream_settings

        given["checkpoint"] = checkpoint_dir(args)
        given.update(stream_settings(args))
    elif args.resume or args.checkpoint:
        raise UsageError("--resume and --checkpoint need --out (the grid's npz)")
    try:
        return SweepSettings(**{**LYAPUNOV_MAP.settings_defaults(given), **given})
    except InputError as error:
        raise UsageError(f"--{error}") from None


def compute(grid, *, method, periods, transient, steps_per_period, d0, precision, t1=200.0):
    """lambda_max, spectrum (or None) and status of the single point of `grid`."""
    model, y0 = grid.model_and_state()
    if method == "tangent":
        from .._analysis.tangent_lyapunov import tangent_lyapunov

        result = tangent_lyapunov(
            model,
            y0,
            periods=periods,
            transient=transient,
            steps_per_period=steps_per_period,
            precision=precision,
        )
        spectrum = np.asarray(result.exponents).reshape(-1)
        return spectrum[0], spectrum, np.asarray(result.status).reshape(())
    if method == "two-trajectory":
        from .._analysis.two_trajectory import two_trajectory_lyapunov

        result = two_trajectory_lyapunov(
            model,
            y0,
            periods=periods,
            transient=transient,
            d0=d0,
            steps_per_period=steps_per_period,
            precision=precision,
        )
        return (
            np.asarray(result.lambda_max).reshape(()),
            None,
            np.asarray(result.status).reshape(()),
        )
    from .._analysis.paper_lyapunov import paper_lyapunov

    # The paper's method has no transient and no periods: one pair from t = 0 to t1 s,
    # a straight line through log|dtheta| on all of [0, t1].
    result = paper_lyapunov(model, y0, t1=t1, precision=precision)
    lam = np.asarray(result.slope).reshape(())
    status = np.where(np.isfinite(lam), 0, 1).astype(np.int32)
    return lam, None, status


def run(args) -> int:
    # Every argument is checked before JAX is imported.
    spec = GridSpec(args)
    if args.method != "tangent" and args.model != "pendulum":
        raise UsageError(
            f"--method {args.method} is written for the pendulum's (theta, v); with --model "
            f"{args.model} use --method tangent"
        )
    if spec.axes and args.method != "tangent":
        raise UsageError(
            f"--method {args.method} takes one point (single values); over a grid "
            f"({_flag_list(spec.axes)}) use --method tangent"
        )
    if args.out is not None:
        check_out(args.out, streamed=bool(spec.axes))
    if not (np.isfinite(args.d0) and 0 < args.d0 < 1e-2):
        raise UsageError(f"--d0 must be in (0, 1e-2), got {args.d0}")
    # The paper's pair saturates at the attractor's size within ~300 s, after which a
    # straight-line fit means nothing; 1e5 s also bounds its 20000-sample output grid.
    if not (np.isfinite(args.t1) and 0 < args.t1 <= 1e5):
        raise UsageError(f"--t1 must be in (0, 1e5] s, got {args.t1}")
    if args.method != "paper":  # the paper's pair runs to --t1 <= 1e5 s
        check_run_time(
            args,
            members=spec.size,
            periods=args.transient + args.periods,
            steps_per_period=args.steps_per_period,
            companions=len(spec.state) if args.method == "tangent" else 1,
            flags="--periods, --transient",
        )
    if spec.axes:
        return _run_grid(args, spec)
    return _run_point(args, spec)


def _flag_list(names) -> str:
    return ", ".join(f"--{name}" for name in names)


def _run_grid(args, spec) -> int:
    """The Lyapunov-map question over the grid (module docstring)."""
    settings = _grid_settings(args, spec)
    from .._engine.drivers import LYAPUNOV_MAP
    from .._engine.questions import ask
    from ._sweep_outputs import finish_sweep

    grid = spec.grid(args)
    result = ask(LYAPUNOV_MAP, grid, settings, attrs=command_attrs(args))
    if settings.store is not None:
        result = result.loaded() if result.complete else result
        print(f"wrote {args.out}: lambda_max {result.lambda_max.shape} (tangent)")
        return 0
    failures = result.failures()
    if args.out is not None:
        finish_sweep(args, "lyapunov", result.arrays(), settings.checkpoint, failures=failures)
    elif failures:
        print(f"jaxpend lyapunov: {failures}", file=sys.stderr)
    lam, spectrum = result.lambda_max, result.data["spectrum"]

    def summary():
        return {
            "method": "tangent",
            "periods": settings.periods,
            "transient": settings.transient,
            "precision": settings.precision,
            "parameters": {**grid.fixed, **grid.axes},
            "lambda_max": lam,
            "spectrum": spectrum,
            "spectrum_sum": spectrum.sum(axis=-1),
            "grid_shape": list(grid.shape),
            "failed": result.failed,
        }

    return _report(args, summary, f"{lam.shape} (tangent)", grid, lam, spectrum)


def _run_point(args, spec) -> int:
    """One point, by the chosen estimator."""
    from .._core.status import STATUS_OK
    from .._engine.result_files import write_result

    grid = spec.grid(args)
    lam, spectrum, status = compute(
        grid,
        **flag_values(
            args, ("method", "periods", "transient", "steps_per_period", "d0", "precision", "t1")
        ),
    )
    failed = int(status != STATUS_OK)
    if failed:
        from .._engine.result import describe_failures

        print(f"jaxpend lyapunov: {describe_failures(status, grid.axes)}", file=sys.stderr)
    if args.out is not None:
        arrays = {
            "lambda_max": lam,
            "status": status,
            "method": np.asarray(args.method),
            "periods": np.asarray(args.periods),
            "transient": np.asarray(args.transient),
            "precision": np.asarray(args.precision),
        }
        if spectrum is not None:
            arrays["spectrum"] = spectrum
        arrays.update({name: np.asarray(value) for name, value in grid.fixed.items()})
        write_result(args.out, _labelled_point(arrays, grid, args))

    def summary():
        paper = args.method == "paper"
        point = {
            "method": args.method,
            "periods": None if paper else args.periods,
            "transient": None if paper else args.transient,
            "precision": args.precision,
            "parameters": dict(grid.fixed),
            "lambda_max": lam.item(),
            "grid_shape": [],
            "failed": failed,
        }
        if spectrum is not None:
            point["spectrum"] = spectrum
            point["spectrum_sum"] = spectrum.sum(axis=-1)
        if paper:
            point["t1"] = args.t1
        return point

    # The table of a grid of one point.
    table_spectrum = None if spectrum is None else spectrum[None]
    return _report(args, summary, f"({args.method})", grid, lam.reshape(1), table_spectrum)


def _report(args, summary, written: str, grid, lam, spectrum) -> int:
    """The outcome on stdout: with --json the dict `summary()` (naming --out), else with
    --out the line saying what it holds (`written`), else the table of lam and spectrum."""
    if args.json:
        outcome = summary()
        if args.out is not None:
            outcome["out"] = args.out
        print_json(outcome)
    elif args.out is not None:
        print(f"wrote {args.out}: lambda_max {written}")
    else:
        _print_table(grid, lam, spectrum)
    return 0


def _print_table(grid, lam, spectrum):
    names = list(grid.axes)
    header = [*names, "lambda_max"] + (["lambda_2", "sum"] if spectrum is not None else [])
    print("  ".join(f"{h:>12}" for h in header))
    columns = [grid.flat_values(name) for name in names]
    flat_lam = lam.reshape(-1)
    flat_spec = None if spectrum is None else spectrum.reshape(-1, spectrum.shape[-1])
    for i in range(flat_lam.size):
        row = [f"{c[i]:12.6g}" for c in columns] + [f"{flat_lam[i]:12.6f}"]
        if flat_spec is not None:
            row += [f"{flat_spec[i, 1]:12.6f}", f"{flat_spec[i].sum():12.6f}"]
        print("  ".join(row))


def _labelled_point(arrays, grid, args) -> dict:
    """One point's arrays with their Dataset's description: `lambda_max` and `status`
    scalars, `spectrum` along `exponent`; method, settings and the point as attributes."""
    from .._core.labelled import attach, describe, variable
    from .._core.status import STATUS_ATTRS

    variables = {
        "lambda_max": variable([], {"long_name": "largest Lyapunov exponent", "units": "1/s"}),
        "status": variable([], STATUS_ATTRS),
    }
    if "spectrum" in arrays:
        variables["spectrum"] = variable(
            ["exponent"], {"long_name": "Lyapunov spectrum, descending", "units": "1/s"}
        )
    attrs = {
        "model": grid.model_name,
        "method": args.method,
        "precision": args.precision,
        "steps_per_period": args.steps_per_period,
        **(
            {"t1": args.t1}
            if args.method == "paper"
            else {"periods": args.periods, "transient": args.transient}
        ),
        **({"d0": args.d0} if args.method == "two-trajectory" else {}),
        **grid.fixed,
        **command_attrs(args),
    }
    return attach(arrays, describe(result="Lyapunov", variables=variables, attrs=attrs))
