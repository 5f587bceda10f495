"""Shared references and runners for the tests: scipy's DOP853 at tight tolerance, the
command line in process and as a subprocess, and the figures a command draws."""

import contextlib
import dataclasses
import io
import os
import re
import subprocess
import sys

import numpy as np
from scipy.integrate import solve_ivp

PAPER = {"g": 10.0, "L": 10.0, "beta": 0.5, "A": 1.0, "omega": 2.0 / 3.0}

# One short pendulum sweep for the tests whose claim is not the dynamics (files, locks,
# failures, the command line, the explorer): a sweep over A of at most 16 members (one
# chunk, padded to 16 on the session's two devices) with these settings and the same
# observables is one compiled program, so only its first use in a session compiles it.
# Most of the suite's time is compiling (tests/conftest.py).
SHORT_SWEEP = {"transient": 20, "samples": 16}
SHORT_SWEEP_FLAGS = [word for k, v in SHORT_SWEEP.items() for word in (f"--{k}", str(v))]

# The same for `simulate`: three members saved DENSE_SAVES times (between steps) is one
# compiled program per solver, precision and step-size control, whatever t1 (traced)
# and the members' values (test_runge_kutta, test_solve, test_unrolled_step).
DENSE_SAVES = 23


def pendulum_rhs(g=10.0, L=10.0, beta=0.5, A=1.0, omega=2.0 / 3.0):
    def rhs(t, y):
        return [y[1], -(g / L) * np.sin(y[0]) - beta * y[1] + A * np.sin(omega * t)]

    return rhs


# The built-in models' equations written again, independently of jaxpend (numpy, no
# shared code), for the DOP853 references. Each is the equation of the model's docstring.


def duffing_rhs(delta=0.3, alpha=-1.0, beta=1.0, gamma=0.5, omega=1.2):
    """x'' + delta x' + alpha x + beta x^3 = gamma cos(omega t)."""

    def rhs(t, y):
        x, v = y
        return [v, -delta * v - alpha * x - beta * x**3 + gamma * np.cos(omega * t)]

    return rhs


def van_der_pol_rhs(mu=1.0, A=0.5, omega=1.1):
    """x'' - mu (1 - x^2) x' + x = A sin(omega t)."""

    def rhs(t, y):
        x, v = y
        return [v, mu * (1.0 - x**2) * v - x + A * np.sin(omega * t)]

    return rhs


def parametric_rhs(g=9.81, L=0.2, beta=0.1, a=0.01, omega=200.0 * np.pi):
    """theta'' + beta theta' + (g - a omega^2 cos(omega t)) / L sin(theta) = 0."""

    def rhs(t, y):
        theta, v = y
        return [v, -beta * v - (g - a * omega**2 * np.cos(omega * t)) / L * np.sin(theta)]

    return rhs


def dop853(rhs, y0, t_eval, rtol=1e-12, atol=1e-12):
    """scipy DOP853 reference at the given times, shape (len(t_eval), 2)."""
    t_eval = np.asarray(t_eval, dtype=float)
    sol = solve_ivp(
        rhs,
        (0.0, float(t_eval[-1])),
        list(y0),
        method="DOP853",
        rtol=rtol,
        atol=atol,
        t_eval=t_eval,
    )
    assert sol.success, sol.message
    return sol.y.T


# ----------------------------------------------------------------------------- the CLI


@dataclasses.dataclass(frozen=True)
class Ran:
    """What a command line did: its exit status and what it printed."""

    status: int
    out: str
    err: str

    @property
    def lines(self) -> list[str]:
        """stderr's lines (the one-line report of a failure is `lines == [message]`)."""
        return self.err.strip().splitlines()


def run_cli(argv) -> Ran:
    """`jaxpend ARGV` run in this process by `jaxpend.cli.main`, its output captured.
    argparse's own usage errors (SystemExit) count as the exit status they carry."""
    from jaxpend.cli import main

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            status = main([str(word) for word in argv])
        except SystemExit as exit_:
            status = exit_.code
    return Ran(status, out.getvalue(), err.getvalue())


def cli_env(*, devices=None, cache=True, **extra) -> dict:
    """The environment of a subprocess: this session's (two host devices, see
    conftest.py) with its compilation cache, for the command line (`JAXPEND_CACHE_DIR`)
    and for any other JAX program (JAX's own variables); `cache=False`: none, as a run
    with the cache turned off; or a path: that cache. `devices`: that many host devices
    instead of two."""
    env = dict(os.environ, JAX_PLATFORMS="cpu")
    env.pop("PYTEST_CURRENT_TEST", None)
    env.pop("JAXPEND_DEBUG", None)
    path = os.environ["JAXPEND_TEST_XLA_CACHE"] if cache is True else cache
    env["JAXPEND_CACHE_DIR"] = str(path) if path else "off"
    if path:
        env["JAX_COMPILATION_CACHE_DIR"] = str(path)
        env["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] = "0"
        env["JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES"] = "0"
    else:
        for name in ("JAX_COMPILATION_CACHE_DIR", "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"):
            env.pop(name, None)
    if devices is not None:
        flags = re.sub(r"--xla_force_host_platform_device_count=\S*", "", env["XLA_FLAGS"])
        env["XLA_FLAGS"] = f"{flags.strip()} --xla_force_host_platform_device_count={devices}"
    env.update({name: str(value) for name, value in extra.items()})
    return env


def run_cli_process(args, *, timeout=240, cwd=None, **env) -> subprocess.CompletedProcess:
    """`python -m jaxpend ARGS` as a real process (its entry point, its stderr), text
    captured; keywords as `cli_env`."""
    return subprocess.run(
        [sys.executable, "-m", "jaxpend", *map(str, args)],
        capture_output=True,
        text=True,
        env=cli_env(**env),
        cwd=cwd,
        timeout=timeout,
    )


# ----------------------------------------------------------------------------- figures


@contextlib.contextmanager
def drawn_figures():
    """{file name: matplotlib Figure} of every figure saved meanwhile. The Figure is kept
    after the plot layer closes it, so that a test reads what was plotted (its lines'
    data, its meshes' arrays, its labels) rather than counting pixels of the PNG."""
    from unittest import mock

    import matplotlib.figure

    drawn = {}
    save = matplotlib.figure.Figure.savefig

    def recording(self, fname, *args, **kwargs):
        # `jaxpend.plot._paper` writes `.tmp-NAME` and renames it to NAME.
        drawn[os.path.basename(str(fname)).removeprefix(".tmp-")] = self
        return save(self, fname, *args, **kwargs)

    with mock.patch.object(matplotlib.figure.Figure, "savefig", recording):
        yield drawn


def line_data(ax) -> list[np.ndarray]:
    """The (x, y) points of each line of `ax`, in drawing order, shape (n, 2) each."""
    return [np.asarray(line.get_xydata(), dtype=float) for line in ax.get_lines()]


PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def round_trip_every_format(result, tmp_path, name, **to_xarray):
    """Write `result` as npz, netCDF and Zarr, read each back with `jaxpend.open_result`:
    the Dataset must be identical to `to_xarray()`, and every variable equal to the npz's
    array bit for bit (dtype included). Returns the Dataset. Needs jaxpend[xarray]."""
    import jaxpend
    from jaxpend._engine.result_files import write_result

    arrays = result.arrays(**to_xarray) if to_xarray else result.arrays()
    expected = result.to_xarray(**to_xarray)
    for kind in ("npz", "nc", "zarr"):
        path = tmp_path / f"{name}.{kind}"
        write_result(str(path), arrays)
        back = jaxpend.open_result(path).load()
        assert back.identical(expected), (kind, back, expected)
        with np.load(tmp_path / f"{name}.npz") as npz:
            for variable, entry in labels_of(npz)["variables"].items():
                stored = npz[entry.get("key", variable)]
                assert back[variable].dtype == stored.dtype, (kind, variable)
                np.testing.assert_array_equal(back[variable].values, stored, strict=True)
    return expected


def labels_of(npz):
    """The Dataset description an npz carries (`jaxpend._core.labelled`)."""
    import json

    from jaxpend._core.labelled import LABELS_KEY

    return json.loads(str(npz[LABELS_KEY]))
