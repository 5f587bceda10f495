"""Option flags (`--transient`, `--samples`, `--steps-per-period`, ...) from the
library's own definitions, the settings records (`SweepSettings`; `add_option_flags`), and
the argparse `type`s that check their values."""

import argparse
import math

from .._core.defaults import PRECISIONS
from .._core.options import option_fields
from .._engine.settings import SweepSettings

__all__ = ["add_option_flags", "given_options", "flag_values", "positive_float", "positive_int"]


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


def flag_values(args: argparse.Namespace, names) -> dict:
    """The values of the flags `names`, keyed by name: a library keyword and the flag that
    sets it share one name (`max_iter` <- `--max-iter`), so a call passes them on as
    `**flag_values(args, (...))`. Unlike `given_options`, defaults are passed too."""
    return {name: getattr(args, name) for name in names}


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
