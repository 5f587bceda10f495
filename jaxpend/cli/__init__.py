"""The `jaxpend` command line. Each subcommand lives in its own module `_<name>.py`
exposing `add_parser(subparsers)` (which sets `run` as the parser's default `func`)."""

import argparse
import importlib
import sys

from ._common import UsageError

# Subcommand modules, in the order `jaxpend --help` lists them.
SUBCOMMANDS = [
    "paper",
    "simulate",
    "lyapunov",
    "lyapunov-map",
    "bifurcation",
    "period-map",
    "basins",
    "bench",
]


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


def _use_all_host_cores() -> None:
    """One XLA host device per CPU core, unless XLA_FLAGS already chooses.

    XLA runs one computation on one host device single-threaded; the sweep engine shards
    each chunk over all local devices, so N host devices use N cores (measured in
    docs/explorer.md). It only affects the CPU platform (a GPU stays the default device),
    and it must happen before JAX creates its backends, so it lives here and not in the
    library, which never changes process-wide settings. Opt out: JAXPEND_HOST_DEVICES=0
    (or set --xla_force_host_platform_device_count yourself).
    """
    import os

    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_force_host_platform_device_count" in flags:
        return
    setting = os.environ.get("JAXPEND_HOST_DEVICES", "").strip()
    if setting in ("0", "1"):
        return
    try:
        from jax._src import xla_bridge

        if xla_bridge.backends_are_initialized():
            return  # too late (main called inside a process that already used JAX)
    except (ImportError, AttributeError):
        return
    try:
        count = int(setting) if setting else len(os.sched_getaffinity(0))
    except (ValueError, AttributeError):
        count = os.cpu_count() or 1
    if count > 1:
        os.environ["XLA_FLAGS"] = f"{flags} --xla_force_host_platform_device_count={count}".strip()


def main(argv=None) -> int:
    _use_all_host_cores()
    parser = build_parser()
    args = parser.parse_args(argv)  # argparse itself exits 2 on bad flags
    if argv is None:  # a real command line (not a call from Python): cache XLA programs
        from .._compile_cache import enable_compile_cache

        enable_compile_cache()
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
