"""The `jaxpend` command line.

Each subcommand is a value with an `add_parser(subparsers, model_name)`: a sweep command
is a `SweepCommand` (`_sweep_command.py`), the others are modules `_<name>.py` of their
own. `subcommands()` lists them in the order `jaxpend --help` shows them. `--model` is
read before the parser is built, so that each subcommand shows and accepts the chosen
model's own parameter flags. No JAX is imported to build the parser or check the
arguments.
"""

import argparse
import os
import sys

from . import (
    _attractors,
    _bench,
    _cascade,
    _continue,
    _explore,
    _lyapunov,
    _orbits,
    _paper,
    _simulate,
)
from ._sweep_command import COMMANDS as _SWEEPS
from ._usage_error import UsageError  # noqa: F401 (re-exported: the type of bad input)


def subcommands() -> tuple:
    """Every subcommand, in the order `jaxpend --help` lists them (the sweep commands
    as registered in `_sweep_command.COMMANDS`)."""
    return (
        _paper,
        _simulate,
        _lyapunov,
        *_SWEEPS.values(),
        _attractors,
        _orbits,
        _continue,
        _cascade,
        _explore,
        _bench,
    )


DEFAULT_MODEL = "pendulum"


class _Parser(argparse.ArgumentParser):
    """argparse, but a usage error is one line on stderr (then exit status 2)."""

    def error(self, message):
        self.exit(2, f"{self.prog}: error: {message}\n")


def chosen_model(argv) -> str:
    """The `--model NAME` (or `--model=NAME`) of a command line, else the default; an
    unknown name is left for argparse to refuse with the list of models."""
    from ..models._catalog import BUILT_IN

    name = DEFAULT_MODEL
    for i, word in enumerate(argv):
        if word == "--model" and i + 1 < len(argv):
            name = argv[i + 1]
        elif word.startswith("--model="):
            name = word.split("=", 1)[1]
    return name if name in BUILT_IN else DEFAULT_MODEL


def build_parser(model_name: str = DEFAULT_MODEL) -> argparse.ArgumentParser:
    parser = _Parser(
        prog="jaxpend",
        description="JAX-accelerated explorer for periodically driven oscillators: the "
        "damped driven pendulum theta'' = -(g/L) sin(theta) - beta theta' + A sin(omega t) "
        "(default), Duffing, van der Pol and the parametric pendulum (--model).",
    )
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for command in subcommands():
        command.add_parser(subparsers, model_name)
    return parser


def _use_all_host_cores() -> None:
    """One XLA host device per CPU core, unless XLA_FLAGS already chooses; with
    JAXPEND_HOISTED_LOOPS=1 also each device's loops compiled as single kernels
    (`_core/xla_flags.py`), unless XLA_FLAGS sets backend options itself.

    The hoisted loops are an opt-in, not the default: they change the last bits of
    programs over one or a few members (`simulate` of one trajectory, `lyapunov` at one
    point, an orbit's multipliers), so a default would make those results depend on a
    switch (docs/design.md, section 6).

    XLA runs one computation on one host device single-threaded; the sweep engine shards
    each chunk over all local devices, so N host devices use N cores (measured in
    docs/explorer.md). It only affects the CPU platform (a GPU stays the default device),
    and it must happen before JAX creates its backends, so it lives here and not in the
    library, which never changes process-wide settings. Opt out: JAXPEND_HOST_DEVICES=0
    (or set --xla_force_host_platform_device_count yourself).
    """
    import os

    if "jax" in sys.modules:  # JAX may already have created its backends
        try:
            # JAX has no public query for this; without it, a backend created earlier
            # would silently ignore the flag.
            from jax._src import xla_bridge

            if xla_bridge.backends_are_initialized():
                return  # too late (main called inside a process that already used JAX)
        except (ImportError, AttributeError):
            return
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:
        cores = os.cpu_count() or 1
    flags = host_device_flags(os.environ, cores)
    if flags is not None:
        os.environ["XLA_FLAGS"] = flags


def host_device_flags(environ, cores: int) -> str | None:
    """The `XLA_FLAGS` that `_use_all_host_cores` sets from `environ` (XLA_FLAGS,
    JAXPEND_HOST_DEVICES, JAXPEND_HOISTED_LOOPS) on `cores` cores; None to leave them."""
    flags = environ.get("XLA_FLAGS", "")
    if "xla_force_host_platform_device_count" in flags:
        return None
    setting = environ.get("JAXPEND_HOST_DEVICES", "").strip()
    if setting in ("0", "1"):
        return None
    try:
        count = int(setting) if setting else cores
    except ValueError:
        count = cores
    if count <= 1:
        return None
    flags = f"{flags} --xla_force_host_platform_device_count={count}"
    hoist = environ.get("JAXPEND_HOISTED_LOOPS", "").strip() in ("1", "true", "yes")
    if hoist and "xla_backend_extra_options" not in flags:  # the user's own options win
        from .._core.xla_flags import HOISTED_LOOPS_FLAG

        flags = f"{flags} {HOISTED_LOOPS_FLAG}"
    return flags.strip()


def _refuse_other_models_flags(parser, argv, extras, model_name) -> None:
    """A flag of another model gets a message naming the chosen model's own flags."""
    from ._model_flags import model_flags

    unknown = [word.split("=", 1)[0] for word in extras if word.startswith("--")]
    if unknown:
        own = ", ".join(model_flags(model_name))
        parser.exit(
            2,
            f"jaxpend: error: {unknown[0]} is not a flag of --model {model_name} (or of this "
            f"command); the model's flags are {own}\n",
        )
    if extras:
        parser.error(f"unrecognized arguments: {' '.join(extras)}")


def main(argv=None) -> int:
    """Run one command line; never a traceback (unless JAXPEND_DEBUG=1): every failure
    is one line on stderr and an exit status from one table (`_failures.py`): 2 for bad
    input, 1 for a failed computation or environment, 3 for a partial result, 70 for an
    internal error, 130 when interrupted; a reader of the output that has gone
    (`| head`) ends it silently with 141, as SIGPIPE would."""
    args = None
    original_stdout = sys.stdout
    sys.stdout = _GuardedStdout(original_stdout)
    try:
        words = sys.argv[1:] if argv is None else list(argv)
        _use_all_host_cores()
        model_name = chosen_model(words)
        parser = build_parser(model_name)
        args, extras = parser.parse_known_args(words)  # argparse itself exits 2 on bad flags
        _refuse_other_models_flags(parser, words, extras, model_name)
        args._argv = words  # the command line, for the results' attributes
        if argv is None:  # a real command line (not a call from Python): cache XLA programs
            from ._compile_cache import enable_compile_cache

            enable_compile_cache()
        code = int(args.func(args) or 0)
        _flush_stdout()
        return code
    except SystemExit:  # argparse's own exits (usage errors: 2, --help: 0)
        raise
    except BaseException as error:  # noqa: BLE001 (every failure becomes one line)
        from ._failures import report_failure

        code = report_failure(getattr(args, "command", None), error, args)
        if isinstance(error, OSError) and getattr(error, "filename", None) == "<stdout>":
            _silence_stdout()
        return code
    finally:
        sys.stdout = original_stdout


class _GuardedStdout:
    """sys.stdout, but a failed write or flush (a full disk under `> file`) raises an
    `OSError` naming "<stdout>", so that the one-line report says what could not be
    written. A reader that has gone (`BrokenPipeError`) passes unchanged."""

    def __init__(self, stream):
        self._stream = stream

    def write(self, text):
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            raise
        except OSError as error:
            raise OSError(error.errno, error.strerror or str(error), "<stdout>") from error

    def flush(self):
        try:
            return self._stream.flush()
        except BrokenPipeError:
            raise
        except OSError as error:
            raise OSError(error.errno, error.strerror or str(error), "<stdout>") from error

    def __getattr__(self, name):
        return getattr(self._stream, name)


def _flush_stdout() -> None:
    """Deliver what the command printed now, so that a failure to (a full disk under
    `> file`) is the command's failure, not a message lost at interpreter exit."""
    try:
        sys.stdout.flush()
    except BrokenPipeError:
        _silence_stdout()
        raise


def _silence_stdout() -> None:
    """Point stdout at /dev/null: what could not be delivered is dropped, so that the
    interpreter's own flush at exit cannot fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)
    except (OSError, ValueError):
        pass


def entry_point() -> None:
    """The `jaxpend` command: `main()` on `sys.argv`, then an ordinary interpreter exit
    (every output file is written and synced by then, `_core/files.py`)."""
    sys.exit(main())


if __name__ == "__main__":
    entry_point()
