"""An advisory lock on one file (`fcntl.flock`), with its holders' description inside.

The operating system drops the lock when its process ends, however it ends (kill -9
included), so a crashed run never leaves a stale lock behind; the text inside only says
who holds it, for the message of a process that is refused.
"""

__all__ = ["FileLock"]


class FileLock:
    """The lock on `path`: `acquire` takes it without waiting, `release` lets it go."""

    def __init__(self, path: str):
        self.path = path
        self._handle = None

    def acquire(self, stamp: str, *, shared: bool = False) -> str | None:
        """Take the lock, exclusive or shared, and write `stamp` (who holds it) inside:
        in place of the file's text when exclusive, after the other holders' when shared.

        **Returns:** None once it is held, or on a filesystem without locks (the run goes
        on unlocked rather than not at all); while a process that excludes this one
        holds it, the text that process wrote (possibly empty), for the caller's message.
        """
        import fcntl

        handle = open(self.path, "a+")
        try:
            mode = fcntl.LOCK_SH if shared else fcntl.LOCK_EX
            fcntl.flock(handle.fileno(), mode | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            owner = handle.read()
            handle.close()
            return owner
        except OSError:
            handle.close()
            return None
        if not shared:
            handle.seek(0)
            handle.truncate()
        handle.write(stamp)
        handle.flush()
        self._handle = handle
        return None

    def release(self) -> None:
        """Let the lock go (the operating system also drops it when the process ends)."""
        if self._handle is not None:
            self._handle.close()
            self._handle = None
