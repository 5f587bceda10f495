"""Branch-free float64 and float32 sines for XLA's CPU backend.

XLA evaluates `sin` element by element on CPU (float64 about 90 M/s here), and in a
pendulum integration it is the bottleneck. Written with plain `jnp` arithmetic the same
function vectorises: Cody-Waite reduction by pi/2, two short minimax kernels for
|r| <= pi/4, and a select by quadrant. float64 uses the fdlibm kernels (`fast_sin`),
float32 its own shorter ones (`fast_sin32`, below the float64 code, which it does not
touch). On other backends `jnp.sin` is used unchanged, because GPUs have fast native
transcendental units (measure before changing that).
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
    """Cody-Waite reduction: x = k pi/2 + r with |r| <= pi/4; returns (r, k mod 4).

    k mod 4 stays a float64 (0, 1, 2 or 3, exactly: k is an integer below 2**27 in
    magnitude, k / 4 and its floor are exact). The int64 conversion it replaces has no
    vector instruction below AVX-512 (an AVX2 CPU converts the four lanes one by one, a
    fifth of a stage's loop); the quadrants, hence every value, are the same.
    """
    k = jnp.round(x * _TWO_OVER_PI)
    r = x
    for part in _PIO2_PARTS:
        r = r - k * part
    return r, k - 4.0 * jnp.floor(k * 0.25)


def _kernels(r):
    z = r * r
    sin_r = r + (r * z) * _horner(z, _S)
    cos_r = 1.0 - 0.5 * z + (z * z) * _horner(z, _C)
    return sin_r, cos_r


def _select(quadrant, first, second):
    """first(r) rotated by quadrant * pi/2, where second is first shifted by pi/2.

    `quadrant` is k mod 4 as an integer (float32) or as a float64 (`_reduce`); a NaN
    quadrant (x infinite or NaN) selects `first`, as the integer 0 of a NaN's conversion
    did, and the caller's range check makes the result NaN either way.
    """
    if jnp.issubdtype(quadrant.dtype, jnp.floating):
        odd = (quadrant == 1.0) | (quadrant == 3.0)
    else:
        odd = (quadrant & 1) == 1
    value = jnp.where(odd, second, first)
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


# ---------------------------------------------------------------------------------------
# float32. The same three steps with float32 constants. Three differences from float64:
# the split of pi/2 has 8-bit parts (k has up to 16 bits, so k * part is exact in 24),
# the third subtraction is a two-sum so that its rounding error is carried as a tail
# `lo` (a plain subtraction there costs up to 0.9 ulp of sin at r ~ 0.5), and the
# kernels are degree 7 (sin) and 8 (cos) fitted here, not fdlibm's.

# pi/2 = sum of these + 3.2e-17 relative; the first three have 8 significant bits.
_PIO2_PARTS_32 = (
    1.5703125,
    4.825592041015625e-04,
    1.2665987014770508e-06,
    9.92093629470503e-10,
)
_TWO_OVER_PI_32 = 0.6366197466850281  # float32(2 / pi)
# Largest |x| with an exact reduction: k = round(x * 2 / pi) within 2**16.
FAST_SIN32_MAX_ABS_ARG = 2.0**15 * 3.141592653589793

# Relative-error near-minimax (Lawson-weighted least squares in float64, then rounded to
# float32) of (sin r - r) / r**3 and (cos r - 1 + r**2/2) / r**4 in r**2 on
# |r| <= pi/4 + 0.02: the margin covers the float32 rounding of x * 2 / pi, which can
# leave |r| up to pi/4 + 0.012 at the end of the range. Approximation errors 4.7e-9
# (sin) and 1.5e-10 (cos) relative, below 0.1 ulp of float32.
_S32 = (-0.16666652262210846, 0.008332036435604095, -0.00019498511392157525)
_C32 = (0.04166664183139801, -0.0013887147651985288, 2.4413973733317107e-05)


def _reduce32(x):
    """x = k pi/2 + hi + lo with |hi| <= pi/4 + 0.012; returns (hi, lo, k mod 4)."""
    k = jnp.round(x * _TWO_OVER_PI_32)
    p1, p2, p3, p4 = _PIO2_PARTS_32
    # Both subtractions are exact (Cody-Waite: k * p has at most 24 bits and the
    # difference at most as many as x); the third is not, so a two-sum keeps its error.
    r2 = (x - k * p1) - k * p2
    b = -(k * p3)
    hi = r2 + b
    bb = hi - r2
    lo = ((r2 - (hi - bb)) + (b - bb)) - k * p4
    return hi, lo, k.astype(jnp.int32) & 3


def _kernels32(hi, lo):
    """(sin, cos) of hi + lo, to first order in lo (|lo| <= 6.5e-5, lo**2 below 0.03 ulp)."""
    z = hi * hi
    sin_r = hi + (hi * z) * _horner(z, _S32)
    # fdlibm's way to 1 - z/2 + ...: w = 1 - z/2 rounded, and its rounding error
    # (1 - w) - z/2 (exact) added back with the small terms; a plain sum costs 1.2 ulp.
    half_z = 0.5 * z
    w = 1.0 - half_z
    cos_r = w + (((1.0 - w) - half_z) + (z * z) * _horner(z, _C32))
    return sin_r + lo * cos_r, cos_r - lo * sin_r


def _in_range32(x):
    return jnp.abs(x) <= FAST_SIN32_MAX_ABS_ARG


@jax.custom_jvp
def fast_sin32(x: Float[Array, "..."]) -> Float[Array, "..."]:
    """sin(x) in float32 with jnp arithmetic only, so that XLA can vectorise it.

    **Arguments:**

    - `x`: float32 array.

    **Returns:** sin(x) for |x| <= `FAST_SIN32_MAX_ABS_ARG` (2**15 pi, about 1.03e5),
    with error at most 1.5 ulp of sin(x) plus 2**-52 |x| absolute, against the exact
    sine of the float32 argument. This bound is measured, not proved: the largest
    errors over the 3.4e6 arguments of tests/test_sin.py (and over 1.2e7 random ones in
    an exploratory run) are 1.48 ulp and 2**-54 |x|. The second term is the
    reduction's (k times the rounding of k * p4 and the rest of pi/2); it shows only
    near the zeros of sin at large |x|, where it is far below the float32 spacing of x
    itself (2**-23 |x|). Beyond the range the result is NaN, like `fast_sin`'s. The
    derivative is `fast_cos32`, so that `jax.jvp` stays vectorised.
    """
    hi, lo, quadrant = _reduce32(x)
    sin_r, cos_r = _kernels32(hi, lo)
    return jnp.where(_in_range32(x), _select(quadrant, sin_r, cos_r), jnp.nan)


def fast_cos32(x: Float[Array, "..."]) -> Float[Array, "..."]:
    """cos(x) in float32, computed like `fast_sin32`, with the same error bound."""
    hi, lo, quadrant = _reduce32(x)
    sin_r, cos_r = _kernels32(hi, lo)
    return jnp.where(_in_range32(x), _select(quadrant, cos_r, -sin_r), jnp.nan)


@fast_sin32.defjvp
def _fast_sin32_jvp(primals, tangents):
    (x,), (dx,) = primals, tangents
    hi, lo, quadrant = _reduce32(x)
    sin_r, cos_r = _kernels32(hi, lo)
    in_range = _in_range32(x)
    value = jnp.where(in_range, _select(quadrant, sin_r, cos_r), jnp.nan)
    slope = jnp.where(in_range, _select(quadrant, cos_r, -sin_r), jnp.nan)
    return value, slope * dx


_traced_once_fast_sin32 = jax.jit(fast_sin32)
_traced_once_fast_cos = jax.jit(fast_cos)
_traced_once_fast_cos32 = jax.jit(fast_cos32)


def _on_cpu() -> bool:
    return jax.default_backend() == "cpu"


def sin(x: Float[Array, "..."]) -> Float[Array, "..."]:
    """The sine used by jaxpend's models: on CPU `fast_sin` for float64 and `fast_sin32`
    for float32, else `jnp.sin`.

    The choice is made at trace time from the array's dtype and JAX's default backend.
    """
    if x.dtype == jnp.float64 and _on_cpu():
        return _traced_once_fast_sin(x)
    if x.dtype == jnp.float32 and _on_cpu():
        return _traced_once_fast_sin32(x)
    return jnp.sin(x)


def cos(x: Float[Array, "..."]) -> Float[Array, "..."]:
    """The cosine used by jaxpend's models (drive terms): `fast_cos` / `fast_cos32`
    where `sin` uses `fast_sin` / `fast_sin32`, else `jnp.cos`. Models apply it to time
    only, never differentiated."""
    if x.dtype == jnp.float64 and _on_cpu():
        return _traced_once_fast_cos(x)
    if x.dtype == jnp.float32 and _on_cpu():
        return _traced_once_fast_cos32(x)
    return jnp.cos(x)
