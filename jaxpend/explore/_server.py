"""The explorer's HTTP server: the page, its static files and a JSON API.

Routes (all GET; nothing a request sends is written anywhere or run):

- `/` the page; `/static/<name>` its files, from a fixed list (`STATIC`), and
  plotly.js from the installed `plotly` package.
- `/api/models`: every model's fields, initial state and defaults, and the limits.
- `/api/orbit?...`, `/api/map?...`: a window (see `_requests.py` for the query), as
  JSON. A window superseded by a newer one answers 409.
- `/api/basins?...`, `/api/fractions?...`: the attractor views (see `_attractors.py`):
  the initial-state plane labelled by attractor, and basin fractions over a parameter.
- `/api/point?...`: a clicked point's section, portrait, time series, spectrum, period.
- `/api/progress`: the running window's chunks done.
- `/api/download.npz?view=orbit|map&...`: the window's arrays with the CLI's keys,
  written into memory; `/api/download.nc?...` the same as a labelled netCDF-4 file,
  where the extra `jaxpend[xarray]` is installed (`/api/models` lists the formats).

Bad requests answer 400 with `{"error": message}`; the message is the library's.
"""

import functools
import http.server
import importlib.resources
import json
import os
import socket
import threading
import time
import traceback
import webbrowser
from urllib.parse import urlsplit

import numpy as np

from .._core.errors import InputError
from . import _attractors, _engine, _requests
from ._service import Service, Superseded, npz_bytes

__all__ = ["make_server", "serve", "STATIC"]

# The page's files (in this package's static/ folder) and their content types.
STATIC = {
    "index.html": "text/html; charset=utf-8",
    "explore.js": "text/javascript; charset=utf-8",
    "attractors.js": "text/javascript; charset=utf-8",
    "explore.css": "text/css; charset=utf-8",
}


@functools.cache
def _static(name: str) -> bytes:
    if name == "plotly.min.js":
        return _plotly_js()
    return importlib.resources.files(__package__).joinpath("static", name).read_bytes()


def _plotly_js() -> bytes:
    """plotly.js as the `plotly` pip package ships it (nothing is fetched at run time)."""
    try:
        import plotly
    except ImportError:
        raise RuntimeError(
            "the explorer draws with plotly.js from the plotly package: "
            "pip install 'jaxpend[explore]'"
        ) from None
    path = os.path.join(os.path.dirname(plotly.__file__), "package_data", "plotly.min.js")
    with open(path, "rb") as file:
        return file.read()


def download_formats() -> list[str]:
    """The download formats this server offers: npz, and netCDF with the extra."""
    import importlib.util

    extra = all(importlib.util.find_spec(m) for m in ("xarray", "h5netcdf", "h5py"))
    return ["npz", "nc"] if extra else ["npz"]


def _json_orbit(request: _requests.OrbitRequest, arrays: dict) -> dict:
    """What the orbit view shows: the density of `component`'s samples, per column."""
    samples = np.asarray(arrays[request.component], float)
    x = np.asarray(arrays[request.axis], float)
    entry = _engine.catalog()[request.model]
    if request.ylo is not None:
        ylo, yhi = request.ylo, request.yhi
    elif request.component in entry["angles"]:
        ylo, yhi = -np.pi, np.pi
    else:
        finite = samples[np.isfinite(samples)]
        ylo, yhi = (float(finite.min()), float(finite.max())) if finite.size else (-1.0, 1.0)
        if not ylo < yhi:
            ylo, yhi = ylo - 0.5, yhi + 0.5
    density = orbit_density(samples, ylo, yhi, request.bins)
    return {
        "view": "orbit",
        "axis": request.axis,
        "component": request.component,
        "x": x.tolist(),
        "y_edges": np.linspace(ylo, yhi, request.bins + 1).tolist(),
        "density": density.T.tolist(),  # rows: y bins, columns: x
        **_per_point(arrays),
    }


def orbit_density(samples: np.ndarray, lo: float, hi: float, bins: int) -> np.ndarray:
    """Samples per bin of [lo, hi] for each column: (n_columns, bins), int32.

    Each column's samples are counted in `bins` equal bins (the last one closed), the
    way `np.histogram(samples[i], bins, (lo, hi))` counts them; samples outside the
    window or not finite are not counted.
    """
    samples = np.asarray(samples, float)
    n = samples.shape[0]
    with np.errstate(invalid="ignore"):
        index = np.floor((samples - lo) / (hi - lo) * bins)
    index = np.where(samples == hi, bins - 1, index)
    inside = np.isfinite(index) & (index >= 0) & (index < bins)
    rows = np.broadcast_to(np.arange(n)[:, None], samples.shape)[inside]
    flat = rows * bins + index[inside].astype(np.int64)
    return np.bincount(flat, minlength=n * bins).reshape(n, bins).astype(np.int32)


def _per_point(arrays: dict) -> dict:
    """The per-point arrays both views draw: period, winding, status, and lambda_max
    when the sweep computed it (None where not finite)."""
    names = ("period", "winding", "status", "lambda_max")
    return {name: _engine.finite_or_none(arrays[name]) for name in names if name in arrays}


def _json_map(request: _requests.MapRequest, arrays: dict) -> dict:
    return {
        "view": "map",
        "axis_x": request.axis_x,
        "axis_y": request.axis_y,
        "x": np.asarray(arrays[request.axis_x], float).tolist(),
        "y": np.asarray(arrays[request.axis_y], float).tolist(),
        **_per_point(arrays),
    }


def _json_point(request: _requests.PointRequest, result: dict) -> dict:
    entry = _engine.catalog()[request.model]
    states = entry["state_names"]
    ys = np.asarray(result["ys"], float)
    wrapped = ys.copy()
    jumps = np.zeros(ys.shape[1] - 1, bool)
    for name in entry["angles"]:
        i = states.index(name)
        wrapped[i] = (ys[i] + np.pi) % (2 * np.pi) - np.pi
        jumps |= np.abs(np.diff(wrapped[i])) > np.pi
    # A gap (NaN, drawn as a break) where a wrapped angle jumps by 2 pi, so that the
    # portrait's lines do not cross the plot.
    portrait = np.insert(wrapped, np.flatnonzero(jumps) + 1, np.nan, axis=1)
    return {
        "view": "point",
        "model": request.model,
        "values": request.values,
        "state_names": states,
        "angles": entry["angles"],
        "period": int(result["period"]),
        "spectrum": _engine.finite_or_none(result["spectrum"]),
        "section": _engine.finite_or_none(result["section"]),
        "ts": _engine.finite_or_none(result["ts"]),
        "series": _engine.finite_or_none(ys),
        "portrait": _engine.finite_or_none(portrait),
        "drive_period": result["drive_period"],
    }


class _Handler(http.server.BaseHTTPRequestHandler):
    server_version = "jaxpend-explore"
    service: Service  # set by make_server on a subclass
    quiet = True

    def log_message(self, format, *args):  # noqa: A002 - BaseHTTPRequestHandler's name
        if not self.quiet:
            super().log_message(format, *args)

    def do_GET(self):  # noqa: N802 - BaseHTTPRequestHandler's name
        try:
            self._route()
        except BrokenPipeError:  # the page went away (e.g. a superseded fetch aborted)
            pass
        except Exception:  # a bug: answer 500 and keep serving
            traceback.print_exc()
            self._json(500, {"error": "internal error (see the server's log)"})

    def do_POST(self):  # noqa: N802
        self._json(405, {"error": "only GET requests are served"})

    do_PUT = do_DELETE = do_PATCH = do_POST  # noqa: N815

    def _route(self):
        try:
            parts = urlsplit(self.path)
        except ValueError as error:
            return self._json(400, {"error": f"malformed URL: {error}"})
        path, query = parts.path, parts.query
        if path == "/favicon.ico":
            return self._bytes(204, b"", "image/x-icon", cache=True)
        if path in ("/", "/index.html"):
            return self._bytes(200, _static("index.html"), STATIC["index.html"])
        if path.startswith("/static/"):
            name = path[len("/static/") :]
            if name in STATIC:
                return self._bytes(200, _static(name), STATIC[name], cache=True)
            if name == "plotly.min.js":
                return self._bytes(200, _static(name), "text/javascript; charset=utf-8", cache=True)
            return self._json(404, {"error": f"no such file {name[:60]!r}"})
        routes = {
            "/api/models": self._models,
            "/api/orbit": self._orbit,
            "/api/map": self._map,
            "/api/point": self._point,
            "/api/basins": self._basins,
            "/api/fractions": self._fractions,
            "/api/progress": self._progress,
            "/api/download.npz": self._download,
            "/api/download.nc": self._download_netcdf,
        }
        if path not in routes:
            return self._json(404, {"error": f"no such page {path[:60]!r}"})
        try:
            return routes[path](query)
        except Superseded:
            return self._json(409, {"error": "superseded by a newer request"})
        except ValueError as error:
            message = str(error).splitlines()[0] if str(error) else type(error).__name__
            return self._json(400, {"error": message})

    def _models(self, query):
        return self._json(
            200,
            {
                "models": _engine.catalog(),
                "limits": {
                    "transient": 0,
                    "samples": 2,
                    "resolution": 2,
                    "bins": _requests.MAX_BINS,
                    "attractors": _attractors.LIMITS,
                },
                "defaults": {
                    name: {
                        **_requests.DEFAULT_VIEWS.get(name, {}),
                        **_attractors.DEFAULT_ATTRACTOR_VIEWS.get(name, {}),
                    }
                    for name in _engine.catalog()
                },
                "chunks": {"orbit": self.service.orbit_chunk, "map": self.service.map_chunk},
                "formats": download_formats(),
            },
        )

    def _computed(self, kind, query, compute, to_json):
        """Parse a `kind` request, compute it, and answer its JSON with the seconds taken."""
        request = _requests.parse(kind, query)
        start = time.perf_counter()
        out = to_json(request, compute(request))
        out["seconds"] = time.perf_counter() - start
        return self._json(200, out)

    def _orbit(self, query):
        return self._computed("orbit", query, self.service.orbit, _json_orbit)

    def _map(self, query):
        return self._computed("map", query, self.service.map, _json_map)

    def _point(self, query):
        return self._computed("point", query, self.service.point, _json_point)

    def _attractor_view(self, kind, query, compute, to_json):
        """Parse an attractor view's request, run it as one library call (`Service.whole`)
        and answer its JSON with the seconds taken."""
        request = _attractors.parse_attractors(kind, query)
        start = time.perf_counter()
        result = self.service.whole(kind, request, compute, total=request.members)
        out = to_json(request, result)
        out["seconds"] = time.perf_counter() - start
        return self._json(200, out)

    def _basins(self, query):
        return self._attractor_view("basins", query, _attractors.basins, _attractors.basins_json)

    def _fractions(self, query):
        return self._attractor_view(
            "fractions", query, _attractors.fractions, _attractors.fractions_json
        )

    def _progress(self, query):
        return self._json(200, self.service.progress())

    def _download(self, query, kind="npz"):
        q = _requests.parse_query(query)
        view = q.get("view", "orbit")
        if view not in ("orbit", "map"):
            raise InputError(f"unknown view {view[:40]!r}; allowed: orbit, map")
        request = _requests.parse(view, query)
        arrays = self.service.arrays_for(request)
        if kind == "nc":
            from .._engine.result_files import netcdf_bytes

            data = netcdf_bytes(arrays)
        else:
            data = npz_bytes(arrays)
        return self._bytes(
            200,
            data,
            "application/octet-stream",
            disposition=f'attachment; filename="{view}.{kind}"',
        )

    def _download_netcdf(self, query):
        return self._download(query, "nc")

    def _json(self, status: int, payload: dict):
        body = json.dumps(payload, allow_nan=False).encode()
        return self._bytes(status, body, "application/json")

    def _bytes(self, status, body, content_type, *, cache=False, disposition=None):
        self.send_response(status)
        self.send_header("Content-Type", content_type)
        self.send_header("Content-Length", str(len(body)))
        self.send_header("Cache-Control", "max-age=3600" if cache else "no-store")
        self.send_header("X-Content-Type-Options", "nosniff")
        if disposition:
            self.send_header("Content-Disposition", disposition)
        self.end_headers()
        self.wfile.write(body)


class _Server(http.server.ThreadingHTTPServer):
    daemon_threads = True


def make_server(
    host: str = "127.0.0.1", port: int = 8050, *, service: Service | None = None, quiet: bool = True
) -> http.server.ThreadingHTTPServer:
    """The explorer's server bound to `host:port` (port 0: any free port), not started.

    **Arguments:** `host` (default 127.0.0.1, this machine only); `port` (8050);
    `service` (default a new `Service`); `quiet` (no request log).

    **Returns:** a `ThreadingHTTPServer`; `serve_forever()` runs it, `server_address`
    says where it listens.
    """
    handler = type("Handler", (_Handler,), {"service": service or Service(), "quiet": quiet})
    # An IPv6 address (it has colons) needs an IPv6 socket; names and IPv4 take IPv4.
    family = socket.AF_INET6 if ":" in host else socket.AF_INET
    server_class = type("Server", (_Server,), {"address_family": family})
    return server_class((host, port), handler)


def serve(
    host: str = "127.0.0.1", port: int = 8050, *, open_browser: bool = False, quiet: bool = True
) -> None:
    """Run the explorer until Ctrl-C, printing its URL (see `make_server`)."""
    _plotly_js()  # a missing extra is reported before the server starts
    service = Service()
    server = make_server(host, port, service=service, quiet=quiet)
    # The first click's programs compile while the page loads (the first window's
    # compile is the page's first request anyway).
    entry = _engine.catalog()["pendulum"]
    threading.Thread(
        target=service.warm_up,
        args=("pendulum", {**entry["parameters"], **entry["initial_state"]}),
        kwargs={"transient": 300, "samples": 200},
        daemon=True,
    ).start()
    shown = {"": "127.0.0.1", "0.0.0.0": "127.0.0.1", "::": "[::1]"}.get(host, host)
    if ":" in shown and not shown.startswith("["):
        shown = f"[{shown}]"
    url = f"http://{shown}:{server.server_address[1]}/"
    print(f"jaxpend explore: serving on {url} (Ctrl-C stops)", flush=True)
    if open_browser:
        threading.Timer(0.5, webbrowser.open, args=(url,)).start()
    try:
        server.serve_forever()
    except KeyboardInterrupt:
        pass
    finally:
        server.server_close()
