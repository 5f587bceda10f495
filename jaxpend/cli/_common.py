"""Conventions shared by every subcommand: model flags, ranges, grids, outputs.

- `--model pendulum|duffing|vanderpol|parametric` (default pendulum) picks the model;
  its fields and initial state are the flags (`--g --L --beta --A --omega --theta0 --v0`
  for the pendulum, `--delta --alpha --beta --gamma --omega --x0 --v0` for Duffing),
  defaulting to the model's own values. Each takes a number, a range `START:STOP:NUM`
  (inclusive, like numpy.linspace) or a comma list. Ranges and lists become grid axes,
  in the order the flags appear on the command line.
- Option flags (`--transient`, `--samples`, `--steps-per-period`, ...) come from the
  library's own definitions, the settings records (`SweepSettings`; `add_option_flags`).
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

from .._core.defaults import PRECISIONS
from .._core.errors import InputError
from .._core.json_values import to_builtin
from .._core.options import option_fields
from .._engine.settings import SweepSettings
from ..models._catalog import BUILT_IN, model_class, model_info

__all__ = [
    "UsageError",
    "parse_values",
    "add_model_flags",
    "add_option_flags",
    "given_options",
    "model_from_args",
    "GridSpec",
    "OrderedValues",
    "grid_from_args",
    "add_output_flags",
    "check_writable",
    "print_json",
    "positive_int",
    "add_force_flag",
    "check_run_time",
    "check_out",
    "command_attrs",
    "with_command",
]


class UsageError(InputError):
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
            from .._core.memory import check_fits_in_memory

            try:
                check_fits_in_memory(
                    8 * num, f"{flag} axis alone: {num} float64 values", advice="use a smaller NUM"
                )
            except InputError as error:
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


class OrderedValues(argparse.Action):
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


def add_model_flags(
    parser: argparse.ArgumentParser,
    model_name: str,
    *,
    exclude=(),
    choose: bool = True,
    action: type = None,
) -> None:
    """`--model` (unless `choose=False`) and the chosen model's parameter and
    initial-state flags, but those in `exclude`; `action` (default `OrderedValues`)
    parses each flag's value, for a command whose flags take more (e.g. START:STOP).

    The model is chosen before the parser is built (`jaxpend.cli.main` reads `--model`
    first), so each model's own flags, help and defaults are shown. They come from the
    model catalog, which reads the model's class without importing JAX.
    """
    # `--theta0 -3.14:3.14:400`: argparse takes a word that starts with "-" for an option
    # unless it looks like a negative number; make negative ranges and lists look so.
    parser._negative_number_matcher = re.compile(r"^-(\d|\.\d)[\d.eE+\-:,]*$")
    if choose:
        parser.add_argument(
            "--model",
            choices=list(BUILT_IN),
            default=model_name,
            help=f"the model (default {next(iter(BUILT_IN))}); its fields are the flags below",
        )
    else:
        parser.set_defaults(model=model_name)
    action = OrderedValues if action is None else action
    info = model_info(model_name)
    group = parser.add_argument_group(
        f"{model_name} parameters and initial state (a number, START:STOP:NUM, or a comma list)"
    )
    helps = dict(info.units)
    helps.update({f"{n}0": "initial " + info.units.get(n, n) for n in info.state_names})
    defaults = info.defaults()
    for name in info.names:
        if name in exclude:
            continue
        group.add_argument(
            f"--{name}",
            action=action,
            default=None,
            metavar="V",
            help=f"{helps.get(name, name)} (default {defaults[name]:g})",
        )


def model_flags(model_name: str) -> list[str]:
    """The flags of a model's parameters and initial state, e.g. ['--g', ..., '--v0']."""
    return [f"--{n}" for n in model_info(model_name).names]


def model_from_args(args: argparse.Namespace):
    """The template model of `--model` (its defaults; the grid overrides them). This
    imports JAX: call it after every argument check."""
    return model_class(args.model)()


class GridSpec:
    """The grid the model flags describe, checked without JAX: `axes` {name: values}
    in flag order, `fixed` {name: value} for single values, and the model's `info`.

    **Raises:** `UsageError` for a value <= 0 of a parameter that must be positive.
    """

    def __init__(self, args: argparse.Namespace, names=None):
        self.info = model_info(args.model)
        self.axes, self.fixed = {}, {}
        order = [n for n in getattr(args, "_flag_order", []) if names is None or n in names]
        for name in order:
            values = getattr(args, name)
            if name in self.info.positive and not np.all(values > 0):
                bad = float(values[values <= 0][0])
                raise UsageError(f"--{name} must be > 0, got {bad:g}")
            if values.size == 1:
                self.fixed[name] = float(values[0])
            else:
                self.axes[name] = values

    @property
    def state(self) -> tuple:
        return self.info.initial_state_names

    @property
    def shape(self) -> tuple:
        return tuple(v.size for v in self.axes.values())

    @property
    def size(self) -> int:
        return math.prod(self.shape)

    def values_of(self, name: str) -> np.ndarray:
        """Every value `name` takes on the grid (its default when not given)."""
        if name in self.axes:
            return self.axes[name]
        return np.asarray([self.fixed.get(name, self.info.defaults()[name])])

    def grid(self, args: argparse.Namespace):
        """The library's `Grid` (imports JAX)."""
        from .._engine.grid import Grid

        try:
            return Grid(self.axes, self.fixed, model=model_from_args(args))
        except InputError as error:
            raise UsageError(f"--{str(error)}") from None


def grid_from_args(args: argparse.Namespace, names=None):
    """A `Grid` from the model flags: multi-valued flags are axes, in flag order."""
    return GridSpec(args, names).grid(args)


def add_option_flags(
    parser: argparse.ArgumentParser,
    names,
    defaults=None,
    *,
    record=SweepSettings,
    given_only: bool = False,
    help_suffix=None,
) -> None:
    """Flags for the fields `names` of a settings `record` (`steps_per_period` ->
    `--steps-per-period`), with their help and limits from that one definition;
    `defaults` are this command's defaults where they differ from the record's;
    `help_suffix` {name: text} adds to a flag's help what only this command says.

    With `given_only`, a flag the user did not give stays None (a switch False) and the
    help shows the default the library will apply: the command passes on only what was
    given (`given_options`), so the library's defaults are the only ones. Flags already
    defined are skipped.
    """
    defaults = dict(defaults or {})
    help_suffix = dict(help_suffix or {})
    fields = option_fields(record)
    existing = set(parser._option_string_actions)
    for name in names:
        field = fields[name]
        flag = "--" + name.replace("_", "-")
        if flag in existing:
            continue
        default = defaults.get(name, field.default)
        meta = field.metadata
        shown = f" (default {default})" if default is not None else ""
        text = f"{meta['help']}{shown}{help_suffix.get(name, '')}"
        options = dict(default=None if given_only else default, help=text)
        if field.type in ("bool", bool):
            options = dict(action="store_true", help=meta["help"])
        elif name == "precision":
            options.update(choices=PRECISIONS)
        elif meta["minimum"] is not None:
            options.update(type=positive_int(flag, meta["minimum"]), metavar=meta["metavar"])
        elif "float" in str(field.type):
            options.update(type=positive_float(flag), metavar=meta["metavar"])
        else:
            options.update(metavar=meta["metavar"])
        parser.add_argument(flag, **options)


def given_options(args: argparse.Namespace, names) -> dict:
    """The settings among `names` that the command line gave (see `add_option_flags`)."""
    given = {}
    for name in names:
        value = getattr(args, name, None)
        if value is not None and value is not False:
            given[name] = value
    return given


def positive_float(name: str):
    """An argparse `type` for finite numbers > 0, with a message naming the flag."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}") from None
        if not (math.isfinite(value) and value > 0):
            raise argparse.ArgumentTypeError(f"expected a finite number > 0, got {text!r}")
        return value

    parse.__name__ = name
    return parse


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


def add_force_flag(parser) -> None:
    """`--force`: run even when the run-time bound says it would take over a year."""
    parser.add_argument(
        "--force",
        action="store_true",
        help="run even when the estimated time is beyond a year (see docs/robustness.md)",
    )


def check_run_time(args, *, members, periods, steps_per_period, companions=0, flags="--periods"):
    """Refuse, before any work, a run no hardware could finish within a year (unless
    `--force`), naming the bound and the flags to shrink (`jaxpend._core.run_time`)."""
    from .._core.run_time import check_run_time as check

    try:
        check(
            members=members,
            periods=periods,
            steps_per_period=steps_per_period,
            companions=companions,
            force=getattr(args, "force", False),
            advice=f"ask for less ({flags}), or pass --force to run it anyway",
        )
    except InputError as error:
        raise UsageError(str(error)) from None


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
