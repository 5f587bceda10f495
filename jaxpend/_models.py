"""The paper's two models as immutable pytrees with diffrax-style vector fields.

Every parameter may be a scalar or an array; the parameters broadcast together (and with
the initial state) into a batch, so `DampedDrivenPendulum(A=jnp.linspace(1, 1.5, 10000))`
is 10000 pendulums. A vector field takes `y` of shape (2, *batch), the state's
component first, and returns the same shape; `t` is a scalar or an array broadcastable
to the batch. Component first (rather than last) keeps each component contiguous in
memory, which XLA vectorises 1.5x better on CPU (measured in benchmarks/layout.py);
results are handed back with the component last, as `ys[..., time, 2]`.
"""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
from jaxtyping import Array, ArrayLike, Float

from ._sin import sin

__all__ = ["SpringOscillator", "DampedDrivenPendulum", "batch_shape", "cast_model"]


def _field(value: ArrayLike, name: str, *, positive: bool) -> Array:
    """Convert a parameter to an array, rejecting non-finite or non-positive values."""
    array = jnp.asarray(value)
    if not jnp.issubdtype(array.dtype, jnp.floating):
        array = array.astype(float)
    try:
        host = array.__array__()
    except Exception:  # a tracer inside jit: checked by the caller outside jit
        return array
    if not bool((host == host).all() and (abs(host) != math.inf).all()):
        raise ValueError(f"{name} must be finite, got {value!r}")
    if positive and not bool((host > 0).all()):
        raise ValueError(f"{name} must be > 0, got {value!r}")
    return array


class SpringOscillator(eqx.Module):
    """The mass on a spring of the paper's section 1, equation (2):

        dx/dt = v,    dv/dt = -(k/m) x.

    **Arguments:** `k` spring constant in N/m (paper: 9), `m` mass in kg (paper: 1).
    State `y = (x, v)` in (m, m/s).
    """

    k: Float[Array, "..."] = 9.0
    m: Float[Array, "..."] = 1.0

    def __init__(self, k: ArrayLike = 9.0, m: ArrayLike = 1.0):
        self.k = _field(k, "k", positive=True)
        self.m = _field(m, "m", positive=True)

    def __call__(self, t, y: Float[Array, "2 *batch"], args=None) -> Float[Array, "2 *batch"]:  # noqa: F821 (jaxtyping shape)
        x, v = y[0], y[1]
        dx_dt = v
        dv_dt = -(self.k / self.m) * x
        return jnp.stack(jnp.broadcast_arrays(dx_dt, dv_dt))

    @property
    def period(self) -> Float[Array, "..."]:
        """The analytic period 2 pi / sqrt(k/m), in seconds."""
        # A power, not jnp.sqrt, so that the host (numpy parameters) computes it too.
        return 2 * jnp.pi * (self.m / self.k) ** 0.5


class DampedDrivenPendulum(eqx.Module):
    """The damped driven pendulum of the paper's equation (4):

        theta'' = -(g/L) sin(theta) - beta theta' + A sin(omega t).

    **Arguments** (defaults are the paper's values):

    - `g`: gravitational acceleration in m/s^2 (10).
    - `L`: length in m (10).
    - `beta`: damping rate in 1/s (0.5).
    - `A`: drive amplitude in rad/s^2 (the paper says N; 1).
    - `omega`: drive angular frequency in rad/s (2/3).

    State `y = (theta, theta')` in (rad, rad/s).
    """

    g: Float[Array, "..."]
    L: Float[Array, "..."]
    beta: Float[Array, "..."]
    A: Float[Array, "..."]
    omega: Float[Array, "..."]

    def __init__(
        self,
        g: ArrayLike = 10.0,
        L: ArrayLike = 10.0,
        beta: ArrayLike = 0.5,
        A: ArrayLike = 1.0,
        omega: ArrayLike = 2.0 / 3.0,
    ):
        self.g = _field(g, "g", positive=True)
        self.L = _field(L, "L", positive=True)
        self.beta = _field(beta, "beta", positive=False)
        self.A = _field(A, "A", positive=False)
        self.omega = _field(omega, "omega", positive=True)

    def __call__(self, t, y: Float[Array, "2 *batch"], args=None) -> Float[Array, "2 *batch"]:  # noqa: F821 (jaxtyping shape)
        theta, dtheta_dt = y[0], y[1]
        # Equation (4) of the paper, as a first-order system.
        d2theta_dt2 = (
            -(self.g / self.L) * sin(theta) - self.beta * dtheta_dt + self.A * sin(self.omega * t)
        )
        return jnp.stack(jnp.broadcast_arrays(dtheta_dt, d2theta_dt2))

    @property
    def drive_period(self) -> Float[Array, "..."]:
        """2 pi / omega, in seconds."""
        return 2 * jnp.pi / self.omega


def batch_shape(model: eqx.Module) -> tuple[int, ...]:
    """The broadcast shape of all of a model's parameters."""
    leaves = jax.tree_util.tree_leaves(model)
    return jnp.broadcast_shapes(*(jnp.shape(leaf) for leaf in leaves))


def cast_model(model: eqx.Module, dtype) -> eqx.Module:
    """The same model with every parameter converted to `dtype`."""
    return jax.tree_util.tree_map(lambda leaf: jnp.asarray(leaf, dtype), model)
