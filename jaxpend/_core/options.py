"""Settings records: each setting defined once, with its default, limits and help.

A settings record is a frozen dataclass whose fields are made by `option(...)`. The
field is the one definition of the setting: the library's keyword of that name takes
its default, `check_options` enforces its limits with a message naming it, and the
command line builds its flag (`--steps-per-period` for `steps_per_period`) with the same
default and help (`jaxpend.cli._option_flags.add_option_flags`). No JAX here, so the command
line can check its arguments before JAX loads.

A field made with `affects_results=False` (where a sweep checkpoints, how large its
chunks are, whether it prints progress) takes no part in the record's equality and
hash: two sweeps that compute the same numbers share one compiled program however they
are run.
"""

import dataclasses
import math

from .errors import InputError

__all__ = ["option", "check_options", "option_fields", "is_integer", "is_number"]


def option(
    default,
    help: str,
    *,
    minimum=None,
    metavar: str = "N",
    cli: bool = True,
    affects_results: bool = True,
):
    """A settings field: `default`, a one-line `help`, `minimum` for integers (None: not
    an integer setting), the flag's `metavar`, whether the CLI offers it (`cli`), and
    whether it changes the numbers computed (`affects_results`)."""
    return dataclasses.field(
        default=default,
        compare=affects_results,
        metadata={"help": help, "minimum": minimum, "cli": cli, "metavar": metavar},
    )


def option_fields(record) -> dict:
    """{name: dataclasses.Field} of a settings record (class or instance)."""
    return {field.name: field for field in dataclasses.fields(record)}


def check_options(record) -> None:
    """Enforce every integer field's minimum.

    **Raises:** `InputError` naming the field, the value and the minimum.
    """
    for field in dataclasses.fields(record):
        minimum = field.metadata.get("minimum")
        value = getattr(record, field.name)
        if minimum is None or (value is None and field.default is None):
            continue
        if isinstance(value, bool) or not is_integer(value) or value < minimum:
            raise InputError(f"{field.name} must be an integer >= {minimum}, got {value!r}")


def is_integer(value) -> bool:
    try:
        return int(value) == value
    except (TypeError, ValueError, OverflowError):
        return False


def is_number(value) -> bool:
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError, OverflowError):
        return False
