"""`SecondOrderModel`: a driven oscillator x'' = a(t, x, x'), written as its acceleration.

Every built-in driven model is one of these: the state is y = (x, v) with v = x', and
the first-order field diffrax integrates is (v, a(t, x, v)). The stacking is written
here once; a model writes only `acceleration`, its equation of motion.
"""

import abc

import jax.numpy as jnp
from jaxtyping import Array, Float

from ._base import DrivenModel

__all__ = ["SecondOrderModel"]


class SecondOrderModel(DrivenModel):
    """A `DrivenModel` with state y = (x, v), v = x', whose subclasses implement
    `acceleration(t, x, v)`, the x'' of their equation of motion."""

    def __call__(self, t, y: Float[Array, "2 *batch"], args=None) -> Float[Array, "2 *batch"]:  # noqa: F821 (jaxtyping shape)
        x, v = y[0], y[1]
        # v and x'' may differ in shape: parameters and y broadcast into the batch.
        return jnp.stack(jnp.broadcast_arrays(v, self.acceleration(t, x, v)))

    @abc.abstractmethod
    def acceleration(self, t, x, v):
        """x'' at time t, for the position x and velocity v (each of the batch's shape)."""
