// jaxpend explore: the page. Every view is a URL query (?view=orbit&model=...), the same
// one the API takes, so the page's address reproduces what is shown and the browser's
// history is the zoom history. Drawing is plotly.js (served from the plotly package).
"use strict";

const $ = (id) => document.getElementById(id);
const VIEWS = ["orbit", "map", "basins", "fractions"];
const explore = {
  formats: [], basinColours: null,
  models: null, defaults: null, query: null, result: null, point: null,
  busy: false, seq: 0, shownSeq: 0, pointSeq: 0, error: "", controller: null,
};
window.explore = explore;

// ---------------------------------------------------------------- the panel <-> query

function entry(model) { return explore.models[model]; }
function names(model) {
  const e = entry(model);
  return [...Object.keys(e.parameters), ...Object.keys(e.initial_state)];
}
function defaultValue(model, name) {
  const e = entry(model);
  return name in e.parameters ? e.parameters[name] : e.initial_state[name];
}

function defaultQuery(model, view) {
  const d = explore.defaults[model] || {};
  const all = names(model);
  const around = (name) => {
    const v = defaultValue(model, name);
    return v !== 0 ? [0.5 * v, 1.5 * v] : [-1, 1];
  };
  const q = { view, model, transient: String(d.transient || 300), samples: "200" };
  if (view === "basins" || view === "fractions") return defaultAttractorQuery(model, view);
  if (view === "orbit") {
    const x = d.orbit ? d.orbit[0] : all[0];
    const [lo, hi] = d.orbit ? [d.orbit[1], d.orbit[2]] : around(x);
    Object.assign(q, { x, xmin: String(lo), xmax: String(hi), nx: "500", bins: "300",
                       component: entry(model).state_names[0], lyapunov: "1" });
  } else {
    const m = d.map || [all[1] || all[0], ...around(all[1] || all[0]), all[0], ...around(all[0])];
    Object.assign(q, { x: m[0], xmin: String(m[1]), xmax: String(m[2]), nx: "64",
                       y: m[3], ymin: String(m[4]), ymax: String(m[5]), ny: "64",
                       observable: "period", lyapunov: "0" });
  }
  return q;
}

// The names the panel disables as "(axis)" or "(box)" in view q.
function axesOf(q) {
  if (q.view === "orbit") return [q.x];
  if (q.view === "fractions") {
    return [q.x, ...Object.keys(entry(q.model).initial_state).filter((s) => (q[s + "min"] ?? "") !== "")];
  }
  return [q.x, q.y];
}

function queryString(q) {
  const p = new URLSearchParams();
  for (const [k, v] of Object.entries(q)) if (v !== "" && v !== undefined && v !== null) p.set(k, v);
  return p.toString();
}

function fillSelect(select, options, value) {
  select.innerHTML = "";
  for (const name of options) {
    const o = document.createElement("option");
    o.value = o.textContent = name;
    select.appendChild(o);
  }
  if (value !== undefined && value !== null) select.value = value;
}

// Show a query in the panel (the panel is the query's editor).
function showQuery(q) {
  const model = q.model;
  document.body.className = q.view;
  for (const view of VIEWS) $("view-" + view).checked = q.view === view;
  document.querySelectorAll("[data-views]").forEach((el) => {
    el.hidden = !el.dataset.views.split(" ").includes(q.view) ||
      (el.id === "download-nc" && !explore.formats.includes("nc"));
  });
  $("model").value = model;
  const all = names(model);
  const states = Object.keys(entry(model).initial_state);
  const xNames = { basins: states, fractions: Object.keys(entry(model).parameters) }[q.view] || all;
  fillSelect($("x"), xNames, q.x);
  fillSelect($("y"), q.view === "basins" ? states : all, q.y);
  fillSelect($("component"), entry(model).state_names, q.component);
  $("xmin").value = q.xmin || ""; $("xmax").value = q.xmax || ""; $("nx").value = q.nx || "";
  $("transient").value = q.transient || ""; $("samples").value = q.samples || "";
  if (q.view === "orbit") {
    $("ymin").value = q.ymin || ""; $("ymax").value = q.ymax || ""; $("bins").value = q.bins || "300";
    $("lyapunov").checked = q.lyapunov !== "0";
  } else {
    $("ymin-map").value = q.ymin || ""; $("ymax-map").value = q.ymax || "";
    $("ny").value = q.ny || ""; $("observable").value = q.observable || "period";
  }
  if (q.view === "basins" || q.view === "fractions") {
    $("max_periods").value = q.max_periods || "";
    $("att-samples").value = q.samples || ""; $("seed").value = q.seed || "";
    $("threshold").value = q.threshold || "";
    $("transient").value = ""; $("samples").value = "";
  }
  const boxes = $("box");
  boxes.querySelectorAll(".axis").forEach((el) => el.remove());
  for (const name of states) {
    const row = document.createElement("div");
    row.className = "axis";
    row.textContent = name + " ";
    for (const end of ["min", "max"]) {
      const input = document.createElement("input");
      input.type = "text"; input.inputMode = "decimal"; input.id = `box-${name}${end}`;
      input.setAttribute("aria-label", `${name} ${end}`);
      input.value = q[name + end] || "";
      row.appendChild(input);
    }
    boxes.appendChild(row);
  }
  const box = $("fields");
  box.querySelectorAll(".field").forEach((el) => el.remove());
  const axes = axesOf(q);
  for (const name of all) {
    const label = document.createElement("label");
    label.className = "field";
    const unit = entry(model).units[name] || entry(model).units[name.replace(/0$/, "")] || "";
    label.title = unit;
    label.textContent = name + " ";
    const input = document.createElement("input");
    input.type = "text"; input.inputMode = "decimal"; input.id = "field-" + name;
    input.dataset.name = name;
    if (axes.includes(name)) {
      input.value = q.view === "fractions" && name !== q.x ? "(box)" : "(axis)";
      input.disabled = true;
    }
    else input.value = name in q ? q[name] : String(defaultValue(model, name));
    label.appendChild(input);
    box.appendChild(label);
  }
}

// Read the panel back into a query (text is sent as typed: the server checks it).
function readPanel() {
  const view = VIEWS.find((v) => $("view-" + v).checked) || "orbit";
  const model = $("model").value;
  const q = { view, model, x: $("x").value, xmin: $("xmin").value.trim(),
              xmax: $("xmax").value.trim(), nx: $("nx").value.trim() };
  if (view === "orbit" || view === "map") {
    Object.assign(q, { transient: $("transient").value.trim(), samples: $("samples").value.trim() });
  } else {
    q.max_periods = $("max_periods").value.trim();
  }
  if (view === "basins") {
    Object.assign(q, { y: $("y").value, ymin: $("ymin-map").value.trim(),
                       ymax: $("ymax-map").value.trim(), ny: $("ny").value.trim() });
  } else if (view === "fractions") {
    Object.assign(q, { samples: $("att-samples").value.trim(), seed: $("seed").value.trim(),
                       threshold: $("threshold").value.trim() });
    for (const name of Object.keys(entry(model).initial_state)) {
      q[name + "min"] = $(`box-${name}min`).value.trim();
      q[name + "max"] = $(`box-${name}max`).value.trim();
    }
  } else if (view === "orbit") {
    Object.assign(q, { component: $("component").value, ymin: $("ymin").value.trim(),
                       ymax: $("ymax").value.trim(), bins: $("bins").value.trim(),
                       lyapunov: $("lyapunov").checked ? "1" : "0" });
  } else {
    const observable = $("observable").value;
    Object.assign(q, { y: $("y").value, ymin: $("ymin-map").value.trim(),
                       ymax: $("ymax-map").value.trim(), ny: $("ny").value.trim(), observable,
                       lyapunov: observable === "lambda_max" ? "1" : "0" });
  }
  const axes = axesOf(q);
  document.querySelectorAll("#fields input").forEach((input) => {
    const name = input.dataset.name;
    if (!axes.includes(name) && String(defaultValue(model, name)) !== input.value.trim())
      q[name] = input.value.trim();
  });
  return q;
}

function apiQuery(q) {
  const copy = { ...q };
  delete copy.observable;
  delete copy.view;
  return queryString(copy);
}

// ---------------------------------------------------------------- messages, progress

function setMessage(text) {
  explore.error = text || "";
  $("message").textContent = explore.error;
}

function setBusy(busy, text) {
  explore.busy = busy;
  $("progress").hidden = !busy;
  $("status-text").textContent = text || "";
}

async function pollProgress(seq) {
  while (explore.seq === seq && explore.busy) {
    try {
      const p = await (await fetch("/api/progress")).json();
      if (explore.seq === seq && explore.busy && p.total) {
        $("progress").max = p.total; $("progress").value = p.done;
        // An attractor view is one library call: no count of points done until it ends.
        $("status-text").textContent = p.view === "basins" || p.view === "fractions"
          ? `searching from ${p.total} initial states (one run)`
          : `computing ${p.done} / ${p.total} points`;
      }
    } catch (e) { /* the next poll tries again */ }
    await new Promise((r) => setTimeout(r, 150));
  }
}

// ---------------------------------------------------------------- views

// Compute and show the view of query `q`; once shown, push it on the history (or, with
// push false, replace the current entry: the first view, and back and forward).
async function load(q, { push = true, retries = 3 } = {}) {
  const seq = ++explore.seq;
  if (explore.controller) explore.controller.abort();  // the latest view wins
  const controller = new AbortController();
  explore.controller = controller;
  explore.query = q;
  showQuery(q);
  setMessage("");
  setBusy(true, "computing");
  pollProgress(seq);
  let response, body;
  try {
    response = await fetch(`/api/${q.view}?${apiQuery(q)}`, { signal: controller.signal });
    body = await response.json();
  } catch (e) {
    if (seq === explore.seq) { setBusy(false); setMessage(`request failed: ${e}`); }
    return;
  }
  if (seq !== explore.seq) return;  // a newer view was asked for meanwhile
  setBusy(false);
  // Superseded on the server although it is the page's latest: an older, aborted request
  // reached the server after it. Asking again supersedes that one (a few times at most:
  // two pages on one server would otherwise take turns forever).
  if (response.status === 409) {
    if (retries > 0) load(q, { push, retries: retries - 1 });
    else setMessage("superseded by another page's request on this server");
    return;
  }
  if (!response.ok) { setMessage(body.error || `HTTP ${response.status}`); return; }
  explore.result = body;
  const size = { map: () => `${body.x.length} x ${body.y.length} points`,
                 basins: () => `${body.x.length} x ${body.y.length} initial states`,
                 fractions: () => `${body.x.length} values x ${body.samples} initial states` };
  $("status-text").textContent = `${(size[q.view] || (() => `${body.x.length} points`))()} in ${body.seconds.toFixed(2)} s`;
  $("legend").hidden = q.view !== "basins";
  await DRAW[q.view](q, body);
  if (seq !== explore.seq) return;
  // Only a window that was shown enters the history (a superseded zoom does not).
  const url = "?" + queryString(q);
  if (push) history.pushState(q, "", url); else history.replaceState(q, "", url);
  $("link").href = url;
  explore.shownSeq = seq;  // what is drawn is this request's
}

const plotConfig = { displaylogo: false, doubleClick: false, responsive: true,
                     modeBarButtonsToRemove: ["autoScale2d", "resetScale2d", "toImage"] };

function drawOrbit(q, r) {
  const edges = r.y_edges;
  const centres = edges.slice(0, -1).map((e, i) => 0.5 * (e + edges[i + 1]));
  // log10(1 + count): a chaotic band (few samples per bin) stays visible beside a cycle.
  const z = r.density.map((row) => row.map((c) => Math.log10(1 + c)));
  const traces = [{
    type: "heatmap", x: r.x, y: centres, z, xaxis: "x", yaxis: "y", showscale: false,
    colorscale: [[0, "#ffffff"], [1e-6, "#b8bcc4"], [1, "#000000"]], zmin: 0,
    hoverinfo: "x+y",
  }];
  const withLyapunov = "lambda_max" in r;
  if (withLyapunov) {
    traces.push({ type: "scatter", mode: "lines", x: r.x, y: r.lambda_max, xaxis: "x",
                  yaxis: "y2", line: { width: 1, color: "#c03" }, name: "lambda_1",
                  hovertemplate: "%{x}<br>lambda_1 = %{y:.4f}<extra></extra>" });
  }
  const layout = {
    margin: { l: 60, r: 10, t: 30, b: 45 }, dragmode: "zoom", showlegend: false,
    title: { text: `${q.model}: ${r.component} after ${q.transient} periods, ${q.samples} samples`, font: { size: 13 } },
    xaxis: { title: { text: r.axis }, range: [r.x[0], r.x[r.x.length - 1]],
             anchor: withLyapunov ? "y2" : "y" },
    yaxis: { title: { text: r.component }, domain: withLyapunov ? [0.3, 1] : [0, 1],
             range: [edges[0], edges[edges.length - 1]] },
  };
  if (withLyapunov) {
    layout.yaxis2 = { title: { text: "lambda_1 (1/s)" }, domain: [0, 0.24], zeroline: true };
  }
  return Plotly.react("plot", traces, layout, plotConfig).then(bindPlot);
}

// Periods as classes with a colour each (0 = none found, in black), so that a period-2
// tongue does not blend into its period-1 neighbour as on a continuous scale.
const PERIOD_CLASSES = [["none", "#111111"], ["1", "#eeeeee"], ["2", "#4477aa"],
  ["3", "#66ccee"], ["4", "#228833"], ["5-7", "#ccbb44"], ["8", "#ee6677"], [">8", "#aa3377"]];
function periodClass(p) {
  if (p === null || p === 0) return 0;
  if (p <= 4) return p;
  if (p < 8) return 5;
  return p === 8 ? 6 : 7;
}

function drawMap(q, r) {
  const observable = q.observable || "period";
  let values = r[observable];
  if (values === undefined) { setMessage("lambda_1 needs lyapunov=1"); values = r.period; }
  const titles = { period: "period (none = no period up to samples / 2)",
                   lambda_max: "lambda_1 (1/s)", winding: "winding per cycle" };
  const trace = {
    type: "heatmap", x: r.x, y: r.y, customdata: values,
    hovertemplate: `${r.axis_x} = %{x}<br>${r.axis_y} = %{y}<br>${observable} = ` +
      (observable === "lambda_max" ? "%{customdata:.4f}" : "%{customdata}") + "<extra></extra>",
  };
  if (observable === "period") {
    const n = PERIOD_CLASSES.length;
    Object.assign(trace, {
      z: values.map((row) => row.map(periodClass)), zmin: -0.5, zmax: n - 0.5,
      colorscale: PERIOD_CLASSES.flatMap(([, c], i) => [[i / n, c], [(i + 1) / n, c]]),
      colorbar: { title: { text: "period" }, tickvals: [...Array(n).keys()],
                  ticktext: PERIOD_CLASSES.map(([t]) => t) },
    });
  } else {
    Object.assign(trace, {
      z: values, colorbar: { title: { text: observable === "lambda_max" ? "lambda_1" : observable } },
      // plotly's RdBu runs blue (low) to red (high): chaos (lambda_1 > 0) is red.
      colorscale: observable === "lambda_max" ? "RdBu" : "Viridis",
      zmid: observable === "lambda_max" ? 0 : undefined,
    });
  }
  const layout = {
    margin: { l: 60, r: 10, t: 30, b: 45 }, dragmode: "zoom",
    title: { text: `${q.model}: ${titles[observable]}`, font: { size: 13 } },
    xaxis: { title: { text: r.axis_x }, range: [r.x[0], r.x[r.x.length - 1]] },
    yaxis: { title: { text: r.axis_y }, range: [r.y[0], r.y[r.y.length - 1]] },
  };
  return Plotly.react("plot", [trace], layout, plotConfig).then(bindPlot);
}

const DRAW = { orbit: drawOrbit, map: drawMap, basins: drawBasins, fractions: drawFractions };

function bindPlot(gd) {
  if (gd._exploreBound) return;
  gd._exploreBound = true;
  gd.on("plotly_relayout", onRelayout);
  gd.on("plotly_click", (event) => {
    const p = event.points && event.points[0];
    if (p) click(p.x, p.y);
  });
}

// A dragged rectangle: recompute that window at the view's resolution.
function onRelayout(event) {
  const q = explore.query;
  if (!q || !("xaxis.range[0]" in event || "yaxis.range[0]" in event || "yaxis2.range[0]" in event)) return;
  const x0 = event["xaxis.range[0]"], x1 = event["xaxis.range[1]"];
  let y0 = event["yaxis.range[0]"], y1 = event["yaxis.range[1]"];
  zoom(x0 ?? Number(q.xmin), x1 ?? Number(q.xmax), y0, y1);
}

function fmt(v) { return String(Number(Number(v).toPrecision(8))); }

// The zoom control (also used by the tests): the new window [x0, x1] x [y0, y1].
function zoom(x0, x1, y0, y1) {
  const q = { ...explore.query };
  q.xmin = fmt(Math.min(x0, x1)); q.xmax = fmt(Math.max(x0, x1));
  // The fractions view's y is the share (0..1): its zoom is the parameter's alone.
  if (y0 !== undefined && y1 !== undefined && q.view !== "fractions") {
    q.ymin = fmt(Math.min(y0, y1)); q.ymax = fmt(Math.max(y0, y1));
  }
  return load(q);
}
explore.zoom = zoom;
explore.load = load;

// ---------------------------------------------------------------- a clicked point

async function click(x, y) {
  const q = explore.query;
  const values = {};
  document.querySelectorAll("#fields input").forEach((input) => {
    if (!input.disabled) values[input.dataset.name] = input.value.trim();
  });
  values[q.x] = fmt(x);
  if (q.view === "map" || q.view === "basins") values[q.y] = fmt(y);
  const pq = { model: q.model, transient: q.transient, samples: q.samples, ...values };
  const seq = ++explore.pointSeq;
  explore.point = null;
  $("point-info").textContent = `computing the orbit at ${q.x} = ${fmt(x)}` +
    (q.view === "map" || q.view === "basins" ? `, ${q.y} = ${fmt(y)}` : "");
  const response = await fetch(`/api/point?${queryString(pq)}`);
  const body = await response.json();
  if (seq !== explore.pointSeq) return;
  if (!response.ok) { setMessage(body.error || `HTTP ${response.status}`); return; }
  explore.point = body;
  drawPoint(body);
}
explore.click = click;

function drawPoint(p) {
  const [a, b] = p.state_names;
  const spectrum = p.spectrum.map((l) => (l === null ? "nan" : l.toFixed(5)));
  const where = Object.entries(p.values).map(([k, v]) => `${k} = ${fmt(v)}`).join(", ");
  $("point-info").textContent =
    `${p.model}: ${where}\nperiod ${p.period || "none found (0)"}\n` +
    `Lyapunov spectrum (1/s): ${spectrum.join(", ")}\n` +
    `(over ${explore.query.transient ? explore.query.samples : 200} periods after ` +
    `${explore.query.transient || 300}; ${p.seconds.toFixed(3)} s)`;
  const small = (title, x, y) => ({
    margin: { l: 45, r: 8, t: 24, b: 34 }, title: { text: title, font: { size: 12 } },
    xaxis: { title: { text: x } }, yaxis: { title: { text: y } }, showlegend: false,
  });
  const cfg = { displaylogo: false, responsive: true };
  Plotly.react("portrait", [{ type: "scatter", mode: "lines", x: p.portrait[0], y: p.portrait[1],
    line: { width: 1, color: "#246" }, connectgaps: false }], small("phase portrait", a + (p.angles.includes(a) ? " (wrapped)" : ""), b), cfg);
  Plotly.react("section", [{ type: "scatter", mode: "markers", x: p.section[0], y: p.section[1],
    marker: { size: 3, color: "#c03" } }], small("Poincare section (t = kT)", a, b), cfg);
  Plotly.react("series", [{ type: "scatter", mode: "lines", x: p.ts, y: p.series[0],
    line: { width: 1, color: "#246" } }], small("time series", "t (s)", a + (p.angles.includes(a) ? " (unwrapped)" : "")), cfg);
}

// ---------------------------------------------------------------- buttons, startup

function download(kind) {
  const q = explore.query;
  if (!q) return;
  if (kind === "png") {
    Plotly.downloadImage("plot", { format: "png", filename: `${q.view}`, width: 1200, height: 800 });
  } else {
    const a = document.createElement("a");
    a.href = `/api/download.${kind}?${queryString({ ...q, observable: undefined })}`;
    a.download = `${q.view}.${kind}`;
    document.body.appendChild(a); a.click(); a.remove();
  }
}

function queryFromLocation() {
  const p = new URLSearchParams(location.search);
  if (![...p.keys()].length) return null;
  const q = {};
  for (const [k, v] of p) q[k] = v;
  q.view = VIEWS.includes(q.view) ? q.view : "orbit";
  return q;
}

// An address whose model the page cannot show: the server says why (HTTP 400).
async function refuseAddress(q) {
  const response = await fetch(`/api/${q.view}?${apiQuery(q)}`);
  const body = await response.json();
  setMessage(body.error || `HTTP ${response.status}`);
}

async function start() {
  const info = await (await fetch("/api/models")).json();
  explore.models = info.models;
  // netCDF beside npz when the server has the extra jaxpend[xarray].
  explore.formats = info.formats || [];
  $("download-nc").hidden = !explore.formats.includes("nc");
  explore.defaults = info.defaults || {};
  fillSelect($("model"), Object.keys(explore.models));
  $("model").addEventListener("change", () => load(defaultQuery($("model").value, explore.query.view)));
  for (const view of VIEWS) {
    $("view-" + view).addEventListener("change", () => load(defaultQuery($("model").value, view)));
  }
  $("x").addEventListener("change", () => { const q = readPanel(); showQuery(q); });
  $("y").addEventListener("change", () => { const q = readPanel(); showQuery(q); });
  $("observable").addEventListener("change", () => {
    const q = readPanel();
    if (q.observable === "lambda_max" && !(explore.result && "lambda_max" in explore.result)) load(q);
    else if (explore.result) { explore.query = q; history.replaceState(q, "", "?" + queryString(q)); drawMap(q, explore.result); }
  });
  $("compute").addEventListener("click", () => load(readPanel()));
  $("back").addEventListener("click", () => history.back());
  $("forward").addEventListener("click", () => history.forward());
  $("reset").addEventListener("click", () => {
    explore.basinColours = null;  // the first window's colours again
    load(defaultQuery(explore.query.model, explore.query.view));
  });
  $("download-npz").addEventListener("click", () => download("npz"));
  $("download-nc").addEventListener("click", () => download("nc"));
  $("download-png").addEventListener("click", () => download("png"));
  document.querySelectorAll("#panel input[type=text]").forEach((el) =>
    el.addEventListener("keydown", (e) => { if (e.key === "Enter") load(readPanel()); }));
  $("fields").addEventListener("keydown", (e) => { if (e.key === "Enter") load(readPanel()); });
  window.addEventListener("popstate", (event) => {
    const q = event.state || queryFromLocation();
    if (q) load(q, { push: false });
  });
  const asked = queryFromLocation();
  explore.ready = true;
  if (!asked || asked.model in explore.models) {
    load(asked || defaultQuery(Object.keys(explore.models)[0], "orbit"), { push: false });
    return;
  }
  // The panel shows the default view, not computed until asked, under the message.
  explore.query = defaultQuery(Object.keys(explore.models)[0], asked.view);
  showQuery(explore.query);
  refuseAddress(asked);
}

start();
