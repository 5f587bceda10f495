"""`jaxpend simulate` end to end, and the CLI's conventions for bad input."""

import os
import subprocess
import sys

import numpy as np
import pytest
from helpers import dop853, pendulum_rhs

from jaxpend.cli import main


def test_simulate_writes_the_grid(tmp_path):
    out = tmp_path / "traj.npz"
    assert (
        main(
            [
                "simulate",
                "--A",
                "1.2,1.3",
                "--omega",
                "0.6:0.7:3",
                "--t1",
                "20",
                "--n-save",
                "41",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    data = np.load(out)
    assert data["ys"].shape == (2, 3, 41, 2) and data["ts"].shape == (41,)
    np.testing.assert_array_equal(data["A"], [1.2, 1.3])
    np.testing.assert_allclose(data["omega"], [0.6, 0.65, 0.7])
    assert str(data["precision"]) == "float64"
    reference = dop853(pendulum_rhs(A=1.3, omega=0.65), (0.5, 0.0), data["ts"])
    # Per-member omega takes the vmapped path with adaptive-free constant steps per member.
    np.testing.assert_allclose(data["ys"][1, 1], reference, atol=1e-8)


def _cli(*args):
    return subprocess.run(
        [sys.executable, "-m", "jaxpend", *args],
        capture_output=True,
        text=True,
        env={**os.environ, "JAX_PLATFORMS": "cpu"},
        timeout=120,
    )


@pytest.mark.parametrize(
    "args,needle",
    [
        (["--A", "1:2:0"], "--A"),
        (["--omega", "abc"], "--omega"),
        (["--L", "-2"], "L"),
        (["--g", "0"], "g"),
        (["--beta", "nan"], "--beta"),
        (["--n-save", "1"], "--n-save"),
        (["--precision", "float16"], "--precision"),
        (["--t1", "-5"], "--t1"),
        (["--out", "/proc/version/x.npz"], "--out"),
    ],
)
def test_bad_input_is_one_line_and_exit_status_two(args, needle):
    result = _cli("simulate", *args)
    assert result.returncode == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], result.stderr
    assert "Traceback" not in result.stderr
