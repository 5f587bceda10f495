"""What the command line says when a command fails: one line on stderr, an exit status.

The status comes from the exception's type alone, in one table (`_TABLE`; the kinds
are `jaxpend._core.errors`), never from the words of its message:

- 0: done;
- 1: a failed computation or environment: no convergence, out of memory (host or
  device), disk full or not writable, a damaged or busy checkpoint, a lost process of a
  `jax.distributed` run, XLA's runtime errors;
- 2: bad input (`InputError`: the message names the argument, the value and what is
  allowed), including a request too large for the machine, refused up front;
- 3: a partial result: what was found is written, printed and plotted, marked
  incomplete, with a warning line (`cascade`, `continue`);
- 70: an internal error (a bug): `internal error: TYPE: ...; rerun with
  JAXPEND_DEBUG=1 ...`;
- 130: interrupted (Ctrl-C); 141: the reader of the output went away (`| head`),
  silently, as SIGPIPE would.

For a sweep whose finished chunks are on disk, the line says where, and that `--resume`
continues from them. `JAXPEND_DEBUG=1` prints the traceback first, for bug reports. No
JAX here: JAX's runtime error is recognised by its class name and its status code (the
first word of its message, XLA's `RESOURCE_EXHAUSTED` and so on), so a failure before
JAX is imported is reported the same way.
"""

import errno
import os
import sys
import traceback

from .._core.errors import (
    CheckpointError,
    ComputationMemoryError,
    ConvergenceError,
    DistributedError,
    InputError,
)

__all__ = [
    "report_failure",
    "report_partial",
    "debug_enabled",
    "EXIT_FAILED",
    "EXIT_USAGE",
    "EXIT_PARTIAL",
    "EXIT_INTERNAL",
]

EXIT_FAILED = 1
EXIT_USAGE = 2
EXIT_PARTIAL = 3
EXIT_INTERNAL = 70  # EX_SOFTWARE of sysexits.h
EXIT_INTERRUPTED = 130
EXIT_PIPE = 141  # 128 + SIGPIPE

_JAX_RUNTIME_ERRORS = ("JaxRuntimeError", "XlaRuntimeError")


def debug_enabled() -> bool:
    return os.environ.get("JAXPEND_DEBUG", "").strip().lower() not in ("", "0", "off", "no")


def _first_line(error: BaseException) -> str:
    text = str(error).strip()
    return text.splitlines()[0].strip() if text else type(error).__name__


def _kept_chunks(args) -> str:
    """'; N finished chunks are kept in DIR: rerun with --resume ...', when a sweep's
    checkpoint holds some, else ''."""
    if args is None or not hasattr(args, "resume") or not getattr(args, "out", None):
        return ""
    from ._sweep_outputs import checkpoint_dir

    directory = checkpoint_dir(args)
    if directory is None:  # a .zarr store: its own checkpoint
        return _kept_in_store(args.out)
    try:
        chunks = [n for n in os.listdir(directory) if n.startswith("chunk-")]
    except OSError:
        return ""
    if not os.path.exists(os.path.join(directory, "manifest.json")):
        return ""
    return (
        f"; {len(chunks)} finished chunk{'s are' if len(chunks) != 1 else ' is'} kept in "
        f"{directory!r}: rerun the same command with --resume to continue"
    )


def _kept_in_store(path) -> str:
    done = os.path.join(path, "_jaxpend", "done")
    try:
        count = len(os.listdir(done))
    except OSError:
        return ""
    return (
        f"; {count} finished chunk{'s are' if count != 1 else ' is'} in the store {path!r}: "
        "rerun the same command with --resume to continue"
    )


def _describe_os_error(error: OSError) -> str:
    where = f" {error.filename!r}" if error.filename else ""
    reason = error.strerror or _first_line(error)
    if error.errno in (errno.ENOSPC, errno.EDQUOT):
        return f"no space left on the device writing{where} ({reason}); free some space"
    if error.errno in (errno.EACCES, errno.EPERM):
        return f"permission denied for{where} ({reason}); choose a writable path"
    if error.errno == errno.EROFS:
        return f"read-only file system at{where}; choose a writable path"
    return f"{reason}{(' for' + where) if where else ''}"


def _runtime_status_code(error: BaseException) -> str:
    """XLA's status code of a JAX runtime error: the first word of its message."""
    return _first_line(error).split(":", 1)[0].strip()


def _is_jax_runtime_error(error: BaseException) -> bool:
    return type(error).__name__ in _JAX_RUNTIME_ERRORS


def _out_of_memory_advice(args) -> str:
    return "; use a smaller --chunk-size or fewer points" + _kept_chunks(args)


# (type or predicate, status, message). The first entry the exception matches decides.
_TABLE = (
    (KeyboardInterrupt, EXIT_INTERRUPTED, lambda e, a: "interrupted" + _kept_chunks(a)),
    (InputError, EXIT_USAGE, lambda e, a: "error: " + _first_line(e)),
    (
        DistributedError,
        EXIT_FAILED,
        lambda e, a: "error: " + _first_line(e) + _kept_chunks(a),
    ),
    (ConvergenceError, EXIT_FAILED, lambda e, a: "error: " + _first_line(e)),
    (CheckpointError, EXIT_FAILED, lambda e, a: "error: " + _first_line(e)),
    (
        ComputationMemoryError,
        EXIT_FAILED,
        lambda e, a: f"error: out of memory ({_first_line(e)})" + _out_of_memory_advice(a),
    ),
    (
        MemoryError,
        EXIT_FAILED,
        lambda e, a: (
            f"error: out of host memory ({_first_line(e) if str(e) else 'MemoryError'}); ask "
            "for fewer points or samples (or a smaller --chunk-size for a sweep)" + _kept_chunks(a)
        ),
    ),
    (OSError, EXIT_FAILED, lambda e, a: "error: " + _describe_os_error(e) + _kept_chunks(a)),
    (
        lambda e: _is_jax_runtime_error(e) and _runtime_status_code(e) == "RESOURCE_EXHAUSTED",
        EXIT_FAILED,
        lambda e, a: (
            f"error: out of memory on the device ({_first_line(e)})" + _out_of_memory_advice(a)
        ),
    ),
    (
        _is_jax_runtime_error,
        EXIT_FAILED,
        lambda e, a: f"error: the computation failed ({_first_line(e)})" + _kept_chunks(a),
    ),
)


def _describe(error: BaseException, args) -> tuple[int, str]:
    """(exit status, message) for an exception that left a subcommand."""
    for kind, status, message in _TABLE:
        matches = isinstance(error, kind) if isinstance(kind, type) else kind(error)
        if matches:
            return status, message(error, args)
    return EXIT_INTERNAL, (
        f"internal error: {type(error).__name__}: {_first_line(error)}; rerun with "
        "JAXPEND_DEBUG=1 for the traceback and report it" + _kept_chunks(args)
    )


def report_failure(command: str | None, error: BaseException, args=None) -> int:
    """Print the one line for `error` (and, with JAXPEND_DEBUG=1, the traceback first);
    return the exit status."""
    if isinstance(error, BrokenPipeError):
        # Whoever read the output has gone (`jaxpend simulate --json | head`): the
        # command's files are written, and there is no one left to tell. Exit as a
        # tool stopped by SIGPIPE does, silently.
        return EXIT_PIPE
    status, message = _describe(error, args)
    if debug_enabled():
        traceback.print_exception(error, file=sys.stderr)
    print(f"jaxpend{' ' + command if command else ''}: {message}", file=sys.stderr, flush=True)
    if isinstance(error, DistributedError) and _distributed_runtime_running():
        # Leave now: at a normal exit jax.distributed's shutdown barrier waits for the
        # dead peer, fails, and XLA aborts the process with a C++ stack trace.
        os._exit(status)
    return status


def report_partial(command: str, reason: str) -> int:
    """The warning line of a partial result (everything found is already written and
    printed); returns `EXIT_PARTIAL`."""
    print(
        f"jaxpend {command}: warning: the result is partial (complete: false): {reason}",
        file=sys.stderr,
        flush=True,
    )
    return EXIT_PARTIAL


def _distributed_runtime_running() -> bool:
    jax = sys.modules.get("jax")
    if jax is None:
        return False
    try:
        return bool(jax.distributed.is_initialized())
    except Exception:  # noqa: BLE001 (an old JAX without the query)
        return False
