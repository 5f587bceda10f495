"""`jaxpend simulate`: trajectories over a grid, written to an npz."""

import sys

import numpy as np

from .._core.defaults import MAX_STEPS_LIMIT
from .._core.memory import check_fits_in_memory
from ._grid_spec import GridSpec
from ._model_flags import add_model_flags
from ._option_flags import add_option_flags, positive_int
from ._outputs import add_output_flags, check_out, command_attrs, print_json
from ._usage_error import UsageError

_HELP = "integrate trajectories and save them (npz)"
# argparse folds the white space of a description, so it is written as the prose it is.
_DESCRIPTION = """Integrate the model (--model, default the pendulum) over a grid of
parameters and initial states. Writes ts (n_save,), ys (*grid, n_save, n) and the parameter
values."""


def add_parser(subparsers, model_name):
    parser = subparsers.add_parser("simulate", help=_HELP, description=_DESCRIPTION)
    add_model_flags(parser, model_name)
    parser.add_argument("--t0", type=float, default=0.0, help="start time, s (default 0)")
    parser.add_argument("--t1", type=float, default=200.0, help="end time, s (default 200)")
    parser.add_argument(
        "--n-save",
        type=positive_int("--n-save", 2),
        default=20000,
        help="number of saved times (default 20000)",
    )
    parser.add_argument(
        "--rtol",
        type=float,
        default=None,
        help="adaptive steps with this relative tolerance (default: fixed steps)",
    )
    parser.add_argument(
        "--atol",
        type=float,
        default=None,
        help="absolute tolerance for adaptive steps (default: rtol)",
    )
    add_option_flags(parser, ["steps_per_period"])
    add_output_flags(
        parser,
        out_default="trajectories.npz",
        out_help="output (default trajectories.npz): .npz, .nc or .zarr (these two need "
        "jaxpend[xarray])",
    )
    parser.set_defaults(func=run)


def run(args) -> int:
    # Every argument is checked before JAX is imported.
    spec = GridSpec(args)
    check_out(args.out)
    for flag in ("t0", "t1"):
        if not np.isfinite(getattr(args, flag)):
            raise UsageError(f"--{flag} must be finite, got {getattr(args, flag)}")
    if not args.t1 > args.t0:
        raise UsageError(f"--t1 must be > --t0, got t0={args.t0}, t1={args.t1}")
    # Every built-in model's drive period is 2 pi / omega.
    shortest = 2 * np.pi / float(np.max(spec.values_of("omega")))
    steps = (args.t1 - args.t0) / shortest * args.steps_per_period
    if args.rtol is None and args.atol is None and steps > MAX_STEPS_LIMIT:
        raise UsageError(
            f"--t1 {args.t1:g} (from --t0 {args.t0:g}) takes {steps:.3g} steps of "
            f"{args.steps_per_period} per drive period; at most {MAX_STEPS_LIMIT} "
            "are allowed"
        )
    for flag in ("rtol", "atol"):  # each checked as given, before one defaults to the other
        value = getattr(args, flag)
        if value is not None and not (np.isfinite(value) and value > 0):
            raise UsageError(f"--{flag} must be finite and > 0, got {value}")
    # Refuse a result that cannot fit before building the grid's arrays (the API checks
    # again, but by then the per-member parameters exist).
    itemsize = np.dtype(args.precision).itemsize
    n = len(spec.state)
    check_fits_in_memory(
        2 * spec.size * args.n_save * n * itemsize,
        f"{spec.size} members x {args.n_save} saved times x {n} x {itemsize} B, "
        "held twice while it is computed",
        advice="use fewer points or a smaller --n-save",
    )
    from .._core.files import Blocks
    from .._core.labelled import attach
    from .._core.status import STATUS_OK
    from .._engine.result import describe_failures
    from .._engine.result_files import write_result
    from .._integration.labels import batch_axes, trajectory_labels
    from .._integration.simulate import simulate
    from ..models._base import state_names_of

    controller = None  # constant steps: the path that imports no diffrax
    if args.rtol is not None or args.atol is not None:
        import diffrax

        rtol = args.rtol if args.rtol is not None else args.atol
        atol = args.atol if args.atol is not None else rtol
        controller = diffrax.PIDController(rtol=rtol, atol=atol)
    grid = spec.grid(args)
    model, y0 = grid.model_and_state()
    sol = simulate(
        model,
        y0,
        args.t0,
        args.t1,
        n_save=args.n_save,
        stepsize_controller=controller,
        steps_per_period=args.steps_per_period,
        precision=args.precision,
    )
    shape = grid.shape
    status = np.asarray(sol.status).reshape(shape)
    arrays = {
        "ts": np.asarray(sol.ts),
        # Written from the devices' buffers as they are (no joined copy on the host).
        "ys": Blocks.of(sol.ys, (*shape, args.n_save, n)),
        "status": status,
        "precision": np.asarray(args.precision),
    }
    arrays.update({name: values for name, values in grid.axes.items()})
    arrays.update({name: np.asarray(value) for name, value in grid.fixed.items()})
    batch = batch_axes(shape, model=grid.model, axes=grid.axes)
    batch.fixed = dict(grid.fixed)
    attrs = {"model": grid.model_name, "precision": args.precision, **dict(sol.provenance)}
    labels = trajectory_labels(
        batch,
        state_names=state_names_of(grid.model),
        units=dict(grid.model.units),
        attrs={**attrs, **command_attrs(args)},
    )
    write_result(args.out, attach(arrays, labels))
    failed = int(np.sum(status != STATUS_OK))
    if failed:
        print(f"jaxpend simulate: {describe_failures(status, grid.axes)}", file=sys.stderr)
    if args.json:
        print_json(
            {
                "out": args.out,
                "grid_shape": list(shape),
                "n_save": args.n_save,
                "precision": args.precision,
                "failed": failed,
                "axes": {k: v.tolist() for k, v in grid.axes.items()},
                "fixed": grid.fixed,
                "final_state": np.asarray(sol.ys[:100, -1, :]).tolist(),
            }
        )
    else:
        print(f"wrote {args.out}: ys {arrays['ys'].shape}, {args.precision}")
    return 0
