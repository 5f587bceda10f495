"""Periodic orbits of the stroboscopic map, located by Newton's method, and their multipliers.

A periodic orbit of a driven model of minimal period p (in drive periods) is a fixed
point of P^p, where P maps the state at t0 to the state at t0 + T (T the drive period):

    F(y) = P^p(y) - y - 2 pi w e_angles = 0,

with w the whole turns the angle components make over the p periods (the winding). We
never choose w: the angle components of P^p(y) - y are taken modulo 2 pi, to [-pi, pi),
and w is read off at the solution. P is the library's fixed-step integrator
(`advance_one_period`, Dopri8 with 32 steps per period by default), and its Jacobian
D P^p, the monodromy matrix, comes from `jax.jacfwd` through the same steps: Newton's
method then solves the discrete map exactly (to rounding), and what differs from the
true flow is the integrator's error, which `docs/orbits.md` measures against the steps
per period.

The Floquet multipliers are the eigenvalues of D P^p at the fixed point; the orbit is
stable when all of them lie inside the unit circle. For the damped driven pendulum
their product is det D P^p = exp(-beta p T) (Liouville: the field's divergence is
-beta), which the tests check.

`search.py` finds the orbits; this module is the shooting core every orbit computation
shares: the stroboscopic map, its residual, its Jacobian (the monodromy matrix) and the
batched advance over members.
"""

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jaxtyping import Array, Float

from .._core.errors import InputError
from .._core.precision import resolve_dtype
from .._integration.stepping import (
    DEFAULT_SOLVER,
    DEFAULT_STEPS_PER_PERIOD,
    PhaseTime,
    advance_one_period,
)
from .._numerics.runge_kutta import VectorFieldTerm
from ..models._base import angles_of, batch_shape, cast_model, state_names_of

__all__ = [
    "stroboscopic_map",
    "monodromy",
    "with_parameter",
    "orbit_points",
    "require_float64",
    "angle_mask",
]


TWO_PI = 2 * math.pi


def require_float64(precision: str, what: str) -> None:
    """Refuse float32: Newton on P^p and the multipliers need float64.

    In float32 the residual floor of P^8 (rounding amplified by the unstable multiplier)
    is ~1e-4, so neither the fixed point nor a located bifurcation would mean anything.
    """
    if precision == "float32":
        raise InputError(
            f"{what} needs precision='float64' (Newton's method on the stroboscopic map "
            "resolves nothing in float32), got precision='float32'"
        )
    resolve_dtype(precision)  # unknown names, or float64 while x64 is off


def angle_mask(model) -> np.ndarray:
    """A boolean array over the state components, True for the angles."""
    n = len(state_names_of(model))
    mask = np.zeros(n, bool)
    mask[list(angles_of(model))] = True
    return mask


def _check_scalar_model(model, what: str):
    shape = batch_shape(model)
    if shape != ():
        raise InputError(
            f"{what} takes a model with scalar parameters, got parameters of batch shape "
            f"{shape} (loop over the values, or use the batched drivers in jaxpend._orbits.cascade)"
        )
    return cast_model(model, jnp.float64)


def _wrap(delta, mask):
    """Angle components of a difference taken to [-pi, pi); others unchanged.

    `delta` is component first, (n, *batch); `mask` is `angle_mask(model)`.
    """
    mask = jnp.reshape(jnp.asarray(mask), (-1,) + (1,) * (jnp.ndim(delta) - 1))
    return jnp.where(mask, jnp.mod(delta + jnp.pi, TWO_PI) - jnp.pi, delta)


def _one_period(model, y, solver, steps_per_period, t0):
    term = VectorFieldTerm(PhaseTime(model, model.drive_period, t0))
    return advance_one_period(term, solver, steps_per_period, y, 0)


def stroboscopic_map(
    model,
    y: Float[Array, "n *batch"],  # noqa: F821 (jaxtyping shape)
    periods,
    *,
    solver=DEFAULT_SOLVER,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
    t0: float = 0.0,
) -> Float[Array, "n *batch"]:  # noqa: F821 (jaxtyping shape)
    """P^periods(y): the state `periods` drive periods after t0, angles not wrapped.

    **Arguments:**

    - `model`: a driven model (parameters broadcasting with y's batch).
    - `y`: the state at t0, component first: shape (n,) or (n, *batch).
    - `periods`: how many drive periods (an integer, may be traced: one compiled
      program serves every p).
    - `solver`, `steps_per_period`: the fixed-step method (default Dopri8, 32 steps).
    - `t0`: the drive phase of the section, as a time in seconds (default 0).

    **Returns:** the state at t0 + periods T, y's shape. Angles are wrapped after each
    period (which keeps them where floats are dense) and the whole turns added back,
    so the result is continuous and differentiable in y.
    """
    mask = angle_mask(model)

    def body(_, carry):
        z, shift = carry
        z = _one_period(model, z, solver, steps_per_period, t0)
        # The turns removed are piecewise constant in y: derivative zero, as it must be.
        wrapped = _wrap(z, mask)
        return wrapped, shift + jax.lax.stop_gradient(z - wrapped)

    z, shift = jax.lax.fori_loop(0, periods, body, (y, jnp.zeros_like(y)))
    return z + shift


def _residual(model, y, periods, solver, steps_per_period, t0):
    """F(y) = P^p(y) - y with angle components modulo 2 pi, and the winding."""
    delta = (
        stroboscopic_map(model, y, periods, solver=solver, steps_per_period=steps_per_period, t0=t0)
        - y
    )
    wrapped = _wrap(delta, angle_mask(model))
    winding = jnp.round(jax.lax.stop_gradient(delta - wrapped) / TWO_PI)
    return wrapped, winding


def value_and_jacobian(fun, y):
    """fun(y) and its Jacobian for a component-first batch, by forward mode.

    `fun` maps (n, *batch) to (k, *batch) member by member. One jvp per state component
    (the tangents of all members pushed together, so the batch stays component first,
    the layout XLA vectorises best); returns fun(y), (k, *batch), and the Jacobian,
    (*batch, k, n).
    """
    n = y.shape[0]
    basis = jnp.eye(n, dtype=y.dtype).reshape((n, n) + (1,) * (y.ndim - 1))
    basis = jnp.broadcast_to(basis, (n, *y.shape))

    def jvp(v):
        return jax.jvp(fun, (y,), (v,))

    values, columns = jax.vmap(jvp)(basis)  # (n_dir, k, *batch) each
    jac = jnp.moveaxis(jnp.moveaxis(columns, 0, -1), 0, -2)  # (*batch, k, n_dir)
    return values[0], jac


def batched_solve(jac, rhs):
    """Solve jac x = rhs per member: jac (*batch, n, n), rhs component first (n, *batch)."""
    x = jnp.linalg.solve(jac, jnp.moveaxis(rhs, 0, -1)[..., None])[..., 0]
    return jnp.moveaxis(x, -1, 0)


def monodromy(
    model,
    y: Float[Array, "n *batch"],  # noqa: F821 (jaxtyping shape)
    periods,
    *,
    solver=DEFAULT_SOLVER,
    steps_per_period: int = DEFAULT_STEPS_PER_PERIOD,
    t0: float = 0.0,
) -> Float[Array, "*batch n n"]:
    """D P^periods at y: the monodromy matrix, by forward-mode autodiff through the steps.

    `y` is component first, (n,) or (n, *batch); the result is (*batch, n, n).
    """
    _, jac = value_and_jacobian(
        lambda z: stroboscopic_map(
            model, z, periods, solver=solver, steps_per_period=steps_per_period, t0=t0
        ),
        y,
    )
    return jac


def bucket(m: int) -> int:
    """The padded batch size for m members: a power of two >= 8, so that calls with
    different numbers of members share a few compiled programs."""
    return max(8, 1 << max(0, m - 1).bit_length())


def pad_rows(a: np.ndarray, size: int) -> np.ndarray:
    """a padded to `size` rows by repeating its last row (a valid member, never NaN)."""
    a = np.asarray(a)
    return np.concatenate([a, np.repeat(a[-1:], size - len(a), axis=0)]) if len(a) < size else a


@eqx.filter_jit
def _advance(model, ys, periods, solver, steps, t0):
    """States (n, m) after `periods` drive periods (traced), angles wrapped."""
    mask = angle_mask(model)
    return jax.lax.fori_loop(
        0, periods, lambda _, z: _wrap(_one_period(model, z, solver, steps, t0), mask), ys
    )


CHUNK = 64  # members per call of `_advance` wherever the count varies (one program)


def orbit_points(model, name, values, states, count, solver, steps, t0, *, periods=1):
    """States every `periods` drive periods from each of `states` (m, n): (m, count, n),
    the first entry the states themselves, angles wrapped.

    `name` (or None) is a parameter set to `values` (m,) member by member; the model's
    other parameters are scalars or per member (m,). Members go in chunks of `CHUNK`,
    padded, and one call per entry, so every count, m and model value shares one
    compiled program per model class: a branch of 64-periodic orbits costs 64 short
    calls, not a compile.
    """
    states = np.asarray(states, float)
    m = len(states)
    mask = angle_mask(model)
    out = np.empty((m, count, states.shape[1]))
    for lo in range(0, m, CHUNK):
        hi = min(lo + CHUNK, m)

        def widen(leaf, lo=lo, hi=hi):  # scalars broadcast; per-member leaves sliced
            if jnp.ndim(leaf) == 0:
                return jnp.broadcast_to(leaf, (CHUNK,))
            return jnp.asarray(pad_rows(np.asarray(leaf)[lo:hi], CHUNK))

        models = jax.tree_util.tree_map(widen, model)
        if name is not None:
            chunk_values = pad_rows(np.asarray(values, float)[lo:hi], CHUNK)
            models = with_parameter(models, name, jnp.asarray(chunk_values))
        z = _wrap(jnp.asarray(pad_rows(states[lo:hi], CHUNK).T), mask)
        for k in range(count):
            out[lo:hi, k] = np.asarray(z).T[: hi - lo]
            if k + 1 < count:
                z = _advance(models, z, jnp.asarray(periods), solver, steps, t0)
    return out


def _transient(model, ys, periods, solver, steps, t0):
    """Where states (m, n) are after `periods` drive periods, angles wrapped."""
    return orbit_points(model, None, None, ys, 2, solver, steps, t0, periods=periods)[:, 1]


def with_parameter(model, name, value):
    """The model with parameter `name` set to `value` (a traced scalar is fine).

    A Python number becomes a float64 array, as the continuation's own steps set the
    parameter: weakly typed, it would be another program to trace and compile for the
    same arithmetic (the orbit code is float64 only)."""
    if isinstance(value, (int, float)):
        value = jnp.asarray(float(value), jnp.float64)
    return eqx.tree_at(lambda m: getattr(m, name), model, value)
