// rtbench cross-machine page: the headline table (each cell a link to its row) and Mrays/s per engine.
"use strict";
const D = JSON.parse(document.getElementById("rtb-data").textContent);
const el = (id) => document.getElementById(id);
const esc = (s) => String(s).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" }[c]));
const md = (s) => esc(s).replace(/`([^`]+)`/g, "<code>$1</code>");
const COLOURS = { naive: "#1f77b4", embree: "#ff7f0e", vulkan: "#2ca02c" };

el("prose").innerHTML = D.prose.map((p) => `<p class="note">${p}</p>`).join("");

function drawTable() {
  const head = "<tr>" + D.columns.map((c) => `<th>${esc(c)}</th>`).join("") + "</tr>";
  const body = D.lines.map((l) => "<tr>" + l.cells.map((c, i) => {
    const href = i === 0 ? l.machine_href : l.href;
    const cls = i >= 3 && i <= 6 ? " class=\"num\"" : "";
    return `<td${cls}><a class="cell" href="${esc(href)}">${md(c)}</a></td>`;
  }).join("") + "</tr>").join("");
  el("headline").innerHTML = `<table id="headline-table">${head}${body}</table>`;
}

function drawMrays() {
  const num = (s) => { const v = parseFloat(String(s).replace(/,/g, "")); return Number.isFinite(v) ? v : null; };
  const machines = [...new Set(D.lines.map((l) => l.cells[0]))];
  const traces = [];
  for (const e of [...new Set(D.lines.map((l) => l.cells[2]))]) {
    for (const spp of [...new Set(D.lines.map((l) => l.cells[1]))]) {
      const ls = machines.map((m) => D.lines.find((l) => l.cells[0] === m && l.cells[1] === spp && l.cells[2] === e));
      traces.push({ type: "bar", name: `${e}, spp ${spp}`, x: machines, y: ls.map((l) => (l ? num(l.cells[4]) : null)),
        customdata: ls.map((l) => (l ? esc(l.cells[7]) : "")), textposition: "none",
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
