"""The explorer's attractor views (`/api/basins`, `/api/fractions`), without a browser.

A server runs in a thread of the test process on a free port of 127.0.0.1; what it
answers is compared with `jaxpend.find_attractors` and `jaxpend.global_continuation`
called directly with the same settings. Tiny problems: 12 x 12 grids and 4 x 36 random
states of the paper's pendulum at A ~ 1.35, whose members settle on one of its two
period-1 rotations within tens of periods; 144 members in every run, so that every
search runs on the one program the first compiled.
"""

import json
import threading
import urllib.error
import urllib.request

import numpy as np
import pytest

import jaxpend
from jaxpend.explore import _service, make_server

MAX_PERIODS = 400
BASINS = (
    "model=pendulum&A=1.35&x=theta0&xmin=-3&xmax=3&nx=12&y=v0&ymin=-3&ymax=3&ny=12"
    f"&max_periods={MAX_PERIODS}"
)
FRACTIONS = (
    "model=pendulum&x=A&xmin=1.3&xmax=1.38&nx=4&theta0min=-3&theta0max=3&v0min=-3&v0max=3"
    f"&samples=36&seed=2&threshold=0.3&max_periods={MAX_PERIODS}"
)


@pytest.fixture(scope="module")
def server():
    httpd = make_server("127.0.0.1", 0, service=_service.Service())
    thread = threading.Thread(target=httpd.serve_forever, daemon=True)
    thread.start()
    yield httpd
    httpd.shutdown()
    httpd.server_close()


def get(server, path):
    """(status, JSON body) of a GET (tests/test_explore_api.py's, without its options)."""
    url = f"http://127.0.0.1:{server.server_address[1]}{path}"
    try:
        with urllib.request.urlopen(url, timeout=300) as response:
            return response.status, json.loads(response.read())
    except urllib.error.HTTPError as error:
        return error.code, json.loads(error.read())


def library_basins(xmin, xmax, ymin, ymax, n=12):
    return jaxpend.find_attractors(
        jaxpend.DampedDrivenPendulum(A=1.35),
        theta0=np.linspace(xmin, xmax, n),
        v0=np.linspace(ymin, ymax, n),
        max_periods=MAX_PERIODS,
        quiet=True,
    )


def check_basins(shown, ref):
    np.testing.assert_array_equal(shown["x"], ref.axes["theta0"])
    np.testing.assert_array_equal(shown["y"], ref.axes["v0"])
    # Rows are v0 (the image's y), columns theta0; the same labels bit for bit.
    np.testing.assert_array_equal(np.asarray(shown["labels"]).T, ref.labels)
    assert len(shown["attractors"]) == len(ref.attractors)
    for a, b in zip(shown["attractors"], ref.attractors):
        assert (a["id"], a["kind"], a["period"], a["winding"]) == (
            b.id,
            b.kind,
            b.period,
            b.winding,
        )
        assert (a["fraction"], a["fraction_error"]) == (b.fraction, b.fraction_error)
        np.testing.assert_array_equal(a["points"], b.points[:16])
    assert (shown["unsettled"], shown["diverged"]) == (ref.unsettled, ref.diverged)


def test_basins_equal_the_library(server):
    status, shown = get(server, f"/api/basins?{BASINS}")
    assert status == 200, shown
    ref = library_basins(-3, 3, -3, 3)
    check_basins(shown, ref)
    # The paper's pendulum at A = 1.35: the two period-1 rotations, winding -1 and +1.
    assert sorted(a["winding"] for a in shown["attractors"]) == [-1, 1]


def test_a_zoom_equals_the_library_on_the_sub_box(server):
    zoomed = BASINS.replace("xmin=-3&xmax=3", "xmin=-1&xmax=0.5").replace(
        "ymin=-3&ymax=3", "ymin=0&ymax=2"
    )
    status, shown = get(server, f"/api/basins?{zoomed}")
    assert status == 200, shown
    check_basins(shown, library_basins(-1, 0.5, 0, 2))


def test_a_repeated_request_is_answered_from_memory(server, monkeypatch):
    assert get(server, f"/api/basins?{BASINS}")[0] == 200
    from jaxpend.explore import _engine

    monkeypatch.setattr(_engine, "attractor_basins", lambda *a, **k: pytest.fail("recomputed"))
    status, shown = get(server, f"/api/basins?{BASINS}")
    assert status == 200 and len(shown["labels"]) == 12


def test_a_newer_view_supersedes_a_search_once_it_ends(server, monkeypatch):
    """A basins search blocked in its library call while a newer basins view is asked
    for: the search runs to its end and answers 409, the newer one 200; asked again, the
    superseded one is answered from memory (the page's retry)."""
    from jaxpend.explore import _engine

    entered, release = threading.Event(), threading.Event()
    real = _engine.attractor_basins

    def slow(*args, **kwargs):
        if not release.is_set():
            entered.set()
            release.wait(60)
        return real(*args, **kwargs)

    monkeypatch.setattr(_engine, "attractor_basins", slow)
    first_query = BASINS.replace("xmax=3", "xmax=2.5")
    newer_query = BASINS.replace("xmax=3", "xmax=2")
    generation = get(server, "/api/progress")[1]["generation"]
    first, second = {}, {}
    thread = threading.Thread(
        target=lambda: first.update(r=get(server, f"/api/basins?{first_query}"))
    )
    thread.start()
    assert entered.wait(60)
    thread2 = threading.Thread(
        target=lambda: second.update(r=get(server, f"/api/basins?{newer_query}"))
    )
    thread2.start()
    for _ in range(6000):  # released once the newer request has begun
        if get(server, "/api/progress")[1]["generation"] >= generation + 2:
            break
        threading.Event().wait(0.01)
    release.set()
    thread.join(120), thread2.join(120)
    assert first["r"][0] == 409 and "superseded" in first["r"][1]["error"]
    assert second["r"][0] == 200 and second["r"][1]["x"][-1] == 2.0
    monkeypatch.setattr(_engine, "attractor_basins", lambda *a, **k: pytest.fail("recomputed"))
    status, again = get(server, f"/api/basins?{first_query}")
    assert status == 200 and again["x"][-1] == 2.5


def test_fractions_equal_the_library(server):
    status, shown = get(server, f"/api/fractions?{FRACTIONS}")
    assert status == 200, shown
    ref = jaxpend.global_continuation(
        jaxpend.DampedDrivenPendulum(),
        A=np.linspace(1.3, 1.38, 4),
        theta0=(-3.0, 3.0),
        v0=(-3.0, 3.0),
        samples=36,
        seed=2,
        threshold=0.3,
        max_periods=MAX_PERIODS,
        quiet=True,
    )
    np.testing.assert_array_equal(shown["x"], ref.parameters["A"])
    assert shown["attractor_ids"] == list(ref.attractor_ids)
    np.testing.assert_array_equal(shown["fractions"], ref.fractions)
    np.testing.assert_array_equal(shown["fraction_errors"], ref.fraction_errors)
    np.testing.assert_array_equal(shown["unsettled"], ref.unsettled)
    np.testing.assert_array_equal(shown["diverged"], ref.diverged)
    assert shown["events"] == [dict(e) for e in ref.events]
    assert shown["kinds"] == {str(i): sorted(k) for i, k in ref.kinds.items()}
    for k, i in enumerate(ref.attractor_ids):
        periods = {int(p) for p in ref.period[:, k] if np.isfinite(p)}
        assert shown["periods"][str(i)] == sorted(periods)
    # Every value's shares add up to one, unsettled and diverged included.
    total = np.sum(shown["fractions"], axis=1) + shown["unsettled"] + shown["diverged"]
    np.testing.assert_allclose(total, 1.0, rtol=0, atol=1e-12)


BAD = [
    ("/api/basins?" + BASINS.replace("nx=12", "nx=300"), "nx must be an integer in 2..256"),
    ("/api/basins?" + BASINS.replace("ny=12", "ny=1000"), "got 1000"),
    ("/api/basins?" + BASINS.replace("xmax=3", "xmax=-3"), "xmin must be < xmax"),
    ("/api/basins?" + BASINS.replace("ymin=-3", "ymin=abc"), "ymin must be a number, got 'abc'"),
    ("/api/basins?" + BASINS.replace("xmin=-3", "xmin=inf"), "xmin must be finite, got inf"),
    ("/api/basins?" + BASINS.replace("nx=12", "nx=x"), "nx must be an integer >= 2, got 'x'"),
    ("/api/basins?" + BASINS + "&zeta=1", "unknown parameter 'zeta' for model 'pendulum'"),
    ("/api/basins?" + BASINS + "&batch=8", "unknown parameter 'batch'"),
    ("/api/basins?" + BASINS + "&g=-1", "g must be > 0, got -1"),
    ("/api/basins?" + BASINS.replace("x=theta0", "x=A"), "unknown x 'A'; allowed: theta0, v0"),
    ("/api/basins?" + BASINS.replace("y=v0", "y=theta0"), "two different initial-state names"),
    ("/api/basins?" + BASINS + "&theta0=1", "given both as an axis and as a fixed value"),
    ("/api/basins?" + BASINS.replace("max_periods=400", "max_periods=5000"), "1..2000"),
    ("/api/fractions?" + FRACTIONS.replace("nx=4", "nx=500"), "nx must be an integer in 2..100"),
    ("/api/fractions?" + FRACTIONS.replace("samples=36", "samples=20000"), "1..10000, got 20000"),
    (
        "/api/fractions?"
        + FRACTIONS.replace("nx=4", "nx=100").replace("samples=36", "samples=9000"),
        "got 100 x 9000 = 900000",
    ),
    ("/api/fractions?" + FRACTIONS.replace("v0max=3", "v0max=-4"), "v0min must be < v0max"),
    ("/api/fractions?" + FRACTIONS.replace("&v0max=3", ""), "v0min and v0max must be given"),
    (
        "/api/fractions?" + FRACTIONS.replace("theta0min=-3&theta0max=3&v0min=-3&v0max=3&", ""),
        "need a box: give theta0min/theta0max, v0min/v0max",
    ),
    ("/api/fractions?" + FRACTIONS.replace("x=A", "x=theta0"), "unknown x 'theta0'; allowed: g,"),
    ("/api/fractions?" + FRACTIONS.replace("threshold=0.3", "threshold=-1"), "threshold must"),
    ("/api/fractions?" + FRACTIONS.replace("threshold=0.3", "threshold=nan"), "threshold must"),
    ("/api/fractions?" + FRACTIONS.replace("seed=2", "seed=two"), "seed must be an integer >= 0"),
    ("/api/fractions?" + FRACTIONS.replace("xmin=1.3", "xmin=1.3e"), "xmin must be a number"),
    ("/api/fractions?" + FRACTIONS + "&v0=1", "given both as an axis and as a fixed value"),
    ("/api/fractions?" + FRACTIONS + "&checkpoint=/tmp/x", "unknown parameter 'checkpoint'"),
]


@pytest.mark.parametrize("path, message", BAD, ids=[m[:30] for _, m in BAD])
def test_bad_requests_get_400_and_the_message(server, path, message):
    status, body = get(server, path)
    assert status == 400, body
    assert message in body["error"], body["error"]


def test_bad_requests_start_nothing_and_write_nothing(server, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    before = get(server, "/api/progress")[1]["generation"]
    for path, _ in BAD:
        assert get(server, path)[0] == 400
    assert get(server, "/api/progress")[1]["generation"] == before
    assert list(tmp_path.iterdir()) == []


def test_models_list_the_attractor_views(server):
    status, models = get(server, "/api/models")
    assert status == 200
    assert models["limits"]["attractors"]["grid"] == 256
    assert models["defaults"]["duffing"]["fractions"]["axis"] == ["gamma", 0.1, 0.4]
    assert "orbit" in models["defaults"]["pendulum"]
