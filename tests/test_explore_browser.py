"""The explorer in a real browser: headless Chromium (Debian's package) via Playwright.

The page is loaded from a server running in a thread of this process; the test drags a
rectangle to zoom, clicks a point, switches to the map, types a bad value, and goes back
in the zoom history, checking each time that what is shown changed and that its numbers
equal the library's own results for the same window. Skipped, with the reason, where
Chromium or Playwright is missing (`.ci/run` installs both).

`JAXPEND_EXPLORE_FIGURES=docs/figures` also writes the screenshots of docs/explore.md
(at larger, documentation-sized windows).
"""

import os
import shutil
import threading

import numpy as np
import pytest

CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
if not os.path.exists(CHROMIUM):
    pytest.skip(
        "no Chromium (apt-get install chromium) for the browser tests", allow_module_level=True
    )
sync_api = pytest.importorskip(
    "playwright.sync_api", reason="no Playwright (pip install playwright) for the browser tests"
)
pytest.importorskip("plotly", reason="the explorer's page needs the explore extra (plotly)")

import jaxpend  # noqa: E402
from jaxpend.explore import _service, make_server  # noqa: E402

FIGURES = os.environ.get("JAXPEND_EXPLORE_FIGURES")
if FIGURES:  # the documentation's windows
    TRANSIENT, SAMPLES, NX, NMAP = 300, 200, 800, 96
    CHUNKS = {"orbit_chunk": _service.ORBIT_CHUNK, "map_chunk": _service.MAP_CHUNK}
else:  # small and quick; the comparisons hold at any size
    # The sweep settings and chunks of tests/test_explore_api.py, so that a test process
    # running both compiles each program once.
    TRANSIENT, SAMPLES, NX, NMAP = 20, 16, 48, 8
    CHUNKS = {"orbit_chunk": 16, "map_chunk": 32}
SWEEP = f"transient={TRANSIENT}&samples={SAMPLES}"


@pytest.fixture(scope="module")
def base():
    httpd = make_server("127.0.0.1", 0, service=_service.Service(**CHUNKS))
    threading.Thread(target=httpd.serve_forever, daemon=True).start()
    yield f"http://127.0.0.1:{httpd.server_address[1]}"
    httpd.shutdown()
    httpd.server_close()


@pytest.fixture(scope="module")
def page(base):
    with sync_api.sync_playwright() as playwright:
        browser = playwright.chromium.launch(executable_path=CHROMIUM, args=["--no-sandbox"])
        page = browser.new_page(viewport={"width": 1500, "height": 850})
        errors = []
        page.on("pageerror", lambda error: errors.append(str(error)))
        page.errors = errors
        yield page
        browser.close()


def wait_for_view(page, previous_seq=None):
    """Wait until the page shows the result of its latest request."""
    page.wait_for_function(
        "(s) => window.explore && explore.seq > 0 && !explore.busy && explore.seq !== s"
        " && (explore.shownSeq === explore.seq || explore.error !== '')",
        arg=previous_seq if previous_seq is not None else -1,
        timeout=120_000,
    )
    state = page.evaluate(
        "({query: explore.query, result: explore.result, seq: explore.seq, error: explore.error})"
    )
    assert state["error"] == "", state["error"]
    return state


def library(query):
    """The library's own result for the window of a page query."""
    common = dict(transient=int(query["transient"]), samples=int(query["samples"]))
    if query["view"] == "orbit":
        return jaxpend.bifurcation(
            jaxpend.DampedDrivenPendulum(),
            lyapunov=query.get("lyapunov") != "0",
            A=np.linspace(float(query["xmin"]), float(query["xmax"]), int(query["nx"])),
            chunk_size=CHUNKS["orbit_chunk"],
            **common,
        )
    nx = int(query["nx"])
    rows = -(-CHUNKS["map_chunk"] // nx)  # the server's blocks of rows
    return jaxpend.period_map(
        jaxpend.DampedDrivenPendulum(),
        lyapunov=query.get("lyapunov") == "1",
        A=np.linspace(float(query["ymin"]), float(query["ymax"]), int(query["ny"])),
        omega=np.linspace(float(query["xmin"]), float(query["xmax"]), nx),
        chunk_size=rows * nx,
        **common,
    )


def plot_box(page):
    """The main plot's drawing area (Plotly's drag layer) in page pixels."""
    return page.locator("#plot .nsewdrag").first.bounding_box()


def shot(page, name):
    if FIGURES:
        page.wait_for_timeout(500)
        page.screenshot(path=os.path.join(FIGURES, f"explore_{name}.png"))


def test_zoom_click_map_and_history(base, page):
    page.goto(f"{base}/?view=orbit&model=pendulum&x=A&xmin=1.3&xmax=1.5&nx={NX}&{SWEEP}")
    first = wait_for_view(page)
    ref = library(first["query"])
    np.testing.assert_array_equal(first["result"]["x"], ref.axes["A"])
    np.testing.assert_array_equal(first["result"]["period"], ref.period)
    np.testing.assert_array_equal(np.asarray(first["result"]["lambda_max"], float), ref.lambda_max)

    # Drag a rectangle over the middle of the diagram: the window is recomputed.
    box = plot_box(page)
    x0, x1 = box["x"] + 0.55 * box["width"], box["x"] + 0.85 * box["width"]
    y0, y1 = box["y"] + 0.05 * box["height"], box["y"] + 0.6 * box["height"]
    page.mouse.move(x0, y0)
    page.mouse.down()
    page.mouse.move((x0 + x1) / 2, (y0 + y1) / 2, steps=5)
    page.mouse.move(x1, y1, steps=5)
    page.mouse.up()
    zoomed = wait_for_view(page, first["seq"])
    q = zoomed["query"]
    assert 1.3 < float(q["xmin"]) < float(q["xmax"]) < 1.5
    assert len(zoomed["result"]["x"]) == NX  # the view's resolution, in the new window
    assert zoomed["result"]["x"][0] == pytest.approx(float(q["xmin"]), abs=0)
    ref = library(q)
    np.testing.assert_array_equal(zoomed["result"]["period"], ref.period)
    np.testing.assert_array_equal(np.asarray(zoomed["result"]["lambda_max"], float), ref.lambda_max)
    ylo, yhi = float(q["ymin"]), float(q["ymax"])
    bins = int(q.get("bins") or 300)
    counts = np.array([np.histogram(row, bins, (ylo, yhi))[0] for row in ref.theta])
    np.testing.assert_array_equal(np.asarray(zoomed["result"]["density"]).T, counts)
    assert "xmin=" + q["xmin"] in page.url  # the address reproduces the view

    # Click a point of the diagram: its orbit is shown beside it.
    page.mouse.click(box["x"] + 0.5 * box["width"], box["y"] + 0.5 * box["height"])
    page.wait_for_function("explore.point !== null", timeout=120_000)
    point = page.evaluate("explore.point")
    A = point["values"]["A"]
    assert float(q["xmin"]) <= A <= float(q["xmax"])
    model = jaxpend.DampedDrivenPendulum(A=A)
    y0 = (point["values"]["theta0"], point["values"]["v0"])  # as the server passes it
    spectrum = jaxpend.tangent_lyapunov(model, y0, periods=SAMPLES, transient=TRANSIENT)
    np.testing.assert_array_equal(point["spectrum"], np.asarray(spectrum.exponents))
    shown = page.inner_text("#point-info")
    assert f"{point['spectrum'][0]:.5f}" in shown and "period" in shown
    assert page.locator("#portrait .scatterlayer .trace").count() == 1
    shot(page, "orbit")

    # Back in the zoom history: the first window again, recomputed.
    page.click("#back")
    back = wait_for_view(page, zoomed["seq"])
    assert back["query"]["xmin"] == first["query"]["xmin"]
    assert back["result"]["x"] == first["result"]["x"]
    assert back["result"]["period"] == first["result"]["period"]

    # Two zooms in quick succession: the latest wins, and only it enters the history.
    page.evaluate("explore.zoom(1.40, 1.45); explore.zoom(1.41, 1.44)")
    latest = wait_for_view(page, back["seq"] + 1)
    assert (latest["query"]["xmin"], latest["query"]["xmax"]) == ("1.41", "1.44")
    assert latest["result"]["x"][0] == 1.41 and latest["result"]["x"][-1] == 1.44
    assert "xmin=1.41" in page.url

    # A bad value typed in the panel: the server's message is shown, nothing else changes.
    page.fill("#nx", "abc")
    page.click("#compute")
    page.wait_for_function("explore.error !== ''", timeout=60_000)
    assert "nx must be an integer >= 2, got 'abc'" in page.inner_text("#message")

    # An address the page cannot show: the server's message, over the default view.
    page.goto(f"{base}/?view=orbit&model=rocket&x=A")
    page.wait_for_function("explore.error !== ''", timeout=60_000)
    assert "unknown model 'rocket'; allowed: pendulum" in page.inner_text("#message")

    # The map, zoomed with the page's zoom control, equals the library's map.
    page.goto(
        f"{base}/?view=map&model=pendulum&x=omega&xmin=0.5&xmax=0.8&nx={NMAP}"
        f"&y=A&ymin=1.0&ymax=1.5&ny={NMAP}&lyapunov=1&observable=lambda_max&{SWEEP}"
    )
    shown_map = wait_for_view(page)
    ref = library(shown_map["query"])
    np.testing.assert_array_equal(shown_map["result"]["period"], ref.period)
    np.testing.assert_array_equal(
        np.asarray(shown_map["result"]["lambda_max"], float), ref.lambda_max
    )
    page.evaluate("explore.zoom(0.6, 0.7, 1.2, 1.4)")
    zoomed_map = wait_for_view(page, shown_map["seq"])
    ref = library(zoomed_map["query"])
    assert zoomed_map["result"]["x"][0] == 0.6 and zoomed_map["result"]["y"][-1] == 1.4
    np.testing.assert_array_equal(zoomed_map["result"]["period"], ref.period)
    box = plot_box(page)
    page.mouse.click(box["x"] + 0.3 * box["width"], box["y"] + 0.3 * box["height"])
    page.wait_for_function("explore.point && explore.point.values.omega >= 0.6", timeout=120_000)
    shot(page, "map")

    # Another colour of the same map: drawn from the result the page has, not recomputed.
    page.select_option("#observable", "period")
    page.wait_for_function("explore.query.observable === 'period'", timeout=10_000)
    assert page.evaluate("explore.seq") == zoomed_map["seq"]
    ticks = page.evaluate(
        "Array.from(document.querySelectorAll('#plot .colorbar text'), t => t.textContent)"
    )
    assert "none" in ticks and "2" in ticks
    shot(page, "map_period")
    assert page.errors == []


def test_basins_view_shows_the_image_and_its_legend(base, page):
    """The basins view of a 12 x 12 grid (tests/test_explore_attractors.py's): the image
    and its legend appear, the labels are the library's, and a zoom recomputes them on
    the sub-box; the colours of the attractors found again are kept."""
    grid = "x=theta0&nx=12&y=v0&ny=12&max_periods=400&A=1.35"
    page.goto(f"{base}/?view=basins&model=pendulum&{grid}&xmin=-3&xmax=3&ymin=-3&ymax=3")
    shown = wait_for_view(page)

    def reference(q):
        return jaxpend.find_attractors(
            jaxpend.DampedDrivenPendulum(A=1.35),
            theta0=np.linspace(float(q["xmin"]), float(q["xmax"]), 12),
            v0=np.linspace(float(q["ymin"]), float(q["ymax"]), 12),
            max_periods=400,
        )

    ref = reference(shown["query"])
    np.testing.assert_array_equal(np.asarray(shown["result"]["labels"]).T, ref.labels)
    assert page.locator("#plot .heatmaplayer image").count() == 1  # the image
    legend = page.inner_text("#legend")
    assert page.locator("#legend .item").count() == len(ref.attractors) + 2
    a = ref.attractors[0]
    assert f"1: P1, winding {a.winding:+d}: {100 * a.fraction:.1f} ± " in legend
    assert "unsettled: 0.0 %" in legend and "diverged: 0.0 %" in legend
    colours = sorted(page.evaluate("explore.basinColours.refs.map(r => [r.winding, r.slot])"))

    page.evaluate("explore.zoom(-1, 0.5, 0, 2)")
    zoomed = wait_for_view(page, shown["seq"])
    np.testing.assert_array_equal(
        np.asarray(zoomed["result"]["labels"]).T, reference(zoomed["query"]).labels
    )
    assert "xmin=-1&xmax=0.5" in page.url
    assert (
        sorted(page.evaluate("explore.basinColours.refs.map(r => [r.winding, r.slot])")) == colours
    )
    assert page.errors == []
