// rtbench cross-machine page: the headline table (each cell a link to its row) and Mrays/s per engine.
"use strict";
const D = JSON.parse(document.getElementById("rtb-data").textContent);
const el = (id) => document.getElementById(id);
const esc = (s) => String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" }[c]));
const md = (s) => esc(s).replace(/`([^`]+)`/g, "<code>$1</code>");
const COLOURS = { naive: "#1f77b4", embree: "#ff7f0e", vulkan: "#2ca02c" };
const C = D.col;  // column indexes: machine, spp, engine, Mrays/s, how

el("prose").innerHTML = D.prose.map((p) => `<p class="note">${p}</p>`).join("");

function drawTable() {
  const head = "<tr>" + D.columns.map((c) => `<th>${esc(c)}</th>`).join("") + "</tr>";
  const body = D.lines.map((l) => "<tr>" + l.cells.map((c, i) => {
    const href = i === C.machine ? l.machine_href : l.href;
    const cls = /^[0-9—]/.test(c) && i !== C.spp ? " class=\"num\"" : "";
    return `<td${cls}><a class="cell" href="${esc(href)}">${md(c)}</a></td>`;
  }).join("") + "</tr>").join("");
  el("headline").innerHTML = `<table id="headline-table">${head}${body}</table>`;
}

function drawMrays() {
  const num = (s) => { const v = parseFloat(String(s).replace(/,/g, "")); return Number.isFinite(v) ? v : null; };
  const machines = [...new Set(D.lines.map((l) => l.cells[C.machine]))];
  const traces = [];
  for (const e of [...new Set(D.lines.map((l) => l.cells[C.engine]))]) {
    for (const spp of [...new Set(D.lines.map((l) => l.cells[C.spp]))]) {
      const ls = machines.map((m) => D.lines.find((l) => l.cells[C.machine] === m && l.cells[C.spp] === spp &&
        l.cells[C.engine] === e));
      traces.push({ type: "bar", name: `${e}, spp ${spp}`, x: machines,
        y: ls.map((l) => (l ? num(l.cells[C["Mrays/s"]]) : null)),
        customdata: ls.map((l) => (l ? esc(l.cells[C.how]) : "")), textposition: "none",
        hovertemplate: `${e}, spp ${spp}: %{y} Mrays/s<br>%{customdata}<extra>%{x}</extra>`,
        marker: { color: COLOURS[e] || "#7f7f7f", opacity: spp === "1" ? 1 : 0.55 } });
    }
  }
  Plotly.react("mrays", traces, { barmode: "group", margin: { t: 10 }, yaxis: { type: "log", title: { text: "Mrays/s" } } },
    { displaylogo: false, responsive: true });
}

drawTable();
drawMrays();
window.rtbIndex = { data: D };
