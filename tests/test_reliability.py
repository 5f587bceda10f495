"""Long runs in constant memory, absurd runs refused up front, every failure one line.

- Memory: the compiled program of a Lyapunov estimate (tangent space, the sweep pass,
  two trajectories) needs the same temporary memory at 10^3 and 10^5 drive periods,
  read from XLA's own `memory_analysis()` of the compiled program (deterministic, and
  exact: the loop carries fixed-size buffers, so equality is the claim). A guard shows
  the measure does see a buffer that grows with the periods (`history=True`).
- Time: `jaxpend._core.run_time` refuses what no hardware could finish in a year, and its
  bound is below what a real run takes here (it must never refuse feasible work).
- Failures: every kind of exception leaving a command becomes one line and the
  documented exit status; JAXPEND_DEBUG=1 shows the traceback. (Bad input, absurd runs
  among it, is tests/test_cli_errors.py's.)
"""

import errno
import time

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxpend._core.errors import (
    CheckpointBusyError,
    CheckpointError,
    ComputationMemoryError,
    ConvergenceError,
    DistributedError,
    InputError,
    TooLargeError,
)
from jaxpend._core.run_time import TIME_LIMIT_SECONDS, check_run_time, minimum_seconds
from jaxpend.models import DampedDrivenPendulum, cast_model


def _member():
    model = cast_model(DampedDrivenPendulum(A=jnp.asarray([1.5])), jnp.float64)
    return model, jnp.asarray([[0.5], [0.0]])


def _cheap_solver():
    # What is measured is the loop over the periods, the same for every explicit tableau
    # (`stepping.advance_one_period` writes Dopri8's stages out just as Heun's); Heun's
    # two stages compile in a fraction of Dopri8's thirteen. The default solver's own
    # results are checked in tests/test_lyapunov.py.
    import diffrax

    return diffrax.Heun()


# No transient (a state-only loop of its own before the periods' loop): what grows or
# not with the periods is the periods' loop, and the program compiles faster without it.
TRANSIENT = 0


def _temp_bytes(function, *args) -> int:
    return jax.jit(function).lower(*args).compile().memory_analysis().temp_size_in_bytes


@pytest.mark.parametrize("history", [False, True])
def test_tangent_lyapunov_memory_does_not_grow_with_the_periods(history):
    from jaxpend._analysis.tangent_lyapunov import _tangent_lyapunov

    model, y0 = _member()
    solver = _cheap_solver()

    def temp(periods):
        return _temp_bytes(
            lambda m, y: _tangent_lyapunov(m, y, 2, TRANSIENT, periods, 1, 0, history, solver, 32),
            model,
            y0,
        )

    small, large = temp(10**3), temp(10**5)
    if history:  # guard: the measure sees a buffer of periods x k floats
        assert large - small >= (10**5 - 10**3) * 2 * 8
    else:
        assert large == small


def test_two_trajectory_memory_does_not_grow_with_the_periods():
    from jaxpend._analysis.two_trajectory import _two_trajectory

    model, y0 = _member()
    d0 = jnp.asarray(1e-9)
    solver = _cheap_solver()

    def temp(periods):
        return _temp_bytes(
            lambda m, y: _two_trajectory(
                m, y, periods, TRANSIENT, d0, d0 * 1e-3, d0 * 1e3, False, True, solver, 32
            ),
            model,
            y0,
        )

    # Before the fix a scan over jnp.arange(periods) held 8 B per period.
    assert temp(10**5) == temp(10**3)


def test_two_trajectory_estimate_is_the_same_with_and_without_history():
    # The history branch keeps the series; the other must compute the same numbers.
    from jaxpend._analysis.two_trajectory import two_trajectory_lyapunov

    # Heun (`_cheap_solver`): the claim is the two branches' bookkeeping, the same for
    # every tableau; Dopri8's pair is checked against the tangent estimate in
    # tests/test_lyapunov.py (test_tangent_and_pair_agree_on_regular_and_chaotic_points).
    model = DampedDrivenPendulum(A=jnp.asarray([1.2, 1.5, 1e300]))
    settings = dict(periods=60, transient=5, solver=_cheap_solver())
    plain = two_trajectory_lyapunov(model, **settings)
    kept = two_trajectory_lyapunov(model, **settings, history=True)
    np.testing.assert_array_equal(plain.lambda_max, kept.lambda_max)
    np.testing.assert_array_equal(plain.rescalings, kept.rescalings)
    np.testing.assert_array_equal(plain.status, [0, 0, 1])
    # The last running estimate is the final one (same formula, same operands).
    np.testing.assert_array_equal(kept.history[:2, -1], plain.lambda_max[:2])


def test_run_time_bound_refuses_years_and_is_below_a_real_run():
    # 10^14 periods at 32 steps: 3.2e15 sequential steps, over 5 years at 50 ns.
    with pytest.raises(ValueError, match=r"at least 15\.2 years .*force"):
        check_run_time(members=1, periods=10**14, steps_per_period=32, companions=2)
    assert check_run_time(members=1, periods=10**14, steps_per_period=32, force=True) > (
        TIME_LIMIT_SECONDS
    )
    # A lower bound: what this machine takes for a real run is above it (by ~20x for
    # one trajectory here), so a refused run could not have finished in a year anywhere.
    # The run is the spectrum of `jaxpend paper` and docs/tutorial.ipynb (the defaults,
    # with the running estimate; tests/test_paper.py and test_tutorial.py run it): one
    # compiled program for all three in a session. Its bound is the command line's for it
    # (`jaxpend lyapunov`: the transient's periods counted with the tangents').
    from jaxpend._analysis.tangent_lyapunov import tangent_lyapunov

    model = DampedDrivenPendulum(A=1.5)
    run = dict(periods=2000, transient=200, history=True)
    tangent_lyapunov(model, **run).exponents.block_until_ready()  # compile
    start = time.perf_counter()
    tangent_lyapunov(model, **run).exponents.block_until_ready()
    taken = time.perf_counter() - start
    periods = run["transient"] + run["periods"]
    assert minimum_seconds(members=1, periods=periods, steps_per_period=32, companions=2) < taken


def test_failed_member_of_a_scalar_grid_is_named(tmp_path, cli):
    ran = cli(
        [
            "simulate",
            "--A",
            "1e308",
            "--t1",
            "10",
            "--n-save",
            "3",
            "--out",
            str(tmp_path / "s.npz"),
        ]
    )
    assert ran.status == 0
    assert "1 of 1 members failed (non-finite); first: the only point" in ran.err, ran.err
    assert "[]" not in ran.err


_JAX_ERROR = jax.errors.JaxRuntimeError


# Every kind in the CLI's one table (`cli/_failures.py`), by the exception's type alone:
# an internal `ValueError` (a LinAlgError, a shape mismatch) is a bug, never bad input.
@pytest.mark.parametrize(
    "error, status, words",
    [
        (InputError("--A must be > 0, got -1"), 2, ["error: --A must be > 0"]),
        (ValueError("array must not contain infs or NaNs"), 70, ["internal error: ValueError"]),
        (np.linalg.LinAlgError("Singular matrix"), 70, ["internal error: LinAlgError"]),
        (TooLargeError("the result would need 7 TiB"), 2, ["error: the result would need"]),
        (
            _JAX_ERROR("RESOURCE_EXHAUSTED: Out of memory allocating 800000021400 bytes.\nmore"),
            1,
            ["out of memory on the device", "800000021400", "--chunk-size"],
        ),
        (MemoryError("Unable to allocate 7 TiB"), 1, ["out of host memory", "7 TiB"]),
        (ComputationMemoryError("device 0"), 1, ["out of memory (device 0)", "--chunk-size"]),
        (
            OSError(errno.ENOSPC, "No space left on device", "/x/out.npz"),
            1,
            ["no space left", "/x/out.npz"],
        ),
        (
            PermissionError(errno.EACCES, "Permission denied", "/x"),
            1,
            ["permission denied", "'/x'"],
        ),
        (OSError(errno.EROFS, "Read-only file system", "/x"), 1, ["read-only file system"]),
        (
            DistributedError("a process of the distributed run failed or stopped answering"),
            1,
            ["a process of the distributed run failed"],
        ),
        (_JAX_ERROR("INTERNAL: something in XLA"), 1, ["the computation failed", "INTERNAL"]),
        (ConvergenceError("Newton's method did not converge"), 1, ["did not converge"]),
        (CheckpointError("checkpoint manifest 'x' is damaged"), 1, ["is damaged"]),
        (CheckpointBusyError("checkpoint 'x' is in use by process 7"), 1, ["in use by process"]),
        (RuntimeError("boom"), 70, ["internal error: RuntimeError: boom", "JAXPEND_DEBUG=1"]),
        (KeyboardInterrupt(), 130, ["interrupted"]),
    ],
    ids=lambda v: type(v).__name__ if isinstance(v, BaseException) else None,
)
@pytest.mark.parametrize("debug", [False, True])
def test_every_failure_is_one_line_and_its_exit_status(
    error, status, words, debug, monkeypatch, cli
):
    import jaxpend.cli._simulate as simulate

    def fail(args):
        raise error

    monkeypatch.setattr(simulate, "run", fail)
    if debug:
        monkeypatch.setenv("JAXPEND_DEBUG", "1")
    else:
        monkeypatch.delenv("JAXPEND_DEBUG", raising=False)
    ran = cli(["simulate"])
    assert ran.status == status
    err = ran.err
    last = ran.lines[-1]
    assert last.startswith("jaxpend simulate: ")
    for word in words:
        assert word in last, last
    if debug:
        assert "Traceback" in err and "in fail" in err
    else:
        assert "Traceback" not in err and "\n" not in err.strip(), err
