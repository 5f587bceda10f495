"""`PassSettings`: what an integration pass needs to know, resolved once.

The pass (`one_pass.py`) integrates `transient` drive periods, then a window of `periods`
drive periods whose last `samples` states it records, with a fixed-step method. These
settings are the start of the record a sweep carries from its public function down to
the pass (the sweep engine's `SweepSettings` adds its own to them); `stroboscope` and
`tangent_lyapunov` build one from their keywords. No JAX here.
"""

import dataclasses
from typing import Any

from .._core.defaults import DEFAULT_STEPS_PER_PERIOD, PRECISIONS
from .._core.errors import InputError
from .._core.options import check_options, option

__all__ = ["PassSettings"]


# `periods`' help, also that of a sweep's own `periods` (which asks for two at least).
PERIODS_HELP = (
    "drive periods of the recorded window, over which Lyapunov exponents are averaged "
    "(default: the samples)"
)


@dataclasses.dataclass(frozen=True)
class PassSettings:
    """The settings of one integration pass.

    - `transient`: drive periods of the state alone, discarded first.
    - `samples`: stroboscopic states recorded at the end of the window.
    - `periods`: drive periods of the window (None: `samples`, resolved here), over
      which Lyapunov exponents are averaged; at least `samples`.
    - `steps_per_period`: fixed steps per drive period.
    - `precision`: "float64" or "float32".
    - `solver`: None for jaxpend's Dopri8, or a diffrax solver.

    Frozen and hashable, so that it can be a static argument of a compiled pass.

    **Raises:** `InputError` naming the setting, the value and what is allowed.
    """

    transient: int = option(300, "drive periods discarded first", minimum=0)
    samples: int = option(200, "states kept, one per drive period", minimum=0)
    periods: int | None = option(None, PERIODS_HELP, minimum=1)
    steps_per_period: int = option(
        DEFAULT_STEPS_PER_PERIOD, "fixed steps per drive period", minimum=1
    )
    precision: str = option("float64", "floating-point precision", metavar="NAME")
    solver: Any = option(None, "a diffrax explicit solver (default Dopri8)", cli=False)

    def __post_init__(self):
        check_options(self)
        for name in ("transient", "samples", "periods", "steps_per_period"):
            value = getattr(self, name)
            if value is not None:
                object.__setattr__(self, name, int(value))
        if self.precision not in PRECISIONS:
            raise InputError(
                f"precision must be one of {', '.join(PRECISIONS)}, got {self.precision!r}"
            )
        if self.periods is None:
            object.__setattr__(self, "periods", max(self.samples, 1))
        elif self.periods < self.samples:
            raise InputError(
                f"periods must be >= samples = {self.samples} (the samples are the "
                f"window's last states), got {self.periods}"
            )

    @property
    def window(self) -> int:
        """Drive periods recorded after the transient (the same as `periods`)."""
        return self.periods

    @property
    def stepper(self):
        """The method the pass steps with: `solver`, or jaxpend's Dopri8 (imports JAX)."""
        if self.solver is not None:
            return self.solver
        from .stepping import DEFAULT_SOLVER

        return DEFAULT_SOLVER

    def describe(self) -> dict:
        """Everything here that determines the results, as plain values."""
        counts = ("transient", "periods", "samples", "steps_per_period", "precision")
        solver = "Dopri8" if self.solver is None else type(self.solver).__name__
        return {**{name: getattr(self, name) for name in counts}, "solver": solver}


def _through_settings(name: str) -> property:
    return property(lambda self: getattr(self.settings, name), doc=f"`settings.{name}`")


class ReadsPassSettings:
    """Mixed into a record with a `settings` field (a `PassSettings`, or a sweep's
    settings, which hold its fields): the pass's counts and precision read through it,
    so that they are written in one place."""

    transient = _through_settings("transient")
    periods = _through_settings("periods")
    samples = _through_settings("samples")
    precision = _through_settings("precision")
