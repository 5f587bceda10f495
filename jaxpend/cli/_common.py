"""Conventions shared by every subcommand: parameter flags, ranges, grids, outputs.

- `--g --L --beta --A --omega --theta0 --v0` default to the paper's values. Each takes a
  number, a range `START:STOP:NUM` (inclusive, like numpy.linspace) or a comma list.
  Ranges and lists become grid axes, in the order the flags appear on the command line.
- `--precision float64|float32`, `--out PATH`, `--json`.
- Bad input raises `UsageError`; `jaxpend.cli.main` prints it as one line on stderr and
  exits with status 2, as argparse does.
"""

import argparse
import json
import math
import os
import re
import sys

import numpy as np

from .._grid import PAPER_VALUES, Grid
from .._precision import PRECISIONS

__all__ = [
    "UsageError",
    "parse_values",
    "add_parameter_flags",
    "add_steps_per_period_flag",
    "grid_from_args",
    "add_output_flags",
    "check_writable",
    "print_json",
    "positive_int",
]


class UsageError(ValueError):
    """Bad command-line input: printed as one line, exit status 2."""


def parse_values(text: str, flag: str) -> np.ndarray:
    """Parse a number, `START:STOP:NUM` or a comma list into a 1-D float array.

    **Raises:** `UsageError` naming `flag` for anything else: non-numbers, non-finite
    numbers, NUM < 1 or not an integer, empty items.
    """
    text = text.strip()
    allowed = "a number, START:STOP:NUM with NUM >= 1, or a comma list of numbers"
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise UsageError(f"{flag}: expected START:STOP:NUM, got {text!r}")
        start, stop = (_number(p, flag, text, allowed) for p in parts[:2])
        try:
            num = int(parts[2])
        except ValueError:
            raise UsageError(
                f"{flag}: NUM must be an integer >= 1, got {parts[2]!r} in {text!r}"
            ) from None
        if num < 1:
            raise UsageError(f"{flag}: NUM must be an integer >= 1, got {num} in {text!r}")
        if num > 10**6:  # the axis itself must fit (numpy would raise a MemoryError)
            from .._sweep import check_fits_in_memory

            try:
                check_fits_in_memory(
                    8 * num, f"{flag} axis alone: {num} float64 values", advice="use a smaller NUM"
                )
            except ValueError as error:
                raise UsageError(f"{flag}: {error}") from None
        return np.linspace(start, stop, num)
    items = text.split(",")
    return np.asarray([_number(item, flag, text, allowed) for item in items], dtype=float)


def _number(item: str, flag: str, text: str, allowed: str) -> float:
    try:
        value = float(item)
    except ValueError:
        raise UsageError(
            f"{flag}: {item.strip()!r} in {text!r} is not a number; allowed: {allowed}"
        ) from None
    if not math.isfinite(value):
        raise UsageError(f"{flag}: {item.strip()!r} is not finite; allowed: finite numbers")
    return value


class _OrderedValues(argparse.Action):
    """Stores parsed values and remembers the order in which the flags were given."""

    def __call__(self, parser, namespace, text, option_string=None):
        try:
            values = parse_values(text, option_string)
        except UsageError as error:
            parser.error(str(error))
        setattr(namespace, self.dest, values)
        order = list(getattr(namespace, "_flag_order", []))
        if self.dest in order:
            order.remove(self.dest)
        order.append(self.dest)
        namespace._flag_order = order


_HELP = {
    "g": "gravitational acceleration, m/s^2",
    "L": "length, m",
    "beta": "damping, 1/s",
    "A": "drive amplitude, rad/s^2",
    "omega": "drive frequency, rad/s",
    "theta0": "initial angle, rad",
    "v0": "initial angular velocity, rad/s",
}


def add_parameter_flags(parser: argparse.ArgumentParser, names=tuple(PAPER_VALUES)) -> None:
    """The pendulum's parameter and initial-state flags, with the paper's defaults."""
    # `--theta0 -3.14:3.14:400`: argparse takes a word that starts with "-" for an option
    # unless it looks like a negative number; make negative ranges and lists look so.
    parser._negative_number_matcher = re.compile(r"^-(\d|\.\d)[\d.eE+\-:,]*$")
    group = parser.add_argument_group("parameters (a number, START:STOP:NUM, or a comma list)")
    for name in names:
        group.add_argument(
            f"--{name}",
            action=_OrderedValues,
            default=None,
            metavar="V",
            help=f"{_HELP[name]} (default {PAPER_VALUES[name]:g})",
        )


def grid_from_args(args: argparse.Namespace, names=tuple(PAPER_VALUES)) -> Grid:
    """A `Grid` from the parameter flags: multi-valued flags are axes, in flag order."""
    axes, fixed = {}, {}
    order = [name for name in getattr(args, "_flag_order", []) if name in names]
    for name in order:
        values = getattr(args, name)
        if values.size == 1:
            fixed[name] = float(values[0])
        else:
            axes[name] = values
    try:
        return Grid(axes, fixed)
    except ValueError as error:
        raise UsageError(f"--{str(error)}") from None


def positive_int(name: str, minimum: int = 1):
    """An argparse `type` for integers >= minimum, with a message naming the flag."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected an integer >= {minimum}, got {text!r}"
            ) from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"expected an integer >= {minimum}, got {value}")
        return value

    parse.__name__ = name
    return parse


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


def add_steps_per_period_flag(parser: argparse.ArgumentParser) -> None:
    """`--steps-per-period`, defaulting to the library's own default."""
    from .._stepping import DEFAULT_STEPS_PER_PERIOD

    parser.add_argument(
        "--steps-per-period",
        type=positive_int("--steps-per-period"),
        default=DEFAULT_STEPS_PER_PERIOD,
        help=f"fixed steps per drive period (default {DEFAULT_STEPS_PER_PERIOD})",
    )


def check_writable(path: str, flag: str = "--out", *, directory: bool = False) -> None:
    """Refuse, before any work, an output path that cannot be written."""
    target = path if directory else (os.path.dirname(os.path.abspath(path)) or ".")
    if directory and os.path.exists(path) and not os.path.isdir(path):
        raise UsageError(f"{flag}: {path!r} exists and is not a directory")
    probe = target
    while not os.path.exists(probe):
        probe = os.path.dirname(probe) or "."
    if not os.path.isdir(probe) or not os.access(probe, os.W_OK | os.X_OK):
        raise UsageError(
            f"{flag}: cannot write to {path!r} ({probe!r} is not a writable directory)"
        )
    if not directory and os.path.isdir(path):
        raise UsageError(f"{flag}: {path!r} is a directory; give a file name")


def print_json(summary: dict) -> None:
    json.dump(summary, sys.stdout, indent=2, default=_to_builtin)
    sys.stdout.write("\n")


def _to_builtin(value):
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")
