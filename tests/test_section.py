"""Stroboscopic samples: consistent with `simulate` at t = k T, and winding counted."""

import jax.numpy as jnp
import numpy as np

import jaxpend


def test_samples_are_the_states_at_whole_drive_periods():
    amplitudes = jnp.array([1.2, 1.35])
    section = jaxpend.stroboscope(
        jaxpend.DampedDrivenPendulum(A=amplitudes), transient=3, samples=4
    )
    period = 3 * np.pi  # 2 pi / (2/3)
    sol = jaxpend.simulate(
        jaxpend.DampedDrivenPendulum(A=amplitudes), t1=7 * period, ts=period * np.arange(3, 7)
    )
    # The same method and the same steps (the saves at k T are step ends: 32 steps per
    # period), written in phase time tau = t / T against physical time: only the
    # rounding of the step times differs, grown over 7 periods (measured 1.3e-13).
    np.testing.assert_allclose(section.theta, jaxpend.wrap_angle(sol.ys[..., 0]), atol=1e-11)
    np.testing.assert_allclose(section.v, sol.ys[..., 1], atol=1e-11)
    wrapped_jumps = np.diff(np.asarray(section.theta), axis=-1)
    # turns counts the whole turns that the wrap removed between consecutive samples.
    np.testing.assert_allclose(
        2 * np.pi * np.asarray(section.turns) + wrapped_jumps,
        np.diff(np.asarray(sol.ys[..., 0]), axis=-1),
        atol=1e-11,
    )
    # A member alone is the same member of the batch to the last bit. (A batch of one
    # member compiles to other code, which rounded otherwise: 1.8e-15 here, before the
    # pass ran a lone member with copies of itself; `_integration/lanes.py`.)
    alone = jaxpend.stroboscope(
        jaxpend.DampedDrivenPendulum(A=amplitudes[1:]), transient=3, samples=4
    )
    np.testing.assert_array_equal(alone.ys[0], section.ys[1])


def test_wrap_angle_range():
    theta = jnp.linspace(-50, 50, 10001)
    wrapped = jaxpend.wrap_angle(theta)
    assert float(wrapped.min()) >= -np.pi and float(wrapped.max()) < np.pi
    np.testing.assert_allclose(jnp.sin(wrapped), jnp.sin(theta), atol=1e-13)
