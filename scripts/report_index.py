"""results/index.html: the cross-machine headline of results/README.md as a page whose every cell links to
the row (in the machine folder's report.html) or the file it comes from, with Mrays/s per engine and machine.

The table is cross_machine.py's own: its text is parsed from cross_machine.build() and each cell's row is
the one cross_machine.figure() picked, so the page and the README cannot disagree. Standard library only.
"""
import html
import os
import re

import cross_machine as cm
import report

COLUMNS = ["machine", "spp", "engine", "time per render", "Mrays/s", "x naive (same machine)",
           f"x naive on {cm.BASE_MACHINE}", "how"]


def table_lines(text):
    """The headline table's body rows (cells as text) and the prose around it, from the README text."""
    rows, prose, seen = [], [], False
    for line in text.splitlines():
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if seen and not set(line) <= set("|-"):
                rows.append(cells)
            seen = True
        else:
            prose.append(line)
    return rows, prose


def source_of(how):
    m = re.search(r"`([^`]+)`", how)
    return m.group(1) if m else ""


def target(root, machine, engine, spp, how, rows, stats):
    """The link of one table line: the row's anchor in its folder's report, else the file it names."""
    src = source_of(how)
    try:
        found = cm.figure(machine, engine, int(spp), rows, stats)
    except Exception:  # cross_machine's internals may change under us: the file link still holds
        found = None
    row = found[4] if found and len(found) > 4 and isinstance(found[4], dict) else {}
    report_html = os.path.join(root, machine, "report.html")
    if row.get("key") and found[3] == src and src.endswith(".csv") and os.path.exists(report_html):
        return f"{machine}/report.html#{report.row_id(src, row['key'])}"
    return src or (f"{machine}/report.html" if os.path.exists(report_html) else f"{machine}/")


def inline(text):
    """Markdown's `code` in one line of the README's prose, the rest escaped."""
    parts = text.split("`")
    return "".join(f"<code>{html.escape(p)}</code>" if i % 2 else html.escape(p) for i, p in enumerate(parts))


def index_data(root):
    text = cm.build(root)
    body, prose = table_lines(text)
    rows, stats = cm.read_rows(root), cm.read_stats(root)
    lines = []
    for cells in body:
        if len(cells) != len(COLUMNS):
            continue
        machine, spp, engine = cells[0], cells[1], cells[2]
        has_report = os.path.exists(os.path.join(root, machine, "report.html"))
        lines.append({"cells": cells, "href": target(root, machine, engine, spp, cells[7], rows, stats),
                      "machine_href": f"{machine}/report.html" if has_report else f"{machine}/"})
    paras = [inline(p.lstrip("# -")) for p in prose if p.strip() and not p.startswith("# ")]
    return {"columns": COLUMNS, "lines": lines, "prose": paras}


def write_index(root):
    data = index_data(root)
    out = os.path.join(root, "index.html")
    report.write_atomic(out, report.page("rtbench results across machines", "index.html", data, root))
    if not report.CHECK_ONLY:
        print(f"report: wrote {out} ({os.path.getsize(out) // 1024} KiB; {len(data['lines'])} table lines)")
    return out
