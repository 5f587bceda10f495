"""The parametrically driven pendulum: the pivot shaken vertically (Kapitza's pendulum)."""

from typing import ClassVar

import equinox as eqx
from jaxtyping import Array, Float

from .._numerics.sin import cos, sin
from ._base import as_parameter
from ._second_order import SecondOrderModel

__all__ = ["ParametricPendulum"]


class ParametricPendulum(SecondOrderModel):
    """A pendulum whose pivot moves vertically, y_pivot = a cos(omega t):

        theta'' + beta theta' + (g - a omega^2 cos(omega t)) / L sin(theta) = 0,

    theta measured from the downward vertical (theta = pi is inverted).

    **Arguments** (defaults: a 20 cm pendulum on a 1 cm, 100 Hz shaker; Kapitza 1951):

    - `g`: gravitational acceleration, m/s^2 (9.81).
    - `L`: length, m (0.2).
    - `beta`: damping rate, 1/s (0.1).
    - `a`: pivot amplitude, m (0.01).
    - `omega`: pivot angular frequency, rad/s (2 pi x 100 Hz = 628.3).

    Kapitza: for a << L and fast driving the inverted position is stable when
    a^2 omega^2 > 2 g L (small damping); the defaults (a omega)^2 = 39.5 > 2 g L = 3.9.

    State `y = (theta, v)` in (rad, rad/s); theta is an angle. Default initial state
    (pi - 0.1, 0): near the inverted position.
    """

    g: Float[Array, "..."] = eqx.field(default=9.81, converter=as_parameter)
    L: Float[Array, "..."] = eqx.field(default=0.2, converter=as_parameter)
    beta: Float[Array, "..."] = eqx.field(default=0.1, converter=as_parameter)
    a: Float[Array, "..."] = eqx.field(default=0.01, converter=as_parameter)
    omega: Float[Array, "..."] = eqx.field(default=628.3185307179587, converter=as_parameter)

    state_names: ClassVar[tuple[str, ...]] = ("theta", "v")
    angles: ClassVar[tuple[int, ...]] = (0,)
    initial_state: ClassVar[tuple[float, ...]] = (3.041592653589793, 0.0)  # pi - 0.1
    positive: ClassVar[tuple[str, ...]] = ("g", "L", "omega")
    units: ClassVar[dict[str, str]] = {
        "g": "gravitational acceleration, m/s^2",
        "L": "length, m",
        "beta": "damping, 1/s",
        "a": "pivot amplitude, m",
        "omega": "pivot frequency, rad/s",
        "theta": "angle from the downward vertical, rad",
        "v": "angular velocity, rad/s",
    }

    def acceleration(self, t, theta, v):
        gravity = (self.g - self.a * self.omega**2 * cos(self.omega * t)) / self.L
        return -self.beta * v - gravity * sin(theta)
