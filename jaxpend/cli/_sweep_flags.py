"""Flags shared by the sweep subcommands (bifurcation, period-map, basins, lyapunov-map).

- `--transient N` drive periods discarded (>= 0), `--samples N` states kept (>= 2);
- `--chunk-size N` grid points per chunk (>= 1; default sized to memory);
- `--quiet` no progress; `--plot PNG` also draw the figure;
- `--resume` continue an interrupted sweep from its checkpoint, `--checkpoint DIR`
  (default: `OUT.partial/` beside `--out`). Finished chunks are kept there until the
  output has been written; a run without `--resume` refuses to overwrite them.

`add_sweep_flags` adds only the flags the parser does not define yet, so a subcommand
with its own `--transient` default keeps it.
"""

import argparse
import os

from ._common import UsageError, check_writable, positive_int

__all__ = [
    "add_sweep_flags",
    "checkpoint_dir",
    "check_sweep_paths",
    "init_distributed",
    "finish_sweep",
    "local_device_count",
]


def add_sweep_flags(
    parser: argparse.ArgumentParser, *, transient: int = 300, samples: int = 200
) -> None:
    existing = set(parser._option_string_actions)
    group = parser.add_argument_group("sweep")
    flags = [
        (
            "--transient",
            dict(
                type=positive_int("--transient", 0),
                default=transient,
                metavar="N",
                help=f"drive periods discarded first (default {transient})",
            ),
        ),
        (
            "--samples",
            dict(
                type=positive_int("--samples", 2),
                default=samples,
                metavar="N",
                help=f"states kept, one per drive period (default {samples})",
            ),
        ),
        (
            "--chunk-size",
            dict(
                type=positive_int("--chunk-size"),
                default=None,
                metavar="N",
                help="grid points per chunk (default: sized to the memory)",
            ),
        ),
        ("--quiet", dict(action="store_true", help="no progress output")),
        (
            "--resume",
            dict(action="store_true", help="continue an interrupted sweep from its checkpoint"),
        ),
        (
            "--checkpoint",
            dict(
                default=None,
                metavar="DIR",
                help="directory for finished chunks (default: OUT.partial)",
            ),
        ),
        ("--plot", dict(default=None, metavar="PNG", help="also draw the figure")),
    ]
    for flag, options in flags:
        if flag not in existing:
            group.add_argument(flag, **options)


def checkpoint_dir(args: argparse.Namespace) -> str:
    """`--checkpoint`, or `OUT.partial` beside the output file."""
    if getattr(args, "checkpoint", None):
        return args.checkpoint
    return os.path.abspath(args.out) + ".partial"


def check_sweep_paths(args: argparse.Namespace) -> str:
    """Refuse unwritable --out, --plot and checkpoint paths before any work; return the
    checkpoint directory."""
    check_writable(args.out)
    if getattr(args, "plot", None):
        check_writable(args.plot, "--plot")
    directory = checkpoint_dir(args)
    check_writable(directory, "--checkpoint", directory=True)
    if os.path.abspath(directory) == os.path.abspath(args.out):
        raise UsageError(f"--checkpoint: {directory!r} is the output file; give another path")
    return directory


def init_distributed() -> None:
    """Join a multi-process run when one is configured (see docs/explorer.md).

    `JAX_COORDINATOR_ADDRESS` (host:port of process 0), `JAX_NUM_PROCESSES` and
    `JAX_PROCESS_ID`, or `JAXPEND_DISTRIBUTED=1` on a cluster that JAX detects itself
    (SLURM, Open MPI, TPU pods). Nothing happens otherwise.
    """
    wanted = os.environ.get("JAXPEND_DISTRIBUTED", "").strip().lower() in ("1", "true", "yes")
    if not wanted and not os.environ.get("JAX_COORDINATOR_ADDRESS"):
        return
    import jax

    def number(name):
        text = os.environ.get(name)
        if text is None:
            return None
        try:
            return int(text)
        except ValueError:
            raise UsageError(f"{name} must be an integer, got {text!r}") from None

    if not jax.distributed.is_initialized():
        jax.distributed.initialize(
            num_processes=number("JAX_NUM_PROCESSES"), process_id=number("JAX_PROCESS_ID")
        )


def sweep_keywords(args: argparse.Namespace, checkpoint: str) -> dict:
    """The keywords that the Python API functions share with these flags."""
    return {
        "transient": args.transient,
        "samples": args.samples,
        "chunk_size": args.chunk_size,
        "precision": args.precision,
        "checkpoint": checkpoint,
        "resume": args.resume,
        "quiet": args.quiet,
    }


def grid_keywords(grid) -> dict:
    """A grid as the API's parameter keywords: its axes (in order), then fixed values."""
    return {**grid.axes, **grid.fixed}


def is_main_process() -> bool:
    import jax

    return jax.process_index() == 0


def period_summary(period, rotating=None) -> str:
    """'P1: 310, P2: 200, none: 12' (and how many rotate)."""
    import numpy as np

    values, counts = np.unique(np.asarray(period), return_counts=True)
    parts = [f"{'none' if v == 0 else f'P{int(v)}'}: {int(c)}" for v, c in zip(values, counts)]
    text = ", ".join(parts)
    if rotating is not None:
        text += f"; rotating: {int(np.sum(rotating))}"
    return text


def finish_sweep(
    args, command: str, arrays: dict, checkpoint, *, plot=None, failures: str = ""
) -> None:
    """What every sweep command does with its result, in this order: write the npz
    atomically, only then drop the checkpoint (so a crash in between loses nothing),
    draw the figure with `plot(path)` when `--plot` was given, and name failed members
    on stderr."""
    import sys

    from .._io import save_npz_atomic
    from .._sweep import discard_checkpoint

    save_npz_atomic(args.out, arrays)
    discard_checkpoint(checkpoint)
    if args.plot and plot is not None:
        plot(args.plot)
    if failures:
        print(f"jaxpend {command}: {failures}", file=sys.stderr)


def local_device_count() -> int:
    import jax

    return jax.local_device_count()
