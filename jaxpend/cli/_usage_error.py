"""The type of bad command-line input."""

from .._core.errors import InputError

__all__ = ["UsageError"]


class UsageError(InputError):
    """Bad command-line input: printed as one line, exit status 2."""
