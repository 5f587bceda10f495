"""Issue 6 through the public API and the command line: every exported function refuses
bad input with a ValueError naming the argument; oversize work is refused before any
work; one diverging member of a CLI batch is reported and spoils nothing; the same
command twice writes the same bytes.
"""

import math
import re

import jax.numpy as jnp
import numpy as np
import pytest
from helpers import SHORT_SWEEP_FLAGS, run_cli_process

import jaxpend as jp
from jaxpend._core.status import STATUS_NONFINITE, STATUS_OK
from jaxpend._engine.settings import SweepSettings
from jaxpend.cli import main

NAN, INF = math.nan, math.inf
A3 = np.linspace(1.3, 1.4, 3)
TH = np.linspace(-1.0, 1.0, 2)


def _pendulum(**kwargs):
    return jp.DampedDrivenPendulum(**kwargs)


def _grid():
    return jp.Grid({"A": A3})


def _kernel(observables=(jp.StroboscopicSamples(), jp.Period()), samples=16):

    return jp.SweepKernel.for_model(
        _pendulum(),
        observables,
        SweepSettings(
            transient=0,
            periods=16,
            samples=samples,
            steps_per_period=32,
        ),
    )


# (call, the argument the message must name). Each call fails in its own argument checks,
# before anything is traced or compiled.
API_CASES = {
    "DampedDrivenPendulum L=0": (lambda: _pendulum(L=0.0), "L"),
    "DampedDrivenPendulum g<0 in array": (lambda: _pendulum(g=jnp.array([1.0, -1.0])), "g"),
    "DampedDrivenPendulum omega=inf": (lambda: _pendulum(omega=INF), "omega"),
    "DampedDrivenPendulum A=nan": (lambda: _pendulum(A=NAN), "A"),
    "DampedDrivenPendulum beta=nan": (lambda: _pendulum(beta=NAN), "beta"),
    "SpringOscillator k=0": (lambda: jp.SpringOscillator(k=0.0), "k"),
    "SpringOscillator m<0": (lambda: jp.SpringOscillator(m=-1.0), "m"),
    "SpringOscillator k=nan": (lambda: jp.SpringOscillator(k=NAN), "k"),
    "Grid unknown name": (lambda: jp.Grid({"zeta": A3}), "zeta"),
    "Grid empty axis": (lambda: jp.Grid({"A": np.array([])}), "A"),
    "Grid L=0 in axis": (lambda: jp.Grid({"L": np.array([1.0, 0.0])}), "L"),
    "Grid fixed nan": (lambda: jp.Grid({}, {"A": NAN}), "A"),
    "simulate n_save=1": (lambda: jp.simulate(_pendulum(), n_save=1), "n_save"),
    "simulate n_save=2.5": (lambda: jp.simulate(_pendulum(), n_save=2.5), "n_save"),
    "simulate t1=nan": (lambda: jp.simulate(_pendulum(), t1=NAN), "t1"),
    "simulate t1<t0": (lambda: jp.simulate(_pendulum(), (0.5, 0.0), 5.0, 1.0), "t0"),
    "simulate y0 nan": (lambda: jp.simulate(_pendulum(), (NAN, 0.0)), "y0"),
    "simulate y0 inf in batch": (
        lambda: jp.simulate(_pendulum(), (np.array([0.1, INF]), 0.0)),
        "y0",
    ),
    "simulate ts outside": (lambda: jp.simulate(_pendulum(), t1=1.0, ts=[2.0]), "ts"),
    "simulate max_steps=0": (lambda: jp.simulate(_pendulum(), max_steps=0), "max_steps"),
    "simulate t1=1e300": (lambda: jp.simulate(_pendulum(), t1=1e300), "t1"),
    "simulate dt0=0": (lambda: jp.simulate(_pendulum(), dt0=0.0), "dt0"),
    "simulate steps_per_period=0": (
        lambda: jp.simulate(_pendulum(), steps_per_period=0),
        "steps_per_period",
    ),
    "simulate precision": (lambda: jp.simulate(_pendulum(), precision="float16"), "precision"),
    "stroboscope samples=0": (lambda: jp.stroboscope(_pendulum(), samples=0), "samples"),
    "stroboscope transient=-1": (lambda: jp.stroboscope(_pendulum(), transient=-1), "transient"),
    "stroboscope y0 inf": (lambda: jp.stroboscope(_pendulum(), (INF, 0.0)), "y0"),
    "stroboscope precision": (lambda: jp.stroboscope(_pendulum(), precision="x"), "precision"),
    "detect_period tol=nan": (
        lambda: jp.detect_period(np.zeros(8), np.zeros(8), tol=NAN, max_period=2),
        "tol",
    ),
    "detect_period tol<0": (
        lambda: jp.detect_period(np.zeros(8), np.zeros(8), tol=-1.0, max_period=2),
        "tol",
    ),
    "detect_period shapes": (
        lambda: jp.detect_period(np.zeros(8), np.zeros(7), max_period=2),
        "theta and v",
    ),
    "detect_period max_period": (
        lambda: jp.detect_period(np.zeros(8), np.zeros(8), max_period=8),
        "max_period",
    ),
    "rotation_number shapes": (
        lambda: jp.rotation_number(np.zeros((3, 7), np.int32), np.zeros(4, np.int32)),
        "turns",
    ),
    "bifurcation nothing swept": (lambda: jp.bifurcation(A=1.0), "swept"),
    "bifurcation transient=-1": (lambda: jp.bifurcation(A=A3, transient=-1), "transient"),
    "bifurcation samples=1": (lambda: jp.bifurcation(A=A3, samples=1), "samples"),
    "bifurcation chunk_size=0": (lambda: jp.bifurcation(A=A3, chunk_size=0), "chunk_size"),
    "bifurcation precision": (lambda: jp.bifurcation(A=A3, precision="f"), "precision"),
    "bifurcation omega=0": (lambda: jp.bifurcation(A=A3, omega=0.0), "omega"),
    "bifurcation tol=nan": (lambda: jp.bifurcation(A=A3, tol=NAN), "tol"),
    "bifurcation unknown": (lambda: jp.bifurcation(A=A3, zeta=1.0), "zeta"),
    "period_map one axis": (lambda: jp.period_map(A=A3), "two swept"),
    "period_map samples=0": (lambda: jp.period_map(A=A3, omega=A3 / 2, samples=0), "samples"),
    "basins match_tol=nan": (lambda: jp.basins(theta0=TH, v0=TH, match_tol=NAN), "match_tol"),
    "basins transient=-2": (lambda: jp.basins(theta0=TH, v0=TH, transient=-2), "transient"),
    "basins wrong axes": (lambda: jp.basins(A=A3, v0=TH), "theta0"),
    "Period tol=0": (lambda: jp.Period(tol=0.0), "tol"),
    "Period max_period=0": (lambda: jp.Period(max_period=0), "max_period"),
    "Lyapunov k=0": (lambda: jp.Lyapunov(k=0), "k"),
    "Lyapunov renormalize_every=0": (
        lambda: jp.Lyapunov(renormalize_every=0),
        "renormalize_every",
    ),
    "SweepKernel samples=1": (lambda: _kernel(samples=1), "samples"),
    "SweepKernel no observables": (lambda: _kernel(observables=()), "observables"),
    "SweepKernel k > n": (lambda: _kernel(observables=(jp.Lyapunov(k=3),)), "k"),
    "SweepKernel renormalize_every": (
        lambda: _kernel(observables=(jp.Lyapunov(renormalize_every=3),)),
        "renormalize_every",
    ),
    "SweepOptions memory_fraction": (
        lambda: jp.SweepOptions(memory_fraction=0.0),
        "memory_fraction",
    ),
    "SweepOptions periods < samples": (lambda: jp.SweepOptions(periods=10), "periods"),
    "bifurcation memory_fraction": (
        lambda: jp.bifurcation(A=A3, memory_fraction=0.0),
        "memory_fraction",
    ),
    "bifurcation other model's name": (
        lambda: jp.bifurcation(jp.Duffing(), gamma=A3, theta0=1.0),
        "theta0",
    ),
    "lyapunov_map periods=0": (lambda: jp.lyapunov_map(A=A3, periods=0), "periods"),
    "run_sweep not a grid": (
        lambda: jp.run_sweep("A=1:2:3", _kernel(), outputs=_kernel().outputs()),
        "grid",
    ),
    "run_sweep chunk_size=0": (
        lambda: jp.run_sweep(_grid(), _kernel(), outputs=_kernel().outputs(), chunk_size=0),
        "chunk_size",
    ),
    "run_sweep no outputs": (
        lambda: jp.run_sweep(_grid(), _kernel(), outputs={}),
        "outputs",
    ),
    "tangent_lyapunov periods=0": (lambda: jp.tangent_lyapunov(_pendulum(), periods=0), "periods"),
    "tangent_lyapunov transient=-1": (
        lambda: jp.tangent_lyapunov(_pendulum(), transient=-1),
        "transient",
    ),
    "tangent_lyapunov precision": (
        lambda: jp.tangent_lyapunov(_pendulum(), precision="f"),
        "precision",
    ),
    "tangent_lyapunov y0 nan": (lambda: jp.tangent_lyapunov(_pendulum(), (NAN, 0.0)), "y0"),
    "two_trajectory d0=nan": (lambda: jp.two_trajectory_lyapunov(_pendulum(), d0=NAN), "d0"),
    "two_trajectory periods=0": (
        lambda: jp.two_trajectory_lyapunov(_pendulum(), periods=0),
        "periods",
    ),
    "two_trajectory transient=-1": (
        lambda: jp.two_trajectory_lyapunov(_pendulum(), transient=-1),
        "transient",
    ),
    "paper_lyapunov t1=inf": (lambda: jp.paper_lyapunov(_pendulum(), t1=INF), "t1"),
    "paper_lyapunov eps=0": (lambda: jp.paper_lyapunov(_pendulum(), eps=0.0), "eps"),
    "paper_lyapunov n_save=1": (lambda: jp.paper_lyapunov(_pendulum(), n_save=1), "n_save"),
    "paper_lyapunov precision": (
        lambda: jp.paper_lyapunov(_pendulum(), precision="f"),
        "precision",
    ),
}


@pytest.mark.parametrize("name", list(API_CASES))
def test_public_function_refuses_bad_input_naming_the_argument(name):
    # jaxpend's own type of bad input (still a ValueError for callers that catch that).
    call, argument = API_CASES[name]
    with pytest.raises(jp.InputError, match=re.escape(argument)):
        call()


@pytest.mark.parametrize(
    "call,needle",
    [
        # 10^6 members x 10^6 saved times x (theta, v) x 8 B, held twice: 29.1 TiB.
        (
            lambda: jp.simulate(_pendulum(A=jnp.zeros(10**6)), n_save=10**6),
            r"would need 29\.1 TiB \(1000000 members x 1000000 saved times",
        ),
        # 10^6 members x 10^7 samples x (8 + 8 + 4) B: 181.9 TiB.
        (
            lambda: jp.stroboscope(_pendulum(A=jnp.zeros(10**6)), samples=10**7),
            r"would need 181\.9 TiB \(1000000 members x 10000000 samples",
        ),
    ],
)
def test_oversize_api_calls_are_refused_with_the_numbers(call, needle):
    with pytest.raises(ValueError, match=needle + r".* of memory is available"):
        call()


# One configuration for every CLI run below (the suite's short sweep), so that they
# share one compiled kernel.
BIFURCATION = ["bifurcation", *SHORT_SWEEP_FLAGS, "--quiet"]


def _arrays(path):
    with np.load(path) as data:
        return {key: data[key] for key in data.files}


def test_bifurcation_reports_a_diverging_member_and_spoils_nothing(tmp_path, capsys):
    clean, bad = tmp_path / "clean.npz", tmp_path / "bad.npz"
    assert main([*BIFURCATION, "--A", "1.40,1.45", "--out", str(clean)]) == 0
    capsys.readouterr()
    # A = 1e300 overflows to inf in the first step (the drive term is 1e300 rad/s^2).
    assert main([*BIFURCATION, "--A", "1.40,1e300,1.45", "--out", str(bad)]) == 0
    err = capsys.readouterr().err
    assert "1 of 3 members failed (non-finite); first: [1] A=1e+300" in err, err
    a, b = _arrays(clean), _arrays(bad)
    assert b["status"].tolist() == [STATUS_OK, STATUS_NONFINITE, STATUS_OK]
    assert np.isnan(b["theta"][1]).all() and np.isnan(b["v"][1]).all() and b["period"][1] == 0
    for key in ("theta", "v", "period", "winding", "rotating", "status", "theta_c", "v_c"):
        # Members are independent: the others are bit-identical to the run without it.
        np.testing.assert_array_equal(b[key][[0, 2]], a[key], err_msg=key)


def test_simulate_reports_a_diverging_member_and_spoils_nothing(tmp_path, capsys):
    flags = ["simulate", "--t1", "20", "--n-save", "41"]
    clean, bad = tmp_path / "clean.npz", tmp_path / "bad.npz"
    # The clean run has a healthy member in the bad one's place: the same batch shape,
    # so both runs share one compiled solve (a run with the member left out gives the
    # same bits too, measured, but costs a second compile of ~7 s).
    assert main([*flags, "--g", "10,10,9.5", "--out", str(clean)]) == 0
    capsys.readouterr()
    # g = 1e300: g/L sin(theta) overflows within the first steps.
    assert main([*flags, "--g", "10,1e300,9.5", "--out", str(bad)]) == 0
    err = capsys.readouterr().err
    assert "1 of 3 members failed (non-finite); first: [1] g=1e+300" in err, err
    a, b = _arrays(clean), _arrays(bad)
    assert a["status"].tolist() == [STATUS_OK] * 3
    assert b["status"].tolist() == [STATUS_OK, STATUS_NONFINITE, STATUS_OK]
    assert np.isnan(b["ys"][1]).all()
    np.testing.assert_array_equal(b["ys"][[0, 2]], a["ys"][[0, 2]])


def test_same_command_twice_writes_identical_bytes(tmp_path):
    """The bifurcation run in this process and the same command in a fresh process (its
    own trace and compile, no persistent cache) write byte-identical npz files."""
    here, there = tmp_path / "here.npz", tmp_path / "there.npz"
    flags = [*BIFURCATION, "--A", "1.40,1.45"]
    assert main([*flags, "--out", str(here)]) == 0
    # The devices of this process (two, conftest.py): the same machine configuration.
    result = run_cli_process([*flags, "--out", there], cache=False, timeout=120)
    assert result.returncode == 0, result.stderr
    assert here.read_bytes() == there.read_bytes()
