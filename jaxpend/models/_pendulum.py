"""The damped driven pendulum of the paper, equation (4)."""

from typing import ClassVar

import equinox as eqx
from jaxtyping import Array, Float

from .._numerics.sin import sin
from ._base import as_parameter
from ._second_order import SecondOrderModel

__all__ = ["DampedDrivenPendulum"]


class DampedDrivenPendulum(SecondOrderModel):
    """The damped driven pendulum of the paper's equation (4):

        theta'' = -(g/L) sin(theta) - beta theta' + A sin(omega t).

    **Arguments** (defaults are the paper's values):

    - `g`: gravitational acceleration in m/s^2 (10).
    - `L`: length in m (10).
    - `beta`: damping rate in 1/s (0.5).
    - `A`: drive amplitude in rad/s^2 (the paper says N; 1).
    - `omega`: drive angular frequency in rad/s (2/3).

    State `y = (theta, v)`, v = theta', in (rad, rad/s); theta is an angle. Default
    initial state (0.5, 0), the paper's.
    """

    g: Float[Array, "..."] = eqx.field(default=10.0, converter=as_parameter)
    L: Float[Array, "..."] = eqx.field(default=10.0, converter=as_parameter)
    beta: Float[Array, "..."] = eqx.field(default=0.5, converter=as_parameter)
    A: Float[Array, "..."] = eqx.field(default=1.0, converter=as_parameter)
    omega: Float[Array, "..."] = eqx.field(default=2.0 / 3.0, converter=as_parameter)

    state_names: ClassVar[tuple[str, ...]] = ("theta", "v")
    angles: ClassVar[tuple[int, ...]] = (0,)
    initial_state: ClassVar[tuple[float, ...]] = (0.5, 0.0)
    positive: ClassVar[tuple[str, ...]] = ("g", "L", "omega")
    units: ClassVar[dict[str, str]] = {
        "g": "gravitational acceleration, m/s^2",
        "L": "length, m",
        "beta": "damping, 1/s",
        "A": "drive amplitude, rad/s^2",
        "omega": "drive frequency, rad/s",
        "theta": "angle, rad",
        "v": "angular velocity, rad/s",
    }

    def acceleration(self, t, theta, dtheta_dt):
        # Equation (4) of the paper.
        return (
            -(self.g / self.L) * sin(theta) - self.beta * dtheta_dt + self.A * sin(self.omega * t)
        )
