"""The open engine: any model in every sweep, every observable from one pass."""

import dataclasses
from typing import ClassVar

import equinox as eqx
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import SHORT_SWEEP

import jaxpend as jp
from jaxpend._engine.drivers import BIFURCATION
from jaxpend._engine.questions import plan
from jaxpend._engine.questions import run as sweep
from jaxpend.models import as_parameter

# The suite's short sweep (helpers.SHORT_SWEEP, the explorer tests' too): one compiled
# kernel per observable set serves them all.
SHORT = SHORT_SWEEP


def test_lyapunov_comes_from_the_same_pass_as_the_samples():
    """Adding the Lyapunov observable adds tangents to the pass but leaves the state's
    own arithmetic alone: samples and periods are the same to the last bit."""
    A = np.linspace(1.3, 1.5, 16)
    alone = jp.bifurcation(A=A, **SHORT)
    both = jp.bifurcation(A=A, lyapunov=True, **SHORT)
    for name in ("theta", "v", "period", "winding"):
        np.testing.assert_array_equal(both.data[name], alone.data[name])
    assert alone.lambda_max is None and both.spectrum.shape == (16, 2)


def test_sweep_spectrum_equals_tangent_lyapunov_over_the_same_window():
    A = np.linspace(1.3, 1.5, 8)
    swept = jp.bifurcation(A=A, lyapunov=True, **SHORT)  # a window of `samples` periods
    direct = jp.tangent_lyapunov(jp.DampedDrivenPendulum(A=A), periods=16, transient=20)
    # One pass, the same steps: only the reduction order of a batch of 8 against 8 differs.
    np.testing.assert_allclose(swept.spectrum, np.asarray(direct.exponents), rtol=0, atol=1e-13)


@pytest.mark.parametrize(
    ("model", "axis", "trace"),
    [
        (jp.DampedDrivenPendulum(), {"A": np.linspace(1.3, 1.5, 8)}, -0.5),
        (jp.Duffing(), {"gamma": np.linspace(0.2, 0.6, 8)}, -0.3),
        (jp.ParametricPendulum(), {"a": np.linspace(0.005, 0.02, 8)}, -0.1),
    ],
)
def test_spectrum_sums_to_the_trace_of_the_jacobian(model, axis, trace):
    """Liouville: sum lambda_i = <trace J>, constant (-damping) for these three models.
    The Gram-Schmidt log sums telescope to log det, exact up to the integration error
    (< 1e-9 relative per period) and rounding, both accumulating with the periods as the
    averaging time does: 1e-10 is ample at any window (here the pendulum's shared one)."""
    result = jp.bifurcation(model, lyapunov=True, **SHORT, **axis)
    np.testing.assert_allclose(result.spectrum.sum(-1), trace, rtol=0, atol=1e-10)


class ForcedLinear(jp.DrivenModel):
    """x'' + c x' + k x = F cos(w t): a user's own model, written outside jaxpend."""

    c: jnp.ndarray = eqx.field(default=0.4, converter=as_parameter)
    k: jnp.ndarray = eqx.field(default=1.0, converter=as_parameter)
    F: jnp.ndarray = eqx.field(default=0.5, converter=as_parameter)
    w: jnp.ndarray = eqx.field(default=1.3, converter=as_parameter)
    state_names: ClassVar = ("x", "v")
    initial_state: ClassVar = (0.0, 0.0)
    positive: ClassVar = ("w",)

    def __call__(self, t, y, args=None):
        x, v = y[0], y[1]
        return jnp.stack(
            jnp.broadcast_arrays(v, -self.c * v - self.k * x + self.F * jnp.cos(self.w * t))
        )

    @property
    def drive_period(self):
        return 2 * jnp.pi / self.w


def test_a_users_model_in_every_sweep():
    """The steady state of the forced linear oscillator is x = R cos(w t - phi) with
    R = F / sqrt((k - w^2)^2 + (c w)^2): at t = kT, x = R cos(phi). After 60 periods the
    transient has decayed by exp(-c/2 * 60 T) ~ 1e-25, so only the method's error
    (~1e-10) remains."""
    w = np.linspace(0.8, 1.6, 5)
    result = jp.bifurcation(
        ForcedLinear(), w=w, transient=60, samples=4, periods=400, lyapunov=True
    )
    R = 0.5 / np.sqrt((1 - w**2) ** 2 + (0.4 * w) ** 2)
    phi = np.arctan2(0.4 * w, 1 - w**2)
    np.testing.assert_allclose(result.x, np.repeat((R * np.cos(phi))[:, None], 4, 1), atol=1e-9)
    np.testing.assert_array_equal(result.period, 1)
    np.testing.assert_array_equal(result.winding, 0)  # no angle: nothing winds
    # Linear, constant coefficients, complex eigenvalues -c/2 +- i sqrt(k - c^2/4): the
    # sum is the trace -c exactly; each exponent tends to -c/2, with a finite-time term
    # bounded by the log of the eigenbasis' condition (~0.4) over t = 400 T >= 1570 s.
    np.testing.assert_allclose(result.spectrum.sum(-1), -0.4, rtol=0, atol=1e-10)
    np.testing.assert_allclose(result.spectrum, -0.2, rtol=0, atol=3e-4)
    grid = jp.period_map(ForcedLinear(), w=w, F=np.array([0.1, 1.0]), **SHORT)
    assert grid.period.shape == (5, 2)


def test_unknown_keyword_names_the_models_names_and_the_options():
    with pytest.raises(ValueError) as error:
        jp.bifurcation(jp.Duffing(), A=np.linspace(0, 1, 3))
    message = str(error.value)
    assert "'A'" in message and "Duffing" in message
    assert "gamma" in message and "x0" in message and "transient" in message


def test_options_are_validated_once_with_the_name_and_the_value():
    with pytest.raises(ValueError, match="transient must be an integer >= 0, got -1"):
        jp.bifurcation(A=np.linspace(1, 2, 3), transient=-1)
    with pytest.raises(ValueError, match="periods must be >= samples"):
        jp.period_map(A=np.linspace(1, 2, 3), omega=np.linspace(0.5, 1, 2), periods=5)
    with pytest.raises(ValueError, match="precision must be one of"):
        jp.lyapunov_map(A=np.linspace(1, 2, 3), precision="float16")


def test_basins_of_the_duffing_double_well():
    """A weak drive (gamma = 0.1) leaves one small period-1 orbit in each well: two
    attractors, mirror images under x -> -x (the forcing flips sign half a period later,
    so the stroboscopic map is symmetric only up to phase: compare |x|)."""
    result = jp.basins(
        jp.Duffing(gamma=0.1),
        x0=np.linspace(-1.8, 1.8, 12),
        v0=np.linspace(-1.0, 1.0, 8),
        transient=150,
        samples=8,
    )
    assert len(result.attractor_period) == 2
    np.testing.assert_array_equal(result.attractor_period, [1, 1])
    x = result.attractor_state[:, 0]
    assert x[0] * x[1] < 0  # one in each well
    assert result.attractor_count.sum() == 96


@dataclasses.dataclass(frozen=True)
class MeanSquare(jp.Observable):
    """A user's own observable: the mean of the square of each component over the samples."""

    def min_samples(self):
        return 1

    def outputs(self, context):
        return {f"{n}_ms": ((), context.dtype) for n in context.state_names}

    def compute(self, record, context, model):
        return {
            f"{n}_ms": jnp.mean(record.samples[:, c] ** 2, axis=0)
            for c, n in enumerate(context.state_names)
        }


def test_an_observable_is_one_class():
    grid, options, _ = plan(jp.VanDerPol(), {"A": np.linspace(0.1, 1.0, 8), **SHORT}, BIFURCATION)
    result = sweep(grid, options, [jp.StroboscopicSamples(), MeanSquare()])
    np.testing.assert_allclose(result.x_ms, np.mean(result.x**2, axis=-1), rtol=1e-14)


def test_lyapunov_map_keeps_the_old_keys_and_defaults():
    # The settings of tests/test_lyapunov.py's command line map (one program for both).
    A, omega = np.linspace(1.3, 1.5, 2), np.linspace(0.6, 0.7, 2)
    result = jp.lyapunov_map(A=A, omega=omega, periods=300, transient=0, steps_per_period=32)
    arrays = result.arrays()
    for key in ("A", "omega", "lambda_max", "lambda_2", "spectrum", "period", "status"):
        assert key in arrays
    assert result.options["samples"] == 128  # min(128, periods)
    np.testing.assert_array_equal(arrays["A"], A)
    np.testing.assert_array_equal(arrays["omega"], omega)
    # The old keys are the spectrum's columns (the spectrum itself is checked against
    # `tangent_lyapunov` above and in test_lyapunov.py), and every member succeeded.
    np.testing.assert_array_equal(arrays["lambda_max"], arrays["spectrum"][..., 0])
    np.testing.assert_array_equal(arrays["lambda_2"], arrays["spectrum"][..., 1])
    assert arrays["spectrum"].shape == (2, 2, 2) and np.all(np.isfinite(arrays["spectrum"]))
    np.testing.assert_array_equal(arrays["status"], 0)


def test_cli_model_flags(tmp_path, cli):
    # The command line of a model other than the pendulum: its flags, its npz, and
    # (through the same pass) the Duffing oscillator's trace identity. The settings of
    # the Duffing case above: one compiled program for both.
    out = tmp_path / "d.npz"
    ran = cli(
        [
            "bifurcation", "--model", "duffing", "--gamma", "0.2:0.4:8", "--transient", "20",
            "--samples", "16", "--lyapunov", "--quiet", "--out", out, "--json",
        ]
    )  # fmt: skip
    assert ran.status == 0, ran.err
    data = np.load(out)
    assert data["x"].shape == (8, 16) and data["gamma"].shape == (8,)
    assert data["spectrum"].shape == (8, 2) and str(data["model"]) == "Duffing"
    np.testing.assert_allclose(data["spectrum"].sum(-1), -0.3, atol=1e-10)
    # The library's sweep with the same settings: the same bits.
    library = jp.bifurcation(
        jp.Duffing(), gamma=np.linspace(0.2, 0.4, 8), transient=20, samples=16, lyapunov=True
    )
    np.testing.assert_array_equal(data["x"], library.x)
    np.testing.assert_array_equal(data["spectrum"], library.spectrum)
    # The help of each model lists that model's own parameters.
    ran = cli(["period-map", "--model", "parametric", "--help"])
    assert ran.status == 0 and "--a V" in ran.out and "pivot amplitude" in ran.out
