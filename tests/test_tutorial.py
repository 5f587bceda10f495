"""docs/tutorial.ipynb runs from top to bottom (nbclient, the notebook's own kernel), and
what it computes is what the library computes.

A cell appended to the notebook (in memory only) writes the values the tutorial shows;
the test compares them with the library called here on the same inputs (the periods of
the paper's amplitudes, the Lyapunov spectrum, the basins: the same programs on the same
machine layout, so the same bits), with scipy's DOP853 (the portraits' transient), with
the paper (periods 1, 2, 4, chaos), and with the located doublings of the cascade
(docs/orbits.md) for the ones the tutorial reads off a sampled diagram. The notebook must
also be committed without outputs.

The portraits, the section and the spectrum are `jaxpend paper`'s calls (same model batch,
shapes and settings), so tests/test_paper.py's run and this notebook share their compiled
programs (the session's compilation cache, conftest.py).
"""

import json
import os
import sys

import numpy as np
import pytest
from helpers import dop853, pendulum_rhs

import jaxpend

nbformat = pytest.importorskip("nbformat", reason="needs nbformat (the test extra)")
nbclient = pytest.importorskip("nbclient", reason="needs nbclient (the test extra)")
pytest.importorskip("ipykernel", reason="needs ipykernel (the test extra)")

NOTEBOOK = os.path.join(os.path.dirname(__file__), os.pardir, "docs", "tutorial.ipynb")
T = 2 * np.pi / (2 / 3)  # the paper's drive period

# Appended to the notebook: what its cells computed, as JSON (floats round-trip exactly).
_REPORT = """
import json
with open("tutorial_values.json", "w") as _file:
    json.dump({
        "T": T,
        "amplitudes": amplitudes.tolist(),
        "portrait_first": np.asarray(sim.ys[:, 0]).tolist(),
        "periods": np.asarray(periods).tolist(),
        "diagram_A": np.asarray(A).tolist(),
        "diagram_period": np.asarray(orbits.period).tolist(),
        "diagram_lambda": np.asarray(orbits.lambda_max).tolist(),
        "spectrum": [float(l1), float(l2)],
        "running": running[-1].tolist(),
        "basins_labels": np.asarray(b.labels).tolist(),
        "basins_winding": np.asarray(b.attractor_winding).tolist(),
        "basins_period": np.asarray(b.attractor_period).tolist(),
        "doublings": [A2, A4, A8],
    }, _file)
"""


def test_committed_without_outputs():
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    for cell in notebook.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None


@pytest.fixture(scope="module")
def tutorial(tmp_path_factory):
    """The notebook run in a kernel of this interpreter; (printed text, its values)."""
    directory = tmp_path_factory.mktemp("tutorial")
    notebook = nbformat.read(NOTEBOOK, as_version=4)
    notebook.cells.append(nbformat.v4.new_code_cell(_REPORT))
    # The kernel is this interpreter (the venv's), with a non-interactive matplotlib,
    # this session's device layout (XLA_FLAGS, inherited) and compilation cache.
    env = {
        "MPLBACKEND": "Agg",
        "PYTHONPATH": os.pathsep.join(sys.path),
        "JAX_COMPILATION_CACHE_DIR": os.environ["JAXPEND_TEST_XLA_CACHE"],
        "JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS": "0",
    }
    old = {name: os.environ.get(name) for name in env}
    os.environ.update(env)
    try:
        client = nbclient.NotebookClient(
            notebook,
            timeout=300,
            kernel_name="python3",
            resources={"metadata": {"path": str(directory)}},
        )
        client.kernel_manager_class = _kernel_manager(sys.executable)
        client.execute()
    finally:
        for name, value in old.items():
            os.environ.pop(name) if value is None else os.environ.__setitem__(name, value)
    printed = "".join(
        o.get("text", "") for c in notebook.cells if c.cell_type == "code" for o in c.outputs
    )
    with open(directory / "tutorial_values.json") as file:
        return printed, json.load(file)


def test_every_cell_runs_and_prints_its_results(tutorial):
    printed, values = tutorial
    assert "drive period T = 9.4248 s" in printed
    assert "(0 = no period: chaos)" in printed
    assert "-beta = -0.5" in printed and "P1 -> P2 at A =" in printed
    assert "Feigenbaum" in printed


def test_portraits_and_periods_are_the_papers(tutorial):
    _, values = tutorial
    assert values["T"] == T
    # Cell 5 is `detect_period` of `stroboscope`: the same call here gives the same bits,
    # and they are the paper's periods: 1 at A = 1 (figures 5, 6), then 1, 2, 4 and chaos
    # (figures 7-10).
    batch = jaxpend.DampedDrivenPendulum(A=np.array(values["amplitudes"]))
    section = jaxpend.stroboscope(batch, (0.5, 0.0), transient=100, samples=5000)
    periods = jaxpend.detect_period(section.theta, section.v)
    assert values["amplitudes"] == [1.0, 1.35, 1.45, 1.47, 1.5]
    assert values["periods"] == np.asarray(periods).tolist() == [1, 1, 2, 4, 0]
    # Cell 3's portraits start after a transient of 100 drive periods: the first saved
    # state is the flow's at t = 100 T from (0.5, 0), here by DOP853 (rtol 1e-12) for the
    # first member (A = 1, period 1). Dopri8 at 32 steps per period drifts ~1e-9 from the
    # exact flow over 100 periods on this attracting orbit (test_periods.py measures
    # 1.2e-9 at P4 after 200); 1e-7 is far below the 0.1 rad that separate points of the
    # cycle, and a portrait that kept the transient (or restarted at t0) is off by radians.
    first = np.array(values["portrait_first"])  # each member's first saved state
    reference = dop853(pendulum_rhs(A=values["amplitudes"][0]), (0.5, 0.0), [100 * T])[-1]
    np.testing.assert_allclose(first[0], reference, rtol=0, atol=1e-7)


def test_orbit_diagram_shows_the_cascade_and_chaos(tutorial):
    _, values = tutorial
    A = np.array(values["diagram_A"])
    np.testing.assert_array_equal(A, np.linspace(1.35, 1.5, 240))
    period, lam = np.array(values["diagram_period"]), np.array(values["diagram_lambda"])
    # The grid points nearest the paper's amplitudes have its periods; chaos at 1.5 has
    # lambda_1 > 0 (0.11 1/s, test_lyapunov.py), a periodic orbit lambda_1 < 0.
    nearest = [int(np.argmin(np.abs(A - a))) for a in (1.35, 1.45, 1.47)]
    assert period[nearest].tolist() == [1, 2, 4]
    assert period[-1] == 0 and lam[-1] > 0.05 and np.all(lam[nearest] < 0)


def test_spectrum_is_the_librarys(tutorial):
    _, values = tutorial
    spectrum = jaxpend.tangent_lyapunov(jaxpend.DampedDrivenPendulum(A=1.5), history=True)
    # The same call: the same bits, for the result and the running estimate the notebook
    # plots; and the trace identity the notebook asserts.
    assert values["spectrum"] == np.asarray(spectrum.exponents).tolist()
    assert values["running"] == np.asarray(spectrum.history)[-1].tolist()
    assert abs(sum(values["spectrum"]) + 0.5) < 1e-8


def test_basins_are_the_librarys(tutorial):
    _, values = tutorial
    # Cell 11 is `basins` on a 48 x 48 grid: the same call gives the same labels, and
    # two rotating period-1 attractors of opposite winding (test_basins.py checks them
    # against DOP853), every start on one of them.
    grid = dict(theta0=np.linspace(-np.pi, np.pi, 48), v0=np.linspace(-3, 3, 48))
    library = jaxpend.basins(**grid, A=1.35, transient=200, samples=64)
    np.testing.assert_array_equal(values["basins_labels"], library.labels)
    assert values["basins_winding"] == np.asarray(library.attractor_winding).tolist()
    assert values["basins_period"] == [1, 1] and sorted(values["basins_winding"]) == [-1, 1]
    assert set(np.unique(values["basins_labels"])) == {1, 2}


def test_doublings_are_read_near_the_located_ones(tutorial):
    _, values = tutorial
    # The located doublings (docs/orbits.md: `jaxpend cascade`, to 1e-10) against the
    # first points of cell 13's grid that show period 2, 4, 8. Near a doubling the
    # period-1 (2, 4) orbit's multiplier is close to -1, so after a 200-period transient
    # its decaying flip still alternates, below the 1e-6 repeat tolerance: the sampled
    # diagram reads period 2p a little before the doubling (the notebook says so;
    # measured 3.7e-3 and 1.5e-3 early, and 4e-4 late for the third, its grid step being
    # 2.9e-4). 5e-3 names each doubling unambiguously (they are 0.035 and 0.017 apart).
    located = np.array([1.424873247206, 1.459824603843, 1.476348757082])
    shown = np.array(values["doublings"])
    np.testing.assert_allclose(shown, located, rtol=0, atol=5e-3)
    assert shown[0] < shown[1] < shown[2]


def _kernel_manager(python):
    from jupyter_client.manager import KernelManager

    class VenvKernel(KernelManager):
        """The python3 kernel run by `python` (not whichever python3 is on PATH)."""

        def format_kernel_cmd(self, extra_arguments=None):
            return [python, "-m", "ipykernel_launcher", "-f", self.connection_file]

    return VenvKernel
