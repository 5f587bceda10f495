"""The forced Duffing oscillator: a double-well (alpha < 0) or hardening spring."""

from typing import ClassVar

import equinox as eqx
from jaxtyping import Array, Float

from .._numerics.sin import cos
from ._base import as_parameter
from ._second_order import SecondOrderModel

__all__ = ["Duffing"]


class Duffing(SecondOrderModel):
    """The forced Duffing oscillator

        x'' + delta x' + alpha x + beta x^3 = gamma cos(omega t).

    **Arguments** (defaults: the textbook double-well set, delta = 0.3 and omega = 1.2
    with gamma swept over 0.2-0.65 through period doubling into chaos; the double well
    itself is the one Guckenheimer & Holmes 1983, section 2.2, study):

    - `delta`: damping, 1/s (0.3).
    - `alpha`: linear stiffness, 1/s^2 (-1: the origin is a hilltop between two wells).
    - `beta`: cubic stiffness, 1/(m^2 s^2) (1).
    - `gamma`: drive amplitude, m/s^2 (0.5).
    - `omega`: drive angular frequency, rad/s (1.2).

    State `y = (x, v)` in (m, m/s), no angle. Default initial state (1, 0), the bottom
    of the right-hand well.
    """

    delta: Float[Array, "..."] = eqx.field(default=0.3, converter=as_parameter)
    alpha: Float[Array, "..."] = eqx.field(default=-1.0, converter=as_parameter)
    beta: Float[Array, "..."] = eqx.field(default=1.0, converter=as_parameter)
    gamma: Float[Array, "..."] = eqx.field(default=0.5, converter=as_parameter)
    omega: Float[Array, "..."] = eqx.field(default=1.2, converter=as_parameter)

    state_names: ClassVar[tuple[str, ...]] = ("x", "v")
    angles: ClassVar[tuple[int, ...]] = ()
    initial_state: ClassVar[tuple[float, ...]] = (1.0, 0.0)
    positive: ClassVar[tuple[str, ...]] = ("omega",)
    units: ClassVar[dict[str, str]] = {
        "delta": "damping, 1/s",
        "alpha": "linear stiffness, 1/s^2",
        "beta": "cubic stiffness, 1/(m^2 s^2)",
        "gamma": "drive amplitude, m/s^2",
        "omega": "drive frequency, rad/s",
        "x": "position, m",
        "v": "velocity, m/s",
    }

    def acceleration(self, t, x, v):
        return (
            -self.delta * v - self.alpha * x - self.beta * x**3 + self.gamma * cos(self.omega * t)
        )
