"""Where a sweep command's results go: the output (an npz, a netCDF file or a Zarr store
that every chunk is written into as it finishes), the checkpoint beside it, the figure.

Every path is checked before any work (`check_sweep_paths`); `finish_sweep` writes the
result atomically and only then drops the checkpoint, so a crash in between loses
nothing; `report_store` says what a streamed sweep (or one worker's share of it) left
in its store.
"""

import argparse
import os
import sys

from .._core.errors import InputError
from .._engine.result_files import check_output, output_format
from ._outputs import check_writable, print_json
from ._usage_error import UsageError

__all__ = ["checkpoint_dir", "check_sweep_paths", "finish_sweep", "report_store", "stream_settings"]


def checkpoint_dir(args: argparse.Namespace) -> str | None:
    """`--checkpoint`, or `OUT.partial` beside the output file; None for a .zarr store
    (its own checkpoint)."""
    if getattr(args, "checkpoint", None):
        return args.checkpoint
    if output_format(args.out) == "zarr":
        return None
    return os.path.abspath(args.out) + ".partial"


def stream_settings(args) -> dict:
    """`store` and `worker` of a .zarr --out (checked: --worker needs one, --checkpoint
    is the store itself)."""
    worker = getattr(args, "worker", None)
    if output_format(args.out) != "zarr":
        if worker is not None:
            raise UsageError(
                f"--worker needs a .zarr --out (the store the workers share), got {args.out!r}"
            )
        return {}
    if getattr(args, "checkpoint", None):
        raise UsageError(
            "--checkpoint: a .zarr --out is its own checkpoint; leave --checkpoint out"
        )
    if worker is not None:
        from .._engine.settings import parse_worker

        try:
            worker = parse_worker(worker)
        except InputError as error:
            raise UsageError(f"--{error}") from None
    return {"store": args.out, "worker": worker}


def check_sweep_paths(args: argparse.Namespace) -> str | None:
    """Refuse unwritable --out, --plot and checkpoint paths, and a format whose extra is
    missing, before any work; return the checkpoint directory (None for a .zarr)."""
    kind = check_output(args.out, streamed=True)
    check_writable(args.out, directory=kind == "zarr")
    if getattr(args, "plot", None):
        check_writable(args.plot, "--plot")
    directory = checkpoint_dir(args)
    if directory is None:
        stream_settings(args)
        return None
    check_writable(directory, "--checkpoint", directory=True)
    if os.path.abspath(directory) == os.path.abspath(args.out):
        raise UsageError(f"--checkpoint: {directory!r} is the output file; give another path")
    return directory


def finish_sweep(
    args, command: str, arrays: dict, checkpoint, *, plot=None, failures: str = ""
) -> None:
    """What every sweep command does with its result, in this order: write the npz
    atomically, only then drop the checkpoint (so a crash in between loses nothing),
    draw the figure with `plot(path)` when `--plot` was given, and name failed members
    on stderr."""
    import sys

    from .._engine.checkpoint import discard_checkpoint
    from .._engine.result_files import write_result

    write_result(args.out, arrays)
    discard_checkpoint(checkpoint)
    if getattr(args, "plot", None) and plot is not None:
        plot(args.plot)
    if failures:
        print(f"jaxpend {command}: {failures}", file=sys.stderr)


def report_store(args, command, result, spec) -> int:
    """What a sweep streamed into a store reports: no result in memory, so a line (or
    JSON) about the store, and the figure from the store read whole."""
    sweep = result.sweep
    store = sweep.store
    done, total = len(store.finished()), store.n_chunks()
    worker = sweep.settings.worker
    who = f"worker {worker[0]}/{worker[1]}: " if worker else ""
    if sweep.complete:
        failures = sweep.failures()
        if failures:
            print(f"jaxpend {command.name}: {failures}", file=sys.stderr)
        if args.plot:
            loaded = result if result is not sweep else sweep.loaded()
            command.plot(loaded, args.plot)
    if args.json:
        print_json(
            {
                "out": args.out,
                "plot": args.plot if sweep.complete else None,
                "model": args.model,
                "axes": list(spec.axes),
                "grid_shape": list(spec.shape),
                "precision": args.precision,
                "chunks_done": done,
                "chunks": total,
                "complete": sweep.complete,
                "worker": list(worker) if worker else None,
                "failed": sweep.failed if sweep.complete else None,
            }
        )
    elif sweep.complete:
        names = ", ".join(sweep.data)
        print(
            f"{who}wrote {args.out}: {names} over ({', '.join(spec.axes)}), {total} chunks"
            + (f"; figure {args.plot}" if args.plot else "")
        )
    else:
        print(
            f"{who}its chunks are in {args.out}; {done} of {total} chunks are done: the store "
            "is complete once every worker has finished (or run one with --resume)"
        )
    return 0
