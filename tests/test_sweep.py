"""The sweep engine: chunk-size and device-count invariance, memory bounds, failure
isolation, progress, checkpoints and a real kill-and-resume.

Every sweep here uses one small configuration (transient 200, samples 64) on A in
[1.40, 1.48], which spans P1, P2 and P4 of the paper's cascade, so the compiled kernel
is shared between tests. On one machine a member's bits depend neither on the chunk
size nor on the device count (every device slice is a multiple of 8 members, see
`_sweep._LANES` and docs/explorer.md), so those comparisons are bit for bit, chaotic
members and period labels included.
"""

import os
import signal
import subprocess
import sys
import time
import types

import jax
import numpy as np
import pytest
from helpers import cli_env

from jaxpend import Period, StroboscopicSamples, SweepKernel, SweepOptions
from jaxpend._core.status import STATUS_NONFINITE, STATUS_OK
from jaxpend._engine.grid import Grid
from jaxpend._engine.questions import run as sweep
from jaxpend._engine.settings import SweepSettings
from jaxpend._engine.sweep import plan_chunk_size, result_bytes, run_sweep
from jaxpend._integration.stepping import DEFAULT_STEPS_PER_PERIOD
from jaxpend.cli import main

SETTINGS = dict(transient=200, samples=64)
A_VALUES = np.linspace(1.40, 1.48, 16)
# The orbit diagram's observables: samples per component, period, winding, cycle point.
ORBITS = (StroboscopicSamples(), Period())


def sweep_orbits(grid, *, desc="orbits", **options):
    """The orbit sweep of the drivers' core, with this file's settings by default."""
    return sweep(grid, SweepOptions(**{**SETTINGS, **options}), ORBITS, desc=desc)


def orbit_kernel(*, transient, samples, steps_per_period=DEFAULT_STEPS_PER_PERIOD):
    """The kernel `bifurcation` builds: a window of `samples` periods, all recorded."""
    return SweepKernel.for_model(
        Grid().model,
        ORBITS,
        SweepSettings(
            transient=transient,
            periods=samples,
            samples=samples,
            steps_per_period=steps_per_period,
        ),
    )


def _assert_bit_identical(a, b, names):
    for name in names:
        np.testing.assert_array_equal(np.asarray(a[name]), np.asarray(b[name]), err_msg=name)


@pytest.fixture(scope="module")
def reference():
    """One chunk of 16: the reference for the invariance tests."""
    return sweep_orbits(Grid({"A": A_VALUES}), chunk_size=16)


def test_reference_resolves_the_cascade(reference):
    # The paper: A = 1.45 period 2, A = 1.47 period 4 (figures 8, 9); P1 below ~1.424.
    assert reference.period[0] == 1 and reference.period[A_VALUES.searchsorted(1.45)] == 2
    assert reference.period[A_VALUES.searchsorted(1.47)] == 4
    assert np.all(reference.status == STATUS_OK)


def test_chunk_size_invariance(reference):
    # Eight other points first, then the reference's 16, in chunks of 16: the first chunk
    # holds the eight and the reference's first half, the second its other half padded
    # from 8 to 16. Each member of the reference has other batch-mates, another place in
    # its chunk and another chunk, yet the same bits for every output, members without a
    # period included (module docstring). Chunks of 16 are the reference's program.
    other = sweep_orbits(Grid({"A": np.r_[np.linspace(1.32, 1.39, 8), A_VALUES]}), chunk_size=16)
    assert sorted(other.data) == sorted(reference.data)
    moved = {name: values[8:] for name, values in other.data.items()}
    _assert_bit_identical(moved, reference.data, reference.data)
    assert np.sum(reference.period == 0) >= 1  # a chaotic member is compared too


def test_device_count_invariance(reference, monkeypatch):
    # The reference is one chunk of 16 on the two devices of every test process
    # (conftest.py): 8 members each. The same 16 points on one device in one chunk of
    # 16: the same bits (module docstring). Three and four devices, and two processes:
    # tests/test_same_bytes.py.
    first = jax.local_devices()[:1]
    monkeypatch.setattr(jax, "local_devices", lambda *args, **kwargs: first)
    one = sweep_orbits(Grid({"A": A_VALUES}), chunk_size=16)
    _assert_bit_identical(one.data, reference.data, reference.data)


def test_result_memory_is_grid_times_samples():
    base = orbit_kernel(**SETTINGS)
    per_member = result_bytes(1, base.outputs())
    # theta and v: 2 x samples float64, plus period, winding, status (int32), rotating
    # (bool) and the cycle point (2 float64): independent of the transient and the steps.
    assert per_member == 2 * 64 * 8 + 3 * 4 + 1 + 2 * 8
    longer = orbit_kernel(transient=5000, samples=64, steps_per_period=256)
    assert result_bytes(1, longer.outputs()) == per_member
    doubled = orbit_kernel(transient=200, samples=128)
    assert result_bytes(1, doubled.outputs()) - per_member == 2 * 64 * 8
    assert result_bytes(1000, base.outputs()) == 1000 * per_member


def test_chunk_size_rounds_to_devices_and_memory():
    outputs = orbit_kernel(**SETTINGS).outputs()
    devices = [types.SimpleNamespace(platform="cpu")] * 3  # three host devices
    # Multiples of 8 members per device, and never more than the grid needs.
    assert plan_chunk_size(100, outputs, chunk_size=30, devices=devices) == 48
    assert plan_chunk_size(5, outputs, chunk_size=30, devices=devices) == 24
    assert plan_chunk_size(10**6, outputs, chunk_size=None, devices=devices) % 24 == 0
    with pytest.raises(ValueError, match="chunk_size must be an integer >= 1, got 0"):
        plan_chunk_size(100, outputs, chunk_size=0)


def test_oversize_result_is_refused_before_any_work():
    grid = Grid({"A": np.linspace(0, 1, 10_000_000)})
    kernel = orbit_kernel(transient=0, samples=100_000)
    start = time.perf_counter()
    with pytest.raises(ValueError, match=r"would need 14\.\d TiB .* but only .* available"):
        run_sweep(grid, kernel, outputs=kernel.outputs())
    assert time.perf_counter() - start < 5  # refused up front: nothing was compiled


def test_failing_member_leaves_the_batch_untouched(reference):
    # A = 1e300 overflows to inf in the first step: that member must get NaN and a status
    # code, and every other member must be bit-identical to the clean batch.
    values = A_VALUES.copy()
    values[5] = 1e300
    bad = sweep_orbits(Grid({"A": values}), chunk_size=16)
    assert bad.status[5] == STATUS_NONFINITE and np.all(np.isnan(bad.theta[5]))
    assert bad.period[5] == 0
    others = np.arange(16) != 5
    assert np.all(bad.status[others] == STATUS_OK)
    np.testing.assert_array_equal(bad.theta[others], reference.theta[others])
    np.testing.assert_array_equal(bad.period[others], reference.period[others])


def test_progress_lines_without_a_tty(capsys):
    sweep_orbits(Grid({"A": A_VALUES}), chunk_size=16, quiet=False, desc="probe")
    assert "probe: 16/16 points (100%)" in capsys.readouterr().err
    sweep_orbits(Grid({"A": A_VALUES}), chunk_size=16, quiet=True, desc="probe")
    assert capsys.readouterr().err == ""


def test_checkpoint_refuses_overwrite_and_other_parameters(reference, tmp_path):
    directory = str(tmp_path / "ckpt")
    first = sweep_orbits(Grid({"A": A_VALUES}), chunk_size=16, checkpoint=directory)
    np.testing.assert_array_equal(first.theta, reference.theta)
    assert sorted(os.listdir(directory)) == ["chunk-000000.npz", "lock", "manifest.json"]
    with pytest.raises(ValueError, match="holds an unfinished sweep; pass resume=True"):
        sweep_orbits(Grid({"A": A_VALUES}), chunk_size=16, checkpoint=directory)
    with pytest.raises(ValueError, match=r"different parameters \(differing: kernel\)"):
        sweep_orbits(
            Grid({"A": A_VALUES}),
            chunk_size=16,
            checkpoint=directory,
            resume=True,
            transient=201,
            samples=64,
        )
    with pytest.raises(ValueError, match=r"different parameters \(differing: grid\)"):
        sweep_orbits(
            Grid({"A": A_VALUES + 1e-3}),
            chunk_size=16,
            checkpoint=directory,
            resume=True,
        )
    # Resuming a finished checkpoint computes nothing and returns the same bits.
    again = sweep_orbits(Grid({"A": A_VALUES}), checkpoint=directory, resume=True)
    np.testing.assert_array_equal(again.theta, reference.theta)


def test_killed_sweep_resumes_bit_for_bit(tmp_path, capsys):
    """kill -9 a CLI sweep mid-way, resume it, compare with an uninterrupted run."""
    # 192 points in chunks of 16 (8 members on each of two devices): 12 chunks of ~0.1 s
    # each after the compile, so the kill lands mid-sweep.
    flags = [
        "--A",
        "1.40:1.48:192",
        "--transient",
        "200",
        "--samples",
        "64",
        "--chunk-size",
        "16",
        "--quiet",
    ]
    killed = tmp_path / "killed.npz"
    partial = str(killed) + ".partial"
    process = subprocess.Popen(
        [sys.executable, "-m", "jaxpend", "bifurcation", *flags, "--out", str(killed)],
        env=cli_env(),  # this process's two devices: it resumes the same chunks
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and process.poll() is None:
            if (
                os.path.isdir(partial)
                and sum(name.startswith("chunk-") for name in os.listdir(partial)) >= 3
            ):
                break
            time.sleep(0.005)
        assert process.poll() is None, "the sweep finished before it could be killed"
        process.send_signal(signal.SIGKILL)
        process.wait(timeout=30)
    finally:
        if process.poll() is None:
            process.kill()
            process.wait()
    chunks = sorted(n for n in os.listdir(partial) if n.startswith("chunk-"))
    assert 3 <= len(chunks) < 12 and not killed.exists()
    for name in chunks:  # every chunk on disk is complete
        with np.load(os.path.join(partial, name)) as data:
            assert data["theta"].shape == (16, 64)

    # Without --resume the unfinished sweep is refused; with other parameters too.
    assert main(["bifurcation", *flags, "--out", str(killed)]) == 2
    assert "--resume" in capsys.readouterr().err
    assert (
        main(["bifurcation", *flags[:-1], "--transient", "201", "--resume", "--out", str(killed)])
        == 2
    )
    assert "different parameters" in capsys.readouterr().err

    assert main(["bifurcation", *flags, "--resume", "--out", str(killed)]) == 0
    assert not os.path.exists(partial)  # removed once the output is written
    whole = tmp_path / "whole.npz"
    assert main(["bifurcation", *flags, "--out", str(whole)]) == 0
    with np.load(killed) as a, np.load(whole) as b:
        assert sorted(a.files) == sorted(b.files)
        for key in a.files:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_fixed_parameters_are_shared_by_the_batch_and_change_no_bit(monkeypatch):
    """`Grid.model_and_state` gives an axis parameter per point and a fixed one once
    (0-d), so the drive term of a fixed drive is computed once per stage; the
    arithmetic per member is the same, so the sweep's bits are those of a model with
    every parameter given per point."""
    import jaxpend

    grid = Grid({"A": np.linspace(1.3, 1.5, 6)}, {"omega": 0.7})
    model, y0 = grid.model_and_state()
    assert np.ndim(model.A) == 1 and np.ndim(model.omega) == 0 and np.ndim(model.beta) == 0
    assert y0.shape == (2, 6)

    def per_point(self, start=0, stop=None):
        fields = {name: self.flat_values(name, start, stop) for name in self.parameters}
        y0 = np.stack([self.flat_values(name, start, stop) for name in self.state])
        return type(self.model)(**fields), y0

    # (The settings of test_engine.py's sweeps: the shared model's program is theirs.)
    settings = dict(A=np.linspace(1.40, 1.48, 6), transient=20, samples=16, lyapunov=True)
    shared = jaxpend.bifurcation(**settings)
    monkeypatch.setattr(Grid, "model_and_state", per_point)
    assert np.ndim(Grid({"A": np.ones(2)}).model_and_state()[0].omega) == 1
    each = jaxpend.bifurcation(**settings)
    assert shared.data.keys() == each.data.keys() and "lambda_max" in shared.data
    for name in shared.data:
        assert np.array_equal(shared.data[name], each.data[name], equal_nan=True), name
