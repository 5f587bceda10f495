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
    # Two different integration paths (phase time vs physical time, and Dopri8's dense
    # output at the save times) of the same method: they agree to its error, ~1e-9.
    np.testing.assert_allclose(section.theta, jaxpend.wrap_angle(sol.ys[..., 0]), atol=1e-8)
    np.testing.assert_allclose(section.v, sol.ys[..., 1], atol=1e-8)
    wrapped_jumps = np.diff(np.asarray(section.theta), axis=-1)
    # turns counts the whole turns that the wrap removed between consecutive samples.
    np.testing.assert_allclose(
        2 * np.pi * np.asarray(section.turns) + wrapped_jumps,
        np.diff(np.asarray(sol.ys[..., 0]), axis=-1),
        atol=1e-8,
    )


def test_wrap_angle_range():
    theta = jnp.linspace(-50, 50, 10001)
    wrapped = jaxpend.wrap_angle(theta)
    assert float(wrapped.min()) >= -np.pi and float(wrapped.max()) < np.pi
    np.testing.assert_allclose(jnp.sin(wrapped), jnp.sin(theta), atol=1e-13)
