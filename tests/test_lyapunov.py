"""Lyapunov exponents: linear systems exactly, the trace identity, scipy DOP853 on the
variational equations, and the tangent-space vs renormalised two-trajectory cross-check."""

import functools
import json
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from helpers import PNG_SIGNATURE, drawn_figures
from scipy.integrate import solve_ivp

import jaxpend
from jaxpend._analysis.tangent_lyapunov import tangent_lyapunov
from jaxpend._analysis.two_trajectory import two_trajectory_lyapunov
from jaxpend._engine.settings import SweepSettings
from jaxpend._numerics.gram_schmidt import gram_schmidt, initial_tangents


class DrivenLinear(eqx.Module):
    """y' = M y + (0, A sin(omega t)): a linear system with a drive, any 2x2 matrix M.

    The drive does not enter the variational equation, so the exponents are the real
    parts of M's eigenvalues, whatever the state does. M's entries are parameters like
    A (traced, not compiled in), so every M is one compiled program.
    """

    # The layout the engine reads (as a `DrivenModel` declares it): no angles, so
    # nothing is wrapped, and the old default start.
    state_names: ClassVar[tuple[str, ...]] = ("x", "v")
    initial_state: ClassVar[tuple[float, ...]] = (0.5, 0.0)

    m00: float
    m01: float
    m10: float
    m11: float
    A: float = 0.3
    omega: float = 1.0

    def __call__(self, t, y, args=None):
        drive = self.A * jnp.sin(self.omega * t)
        return jnp.stack(
            [
                self.m00 * y[0] + self.m01 * y[1],
                self.m10 * y[0] + self.m11 * y[1] + drive,
            ]
        )

    @property
    def drive_period(self):
        return 2 * jnp.pi / self.omega


# One short configuration shared by the fast tests. Compiling dominates their time, so
# they share shapes and static options; transient=0 leaves out the state-only loop.
SHORT = {"periods": 60, "transient": 0}


@functools.cache
def _initial_frame():
    """jaxpend's initial tangent frame for a 2-D state (k = 2), as numpy: one compiled
    program, as inside the estimators, rather than a dozen eager operations."""
    frame = jax.jit(initial_tangents, static_argnums=(0, 1, 2, 3))(2, 2, (), jnp.float64)
    return np.asarray(frame)


def _linear(m):
    """`DrivenLinear` with the 2x2 matrix `m`."""
    (m00, m01), (m10, m11) = (tuple(float(x) for x in row) for row in m)
    return DrivenLinear(m00, m01, m10, m11)


def test_damped_linear_oscillator_both_exponents_are_minus_half_beta():
    k, beta = 1.0, 0.2  # underdamped: beta^2 / 4 < k
    matrix = np.array([[0.0, 1.0], [-k, -beta]])
    result = tangent_lyapunov(_linear(matrix), **SHORT)
    t = SHORT["periods"] * 2 * np.pi
    # The propagator is V diag(exp(mu t)) V^-1 with |exp(mu t)| = exp(-beta t / 2), so its
    # singular values lie in exp(-beta t / 2) [1 / cond V, cond V]: after time t each
    # finite-time exponent is within log(cond V) / t of -beta / 2 (a bound, not a fit).
    bound = np.log(np.linalg.cond(np.linalg.eig(matrix)[1])) / t
    np.testing.assert_allclose(result.exponents, -beta / 2, atol=bound + 1e-12)
    # The trace identity holds to rounding: lambda_1 + lambda_2 = trace M = -beta.
    np.testing.assert_allclose(float(result.exponents.sum()), -beta, atol=1e-12)


def test_diagonal_linear_system_exponents_are_its_eigenvalues_sorted():
    a = (-0.4, 0.05)  # deliberately not in descending order
    result = tangent_lyapunov(_linear(np.diag(a)), **SHORT)
    t = SHORT["periods"] * 2 * np.pi
    # Gram-Schmidt's first vector w(t) = (c1 e^{a1 t}, c2 e^{a2 t}) has norm within a
    # factor 1/|c2| of |c2| e^{a2 t}, c2 its initial component along the growing axis:
    # lambda_1 is within 2 |log |c2|| / t of 0.05 (and lambda_2 = trace - lambda_1).
    c2 = float(_initial_frame()[0, 1])
    bound = 2 * abs(np.log(abs(c2))) / t
    np.testing.assert_allclose(result.exponents, [0.05, -0.4], atol=bound)
    np.testing.assert_allclose(float(result.exponents.sum()), sum(a), atol=1e-12)


BATCH = {"A": (1.35, 1.5, 1.2, 1.5), "beta": (0.5, 0.5, 0.3, 0.7)}


def _batch(**replace):
    values = {**BATCH, **replace}
    return jaxpend.DampedDrivenPendulum(
        A=jnp.asarray(values["A"]), beta=jnp.asarray(values["beta"])
    )


@pytest.fixture(scope="module")
def pendulum_batch():
    return tangent_lyapunov(_batch(), history=True, samples=4, **SHORT)


def test_pendulum_spectrum_sums_to_minus_beta_for_a_batch(pendulum_batch):
    result = pendulum_batch
    # trace J = -beta at every point: the sum of the logs of the Gram-Schmidt stretches
    # is log|det| of the integrated propagator, whose error is Dopri8's truncation on
    # the volume (measured 1e-11 over 400 periods) plus one rounding per period.
    np.testing.assert_allclose(
        np.asarray(result.exponents.sum(-1)), -np.asarray(BATCH["beta"]), atol=1e-9
    )
    assert np.all(np.diff(np.asarray(result.exponents), axis=-1) <= 0)
    np.testing.assert_array_equal(np.asarray(result.status), 0)


def test_history_ends_on_the_result(pendulum_batch):
    result = pendulum_batch
    assert result.history.shape == (4, SHORT["periods"], 2)
    assert result.theta.shape == (4, 4) and result.v.shape == (4, 4)
    # The last running estimate is the result (history is in Gram-Schmidt order).
    np.testing.assert_allclose(
        np.sort(np.asarray(result.history[:, -1]), axis=-1)[:, ::-1],
        np.asarray(result.exponents),
        rtol=1e-14,
    )


def test_renormalizing_every_two_periods_gives_the_same_spectrum(pendulum_batch):
    # The discrete propagator is linear in the tangent vectors, and the diagonal of R in
    # the QR of a product M_2 M_1 W is the product of the per-factor diagonals, so
    # renormalising every 2 periods gives the same finite-time exponents as every period
    # in exact arithmetic: only rounding differs.
    every = tangent_lyapunov(_batch(), history=True, samples=4, renormalize_every=2, **SHORT)
    # The state alone is stepped the same way whatever the renormalisation.
    np.testing.assert_array_equal(np.asarray(every.ys), np.asarray(pendulum_batch.ys))
    np.testing.assert_array_equal(np.asarray(every.status), 0)
    exponents, reference = np.asarray(every.exponents), np.asarray(pendulum_batch.exponents)
    # lambda_1 follows the dominant vector, which renormalising only rescales: a few
    # roundings (measured <= 1.2e-16).
    np.testing.assert_allclose(exponents[:, 0], reference[:, 0], rtol=0, atol=1e-15)
    # The trace identity, as for every period (measured 5.5e-10 at the chaotic A = 1.5).
    np.testing.assert_allclose(exponents.sum(-1), -np.asarray(BATCH["beta"]), atol=1e-9)
    # lambda_2: between renormalisations the second vector shrinks by
    # exp(-(lambda_1 - lambda_2) 2 T) ~ 2e-6 against the first at A = 1.5, so Gram-Schmidt
    # loses ~6 digits of it there (measured 5.6e-10; <= 1e-14 at the regular points).
    np.testing.assert_allclose(exponents[:, 1], reference[:, 1], rtol=0, atol=1e-9)
    # Before the first renormalisation there is no estimate; the last one is the result.
    assert np.isnan(np.asarray(every.history[:, 0])).all()
    np.testing.assert_allclose(
        np.sort(np.asarray(every.history[:, -1]), axis=-1)[:, ::-1], exponents, rtol=1e-14
    )


def test_members_are_independent_of_their_batch_mates(pendulum_batch):
    # Same shapes and options as the fixture (no recompile), different batch-mates.
    other = tangent_lyapunov(
        _batch(A=(1.1, 1.5, 1.4, 1.3), beta=(0.4, 0.5, 0.5, 0.2)), history=True, samples=4, **SHORT
    )
    # Member 1 (A = 1.5, beta = 0.5) does the same arithmetic whatever its batch-mates.
    np.testing.assert_array_equal(
        np.asarray(other.exponents[1]), np.asarray(pendulum_batch.exponents[1])
    )
    # And alone: a batch of one member compiles to other code, which rounded otherwise
    # (7e-3 in these 60 periods of chaos, before the pass ran a lone member with a copy).
    alone = tangent_lyapunov(_batch(A=(1.5,), beta=(0.5,)), history=True, samples=4, **SHORT)
    np.testing.assert_array_equal(
        np.asarray(alone.exponents[0]), np.asarray(pendulum_batch.exponents[1])
    )


def test_usable_inside_jit(pendulum_batch):
    @jax.jit
    def lam(A, beta):
        model = jaxpend.DampedDrivenPendulum(A=A, beta=beta)
        return tangent_lyapunov(model, history=True, samples=4, **SHORT).exponents

    inside = lam(jnp.asarray(BATCH["A"]), jnp.asarray(BATCH["beta"]))
    # The same computation traced inside an outer jit: rounding-level differences at
    # most (fusion may differ), which 60 periods of chaos amplify (measured 1.6e-11).
    np.testing.assert_allclose(inside, pendulum_batch.exponents, atol=1e-9)


def test_gram_schmidt_is_orthonormal_and_reconstructs():
    w = np.random.default_rng(0).normal(size=(2, 2, 5))
    w[1] = w[0] + 1e-6 * w[1]  # nearly parallel: the re-orthogonalised case
    # Compiled, as the estimators run it (one program, not one per eager operation).
    q, r = (np.asarray(x) for x in jax.jit(gram_schmidt)(jnp.asarray(w)))
    gram = np.einsum("inb,jnb->ijb", q, q)
    np.testing.assert_allclose(gram, np.broadcast_to(np.eye(2)[..., None], gram.shape), atol=1e-14)
    # |det W| = r1 r2, the volume the exponents sum over (cancellation in det: 1e-10).
    det = w[0, 0] * w[1, 1] - w[0, 1] * w[1, 0]
    np.testing.assert_allclose(r[0] * r[1], np.abs(det), rtol=1e-8)


def _variational_dop853(A, omega, *, transient, periods, beta=0.5):
    """scipy DOP853 (rtol = atol = 1e-12) on (theta, v, w1, w2), Gram-Schmidt per period,
    starting from jaxpend's initial tangent frame so that finite-time values compare."""

    def state(t, y):
        return [y[1], -np.sin(y[0]) - beta * y[1] + A * np.sin(omega * t)]

    def full(t, y):
        c = -np.cos(y[0])
        return [*state(t, y[:2]), y[3], c * y[2] - beta * y[3], y[5], c * y[4] - beta * y[5]]

    T = 2 * np.pi / omega
    y = np.array([0.5, 0.0])
    if transient:
        y = solve_ivp(state, (0, transient * T), y, method="DOP853", rtol=1e-12, atol=1e-12).y[
            :, -1
        ]
    frame = _initial_frame()
    s = np.concatenate([y, frame[0], frame[1]])
    logs = np.zeros(2)
    for k in range(transient, transient + periods):
        s = solve_ivp(full, (k * T, (k + 1) * T), s, method="DOP853", rtol=1e-12, atol=1e-12).y[
            :, -1
        ]
        w1, w2 = s[2:4], s[4:6]
        r1 = np.linalg.norm(w1)
        w1 = w1 / r1
        w2 = w2 - (w1 @ w2) * w1
        r2 = np.linalg.norm(w2)
        s = np.concatenate([s[:2], w1, w2 / r2])
        logs += np.log([r1, r2])
    return logs / (periods * T)


def test_agrees_with_dop853_on_the_variational_equations(pendulum_batch):
    # The running estimate after 5 periods (history[:, 4]: the first five Gram-Schmidt
    # logs summed over 5 T, the arithmetic of a 5-period run) of the batch above, regular
    # and chaotic members at three dampings, against the same estimate by DOP853.
    periods = 5
    for i in range(4):
        A, beta = BATCH["A"][i], BATCH["beta"][i]
        expected = _variational_dop853(A, 2 / 3, transient=0, periods=periods, beta=beta)
        got = np.asarray(pendulum_batch.history[i, periods - 1])  # Gram-Schmidt order
        # Same trajectory and same initial frame: the finite-time exponents differ only
        # by the two integrations' errors as the motion grows them: measured 3.2e-10,
        # 7.0e-10, 2.3e-9 and 9e-12. The largest (A = 1.2, beta = 0.3, the least damped)
        # is jaxpend's truncation, growing ~2.3x a period: 4.7e-12 at 64 steps per period.
        np.testing.assert_allclose(got, expected, atol=1e-8, err_msg=f"A={A}, beta={beta}")


@pytest.mark.parametrize(
    "kwargs,name",
    [
        ({"periods": 0}, "periods"),
        ({"transient": -1}, "transient"),
        ({"k": 3}, "k must"),
        ({"periods": 10, "renormalize_every": 3}, "renormalize_every"),
        ({"periods": 10, "samples": 11}, "samples"),
        ({"precision": "float16"}, "precision"),
    ],
)
def test_bad_arguments_raise_value_error_naming_them(kwargs, name):
    with pytest.raises(ValueError, match=name):
        tangent_lyapunov(jaxpend.DampedDrivenPendulum(), **kwargs)


@pytest.mark.parametrize("kwargs", [{"d0": -1.0}, {"d0": 1e-9, "d0_lower": 1e-8}, {"periods": 0}])
def test_two_trajectory_bad_arguments(kwargs):
    with pytest.raises(ValueError, match="d0|periods"):
        two_trajectory_lyapunov(jaxpend.DampedDrivenPendulum(), **kwargs)


# Regular and chaotic points: period 1 with complex multipliers (lambda = -beta/2),
# period 1 with real ones, period 2, period 4, and chaotic points at three omega (from
# the 25 x 25 map in docs/lyapunov.md). The first chaotic one is the paper's A = 1.5.
CROSS_A = (1.5, 1.35, 1.0, 1.45, 1.47, 1.2, 1.175)
CROSS_OMEGA = (2 / 3, 2 / 3, 2 / 3, 2 / 3, 2 / 3, 0.7, 0.65)


@pytest.fixture(scope="module")
def cross_check():
    model = jaxpend.DampedDrivenPendulum(A=jnp.asarray(CROSS_A), omega=jnp.asarray(CROSS_OMEGA))
    tangent = tangent_lyapunov(model, periods=1000, transient=0).lambda_max
    pair = two_trajectory_lyapunov(model, periods=1000, transient=0).lambda_max
    return np.asarray(tangent), np.asarray(pair)


@pytest.mark.slow
def test_tangent_matches_renormalised_pair_on_the_papers_chaotic_case(cross_check):
    tangent, pair = (x[0] for x in cross_check)
    # The paper's member alone is the batch's to the last bit (a batch of one member
    # compiles to other code, which rounded otherwise, 4.4e-4 here, before the estimate
    # ran a lone member with a copy of itself; `_integration/lanes.py`).
    model = jaxpend.DampedDrivenPendulum(A=jnp.asarray(CROSS_A[:1]), omega=jnp.asarray([2 / 3]))
    alone = two_trajectory_lyapunov(model, periods=1000, transient=0).lambda_max
    np.testing.assert_array_equal(np.asarray(alone)[0], pair)
    # Two estimators of the same limit, each with a finite-time spread of a few percent
    # at 1000 periods (measured: 0.1129 vs 0.1140 at 2000); the issue asks for 10%.
    assert tangent > 0.05
    assert abs(tangent - pair) < 0.1 * abs(tangent), (tangent, pair)


@pytest.mark.slow
def test_tangent_and_pair_agree_on_regular_and_chaotic_points(cross_check):
    tangent, pair = cross_check
    clear = np.abs(tangent) > 0.01  # |lambda| well above the finite-time spread (~1e-3)
    assert clear.sum() >= 5
    np.testing.assert_array_equal(np.sign(tangent[clear]), np.sign(pair[clear]))
    chaotic = tangent > 0.01
    assert chaotic.sum() >= 2, tangent
    np.testing.assert_allclose(pair[chaotic], tangent[chaotic], rtol=0.1)


def _map_kernel(periods=60, samples=32):
    """The kernel `lyapunov_map` builds: the spectrum and the period from one pass."""
    return jaxpend.SweepKernel.for_model(
        jaxpend.DampedDrivenPendulum(),
        (jaxpend.Lyapunov(), jaxpend.Period()),
        SweepSettings(
            transient=0,
            periods=periods,
            samples=samples,
            steps_per_period=32,
        ),
    )


def test_map_kernel_is_hashable_by_value():
    # run_sweep shares one compile between equal kernels.
    assert _map_kernel() == _map_kernel()
    assert hash(_map_kernel()) == hash(_map_kernel())
    assert _map_kernel() != _map_kernel(periods=120)
    with pytest.raises(ValueError, match="periods must be >= samples = 20"):
        _map_kernel(periods=10, samples=20)


def test_cli_json_single_point(cli):
    ran = cli(["lyapunov", "--A", "1.35", "--periods", "60", "--transient", "0", "--json"])
    assert ran.status == 0, ran.err
    summary = json.loads(ran.out)
    assert summary["method"] == "tangent" and summary["periods"] == 60
    assert summary["parameters"]["A"] == 1.35
    assert abs(sum(summary["spectrum"]) + 0.5) < 1e-9  # trace identity, as above
    assert summary["lambda_max"] == summary["spectrum"][0]
    # The command is `tangent_lyapunov` at its defaults (Dopri8, 32 steps per period):
    # the same numbers to the last digit. The initial state as the command's grid hands
    # it on, a batch of one (the same program, so no second compile).
    y0 = np.array([[0.5], [0.0]])
    reference = tangent_lyapunov(jaxpend.DampedDrivenPendulum(A=1.35), y0, periods=60, transient=0)
    assert summary["spectrum"] == np.asarray(reference.exponents).reshape(-1).tolist()


# The grid and settings of the two command-line Lyapunov maps below: one compiled sweep
# program serves both commands and their library references. omega = 2/3: A = 1.35 has
# period 1 and A = 1.45 period 2 (the paper's figures 7, 8). The map's default is 8 steps
# per period, at which lambda_1 + lambda_2 = -beta holds only to the tangent flow's
# integration error; at 32 (the `lyapunov` command's default) it holds to 1e-9.
MAP_OMEGA, MAP_A = [2 / 3, 0.7], [1.35, 1.45, 1.5]
MAP_GRID = [
    word
    for n, v in (("omega", MAP_OMEGA), ("A", MAP_A))
    for word in (f"--{n}", ",".join(map(repr, v)))
]
MAP_SETTINGS = dict(periods=300, transient=0, steps_per_period=32)


def _flags(settings: dict) -> list:
    return [f"--{name.replace('_', '-')}={value}" for name, value in settings.items()]


def test_cli_over_a_grid_is_the_lyapunov_map_question(tmp_path, cli):
    # One way in: `lyapunov` over a grid runs the sweep engine's Lyapunov map, with this
    # command's settings, and writes lyapunov-map's npz layout. (Over a grid the other
    # estimators are refused: tests/test_cli_errors.py.)
    out = tmp_path / "l.npz"
    settings = {k: v for k, v in MAP_SETTINGS.items() if k != "steps_per_period"}
    argv = ["lyapunov", *MAP_GRID, "--quiet", *_flags(settings)]
    assert cli([*argv, "--out", out]).status == 0
    reference = jaxpend.lyapunov_map(omega=np.array(MAP_OMEGA), A=np.array(MAP_A), **MAP_SETTINGS)
    with np.load(out) as data:
        assert sorted(data.files) == sorted(reference.arrays())
        np.testing.assert_array_equal(data["omega"], MAP_OMEGA)
        np.testing.assert_array_equal(data["A"], MAP_A)
        np.testing.assert_array_equal(data["spectrum"], reference.data["spectrum"])


def test_cli_map_npz_and_plot(tmp_path, cli):
    out, png = tmp_path / "m.npz", tmp_path / "m.png"
    omega, A, settings = MAP_OMEGA, MAP_A, MAP_SETTINGS
    argv = ["lyapunov-map", *MAP_GRID, "--quiet", *_flags(settings)]
    with drawn_figures() as figures:
        assert cli([*argv, "--out", out, "--plot", png]).status == 0
    data = np.load(out)
    # The library's map with the same settings, axes in flag order (--omega given
    # first): (len omega, len A). Same programs, same chunks: the same bits.
    reference = jaxpend.lyapunov_map(omega=np.array(omega), A=np.array(A), **settings)
    assert sorted(data.files) == sorted(reference.arrays())
    assert data["axis_names"].tolist() == ["omega", "A"]
    for key, value in reference.arrays().items():
        np.testing.assert_array_equal(data[key], value, err_msg=key)
    assert data["lambda_max"].shape == (2, 3)
    # The period from the same pass (last 128 of 300 periods; settled by then).
    np.testing.assert_array_equal(data["period"][0, :2], [1, 2])
    np.testing.assert_allclose(data["lambda_max"] + data["lambda_2"], -0.5, atol=1e-9)
    # The figure is lambda_1 over (A, omega), A across: the cells are the map transposed.
    assert png.read_bytes()[:8] == PNG_SIGNATURE
    ax = figures["m.png"].axes[0]
    (mesh,) = ax.collections
    np.testing.assert_array_equal(np.asarray(mesh.get_array()).reshape(2, 3), data["lambda_max"])
