"""Results as labelled data: every result type round-trips through npz, netCDF and Zarr.

For each result, the Dataset read back by `jaxpend.open_result` from each format is
identical to its `to_xarray()` (dimensions, coordinates, attributes, values), its
arrays equal the npz's bit for bit, its coordinates are the grid, and the attributes a
user looks for are there. The sweeps are tiny (a few periods), so the compiled
programs are the only real cost.
"""

import importlib.util
import os

import numpy as np
import pytest
from helpers import SHORT_SWEEP, SHORT_SWEEP_FLAGS, round_trip_every_format

import jaxpend

# Every test but the last needs the extra (in the test extra, so CI runs them); the last
# runs with and without it.
needs_extra = pytest.mark.skipif(
    not all(importlib.util.find_spec(m) for m in ("xarray", "h5netcdf", "zarr")),
    reason="needs the extra jaxpend[xarray] (the test extra installs it)",
)

FORMATS = ("npz", "nc", "zarr")
A = np.linspace(1.3, 1.5, 24)
# The short lyapunov sweep of tests/test_engine.py (one compiled program for both: at
# most 16 members a chunk is one padded chunk on the session's two devices).
SMALL = dict(**SHORT_SWEEP, chunk_size=8)


@pytest.fixture(scope="module")
def orbit_diagram():
    return jaxpend.bifurcation(A=A, lyapunov=True, **SMALL)


@needs_extra
def test_sweep_round_trips_with_its_grid_and_attributes(orbit_diagram, tmp_path):
    ds = round_trip_every_format(orbit_diagram, tmp_path, "sweep")
    assert dict(ds.sizes) == {"A": 24, "sample": SHORT_SWEEP["samples"], "exponent": 2}
    np.testing.assert_array_equal(ds.A.values, A)
    assert ds.A.attrs == {"long_name": "drive amplitude", "units": "rad/s^2"}
    assert ds.theta.dims == ("A", "sample") and ds.theta.attrs["units"] == "rad"
    assert ds.spectrum.dims == ("A", "exponent") and ds.lambda_max.attrs["units"] == "1/s"
    for name, value in {
        "model": "DampedDrivenPendulum",
        "precision": "float64",
        "g": 10.0,
        "solver": "Dopri8",
        "steps_per_period": 32,
        "transient": SHORT_SWEEP["transient"],
    }.items():
        assert ds.attrs[name] == value, name
    assert ds.attrs["jaxpend_version"] == jaxpend.__version__
    assert ds.status.attrs["flag_meanings"] == "ok non_finite max_steps"


@needs_extra
def test_maps_and_basins_round_trip(tmp_path):
    # The map of tests/test_lyapunov.py's command line test (one program for both; 12
    # members in chunks of 8, each padded to 16 as its 6).
    lyap = jaxpend.lyapunov_map(
        A=np.linspace(1.3, 1.5, 4),
        omega=np.linspace(0.6, 0.7, 3),
        transient=0,
        periods=300,
        steps_per_period=32,
        chunk_size=8,
    )
    ds = round_trip_every_format(lyap, tmp_path, "lyap")
    assert ds.lambda_2.dims == ("A", "omega") and ds.omega.attrs["units"] == "rad/s"
    np.testing.assert_array_equal(ds.lambda_2.values, ds.spectrum.values[..., 1])
    # The grid and settings of tests/test_basins.py (one program for both).
    grid = dict(theta0=np.linspace(-3, 3, 4), v0=np.linspace(-2, 2, 4), A=1.35)
    basins = jaxpend.basins(**grid, transient=200, samples=64, chunk_size=8)
    ds = round_trip_every_format(basins, tmp_path, "basins")
    assert ds.label.dims == ("theta0", "v0") and ds.theta0.attrs["long_name"] == "initial angle"
    assert ds.attractor.values.tolist() == list(range(1, len(basins.attractor_period) + 1))
    assert ds.attrs["result"] == "Basins" and ds.attrs["match_tol"] == 1e-3


@needs_extra
def test_trajectories_and_spectra_round_trip(tmp_path):
    # Made by hand, as `simulate` and `tangent_lyapunov` make them (their programs are
    # tested elsewhere; the labels are what is tested here).
    from jaxpend._analysis.tangent_lyapunov import LyapunovSpectrum

    model = jaxpend.DampedDrivenPendulum(A=np.linspace(1.3, 1.5, 3))
    how = (("solver", "Dopri8"), ("steps_per_period", 32))
    rng = np.random.default_rng(0)
    sim = jaxpend.Simulation(
        ts=np.linspace(0, 10, 5),
        ys=rng.normal(size=(3, 5, 2)),
        stats={},
        status=np.zeros(3, np.int32),
        precision="float64",
        provenance=how,
    )
    ds = round_trip_every_format(sim, tmp_path, "sim", model=model)
    assert ds.ys.dims == ("A", "time", "component")
    np.testing.assert_array_equal(ds.A.values, np.linspace(1.3, 1.5, 3))
    assert ds.component.values.tolist() == ["theta", "v"] and ds.time.attrs["units"] == "s"
    assert ds.attrs["steps_per_period"] == 32 and ds.attrs["beta"] == 0.5
    spectrum = LyapunovSpectrum(
        exponents=rng.normal(size=(3, 2)),
        history=None,
        ys=rng.normal(size=(3, 2, 2)),
        status=np.zeros(3, np.int32),
        precision="float64",
        provenance=how,
    )
    ds = round_trip_every_format(spectrum, tmp_path, "spectrum", model=model)
    assert ds.exponents.dims == ("A", "exponent") and ds.ys.dims == ("A", "sample", "component")
    flat = round_trip_every_format(spectrum, tmp_path, "flat")  # no model: the batch is `member`
    assert flat.exponents.dims == ("member", "exponent")


def _event(kind="doubling", n=2):
    from jaxpend._orbits.branch import BifurcationEvent

    return BifurcationEvent(kind, 1.42, np.ones(n), 1, np.array([-1 + 0j, 0.1j]), 1, True, 1e-12)


def _provenance():
    from jaxpend._integration.stepping import DEFAULT_SOLVER
    from jaxpend._orbits.labels import provenance

    model = jaxpend.DampedDrivenPendulum(A=1.4)
    return provenance(model, solver=DEFAULT_SOLVER, steps_per_period=32, tol=1e-10)


@needs_extra
def test_orbit_results_round_trip(tmp_path):
    # Made by hand, as `find_orbits`, `continue_orbit`, `cascade` and `doubling_curves`
    # make them (each takes minutes of compiling on 2 cores; tests/test_orbits.py runs
    # them).
    from jaxpend._orbits.branch import Branch
    from jaxpend._orbits.cascade import Cascade
    from jaxpend._orbits.doubling_curves import DoublingCurves
    from jaxpend._orbits.search import OrbitSearch, PeriodicOrbit

    made = _provenance()
    mu = np.array([0.5 + 0.1j, 0.5 - 0.1j])
    orbit = PeriodicOrbit(1, (1,), np.array([0.1, 0.2]), np.array([[0.1, 0.2]]), mu, True, 1e-12)
    search = OrbitSearch((orbit, orbit), 16, (2,), True, "2 orbits", made)
    ds = round_trip_every_format(search, tmp_path, "orbits")
    assert ds.multipliers.dtype == complex and ds.state.dims == ("orbit", "component")
    assert ds.attrs["A"] == 1.4 and ds.attrs["solver"] == "Dopri8"
    values = np.array([1.40, 1.41, 1.43])
    branch = Branch(
        "A",
        1,
        values,
        np.zeros((3, 2)),
        np.zeros((3, 1, 2)),
        np.ones((3, 2), complex),
        np.array([True, True, False]),
        (_event(),),
        False,
        "stopped",
        ("theta", "v"),
        {"g": 10.0},
        made,
    )
    ds = round_trip_every_format(branch, tmp_path, "branch")
    assert ds.A.dims == ("point",) and ds.attrs["parameter"] == "A" and "A" not in ds.attrs
    np.testing.assert_array_equal(ds.A.values, values)
    assert ds.event_kind.attrs["flag_meanings"] == "doubling fold neimark_sacker"
    assert ds.A.attrs["units"] == "rad/s^2"
    cascade = Cascade("A", (_event(), _event()), np.zeros(0), (), True, "2", provenance=made)
    ds = round_trip_every_format(cascade, tmp_path, "cascade")
    assert ds.value.dims == ("doubling",) and ds.attrs["feigenbaum"] == pytest.approx(4.6692016)
    empty = Cascade("A", (), np.zeros(0), (), False, "not periodic", provenance=made)
    assert round_trip_every_format(empty, tmp_path, "empty").sizes["doubling"] == 0
    curves = DoublingCurves(
        "A",
        "omega",
        np.array([0.66, 0.67]),
        np.array([[1.42, np.nan]]),
        np.array([[1, 0]]),
        np.array([[True, False]]),
        "1 of 2",
        made,
    )
    ds = round_trip_every_format(curves, tmp_path, "curves")
    assert ds.curves.dims == ("level", "omega") and ds.level.values.tolist() == [1]


@needs_extra
def test_a_sweep_larger_than_its_memory_streams_into_a_store(tmp_path, monkeypatch):
    """With a memory limit set below the result, the npz sweep is refused up front and
    the same sweep into a .zarr store completes, equal bit for bit to the reference."""
    import jaxpend._core.memory as memory

    # The settings of `orbit_diagram`: one compiled program serves both.
    grid = dict(A=np.linspace(1.3, 1.5, 256), lyapunov=True, **SMALL)
    reference = jaxpend.bifurcation(**grid)
    result_bytes = sum(v.nbytes for v in reference.data.values())
    monkeypatch.setattr(memory, "available_host_memory", lambda: result_bytes // 2)
    with pytest.raises(jaxpend.InputError, match="the result would need"):
        jaxpend.bifurcation(**grid)
    streamed = jaxpend.bifurcation(**grid, store=str(tmp_path / "big.zarr"))
    assert streamed.complete
    monkeypatch.undo()
    ds = jaxpend.open_result(tmp_path / "big.zarr")
    for name, values in reference.data.items():
        np.testing.assert_array_equal(ds[name].values, values, strict=True)


def _interrupt_after(monkeypatch, chunks):
    """Make the store's writer die after `chunks` chunks: the next chunk's data is
    written, its marker is not (a worker killed mid-chunk)."""
    from jaxpend._engine.zarr_store import ZarrStore

    real, written = ZarrStore.save, []

    def save(self, index, arrays):
        if len(written) == chunks:
            for name, values in arrays.items():
                region = self.layout.region(index)
                self._output(name)[region] = np.zeros_like(values)  # half-written garbage
            raise KeyboardInterrupt("killed")
        written.append(index)
        real(self, index, arrays)

    monkeypatch.setattr(ZarrStore, "save", save)


@needs_extra
def test_a_store_killed_mid_way_resumes_to_the_uninterrupted_result(
    orbit_diagram, tmp_path, monkeypatch
):
    path = str(tmp_path / "resumed.zarr")
    _interrupt_after(monkeypatch, 1)
    with pytest.raises(KeyboardInterrupt):
        jaxpend.bifurcation(A=A, lyapunov=True, **SMALL, store=path)
    monkeypatch.undo()
    with pytest.raises(jaxpend.InputError, match="incomplete"):
        jaxpend.open_result(path)
    with pytest.raises(jaxpend.CheckpointError, match="resume"):
        jaxpend.bifurcation(A=A, lyapunov=True, **SMALL, store=path)
    with pytest.raises(jaxpend.CheckpointError, match="differing: kernel"):
        jaxpend.bifurcation(
            A=A, lyapunov=True, **{**SMALL, "transient": 21}, store=path, resume=True
        )
    resumed = jaxpend.bifurcation(A=A, lyapunov=True, **SMALL, store=path, resume=True)
    assert resumed.complete
    back = jaxpend.open_result(path).load()
    assert back.identical(orbit_diagram.to_xarray())


@needs_extra
def test_three_workers_one_killed_and_rerun_fill_one_store(tmp_path, monkeypatch):
    # Chunks are a multiple of 8 members per device (the engine's rule), so 48 members in
    # chunks of 16 make 3 chunks, one per worker, on the suite's 2 host devices (and 1).
    path = str(tmp_path / "workers.zarr")
    sweep = dict(A=np.linspace(1.3, 1.5, 48), lyapunov=True, **{**SMALL, "chunk_size": 16})
    run = dict(sweep, store=path)
    first = jaxpend.bifurcation(**run, worker=(0, 3))
    assert not first.complete
    _interrupt_after(monkeypatch, 0)
    with pytest.raises(KeyboardInterrupt):
        jaxpend.bifurcation(**run, worker=(1, 3))
    monkeypatch.undo()
    assert not jaxpend.bifurcation(**run, worker=(2, 3)).complete
    done = len(os.listdir(os.path.join(path, "_jaxpend", "done")))
    assert done == 2, done  # worker 1's chunk is missing (half written)
    assert jaxpend.bifurcation(**run, worker=(1, 3)).complete  # rerun: completes the store
    back = jaxpend.open_result(path).load()
    assert back.identical(jaxpend.bifurcation(**sweep).to_xarray())


@needs_extra
def test_workers_starting_together_make_one_store(orbit_diagram, tmp_path):
    """Several workers that find no store create it at once: one skeleton wins, the
    others use it, and each writes its chunks (threads stand for processes here: every
    writer's temporary names are its own)."""
    import threading

    from jaxpend._engine.sweep import _streamed  # noqa: F401 (the engine under test)

    path = str(tmp_path / "race.zarr")
    results, errors = {}, []

    def work(i):
        try:
            run = dict(A=A, lyapunov=True, **SMALL, store=path, worker=(i, 3))
            results[i] = jaxpend.bifurcation(**run)
        except Exception as error:  # noqa: BLE001 (reported below)
            errors.append(error)

    threads = [threading.Thread(target=work, args=(i,)) for i in range(3)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert errors == []
    assert [n for n in os.listdir(tmp_path) if "tmp" in n] == []  # the losers cleaned up
    assert jaxpend.open_result(path).load().identical(orbit_diagram.to_xarray())


@needs_extra
def test_cli_writes_every_format_with_its_command(tmp_path):
    from jaxpend.cli import main

    flags = ["bifurcation", "--A", "1.3:1.5:24", *SHORT_SWEEP_FLAGS]
    flags += ["--lyapunov", "--quiet"]  # the program of `orbit_diagram`
    datasets = {}
    for kind in FORMATS:
        out = str(tmp_path / f"cli.{kind}")
        assert main([*flags, "--chunk-size", "8", "--out", out]) == 0
        datasets[kind] = jaxpend.open_result(out).load()
    # The npz is the same bytes whatever command made it, so only .nc and .zarr say which.
    assert "command" not in datasets["npz"].attrs
    for kind in ("nc", "zarr"):
        out = str(tmp_path / f"cli.{kind}")
        command = ["jaxpend", *flags, "--chunk-size", "8", "--out", out]
        assert datasets[kind].attrs.pop("command") == " ".join(command)
        assert datasets[kind].identical(datasets["npz"])


def test_a_missing_extra_is_one_line_exit_2(orbit_diagram, tmp_path, monkeypatch, capsys):
    import sys

    from jaxpend.cli import main

    monkeypatch.setitem(sys.modules, "xarray", None)  # as if not installed (or it is not)
    for kind in ("nc", "zarr"):
        out = str(tmp_path / f"x.{kind}")
        assert main(["bifurcation", "--A", "1.3:1.5:8", "--out", out]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "jaxpend[xarray]" in err, err
        assert not os.path.exists(out)
    with pytest.raises(jaxpend.MissingExtraError, match=r"jaxpend\[xarray\]"):
        orbit_diagram.to_xarray()
