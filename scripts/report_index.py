"""results/index.html: the cross-machine headline of results/README.md as a page whose every cell links to
the row (in the machine folder's report.html) or the file it comes from, with Mrays/s per engine and machine.

The table is cross_machine.py's own, parsed from the text of cross_machine.build() (so the page and the README
cannot disagree); each line's row is found from the source and point its 'how' column names. Standard library only.
"""
import html
import os
import re

import cross_machine as cm
import report

def table_lines(text):
    """The headline table's header and body rows (cells as text) and the prose around it, from the README."""
    header, rows, prose = None, [], []
    for line in text.splitlines():
        if line.startswith("|"):
            cells = [c.strip() for c in line.strip().strip("|").split("|")]
            if header is None:
                header = cells
            elif not set(line) <= set("|-"):
                rows.append(cells)
        else:
            prose.append(line)
    return header or [], rows, prose


def column(header, name):
    """The index of the first column whose title starts with name (the titles grow notes: 'Mrays/s (wall)')."""
    return next(i for i, h in enumerate(header) if h.startswith(name))


def source_of(how):
    m = re.search(r"`([^`]+)`", how)
    return m.group(1) if m else ""


def family(engine):
    return cm.engine_family(engine)


def threads(row):
    """A row's thread setting for ordering: 0 (all cores) counts as the largest."""
    return int(row.get("threads") or 0) or 10**6


def row_of(root, src, machine, engine, spp, how):
    """The CSV row a table line was taken from: the headline point of that engine, or the smaller point
    whose ray rate it used ('at WxH spp S'); among a point's rows, the last of the largest thread setting,
    as cross_machine.py takes it. Only the table's text is used, so its internals may change freely."""
    m = re.search(r"at (\d+)x(\d+) spp (\d+)", how)
    w, h, s = m.groups() if m else (str(cm.WIDTH), str(cm.HEIGHT), str(spp))
    rows = [r for r in report.read_csv(os.path.join(root, src)) if family(r.get("engine", "")) == engine
            and r.get("scene") == cm.SCENE and (r.get("width"), r.get("height"), r.get("spp"), r.get("max_depth"))
            == (w, h, s, str(cm.DEPTH))]
    if not rows:
        return None
    most = max(threads(r) for r in rows)
    return [r for r in rows if threads(r) == most][-1]


def target(root, machine, engine, spp, how):
    """The link of one table line: the row's anchor in its folder's report, else the file it names."""
    src = source_of(how)
    report_html = os.path.join(root, machine, "report.html")
    if src.endswith("rtbench.csv") and os.path.exists(report_html):
        row = row_of(root, src, machine, engine, spp, how)
        if row:
            return f"{machine}/report.html#{report.row_id(src, row.get('key', ''))}"
    return src or (f"{machine}/report.html" if os.path.exists(report_html) else f"{machine}/")


def inline(text):
    """Markdown's `code` in one line of the README's prose, the rest escaped."""
    parts = text.split("`")
    return "".join(f"<code>{html.escape(p)}</code>" if i % 2 else html.escape(p) for i, p in enumerate(parts))


def index_data(root):
    header, body, prose = table_lines(cm.build(root))
    cols = {k: column(header, k) for k in ("machine", "spp", "engine", "Mrays/s", "how")}
    lines = []
    for cells in body:
        if len(cells) != len(header):
            continue
        machine, spp, engine, how = (cells[cols[k]] for k in ("machine", "spp", "engine", "how"))
        has_report = os.path.exists(os.path.join(root, machine, "report.html"))
        lines.append({"cells": cells, "href": target(root, machine, engine, spp, how),
                      "machine_href": f"{machine}/report.html" if has_report else f"{machine}/"})
    paras = [inline(p.lstrip("# -")) for p in prose if p.strip() and not p.startswith("# ")]
    return {"columns": header, "col": cols, "lines": lines, "prose": paras}


def write_index(root):
    data = index_data(root)
    out = os.path.join(root, "index.html")
    report.write_atomic(out, report.page("rtbench results across machines", "index.html", data, root))
    if not report.CHECK_ONLY:
        print(f"report: wrote {out} ({os.path.getsize(out) // 1024} KiB; {len(data['lines'])} table lines)")
    return out
