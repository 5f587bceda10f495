"""The forced van der Pol oscillator: a self-excited limit cycle entrained by a drive."""

from typing import ClassVar

import equinox as eqx
from jaxtyping import Array, Float

from .._numerics.sin import sin
from ._base import as_parameter
from ._second_order import SecondOrderModel

__all__ = ["VanDerPol"]


class VanDerPol(SecondOrderModel):
    """The forced van der Pol oscillator

        x'' - mu (1 - x^2) x' + x = A sin(omega t).

    **Arguments** (time in units of the linear oscillator's 1/omega_0):

    - `mu`: nonlinear damping (> 0: negative damping for |x| < 1, so a limit cycle of
      amplitude ~2); 1 by default, the textbook's moderately nonlinear case.
    - `A`: drive amplitude (0.5).
    - `omega`: drive angular frequency (1.1). Near omega = 1 the oscillator locks 1:1
      onto the drive for A above an Arnold-tongue boundary; outside it, the motion is
      quasi-periodic (no stroboscopic period).

    State `y = (x, v)`, no angle. Default initial state (1, 0).
    """

    mu: Float[Array, "..."] = eqx.field(default=1.0, converter=as_parameter)
    A: Float[Array, "..."] = eqx.field(default=0.5, converter=as_parameter)
    omega: Float[Array, "..."] = eqx.field(default=1.1, converter=as_parameter)

    state_names: ClassVar[tuple[str, ...]] = ("x", "v")
    angles: ClassVar[tuple[int, ...]] = ()
    initial_state: ClassVar[tuple[float, ...]] = (1.0, 0.0)
    positive: ClassVar[tuple[str, ...]] = ("omega",)
    units: ClassVar[dict[str, str]] = {
        "mu": "nonlinear damping",
        "A": "drive amplitude",
        "omega": "drive frequency",
        "x": "position",
        "v": "velocity",
    }

    def acceleration(self, t, x, v):
        return self.mu * (1 - x**2) * v - x + self.A * sin(self.omega * t)
