"""`SweepSettings`: a sweep's settings, resolved once, carried from the driver to the pass.

A driver (`bifurcation`, `period_map`, `lyapunov_map`, `basins`, ...) resolves its
keywords into one `SweepSettings` with its question's defaults (`SweepQuestion.defaults`,
`questions.py`); the record then goes unchanged to the kernel (which hands the pass its
`PassSettings` part: it is one), to the engine (chunks, checkpoint, progress) and into
the result (`Sweep.settings`), and the command line builds each sweep command's flags,
help and defaults from the same fields. Nothing is resolved twice: the window
(`periods`, default the samples) and the period tolerance (default by precision) are
set here, on construction. No JAX here.
"""

import dataclasses
from collections.abc import Mapping

from .._core.defaults import MAX_PERIOD
from .._core.errors import InputError
from .._core.options import check_options, is_integer, is_number, option, option_fields
from .._integration.settings import PERIODS_HELP, PassSettings

__all__ = ["SweepSettings", "SweepOptions", "default_period_tol", "parse_worker"]

# Period tolerance by precision. float64: integration error < 1e-9 per sample
# (`_analysis/periods.py`), so a settled orbit repeats to ~1e-9; 1e-6 leaves a margin of
# 1000 and still separates distinct points except within ~1e-12 in A of a doubling.
# float32: one rounding of theta ~ 3 * 6e-8 = 2e-7 per step, accumulated over 32 steps
# and the transient's last decay, so 1e-4.
_PERIOD_TOL = {"float64": 1e-6, "float32": 1e-4}


def default_period_tol(precision: str) -> float:
    """The period-detection tolerance of a precision (1e-6 float64, 1e-4 float32)."""
    if precision not in _PERIOD_TOL:
        raise InputError(f"precision must be one of {', '.join(_PERIOD_TOL)}, got {precision!r}")
    return _PERIOD_TOL[precision]


def parse_worker(value) -> tuple[int, int]:
    """`(i, n)` from `(i, n)` or "i/n", with 0 <= i < n.

    **Raises:** `InputError` naming what was given.
    """
    parts = value.split("/") if isinstance(value, str) else value
    try:
        parts = [int(p) if isinstance(p, str) else p for p in parts]
        valid = len(parts) == 2 and all(is_integer(p) and not isinstance(p, bool) for p in parts)
        i, n = (int(p) for p in parts) if valid else (0, 0)
        valid = valid and 0 <= i < n
    except (TypeError, ValueError):
        valid = False
    if not valid:
        raise InputError(f"worker must be I/N (or (i, n)) with 0 <= I < N, got {value!r}")
    return i, n


@dataclasses.dataclass(frozen=True)
class SweepSettings(PassSettings):
    """Every setting of a sweep (the drivers' keywords; the CLI's flags with dashes).

    The pass's settings (`transient` 300, `samples` 200, `periods` None: the samples,
    `steps_per_period` 32, `precision` "float64", `solver` None: Dopri8), and:

    - `tol`: period-detection tolerance (None: 1e-6 in float64, 1e-4 in float32,
      resolved on construction); `max_period`: the longest period detected (64).
    - `chunk_size`: members per chunk (None: sized to the memory); `memory_fraction`:
      the share of device memory a chunk may use (0.25); `checkpoint`: a directory for
      finished chunks (None: none; the CLI's default is OUT.partial); `resume`: continue
      the sweep recorded there (False); `quiet`: no progress output (True).
    - `store`: a Zarr store (a path ending in .zarr) the result is written into chunk
      by chunk instead of being held in memory; the store is its own checkpoint (None:
      none); `worker`: `(i, n)` or "i/n", 0 <= i < n: compute only the i-th of n shares
      of the store's chunks, beside other workers (None: all of them).
      These change how a sweep runs, never its numbers, and take no part in equality.

    **Raises:** `InputError` naming the setting, the value given and what is allowed.
    """

    samples: int = option(200, "states kept, one per drive period", minimum=2)
    periods: int | None = option(None, PERIODS_HELP, minimum=2)
    tol: float | None = option(
        None, "period-detection tolerance (default 1e-6 in float64, 1e-4 in float32)", metavar="X"
    )
    max_period: int = option(MAX_PERIOD, "longest period detected", minimum=1)
    chunk_size: int | None = option(
        None,
        "grid points per chunk (default: sized to the memory)",
        minimum=1,
        affects_results=False,
    )
    memory_fraction: float = option(
        0.25,
        "share of the device memory a chunk may use",
        cli=False,
        metavar="X",
        affects_results=False,
    )
    checkpoint: str | None = option(
        None,
        "directory for finished chunks (default: OUT.partial)",
        metavar="DIR",
        affects_results=False,
    )
    resume: bool = option(
        False, "continue an interrupted sweep from its checkpoint", affects_results=False
    )
    quiet: bool = option(True, "no progress output", cli=False, affects_results=False)
    store: str | None = option(
        None, "a Zarr store (.zarr) to stream the result into", cli=False, affects_results=False
    )
    worker: tuple | None = option(
        None, "compute only share I of N of the store's chunks", cli=False, affects_results=False
    )

    def __post_init__(self):
        super().__post_init__()
        check_options(self)
        if self.store is not None:
            if not str(self.store).rstrip("/").endswith(".zarr"):
                raise InputError(f"store must be a path ending in .zarr, got {self.store!r}")
            if self.checkpoint is not None:
                raise InputError("a store is its own checkpoint: give store or checkpoint")
        if self.worker is not None:
            object.__setattr__(self, "worker", parse_worker(self.worker))
            if self.store is None:
                raise InputError("worker needs a store (store='OUT.zarr') that the workers share")
        if self.tol is None:
            object.__setattr__(self, "tol", default_period_tol(self.precision))
        elif not (is_number(self.tol) and self.tol > 0):
            raise InputError(f"tol must be a finite number > 0, got {self.tol!r}")
        object.__setattr__(self, "tol", float(self.tol))
        if not (is_number(self.memory_fraction) and 0 < self.memory_fraction <= 1):
            raise InputError(f"memory_fraction must be in (0, 1], got {self.memory_fraction!r}")
        if self.resume and self.checkpoint is None and self.store is None:
            raise InputError(
                "resume=True needs a checkpoint directory (checkpoint=DIR) or a store (store=)"
            )

    @classmethod
    def names(cls) -> tuple[str, ...]:
        return tuple(option_fields(cls))

    @classmethod
    def split(cls, keywords: Mapping, defaults: Mapping | None = None):
        """(settings, the other keywords): the setting names taken out of `keywords`,
        with `defaults` (a question's own) for those not given."""
        names = set(cls.names())
        given = {k: v for k, v in keywords.items() if k in names}
        rest = {k: v for k, v in keywords.items() if k not in names}
        return cls(**{**(defaults or {}), **given}), rest

    def describe(self) -> dict:
        """The settings that determine the results (the sweep's fingerprint, the
        result's metadata)."""
        return {**super().describe(), "tol": self.tol, "max_period": self.max_period}

    def execution(self) -> dict:
        """The keywords of `run_sweep` that say how the sweep runs."""
        return {name: getattr(self, name) for name in _EXECUTION}


# The settings that say how a sweep runs, in `run_sweep`'s order; never what it computes.
_EXECUTION = ("chunk_size", "memory_fraction", "checkpoint", "resume", "quiet", "store", "worker")

# The name of this record before it carried the resolved settings (one release).
SweepOptions = SweepSettings
