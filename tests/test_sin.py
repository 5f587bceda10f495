"""The vectorisable float64 sine against numpy's correctly rounded one."""

import jax
import jax.numpy as jnp
import numpy as np

from jaxpend._sin import FAST_SIN_MAX_ABS_ARG, fast_cos, fast_sin, sin

RNG = np.random.default_rng(0)
ARGUMENTS = np.concatenate(
    [
        np.linspace(-7.0, 7.0, 20001),
        RNG.uniform(-2000.0, 2000.0, 200_000),
        RNG.uniform(-FAST_SIN_MAX_ABS_ARG, FAST_SIN_MAX_ABS_ARG, 100_000),
        np.pi / 2 * np.arange(-1000, 1000),  # quadrant boundaries, where reduction is hardest
    ]
)


def _ulps(value, reference):
    return np.max(np.abs(value - reference) / np.spacing(np.maximum(np.abs(reference), 1e-300)))


def test_fast_sin_within_two_ulp():
    value = np.asarray(jax.jit(fast_sin)(ARGUMENTS))
    # Errors are measured in ulps of |sin x| but floored at ulp(1e-300): near the zeros
    # the absolute error is what matters, and it must stay at the rounding of x itself.
    assert np.max(np.abs(value - np.sin(ARGUMENTS))) <= 2.3e-16
    away_from_zeros = np.abs(np.sin(ARGUMENTS)) > 1e-3
    assert _ulps(value[away_from_zeros], np.sin(ARGUMENTS[away_from_zeros])) <= 2.0


def test_fast_cos_and_the_derivative():
    np.testing.assert_allclose(
        jax.jit(fast_cos)(ARGUMENTS), np.cos(ARGUMENTS), rtol=0, atol=2.3e-16
    )
    derivative = jax.jit(jax.vmap(jax.grad(fast_sin)))(ARGUMENTS)
    np.testing.assert_allclose(derivative, np.cos(ARGUMENTS), rtol=0, atol=2.3e-16)


def test_beyond_the_exact_reduction_is_nan_not_wrong():
    big = jnp.array([2.0 * FAST_SIN_MAX_ABS_ARG, -1e300, np.inf, np.nan])
    assert np.all(np.isnan(fast_sin(big)))


def test_dispatch_uses_jnp_sin_for_float32():
    x = jnp.linspace(-10, 10, 101, dtype=jnp.float32)
    np.testing.assert_array_equal(sin(x), jnp.sin(x))
