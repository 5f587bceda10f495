"""A branch-free float64 sine for XLA's CPU backend.

XLA evaluates float64 `sin` element by element on CPU (about 90 M/s here), and in a
pendulum integration it is the bottleneck. Written with plain `jnp` arithmetic the same
function vectorises: Cody-Waite reduction by pi/2, the two short fdlibm kernels for
|r| <= pi/4, and a select by quadrant. On other backends `jnp.sin` is used unchanged,
because GPUs have fast native transcendental units (measure before changing that).
"""

import jax
import jax.numpy as jnp
from jaxtyping import Array, Float

# pi/2 split into four parts of 26 significant bits each, so that k * part is exact for
# |k| < 2**27; the remainder of pi/2 after these parts is 1.1e-32.
_PIO2_PARTS = (
    1.5707963109016418,
    1.5893254712295857e-08,
    6.123233932053594e-17,
    6.368317055225283e-25,
)
_TWO_OVER_PI = 0.6366197723675814
# Largest |x| with an exact reduction: |k| < 2**27 with k = round(x * 2 / pi).
FAST_SIN_MAX_ABS_ARG = 2.0**26 * 3.141592653589793

# fdlibm __kernel_sin / __kernel_cos coefficients (minimax on [-pi/4, pi/4]).
_S = (
    -1.66666666666666324348e-01,
    8.33333333332248946124e-03,
    -1.98412698298579493134e-04,
    2.75573137070700676789e-06,
    -2.50507602534068634195e-08,
    1.58969099521155010221e-10,
)
_C = (
    4.16666666666666019037e-02,
    -1.38888888888741095749e-03,
    2.48015872894767294178e-05,
    -2.75573143513906633035e-07,
    2.08757232129817482790e-09,
    -1.13596475577881948265e-11,
)


def _horner(z, coefficients):
    acc = jnp.asarray(coefficients[-1], z.dtype)
    for c in reversed(coefficients[:-1]):
        acc = c + z * acc
    return acc


def _reduce(x):
    """Cody-Waite reduction: x = k pi/2 + r with |r| <= pi/4; returns (r, k mod 4)."""
    k = jnp.round(x * _TWO_OVER_PI)
    r = x
    for part in _PIO2_PARTS:
        r = r - k * part
    return r, k.astype(jnp.int64) & 3


def _kernels(r):
    z = r * r
    sin_r = r + (r * z) * _horner(z, _S)
    cos_r = 1.0 - 0.5 * z + (z * z) * _horner(z, _C)
    return sin_r, cos_r


def _select(quadrant, first, second):
    """first(r) rotated by quadrant * pi/2, where second is first shifted by pi/2."""
    value = jnp.where((quadrant & 1) == 1, second, first)
    return jnp.where(quadrant >= 2, -value, value)


@jax.custom_jvp
def fast_sin(x: Float[Array, "..."]) -> Float[Array, "..."]:
    """sin(x) in float64 with jnp arithmetic only, so that XLA can vectorise it.

    **Arguments:**

    - `x`: float64 array.

    **Returns:** sin(x), within 2 ulp of the correctly rounded value for
    |x| <= `FAST_SIN_MAX_ABS_ARG` (about 2.1e8). Beyond that the reduction is no longer
    exact and the result is NaN, so that such a member is reported as failed rather
    than silently wrong (a pendulum angle of 1e8 rad has lost more than 1e-8 rad of
    precision in its own representation anyway). Its derivative is `fast_cos`, so that
    `jax.jvp` of a model (tangent-space Lyapunov exponents) stays vectorised too.
    """
    r, quadrant = _reduce(x)
    sin_r, cos_r = _kernels(r)
    value = _select(quadrant, sin_r, cos_r)
    return jnp.where(jnp.abs(x) <= FAST_SIN_MAX_ABS_ARG, value, jnp.nan)


def fast_cos(x: Float[Array, "..."]) -> Float[Array, "..."]:
    """cos(x), computed like `fast_sin` (cos(k pi/2 + r) = rotate(cos r, -sin r))."""
    r, quadrant = _reduce(x)
    sin_r, cos_r = _kernels(r)
    value = _select(quadrant, cos_r, -sin_r)
    return jnp.where(jnp.abs(x) <= FAST_SIN_MAX_ABS_ARG, value, jnp.nan)


@fast_sin.defjvp
def _fast_sin_jvp(primals, tangents):
    (x,), (dx,) = primals, tangents
    r, quadrant = _reduce(x)
    sin_r, cos_r = _kernels(r)
    in_range = jnp.abs(x) <= FAST_SIN_MAX_ABS_ARG
    value = jnp.where(in_range, _select(quadrant, sin_r, cos_r), jnp.nan)
    slope = jnp.where(in_range, _select(quadrant, cos_r, -sin_r), jnp.nan)
    return value, slope * dx


# Jitted so that JAX traces it once per shape: a model's vector field is traced a dozen
# times per Runge-Kutta step, and the ~40 operations of `fast_sin` took 3.6 ms to trace
# each time against 0.2 ms for a cached call (an unrolled Dopri8 step: 138 ms of tracing
# against 20 ms). XLA inlines the call, so the compiled program is the same.
_traced_once_fast_sin = jax.jit(fast_sin)


def sin(x: Float[Array, "..."]) -> Float[Array, "..."]:
    """The sine used by jaxpend's models: `fast_sin` for float64 on CPU, else `jnp.sin`.

    The choice is made at trace time from the array's dtype and JAX's default backend.
    """
    if x.dtype == jnp.float64 and jax.default_backend() == "cpu":
        return _traced_once_fast_sin(x)
    return jnp.sin(x)
