"""The `jaxpend` command line. Each subcommand lives in its own module `_<name>.py`
exposing `add_parser(subparsers)` (which sets `run` as the parser's default `func`)."""

import argparse
import importlib
import sys

from ._common import UsageError

# Subcommand modules, in the order `jaxpend --help` lists them.
SUBCOMMANDS = ["simulate", "lyapunov", "lyapunov-map"]


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr (then exit status 2)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="jaxpend",
        description="JAX-accelerated explorer for the damped driven pendulum "
        "theta'' = -(g/L) sin(theta) - beta theta' + A sin(omega t).",
    )
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in SUBCOMMANDS:
        module = importlib.import_module(f"._{name.replace('-', '_')}", __name__)
        module.add_parser(subparsers)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)  # argparse itself exits 2 on bad flags
    try:
        return int(args.func(args) or 0)
    except (UsageError, ValueError) as error:
        # One line, no traceback: the message names the argument, the value, what is allowed.
        message = str(error).splitlines()[0] if str(error) else type(error).__name__
        print(f"jaxpend {args.command}: error: {message}", file=sys.stderr)
        return 2
    except OSError as error:
        print(f"jaxpend {args.command}: error: {error}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"jaxpend {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
