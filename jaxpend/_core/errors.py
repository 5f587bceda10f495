"""The kinds of failure jaxpend reports, one exception type each.

Every error jaxpend raises on purpose is a `JaxpendError`, and its type says what kind
of failure it is, so that a caller (the command line's one table of exit statuses,
`jaxpend.cli._failures`, or a user's script) can tell a typo from a bug without reading
the message:

- `InputError` (also a `ValueError`, so `except ValueError` in callers keeps working):
  an argument's value, type or combination is not allowed. The message names the
  argument, what was given and what is allowed. `TooLargeError` is the input error of a
  request refused before any work because the machine cannot hold or finish it (the
  numbers say why). `MissingExtraError` is the input error of a request that needs an
  optional extra this installation lacks (`.nc` or `.zarr` output without
  `jaxpend[xarray]`): refused before any work, its message names the extra.
- `ConvergenceError`: a computation ran and did not converge (Newton's method, a
  continuation step, a bifurcation that was bracketed but not located). It carries what
  was found before it, `partial`, where there is any.
- `CheckpointError`: a sweep's checkpoint directory cannot be used: damaged, written by
  another sweep, or held by a process that is still running (`CheckpointBusyError`).
- `ComputationMemoryError` (also a `MemoryError`): the host or a device ran out of
  memory while computing.
- `DistributedError`: a process of a `jax.distributed` run failed or stopped answering.

Anything else that escapes is a bug in jaxpend, and the command line says so.
No JAX here: the command line checks its arguments with these types before JAX loads.
"""

__all__ = [
    "JaxpendError",
    "InputError",
    "TooLargeError",
    "MissingExtraError",
    "ConvergenceError",
    "CheckpointError",
    "CheckpointBusyError",
    "ComputationMemoryError",
    "DistributedError",
]


class JaxpendError(Exception):
    """The base of every error jaxpend raises on purpose."""


class InputError(JaxpendError, ValueError):
    """Bad input: the message names the argument, the value given and what is allowed."""


class TooLargeError(InputError):
    """A request refused before any work: it would need more memory, or more time, than
    the machine has. The message gives the numbers and what to ask for instead."""


class MissingExtraError(InputError, ImportError):
    """A request that needs an optional extra which is not installed (also an
    `ImportError`). The message names the extra to install and what works without it."""


class ConvergenceError(JaxpendError, RuntimeError):
    """A solve did not converge. `partial` holds what was found before, or None."""

    def __init__(self, message: str, *, partial=None):
        super().__init__(message)
        self.partial = partial


class CheckpointError(JaxpendError):
    """A checkpoint directory that cannot be used: damaged or another sweep's. The
    message names the directory and what to do (resume with the original parameters,
    or delete it)."""


class CheckpointBusyError(CheckpointError):
    """A checkpoint held by a process that is still running the sweep (its lock)."""


class ComputationMemoryError(JaxpendError, MemoryError):
    """The host or a device ran out of memory during the computation."""


class DistributedError(JaxpendError, RuntimeError):
    """A process of a `jax.distributed` run failed or stopped answering."""
