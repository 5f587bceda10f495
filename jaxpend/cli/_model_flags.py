"""The model flags: `--model pendulum|duffing|vanderpol|parametric` (default pendulum)
picks the model, and its fields and initial state are the flags (`--g --L --beta --A
--omega --theta0 --v0` for the pendulum, `--delta --alpha --beta --gamma --omega --x0 --v0`
for Duffing), defaulting to the model's own values. Each takes a number, a range
`START:STOP:NUM` (inclusive, like numpy.linspace) or a comma list; ranges and lists become
grid axes, in the order the flags appear on the command line (`GridSpec`).

Bad input raises `UsageError`; `jaxpend.cli.main` prints it as one line on stderr and
exits with status 2, as argparse does.
"""

import argparse
import math
import re
from typing import ClassVar

import numpy as np

from .._core.errors import InputError
from ..models._catalog import BUILT_IN, model_class, model_info
from ._usage_error import UsageError

__all__ = [
    "parse_values",
    "OrderedValues",
    "IntervalOrValues",
    "add_model_flags",
    "model_flags",
    "model_from_args",
]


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


class IntervalOrValues(OrderedValues):
    """A model flag that also takes `START:STOP` (one colon, two finite numbers): an
    interval, whose meaning each command gives in `take_interval`; `expected` and `finite`
    word its errors ("{flag}: {expected}, got {text!r}" for non-numbers, "{flag}:
    {finite}, got ..." for non-finite ends). Any other form is an `OrderedValues` value,
    taken by `take_values`."""

    expected: ClassVar[str]
    finite: ClassVar[str]

    def __call__(self, parser, namespace, text, option_string=None):
        parts = text.split(":")
        if len(parts) != 2:
            self.take_values(parser, namespace, text, option_string)
            return
        try:
            start, stop = (float(p) for p in parts)
        except ValueError:
            parser.error(f"{option_string}: {self.expected}, got {text!r}")
        if not (math.isfinite(start) and math.isfinite(stop)):
            parser.error(f"{option_string}: {self.finite}, got {text!r}")
        self.take_interval(parser, namespace, (start, stop), text, option_string)

    def take_interval(self, parser, namespace, interval, text, option_string):
        raise NotImplementedError

    def take_values(self, parser, namespace, text, option_string):
        super().__call__(parser, namespace, text, option_string)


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
