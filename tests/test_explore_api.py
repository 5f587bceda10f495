"""The explorer's HTTP API (jaxpend/explore), without a browser.

A server runs in a thread of the test process on a free port of 127.0.0.1, with small
chunks so that a window of a few dozen points still spans several library calls. What
it answers is compared with the library called directly on the same window.
"""

import json
import threading
import urllib.error
import urllib.request

import numpy as np
import pytest

import jaxpend
from jaxpend.cli._compile_cache import compile_counter
from jaxpend.explore import _engine, _service, make_server

# Small sweeps: the comparisons hold at any length, and compilation dominates here.
TRANSIENT, SAMPLES = 20, 16
CHUNKS = {"orbit_chunk": 16, "map_chunk": 32}
ORBIT = f"model=pendulum&x=A&xmin=1.40&xmax=1.50&nx=24&transient={TRANSIENT}&samples={SAMPLES}"
MAP = (
    f"model=pendulum&x=omega&xmin=0.6&xmax=0.7&nx=8&y=A&ymin=1.3&ymax=1.5&ny=6"
    f"&transient={TRANSIENT}&samples={SAMPLES}"
)


@pytest.fixture(scope="module")
def server():
    httpd = make_server("127.0.0.1", 0, service=_service.Service(**CHUNKS))
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield httpd
    httpd.shutdown()
    httpd.server_close()


def get(server, path, *, raw=False, method="GET"):
    url = f"http://127.0.0.1:{server.server_address[1]}{path}"
    request = urllib.request.Request(url, method=method)
    try:
        with urllib.request.urlopen(request, timeout=300) as response:
            body = response.read()
            status = response.status
    except urllib.error.HTTPError as error:
        body, status = error.read(), error.code
    return status, (body if raw else json.loads(body))


def library_orbit(lo, hi, n, **fixed):
    """The library's own orbit diagram, in chunks of the server's size (the engine pads
    a chunk with copies of its last point, as the server does)."""
    return jaxpend.bifurcation(
        jaxpend.DampedDrivenPendulum(),
        lyapunov=True,
        A=np.linspace(lo, hi, n),
        transient=TRANSIENT,
        samples=SAMPLES,
        chunk_size=CHUNKS["orbit_chunk"],
        **fixed,
    )


def test_binds_this_machine_only_by_default():
    httpd = make_server(port=0)
    try:
        assert httpd.server_address[0] == "127.0.0.1"
    finally:
        httpd.server_close()


def test_orbit_equals_the_library(server):
    status, shown = get(server, f"/api/orbit?{ORBIT}&bins=40")
    assert status == 200, shown
    ref = library_orbit(1.40, 1.50, 24)
    np.testing.assert_array_equal(shown["x"], ref.axes["A"])
    np.testing.assert_array_equal(shown["period"], ref.period)
    np.testing.assert_array_equal(shown["winding"], ref.winding)
    # The same program on the same inputs in the same chunk layout: bit for bit.
    np.testing.assert_array_equal(np.asarray(shown["lambda_max"], float), ref.lambda_max)
    # The density is np.histogram of each column's wrapped theta over [-pi, pi].
    counts = np.array([np.histogram(row, 40, (-np.pi, np.pi))[0] for row in ref.theta])
    np.testing.assert_array_equal(np.asarray(shown["density"]).T, counts)
    assert np.asarray(shown["density"]).sum() == ref.theta.size  # every sample counted once


def test_orbit_window_of_the_shown_component(server):
    status, shown = get(server, f"/api/orbit?{ORBIT}&component=v&ymin=-1&ymax=1&bins=10")
    assert status == 200, shown
    ref = library_orbit(1.40, 1.50, 24)
    counts = np.array([np.histogram(row, 10, (-1.0, 1.0))[0] for row in ref.v])
    np.testing.assert_array_equal(np.asarray(shown["density"]).T, counts)


def test_map_equals_the_library(server):
    status, shown = get(server, f"/api/map?{MAP}&lyapunov=1")
    assert status == 200, shown
    rows = -(-CHUNKS["map_chunk"] // 8)
    ref = jaxpend.period_map(
        jaxpend.DampedDrivenPendulum(),
        lyapunov=True,
        A=np.linspace(1.3, 1.5, 6),
        omega=np.linspace(0.6, 0.7, 8),
        transient=TRANSIENT,
        samples=SAMPLES,
        chunk_size=rows * 8,
    )
    np.testing.assert_array_equal(shown["y"], ref.axes["A"])
    np.testing.assert_array_equal(shown["x"], ref.axes["omega"])
    np.testing.assert_array_equal(shown["period"], ref.period)
    np.testing.assert_array_equal(shown["winding"], ref.winding)
    np.testing.assert_array_equal(np.asarray(shown["lambda_max"], float), ref.lambda_max)


def test_point_equals_the_library(server):
    status, shown = get(
        server, f"/api/point?model=pendulum&A=1.45&transient={TRANSIENT}&samples={SAMPLES}"
    )
    assert status == 200, shown
    model = jaxpend.DampedDrivenPendulum(A=1.45)
    y0 = (0.5, 0.0)  # the model's initial state, passed as the server passes it
    section = jaxpend.stroboscope(model, y0, transient=TRANSIENT, samples=SAMPLES)
    np.testing.assert_array_equal(shown["section"], np.moveaxis(np.asarray(section.ys), -1, 0))
    spectrum = jaxpend.tangent_lyapunov(model, y0, periods=SAMPLES, transient=TRANSIENT)
    np.testing.assert_array_equal(shown["spectrum"], np.asarray(spectrum.exponents))
    # The click's period is the sweep's period at the same point.
    ref = library_orbit(1.45, 1.46, 2)
    assert shown["period"] == int(ref.period[0])
    # The portrait starts at the section's first point (t = transient T) and follows the
    # ODE: its state one drive period later is the section's second point. Tolerance:
    # the same Dopri8 steps of T/32, but saved at other times (40 per period) by a
    # different loop; the error of either is ~1e-9 after 20 periods (docs/design.md).
    ts = np.asarray(shown["ts"])
    period = 2 * np.pi / (2.0 / 3.0)
    k = int(np.argmin(np.abs(ts - (TRANSIENT + 1) * period)))
    assert ts[0] == pytest.approx(TRANSIENT * period, rel=1e-14)
    theta = (np.asarray(shown["series"])[0][k] + np.pi) % (2 * np.pi) - np.pi
    assert theta == pytest.approx(shown["section"][0][1], abs=1e-7)


def test_a_second_window_of_the_same_size_compiles_nothing(server):
    assert get(server, f"/api/orbit?{ORBIT}")[0] == 200
    counter = compile_counter()
    status, _ = get(server, ORBIT.replace("xmin=1.40", "xmin=1.30").join(["/api/orbit?", ""]))
    assert status == 200
    assert counter["compiles"] == 0, counter


def test_download_has_the_cli_keys(server):
    status, data = get(server, f"/api/download.npz?view=orbit&{ORBIT}", raw=True)
    assert status == 200
    import io

    npz = np.load(io.BytesIO(data))
    ref = library_orbit(1.40, 1.50, 24).arrays()
    assert set(npz.files) == set(ref)
    for key in ("A", "theta", "v", "period", "winding", "lambda_max", "spectrum", "status"):
        np.testing.assert_array_equal(npz[key], ref[key])


def test_download_offers_netcdf_beside_npz(server):
    """With the extra installed the models say so, and the netCDF download is the
    window's labelled Dataset: the npz's arrays, with the orbit diagram's dimensions."""
    pytest.importorskip("xarray")
    import io

    import jaxpend

    assert get(server, "/api/models")[1]["formats"] == ["npz", "nc"]
    status, data = get(server, f"/api/download.nc?view=orbit&{ORBIT}", raw=True)
    assert status == 200
    import xarray as xr

    ds = xr.open_dataset(io.BytesIO(data), engine="h5netcdf").load()
    status, npz = get(server, f"/api/download.npz?view=orbit&{ORBIT}", raw=True)
    expected = jaxpend._core.labelled.to_dataset(np.load(io.BytesIO(npz)))
    assert ds.identical(expected) and ds.theta.dims == ("A", "sample")


def test_a_newer_window_supersedes_the_running_one(server, monkeypatch):
    """The first window blocks in its first chunk until the second one is asked for;
    then the first answers 409 and the second 200 (the latest wins)."""
    entered, release = threading.Event(), threading.Event()
    real = _engine.orbit_chunk

    def slow(*args, **kwargs):
        if not release.is_set():
            entered.set()
            release.wait(60)
        return real(*args, **kwargs)

    monkeypatch.setattr(_engine, "orbit_chunk", slow)
    generation = get(server, "/api/progress")[1]["generation"]
    first = {}
    thread = threading.Thread(target=lambda: first.update(r=get(server, f"/api/orbit?{ORBIT}")))
    thread.start()
    assert entered.wait(60)
    second = {}
    thread2 = threading.Thread(
        target=lambda: second.update(r=get(server, f"/api/orbit?{ORBIT.replace('1.50', '1.45')}"))
    )
    thread2.start()
    # Released once the second request has begun (its window is the newest).
    for _ in range(6000):
        if get(server, "/api/progress")[1]["generation"] >= generation + 2:
            break
        threading.Event().wait(0.01)
    release.set()
    thread.join(120), thread2.join(120)
    assert first["r"][0] == 409 and "superseded" in first["r"][1]["error"]
    assert second["r"][0] == 200 and second["r"][1]["x"][-1] == 1.45


BAD = [
    ("/api/orbit?" + ORBIT.replace("nx=24", "nx=abc"), "nx must be an integer >= 2, got 'abc'"),
    ("/api/orbit?" + ORBIT.replace("xmin=1.40", "xmin=ten"), "xmin must be a number, got 'ten'"),
    ("/api/orbit?" + ORBIT.replace("xmin=1.40", "xmin=nan"), "xmin must be finite, got nan"),
    ("/api/orbit?" + ORBIT + "&beta=inf", "beta must be finite, got inf"),
    ("/api/orbit?" + ORBIT.replace("xmax=1.50", "xmax=1.0"), "xmin must be < xmax"),
    ("/api/orbit?" + ORBIT.replace("samples=16", "samples=1"), "samples must be an integer >= 2"),
    (
        "/api/orbit?" + ORBIT.replace("transient=20", "transient=-3"),
        "transient must be an integer >= 0, got -3",
    ),
    (
        "/api/orbit?" + ORBIT.replace("pendulum", "rocket"),
        "unknown model 'rocket'; allowed: pendulum, duffing, vanderpol, parametric",
    ),
    ("/api/orbit?" + ORBIT + "&zeta=1", "unknown parameter 'zeta' for model 'pendulum'"),
    ("/api/orbit?" + ORBIT.replace("x=A", "x=zeta"), "unknown x 'zeta'; allowed: g, L, beta"),
    ("/api/orbit?" + ORBIT + "&checkpoint=/tmp/x", "unknown parameter 'checkpoint'"),
    ("/api/orbit?" + ORBIT + "&A=1.2", "given both as an axis and as a fixed value"),
    ("/api/orbit?" + ORBIT + "&g=-1", "g must be > 0, got -1"),
    ("/api/orbit?" + ORBIT.replace("x=A&xmin=1.40", "x=omega&xmin=-1"), "omega must be > 0"),
    ("/api/orbit?" + ORBIT + "&samples=2", "given twice"),
    ("/api/orbit?" + ORBIT.replace("nx=24", "nx=100000000000"), "memory is available"),
    (
        "/api/map?" + MAP.replace("ny=6", "ny=10000000").replace("nx=8", "nx=10000000"),
        "memory is available",
    ),
    ("/api/map?" + MAP.replace("y=A", "y=omega"), "two different parameters"),
    ("/api/orbit?%zz=1&&==", "malformed query string"),
    ("/api/point?model=pendulum&A=1.2;rm%20-rf%20/", "A must be a number"),
    ("/api/point?model=duffing&theta0=1", "unknown parameter 'theta0' for model 'duffing'"),
    ("/api/download.npz?view=../../etc&" + ORBIT, "unknown view"),
]


@pytest.mark.parametrize("path, message", BAD, ids=[m[:30] for _, m in BAD])
def test_bad_requests_get_400_and_the_message(server, path, message):
    status, body = get(server, path)
    assert status == 400, body
    assert message in body["error"]


def test_bad_requests_leave_the_server_serving_and_write_nothing(server, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    before = get(server, "/api/progress")[1]
    for path, _ in BAD:
        assert get(server, path)[0] == 400
    # A refused window never started: the progress is the last real window's.
    assert get(server, "/api/progress")[1]["generation"] == before["generation"]
    assert get(server, "/static/../../../etc/passwd")[0] == 404
    assert get(server, "/api/nothing")[0] == 404
    assert get(server, "/api/orbit?" + ORBIT, method="POST")[0] == 405
    assert get(server, "/api/models")[0] == 200
    assert get(server, f"/api/orbit?{ORBIT}")[0] == 200
    assert list(tmp_path.iterdir()) == []


def test_page_and_its_files_are_served(server):
    pytest.importorskip("plotly", reason="the page's plotly.js comes with the explore extra")
    status, page = get(server, "/", raw=True)
    assert status == 200 and b'src="/static/plotly.min.js"' in page
    status, js = get(server, "/static/plotly.min.js", raw=True)
    assert status == 200 and len(js) > 1_000_000  # plotly.js itself, from the package
    status, models = get(server, "/api/models")
    assert set(models["models"]) == set(jaxpend.models.MODELS)
    assert models["models"]["duffing"]["state_names"] == ["x", "v"]


def test_cli_flags():
    from jaxpend.cli import build_parser

    args = build_parser().parse_args(["explore"])
    assert (args.port, args.host, args.open) == (8050, "127.0.0.1", False)
    args = build_parser().parse_args(["explore", "--port", "9000", "--host", "::", "--open"])
    assert (args.port, args.host, args.open) == (9000, "::", True)


def test_cli_serves_and_prints_its_url():
    """`jaxpend explore --port 0` prints its URL, serves the API there, and stops."""
    pytest.importorskip("plotly", reason="jaxpend explore needs the explore extra (plotly)")
    import os
    import subprocess
    import sys

    env = dict(os.environ, JAXPEND_CACHE_DIR="off", JAXPEND_HOST_DEVICES="1")
    process = subprocess.Popen(
        [sys.executable, "-m", "jaxpend", "explore", "--port", "0"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        line = process.stdout.readline()
        assert line.startswith("jaxpend explore: serving on http://127.0.0.1:"), line
        url = line.split("serving on ")[1].split()[0]
        with urllib.request.urlopen(url + "api/models", timeout=60) as response:
            assert "pendulum" in json.loads(response.read())["models"]
    finally:
        process.terminate()
        process.wait(30)
