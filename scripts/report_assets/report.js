// rtbench folder report: draws the inlined rows (scripts/report.py writes them) with Plotly.
"use strict";
const D = JSON.parse(document.getElementById("rtb-data").textContent);
const P = D.points;
const COLOURS = { naive: "#1f77b4", "naive-double": "#9467bd", embree: "#ff7f0e", vulkan: "#2ca02c",
  "vulkan:query": "#2ca02c", "vulkan:pipeline": "#17becf" };
const ORDER = ["naive", "naive-double", "embree", "vulkan", "vulkan:query", "vulkan:pipeline"];
const CONFIG = { displaylogo: false, responsive: true };
const colour = (e) => COLOURS[e] || "#7f7f7f";
const engines = (pts) => [...new Set(pts.map((p) => p.engine))].sort((a, b) => {
  const ia = ORDER.indexOf(a), ib = ORDER.indexOf(b);
  return (ia < 0 ? 99 : ia) - (ib < 0 ? 99 : ib) || a.localeCompare(b);
});
const fmt = (v, d = 3) => (v === null || v === undefined ? "n/a" : Number(v).toPrecision(d));
const el = (id) => document.getElementById(id);
const esc = (s) => String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" }[c]));
const settings = (p) => `${p.width}x${p.height}, spp ${p.spp}, depth ${p.depth}, offset ${p.offset}, ` +
  `threads ${p.threads === 0 ? "all" : p.threads}`;

function hoverText(p) {
  const how = p.measured ? "measured" : `predicted (pilot; ${esc(p.status)})`;
  const t = (p.measured ? `${fmt(p.time_s)} s (${p.time_basis})` : `${fmt(p.predicted_s)} s predicted`) +
    (p.gpu_s ? `<br>GPU timestamps ${fmt(p.gpu_s)} s` : "");
  return `<b>${esc(p.engine)}</b> ${esc(p.engine_name)} on ${esc(p.device || "?")}<br>${esc(p.scene)}: ${settings(p)}` +
    `<br>time ${t}<br>rays ${p.rays === null ? "n/a" : p.rays.toLocaleString("en")}, ${fmt(p.mrays)} Mrays/s` +
    `<br>RMSE ${fmt(p.rmse)}, FLIP ${fmt(p.flip)}<br>${how}` +
    (p.busy ? "<br>timed on a busy machine: the time may be too long" : "") +
    `<br>commit ${esc((p.commit || "?").slice(0, 12))}${(p.commit || "").endsWith("-dirty") ? "-dirty" : ""}`;
}

function front(pts, key) {
  const s = [...pts].sort((a, b) => a.time_s - b.time_s || a[key] - b[key]);
  const out = [];
  let best = Infinity;
  for (const p of s) if (p[key] < best) { out.push(p); best = p[key]; }
  return out;
}

function drawPareto() {
  const key = el("metric").value;
  const grid = P.filter((p) => p.grid && p.measured && p.time_s && p[key] !== null);
  const traces = [];
  for (const e of engines(grid)) {
    const f = new Set(front(grid.filter((p) => p.engine === e), key));
    // Front points first: the legend draws the first point's marker.
    const pts = grid.filter((p) => p.engine === e).sort((a, b) => f.has(b) - f.has(a));
    traces.push({ type: "scatter", mode: "markers", name: e, x: pts.map((p) => p.time_s), y: pts.map((p) => p[key]),
      customdata: pts.map((p) => P.indexOf(p)), text: pts.map(hoverText), hovertemplate: "%{text}<extra></extra>",
      marker: { color: colour(e), size: 9, symbol: pts.map((p) => (f.has(p) ? "circle" : "circle-open")) },
      legendgroup: e, meta: { kind: "points", engine: e } });
    const fl = front(pts, key);
    traces.push({ type: "scatter", mode: "lines", x: fl.map((p) => p.time_s), y: fl.map((p) => p[key]),
      line: { color: colour(e), width: 1.5 }, hoverinfo: "skip", showlegend: false, legendgroup: e,
      meta: { kind: "front", engine: e } });
  }
  const g = grid[0];
  el("pareto-note").textContent = g ? `${g.scene} at ${g.width}x${g.height}, offset ${g.offset}; error against the reference` : "no measured point with an error";
  Plotly.react("pareto", traces, { margin: { t: 10 }, hovermode: "closest",
    xaxis: { type: "log", title: { text: "time per render (s)" } },
    yaxis: { type: "log", title: { text: key === "rmse" ? "RMSE vs reference" : "FLIP mean vs reference" } } }, CONFIG);
}

function peersOf(p) {
  const same = P.filter((q) => q.measured && q.scene === p.scene && q.width === p.width && q.height === p.height &&
    q.spp === p.spp && q.depth === p.depth && q.offset === p.offset && q.source === p.source);
  const byEngine = {};
  for (const q of same) if (!byEngine[q.engine] || (q.grid && !byEngine[q.engine].grid)) byEngine[q.engine] = q;
  if (p.measured) byEngine[p.engine] = p;
  return byEngine;
}

let viewer = null;

function openViewer(p) {
  const peers = peersOf(p);
  const names = engines(Object.values(peers));
  const others = names.filter((e) => e !== p.engine);
  viewer = { peers, a: p.engine, b: others[0] || p.engine, showing: "a" };
  for (const [id, sel] of [["engine-a", viewer.a], ["engine-b", viewer.b]]) {
    el(id).innerHTML = names.map((e) => `<option${e === sel ? " selected" : ""}>${esc(e)}</option>`).join("");
  }
  el("viewer-title").textContent = `${p.scene}: ${settings(p)}`;
  el("viewer").hidden = false;
  showViewer();
  el("viewer").scrollIntoView({ block: "nearest" });
}

function setImage(id, src, caption, missing) {
  const img = el(id), m = el(id + "-missing");
  img.hidden = !src;
  m.hidden = !!src;
  if (src) img.src = src; else { img.removeAttribute("src"); m.textContent = missing; }
}

function showViewer() {
  const e = viewer.showing === "a" ? viewer.a : viewer.b;
  const p = viewer.peers[e];
  el("showing").textContent = `${viewer.showing.toUpperCase()}: ${e}`;
  const none = "no image kept for this point (the sweep ran with --no-images, or the point was skipped)";
  setImage("img-ab", p.image, "", none);
  el("cap-ab").innerHTML = `<b>${esc(e)}</b> ${esc(p.engine_name)}, ${fmt(p.time_s)} s, RMSE ${fmt(p.rmse)}, ` +
    `FLIP ${fmt(p.flip)}. 8-bit sRGB at exposure 1 (clamped to [0, 1]); the errors were computed from the float ` +
    `original.`;
  const ref = D.references[p.ref_hash] || {};
  setImage("img-ref", ref.image, "", "no reference image in this folder");
  el("cap-ref").textContent = ref.engine ? `reference ${p.ref_hash}: ${ref.engine}, ${ref.spp} spp, depth ${ref.max_depth}` : "";
  const vsNaive = el("heat-vs").value === "naive";
  setImage("img-heat", vsNaive ? p.heat_naive : p.heat_ref, "",
    vsNaive && p.engine === "naive" ? "naive against itself: no heatmap" : "no heatmap kept for this point");
  const h = D.heatmap_max;
  el("ticks").innerHTML = [0, 0.25, 0.5, 0.75, 1].map((t) => `<span>${fmt(t * h, 2)}</span>`).join("");
  el("cap-heat").textContent = `|${e} − ${vsNaive ? "naive" : "reference"}|, largest channel per pixel, fixed ` +
    `scale 0 to ${h} (rtbench --heatmap-max; above it: red; non-finite: magenta)`;
}

function drawTiming() {
  const y = el("ty").value, x = el("tx").value, other = x === "depth" ? "spp" : "depth";
  const grid = P.filter((p) => p.grid);
  const traces = [];
  const symbols = ["circle", "square", "diamond", "triangle-up", "cross", "x", "star", "pentagon"];
  for (const e of engines(grid)) {
    const vals = [...new Set(grid.filter((p) => p.engine === e).map((p) => p[other]))].sort((a, b) => a - b);
    vals.forEach((v, i) => {
      const pts = grid.filter((p) => p.engine === e && p[other] === v).sort((a, b) => a[x] - b[x]);
      const meas = pts.filter((p) => p.measured && (y === "time" ? p.time_s : p.mrays));
      const pred = pts.filter((p) => !p.measured && p.predicted_s);
      const base = { type: "scatter", legendgroup: e, hovertemplate: "%{text}<extra></extra>" };
      traces.push({ ...base, mode: "lines+markers", name: `${e}, ${other} ${v}`, x: meas.map((p) => p[x]),
        y: meas.map((p) => (y === "time" ? p.time_s : p.mrays)), text: meas.map(hoverText),
        marker: { color: colour(e), symbol: symbols[i % symbols.length], size: 8 }, line: { color: colour(e) },
        meta: { kind: "measured", engine: e } });
      if (y === "time" && pred.length) {
        traces.push({ ...base, mode: "lines+markers", name: `${e}, ${other} ${v} (predicted)`, x: pred.map((p) => p[x]),
          y: pred.map((p) => p.predicted_s), text: pred.map(hoverText),
          marker: { color: colour(e), symbol: symbols[i % symbols.length] + "-open", size: 9 },
          line: { color: colour(e), dash: "dot" }, meta: { kind: "predicted", engine: e } });
      }
    });
  }
  Plotly.react("timing", traces, { margin: { t: 10 }, hovermode: "closest",
    xaxis: { type: x === "spp" ? "log" : "linear", title: { text: x === "spp" ? "spp" : "max depth" } },
    yaxis: { type: "log", title: { text: y === "time" ? "time per render (s)" : "Mrays/s" } } }, CONFIG);
}

function drawTess() {
  const pts = P.filter((p) => p.scene.includes(":tess=") && p.measured && p.mrays);
  if (!pts.length) { el("tess").hidden = true; el("tess-note").textContent = "No tessellation ladder in this folder."; return; }
  const traces = [];
  for (const e of engines(pts)) {
    for (const t of [...new Set(pts.filter((p) => p.engine === e).map((p) => p.threads))]) {
      const s = pts.filter((p) => p.engine === e && p.threads === t).sort((a, b) => a.triangles - b.triangles);
      traces.push({ type: "scatter", mode: "lines+markers", name: `${e}, threads ${t === 0 ? "all" : t}`,
        x: s.map((p) => p.triangles), y: s.map((p) => p.mrays), text: s.map(hoverText),
        hovertemplate: "%{text}<extra></extra>", marker: { color: colour(e), size: 8 }, line: { color: colour(e) } });
    }
  }
  const g = pts[0];
  el("tess-note").textContent = `The scene refined into more triangles (the same shapes), ${g.width}x${g.height}, ` +
    `spp ${g.spp}, depth ${g.depth}: ray rate against triangle count, measured.`;
  Plotly.react("tess", traces, { margin: { t: 10 }, hovermode: "closest",
    xaxis: { type: "log", title: { text: "triangles" } }, yaxis: { type: "log", title: { text: "Mrays/s" } } }, CONFIG);
}

function drawCold() {
  const rows = D.cold_start;
  if (!rows.length) { el("cold").hidden = true; el("cold-note").textContent = "No cold_start.csv in this folder."; return; }
  const stages = ["startup_s", "parse_s", "scene_s", "engine_create_s", "flatten_s", "build_s", "render_s", "image_write_s"];
  const groups = {};
  for (const r of rows) {
    const k = `${r.engine} ${r.width}x${r.height} spp ${r.spp} depth ${r.depth}`;
    (groups[k] = groups[k] || []).push(r);
  }
  const cats = Object.keys(groups);
  const mean = (rs, s) => rs.reduce((a, r) => a + (r[s] || 0), 0) / rs.length;
  const traces = stages.map((s) => ({ type: "bar", name: s.replace(/_s$/, "").replace("_", " "), x: cats,
    y: cats.map((c) => mean(groups[c], s)), hovertemplate: `${s.replace(/_s$/, "")}: %{y:.4f} s<extra>%{x}</extra>` }));
  el("cold-note").textContent = `Mean of ${rows.length / cats.length} cold process runs per case (cold_start.csv): ` +
    "process start-up, scene parse and build, engine creation (device, pipelines), acceleration structure build, " +
    "render, image write.";
  Plotly.react("cold", traces, { barmode: "stack", margin: { t: 10, b: 150, l: 110 },
    yaxis: { title: { text: "seconds" } }, xaxis: { tickangle: -30 } }, CONFIG);
}

function drawStability() {
  const s = D.stability;
  el("stability").innerHTML = s.length ? s.map((x) => `<figure><img src="${esc(x.image)}" alt="${esc(x.title)}">` +
    `<figcaption>${esc(x.title)}${x.csv.length ? ": data " : ""}${x.csv.map((c) => `<a href="${esc(c)}">${esc(c)}</a>`).join(", ")}` +
    ` (see <a href="stability/README.md">stability/README.md</a>)</figcaption></figure>`).join("")
    : "<p class=\"note\">No stability studies in this folder.</p>";
}

function kv(rows) {
  return "<table>" + rows.filter((r) => r[1] !== undefined && r[1] !== null && r[1] !== "")
    .map(([k, v]) => `<tr><th>${esc(k)}</th><td>${v}</td></tr>`).join("") + "</table>";
}

function drawProvenance() {
  el("provenance").innerHTML = D.provenance.map((m) => {
    const dev = m.devices.map((d) => esc(`${d.deviceName} (${d.deviceType || ""}; driver ${d.driverName || ""} ` +
      `${d.driverInfo || ""}; Vulkan ${d.apiVersion || ""})`)).join("<br>");
    const runs = m.runs.map((r) => `<code>${esc(r.command || "")}</code><br>${esc(r.started || "")} to ` +
      `${esc(r.finished || "")}: ${r.points} points, ${r.ran} ran, ${r.skipped} skipped; commit ` +
      `${esc(r.commit || m.commit)}${r.code_version ? ", code version " + esc(r.code_version) : ""}`).join("<br>");
    return `<h3>${esc(m.source)}</h3>` + kv([["machine", esc(m.machine)], ["CPU", esc(`${m.cpu} (${m.cores} logical cores)`)],
      ["memory", m.memory_bytes ? `${(m.memory_bytes / 2 ** 30).toFixed(1)} GiB` : ""], ["OS", esc(m.os)],
      ["devices", dev], ["engines' devices", esc(Object.entries(m.engines).map(([k, v]) => `${k}: ${v}`).join("; "))],
      ["build", esc(Object.entries(m.build).map(([k, v]) => `${k} ${v}`).join(", "))],
      ["libraries", esc(Object.entries(m.libraries).map(([k, v]) => `${k} ${v}`).join(", "))],
      ["commit", esc(m.commit)], ["created", esc(m.created)], ["updated", esc(m.updated)], ["runs", runs]]);
  }).join("");
}

function drawRows() {
  const cols = [["source", (p) => esc(p.source)], ["status", (p) => esc(p.status) + (p.busy ? " (busy)" : "")],
    ["engine", (p) => esc(p.engine)],
    ["scene", (p) => esc(p.scene)], ["size", (p) => `${p.width}x${p.height}`], ["spp", (p) => p.spp],
    ["depth", (p) => p.depth], ["threads", (p) => p.threads], ["time (s)", (p) => fmt(p.time_s)],
    ["predicted (s)", (p) => fmt(p.predicted_s)], ["Mrays/s", (p) => fmt(p.mrays)], ["RMSE", (p) => fmt(p.rmse)],
    ["FLIP", (p) => fmt(p.flip)], ["commit", (p) => esc((p.commit || "").slice(0, 12))]];
  const busy = P.filter((p) => p.busy).length, measured = P.filter((p) => p.measured).length;
  el("rows").innerHTML = (busy ? `<p class="note">${busy} of ${measured} measured rows were timed while the machine ` +
    "was busy (column busy; the busy rule in docs/harness.md), marked \"ok (busy)\": their times may be too long.</p>" : "") +
    "<table><tr>" + cols.map((c) => `<th>${c[0]}</th>`).join("") + "</tr>" +
    P.map((p) => `<tr id="${p.id}">` + cols.map((c) => `<td>${c[1](p)}</td>`).join("") + "</tr>").join("") + "</table>";
}

el("title").textContent = `rtbench report: ${D.machine}`;
el("links").innerHTML = D.links.map(([href, text]) => `<a href="${esc(href)}">${esc(text)}</a>`).join(" · ");
el("metric").addEventListener("change", drawPareto);
el("ty").addEventListener("change", drawTiming);
el("tx").addEventListener("change", drawTiming);
el("heat-vs").addEventListener("change", () => viewer && showViewer());
el("flip").addEventListener("click", () => { viewer.showing = viewer.showing === "a" ? "b" : "a"; showViewer(); });
for (const [id, k] of [["engine-a", "a"], ["engine-b", "b"]]) {
  el(id).addEventListener("change", (ev) => { viewer[k] = ev.target.value; viewer.showing = k; showViewer(); });
}
drawPareto();
el("pareto").on("plotly_click", (ev) => {
  const pt = ev.points.find((q) => q.data.meta && q.data.meta.kind === "points");
  if (pt) openViewer(P[pt.customdata]);
});
drawTiming();
drawTess();
drawCold();
drawStability();
drawProvenance();
drawRows();
if (location.hash && document.querySelector(location.hash)) document.querySelector(location.hash).scrollIntoView();
window.rtbReport = { data: D, openViewer };
