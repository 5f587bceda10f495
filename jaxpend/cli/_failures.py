"""What the command line says when a command fails: one line on stderr, an exit status.

Every exception that leaves a subcommand is turned into one line, `jaxpend COMMAND:
error: WHAT; WHAT TO DO`, and an exit status (docs/robustness.md lists them all):

- 2: bad input (`UsageError`, `ValueError`: the message names the argument, the value
  and what is allowed);
- 1: a failed computation or environment: out of memory (host or device: XLA's
  `RESOURCE_EXHAUSTED`), disk full, permission denied or a read-only file system, a
  failed or unreachable process of a `jax.distributed` run, or an internal error;
- 130: interrupted (Ctrl-C).

For a sweep whose finished chunks are on disk, the line says where, and that
`--resume` continues from them. `JAXPEND_DEBUG=1` prints the traceback first, for bug
reports. No JAX here: JAX's errors are recognised by name, so a failure before JAX is
imported is reported the same way.
"""

import errno
import os
import sys
import traceback

from ._common import UsageError

__all__ = ["report_failure", "debug_enabled"]

# Words in the status of an XLA runtime error from a `jax.distributed` run whose peer
# died or stopped answering (coordination service, barriers, heartbeats).
_DISTRIBUTED_WORDS = (
    "DEADLINE_EXCEEDED",
    "UNAVAILABLE",
    "ABORTED",
    "barrier",
    "heartbeat",
    "coordination",
    "Coordination",
    "distributed",
)
# Words of a collective that lost its peer (measured: a kill -9 of process 1 of 2 gave
# process 0 "UNKNOWN: Gloo AllGather failed: ... Connection closed by peer"), whatever
# the exception's type.
_PEER_LOST_WORDS = ("Gloo", "Connection closed by peer", "Connection reset by peer")


def debug_enabled() -> bool:
    return os.environ.get("JAXPEND_DEBUG", "").strip().lower() not in ("", "0", "off", "no")


def _first_line(error: BaseException) -> str:
    text = str(error).strip()
    return text.splitlines()[0].strip() if text else type(error).__name__


def _kept_chunks(args) -> str:
    """'; the finished chunks are kept in DIR: rerun with --resume ...', when a sweep's
    checkpoint holds some, else ''."""
    if args is None or not hasattr(args, "resume") or not getattr(args, "out", None):
        return ""
    from ._sweep_command import checkpoint_dir

    directory = checkpoint_dir(args)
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


def _describe_os_error(error: OSError) -> str:
    where = f" {error.filename!r}" if error.filename else ""
    reason = error.strerror or _first_line(error)
    if error.errno == errno.ENOSPC or error.errno == errno.EDQUOT:
        return f"no space left on the device writing{where} ({reason}); free some space"
    if error.errno in (errno.EACCES, errno.EPERM):
        return f"permission denied for{where} ({reason}); choose a writable path"
    if error.errno == errno.EROFS:
        return f"read-only file system at{where}; choose a writable path"
    return f"{reason}{(' for' + where) if where else ''}"


def _peer_lost(error: BaseException) -> bool:
    if isinstance(error, UsageError | KeyboardInterrupt):
        return False
    return any(word in _first_line(error) for word in _PEER_LOST_WORDS)


def _describe(error: BaseException, args) -> tuple[int, str]:
    """(exit status, message) for an exception that left a subcommand."""
    name = type(error).__name__
    if isinstance(error, KeyboardInterrupt):
        return 130, "interrupted" + _kept_chunks(args)
    if _peer_lost(error):
        return 1, (
            f"error: a process of the distributed run failed or stopped answering "
            f"({_first_line(error)}); restart every process" + _kept_chunks(args)
        )
    if isinstance(error, UsageError | ValueError):
        return 2, "error: " + _first_line(error)
    if isinstance(error, MemoryError):
        return 1, (
            "error: out of host memory ("
            + (_first_line(error) if str(error) else "MemoryError")
            + "); ask for fewer points or samples (or a smaller --chunk-size for a sweep)"
            + _kept_chunks(args)
        )
    if isinstance(error, OSError):
        return 1, "error: " + _describe_os_error(error) + _kept_chunks(args)
    text = _first_line(error)
    if name in ("XlaRuntimeError", "JaxRuntimeError"):
        if "RESOURCE_EXHAUSTED" in text or "Out of memory" in text:
            return 1, (
                f"error: out of memory on the device ({text}); use a smaller --chunk-size "
                "or fewer points" + _kept_chunks(args)
            )
        if any(word in text for word in _DISTRIBUTED_WORDS):
            return 1, (
                f"error: a process of the distributed run failed or stopped answering "
                f"({text}); restart every process" + _kept_chunks(args)
            )
        return 1, f"error: the computation failed ({text})" + _kept_chunks(args)
    return 1, (
        f"internal error: {name}: {text}; rerun with JAXPEND_DEBUG=1 for the traceback and "
        "report it" + _kept_chunks(args)
    )


def report_failure(command: str | None, error: BaseException, args=None) -> int:
    """Print the one line for `error` (and, with JAXPEND_DEBUG=1, the traceback first);
    return the exit status."""
    if isinstance(error, BrokenPipeError):
        # Whoever read the output has gone (`jaxpend simulate --json | head`): the
        # command's files are written, and there is no one left to tell. Exit as a
        # tool stopped by SIGPIPE does, silently, with 128 + 13.
        return 141
    status, message = _describe(error, args)
    if debug_enabled():
        traceback.print_exception(error, file=sys.stderr)
    print(f"jaxpend{' ' + command if command else ''}: {message}", file=sys.stderr, flush=True)
    if status == 1 and _in_failed_distributed_run(error):
        # Leave now: at a normal exit jax.distributed's shutdown barrier waits for the
        # dead peer, fails, and XLA aborts the process with a C++ stack trace.
        sys.stdout.flush()
        os._exit(status)
    return status


def _in_failed_distributed_run(error: BaseException) -> bool:
    jax = sys.modules.get("jax")
    if jax is None:
        return False
    try:
        if not jax.distributed.is_initialized():
            return False
    except Exception:  # noqa: BLE001 (an old JAX without the query)
        return False
    text = _first_line(error)
    return _peer_lost(error) or any(word in text for word in _DISTRIBUTED_WORDS)
