// jaxpend explore: the attractor views (basins, fractions over a parameter), loaded
// before explore.js, whose helpers ($, entry, explore, plotConfig, bindPlot) these
// functions use when they run. The views' requests and limits: jaxpend/explore/_attractors.py.
"use strict";

// The attractor views' first windows: the server's defaults (fixed fields, box, axis),
// else the whole circle for an angle and [-2, 2] otherwise.
function defaultAttractorQuery(model, view) {
  const e = entry(model);
  const d = (explore.defaults[model] || {})[view] || {};
  const states = Object.keys(e.initial_state);
  const box = (name) => {
    if (d.box && d.box[name]) return d.box[name].map(String);
    return e.angles.includes(name.replace(/0$/, "")) ? ["-3.14159", "3.14159"] : ["-2", "2"];
  };
  const q = { view, model, max_periods: "2000" };
  for (const [k, v] of Object.entries(d.fixed || {})) q[k] = String(v);
  if (view === "basins") {
    const [x, y] = [states[0], states[1] || states[0]];
    const [x0, x1] = box(x), [y0, y1] = box(y);
    Object.assign(q, { x, xmin: x0, xmax: x1, nx: "64", y, ymin: y0, ymax: y1, ny: "64" });
  } else {
    const params = Object.keys(e.parameters);
    const axis = d.axis || [params[0], ...(v => (v ? [0.5 * v, 1.5 * v] : [-1, 1]))(e.parameters[params[0]])];
    Object.assign(q, { x: axis[0], xmin: String(axis[1]), xmax: String(axis[2]), nx: "12",
                       samples: "200", seed: "0", threshold: String(d.threshold ?? "inf") });
    for (const name of states) [q[name + "min"], q[name + "max"]] = box(name);
    delete q[axis[0]];
  }
  return q;
}

// jaxpend.plot's palette (jaxpend/plot/_attractors.py): attractor k in colour k - 1, the
// unsettled light grey, the diverged near black, in the page and the figures alike.
const PALETTE = ["#4c72b0", "#dd8452", "#55a868", "#c44e52", "#8172b3", "#937860", "#da8bc3",
  "#ccb974", "#64b5cd", "#8c8c8c"];
const UNSETTLED = "#d9d9d9", DIVERGED = "#202020";
const colourOf = (k) => PALETTE[k % PALETTE.length];

function attractorName(a) {
  const what = a.kind === "periodic"
    ? `P${a.period}${a.winding ? `, winding ${a.winding > 0 ? "+" : ""}${a.winding}` : ""}`
    : a.kind;
  return `${a.id}: ${what}`;
}
const percent = (f) => (100 * f).toFixed(1);

// Distance between two attractors' section points (Hausdorff, angles modulo 2 pi), as
// jaxpend.plot matches a zoom's attractors to the first window's.
function hausdorff(a, b, angles) {
  const d = (p, q) => Math.hypot(...p.map((x, c) => {
    let t = Math.abs(x - q[c]);
    if (angles.includes(c)) t = Math.min(t % (2 * Math.PI), 2 * Math.PI - (t % (2 * Math.PI)));
    return t;
  }));
  const one = (u, v) => Math.max(...u.map((p) => Math.min(...v.map((q) => d(p, q)))));
  return Math.max(one(a, b), one(b, a));
}

// Colour slots of a basins result: each attractor keeps the colour of the same attractor
// in the previous basins window of the same model and fields (same kind, period and
// winding, section points within 5 %), so that a zoom does not repaint the basins; the
// others take the free slots in order.
function basinSlots(q, r) {
  const key = JSON.stringify([q.model, Object.entries(q).filter(([k]) =>
    !["view", "x", "xmin", "xmax", "nx", "y", "ymin", "ymax", "ny"].includes(k)).sort()]);
  const known = explore.basinColours && explore.basinColours.key === key ? explore.basinColours.refs : [];
  const angles = r.angles.map((name) => r.state_names.indexOf(name));
  const used = new Set(), slots = {};
  for (const a of r.attractors) {
    let best = null, distance = Infinity;
    for (const b of known) {
      if (used.has(b.slot) || b.kind !== a.kind || b.period !== a.period || b.winding !== a.winding) continue;
      const scale = 0.05 * (1 + Math.max(...a.points.flat().map(Math.abs)));
      const h = hausdorff(a.points, b.points, angles);
      if (h < scale && h < distance) { best = b; distance = h; }
    }
    if (best) { slots[a.id] = best.slot; used.add(best.slot); }
  }
  // New attractors skip every known slot, this window's or not.
  const taken = new Set([...used, ...known.map((b) => b.slot)]);
  let next = 0;
  for (const a of r.attractors) {
    if (a.id in slots) continue;
    while (taken.has(next)) next++;
    slots[a.id] = next; taken.add(next);
  }
  const refs = r.attractors.map((a) => ({ kind: a.kind, period: a.period, winding: a.winding,
                                          points: a.points, slot: slots[a.id] }));
  // Attractors not in this window stay known (a zoom back out finds them again).
  for (const b of known) if (!refs.some((c) => c.slot === b.slot)) refs.push(b);
  explore.basinColours = { key, refs };
  return slots;
}

function drawBasins(q, r) {
  const slots = basinSlots(q, r);
  const n = Math.max(1, ...Object.values(slots).map((s) => s + 1));
  // Codes: 0 diverged, 1 unsettled, 2 + slot an attractor; one colour per code.
  const colours = [DIVERGED, UNSETTLED, ...[...Array(n).keys()].map(colourOf)];
  const code = (label) => (label < 0 ? 0 : label === 0 ? 1 : 2 + slots[label]);
  const m = colours.length;
  const byId = Object.fromEntries(r.attractors.map((a) => [a.id, a]));
  const nameOf = (label) => (label < 0 ? "diverged" : label === 0 ? "unsettled" : attractorName(byId[label]));
  const traces = [{
    type: "heatmap", x: r.x, y: r.y, z: r.labels.map((row) => row.map(code)),
    zmin: -0.5, zmax: m - 0.5, showscale: false,
    colorscale: colours.flatMap((c, i) => [[i / m, c], [(i + 1) / m, c]]),
    customdata: r.labels.map((row) => row.map(nameOf)),
    hovertemplate: `${r.axis_x} = %{x}<br>${r.axis_y} = %{y}<br>%{customdata}<extra></extra>`,
  }];
  // Each attractor's section points, where the plane's axes are two state components.
  const [cx, cy] = [r.axis_x, r.axis_y].map((a) => r.state_names.indexOf(a.replace(/0$/, "")));
  if (cx >= 0 && cy >= 0) {
    for (const a of r.attractors) {
      traces.push({ type: "scatter", mode: "markers", x: a.points.map((p) => p[cx]),
                    y: a.points.map((p) => p[cy]), hoverinfo: "skip",
                    marker: { size: 7, color: colourOf(slots[a.id]), line: { width: 1.5, color: "#fff" } } });
    }
  }
  const legend = $("legend");
  legend.innerHTML = "";
  const item = (colour, text) => {
    const row = document.createElement("div");
    row.className = "item";
    const swatch = document.createElement("span");
    swatch.className = "swatch"; swatch.style.background = colour;
    row.append(swatch, document.createTextNode(text));
    legend.appendChild(row);
  };
  for (const a of r.attractors) {
    item(colourOf(slots[a.id]), `${attractorName(a)}: ${percent(a.fraction)} ± ${percent(a.fraction_error)} %`);
  }
  item(UNSETTLED, `unsettled: ${percent(r.unsettled)} %`);
  item(DIVERGED, `diverged: ${percent(r.diverged)} %`);
  const note = document.createElement("div");
  note.className = "note";
  note.textContent = `shares of ${r.members} grid points (nominal errors)` +
    (r.warnings.length ? `; ${r.warnings.join("; ")}` : "");
  legend.appendChild(note);
  const layout = {
    margin: { l: 60, r: 10, t: 30, b: 45 }, dragmode: "zoom", showlegend: false,
    title: { text: `${q.model}: basins of the attractors found (max ${q.max_periods || 2000} periods)`, font: { size: 13 } },
    xaxis: { title: { text: r.axis_x }, range: [r.x[0], r.x[r.x.length - 1]] },
    yaxis: { title: { text: r.axis_y }, range: [r.y[0], r.y[r.y.length - 1]] },
  };
  return Plotly.react("plot", traces, layout, plotConfig).then(bindPlot);
}

function drawFractions(q, r) {
  const column = (rows, k) => rows.map((row) => row[k]);
  const traces = r.attractor_ids.map((id, k) => {
    const periods = r.periods[id].length ? `, P${r.periods[id].join("/P")}` : "";
    return {
      type: "scatter", mode: "lines", x: r.x, y: column(r.fractions, k), stackgroup: "shares",
      name: `${id}: ${r.kinds[id].join("/")}${r.kinds[id].includes("periodic") ? periods : ""}`,
      line: { width: 0.5, color: colourOf(id - 1) }, fillcolor: colourOf(id - 1),
      customdata: column(r.fraction_errors, k),
      hovertemplate: `${r.axis} = %{x}<br>attractor ${id}: %{y:.3f} ± %{customdata:.3f}<extra></extra>`,
    };
  });
  for (const [name, values, colour] of [["unsettled", r.unsettled, UNSETTLED], ["diverged", r.diverged, DIVERGED]]) {
    if (values.some((v) => v > 0)) {
      traces.push({ type: "scatter", mode: "lines", x: r.x, y: values, stackgroup: "shares", name,
                    line: { width: 0.5, color: colour }, fillcolor: colour,
                    hovertemplate: `${r.axis} = %{x}<br>${name}: %{y:.3f}<extra></extra>` });
    }
  }
  // Events (births, deaths, merges, splits) as dotted lines, and a marker on top of each
  // line whose hover names them (labels would overlap where events crowd).
  const at = new Map();
  for (const e of r.events) {
    const text = `${e.kind} of ${e.id}${"into" in e ? " into " + e.into : ""}${"from" in e ? " from " + e.from : ""}`;
    at.set(e[r.axis], [...(at.get(e[r.axis]) || []), text]);
  }
  const shapes = [...at.keys()].map((x) => ({ type: "line", xref: "x", yref: "paper", x0: x, x1: x,
                                              y0: 0, y1: 1, line: { color: "#000", width: 1, dash: "dot" } }));
  if (at.size) {
    traces.push({ type: "scatter", mode: "markers", x: [...at.keys()], y: [...at.keys()].map(() => 1),
                  cliponaxis: false, name: "events", showlegend: false,
                  marker: { symbol: "triangle-down", size: 9, color: "#000" },
                  text: [...at.values()].map((t) => t.join("<br>")),
                  hovertemplate: `${r.axis} = %{x}<br>%{text}<extra></extra>` });
  }
  const layout = {
    margin: { l: 60, r: 10, t: 40, b: 45 }, dragmode: "zoom", showlegend: true,
    legend: { orientation: "v", x: 1, xanchor: "right", y: 1, bgcolor: "rgba(255,255,255,0.85)" },
    title: { text: `${q.model}: basin fractions, ${r.samples} random initial states per value` +
      (r.threshold === null ? "" : `, threshold ${r.threshold}`), font: { size: 13 } },
    xaxis: { title: { text: r.axis }, range: [r.x[0], r.x[r.x.length - 1]] },
    yaxis: { title: { text: "fraction of the box" }, range: [0, 1], fixedrange: true },
    shapes,
  };
  return Plotly.react("plot", traces, layout, plotConfig).then(bindPlot);
}

