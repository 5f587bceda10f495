"""What a command writes: `--precision float64|float32`, `--out PATH`, `--json`, the
checks that an output can be written before any work, and the command line a result
carries."""

import argparse
import json
import os
import sys

from .._core.defaults import PRECISIONS
from .._core.json_values import to_builtin
from ._usage_error import UsageError

__all__ = [
    "add_output_flags",
    "check_writable",
    "check_out",
    "print_json",
    "command_attrs",
    "with_command",
]


def add_output_flags(
    parser: argparse.ArgumentParser, *, out_default=None, out_help="output file", out=True
) -> None:
    """`--precision`, `--json` and (unless `out=False`, for commands that write no file)
    `--out`."""
    parser.add_argument(
        "--precision",
        choices=PRECISIONS,
        default="float64",
        help="floating-point precision (default float64)",
    )
    if out:
        parser.add_argument("--out", default=out_default, metavar="PATH", help=out_help)
    parser.add_argument(
        "--json", action="store_true", help="print a machine-readable summary on stdout"
    )


def check_writable(path: str, flag: str = "--out", *, directory: bool = False) -> None:
    """Refuse, before any work, an output path that cannot be written."""
    target = path if directory else (os.path.dirname(os.path.abspath(path)) or ".")
    if directory and os.path.exists(path) and not os.path.isdir(path):
        raise UsageError(f"{flag}: {path!r} exists and is not a directory")
    probe = target
    while not os.path.exists(probe):
        probe = os.path.dirname(probe) or "."
    if (
        not os.path.isdir(probe)
        or not os.access(probe, os.W_OK | os.X_OK)
        or not _can_create(probe)
    ):
        raise UsageError(
            f"{flag}: cannot write to {path!r} ({probe!r} is not a writable directory)"
        )
    if not directory and os.path.isdir(path):
        raise UsageError(f"{flag}: {path!r} is a directory; give a file name")


def _can_create(directory: str) -> bool:
    """Whether a file can be created in `directory`: os.access says yes to root
    everywhere, /proc included, so create (and remove) an empty probe file."""
    import tempfile

    try:
        handle, name = tempfile.mkstemp(dir=directory, prefix=".jaxpend-probe-")
    except OSError:
        return False
    os.close(handle)
    os.remove(name)
    return True


def print_json(summary: dict) -> None:
    json.dump(summary, sys.stdout, indent=2, default=to_builtin)
    sys.stdout.write("\n")


def check_out(path: str, *, streamed: bool = False) -> str:
    """Refuse, before any work, an --out that cannot be written in its format (a missing
    extra, an existing store, an unwritable place); return the format."""
    from .._engine.result_files import check_output

    kind = check_output(path, streamed=streamed)
    check_writable(path, directory=kind == "zarr")
    return kind


def command_attrs(args) -> dict:
    """The Dataset attribute naming the command line that made a result: for .nc and
    .zarr outputs. An npz stays the same bytes whatever command made it (a resumed run,
    another --out or --checkpoint, several processes: the suite compares them byte for
    byte), so it carries none."""
    import shlex

    from .._engine.result_files import output_format

    words = getattr(args, "_argv", None)
    if words is None or output_format(getattr(args, "out", None) or "") == "npz":
        return {}
    return {"command": shlex.join(["jaxpend", *words])}


def with_command(arrays: dict, args) -> dict:
    """A result's arrays with the command line among its Dataset's attributes."""
    from .._core.labelled import attach, schema_of

    schema = schema_of(arrays)
    if schema is not None:
        schema["attrs"].update(command_attrs(args))
        attach(arrays, schema)
    return arrays
