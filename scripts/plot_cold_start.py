#!/usr/bin/env python3
"""Stacked bars of where a render process's wall time goes (the CSVs of scripts/cold_start.py).

usage: scripts/plot_cold_start.py OUT.png IN.csv [IN.csv ...] [--md OUT.md] [--run N]
One bar per machine, engine and setting (by default each setting's cold process, the one that
started with an empty shader cache; run 1 in CSVs from before the shader_cache column; --run N
picks run N instead), in seconds and as a share of the process's wall time; --md writes the same
figures as a Markdown table with the part that dominates each bar and the shader cache's state
(cold: emptied by cold_start.py; warm: left by the run before; "not recorded" in CSVs from before
the column). Two rows of one setting and run number are refused: they would be two processes.
"""
import argparse
import csv
import os
import sys

# (label, how to compute it from a row) in stacking order; the last one closes the gap to outer_s.
PARTS = [
    ("process start (exec to main)", lambda r: f(r, "startup_s")),
    ("scene load + flatten", lambda r: f(r, "parse_s") + f(r, "scene_s") + f(r, "flatten_s")),
    ("instance + device", lambda r: f(r, "engine_create_s")),
    ("scene upload", lambda r: f(r, "upload_s")),
    ("BVH / BLAS+TLAS build", lambda r: max(0.0, f(r, "build_s") - f(r, "upload_s"))),
    ("pipeline compile", lambda r: f(r, "pipeline_s")),
    ("trace", lambda r: f(r, "trace_s")),
    ("read-back", lambda r: f(r, "readback_s")),
    ("render, other", lambda r: max(0.0, f(r, "render_s") - f(r, "pipeline_s") - f(r, "trace_s") - f(r, "readback_s"))),
    ("image write", lambda r: f(r, "image_write_s")),
]
COLORS = ["#9e9e9e", "#bcaaa4", "#ffb74d", "#fff176", "#81c784", "#e57373", "#1e88e5", "#4dd0e1", "#90caf9",
          "#ce93d8", "#eeeeee"]


def f(row, key):
    try:
        return float(row.get(key) or 0.0)
    except ValueError:
        return 0.0


def parts_of(row):
    vals = [(name, fn(row)) for name, fn in PARTS]
    rest = max(0.0, f(row, "outer_s") - sum(v for _, v in vals))
    return vals + [("exit + unaccounted", rest)]


def label(row):
    eng = row.get("engine_name") or row["engine"]
    return f"{row['machine']} {eng} {row['width']}x{row['height']} d{row['depth']} spp{row['spp']} run {row['run']}"


def cache_state(row):
    return row.get("shader_cache") or "not recorded"


def first_processes(rows, run=None):
    """The ok rows to draw: run `run`, else every setting's cold run (run 1 where none is recorded)."""
    ok = [r for r in rows if r.get("status") == "ok"]
    if run is not None:
        return [r for r in ok if int(r["run"]) == run]
    if any(r.get("shader_cache") for r in ok):
        return [r for r in ok if r.get("shader_cache") == "cold"]
    return [r for r in ok if int(r["run"]) == 1]


def duplicates(rows):
    seen, dup = set(), []
    for r in rows:
        k = (r["machine"], r.get("engine_name") or r["engine"], r["scene"], r["width"], r["height"], r["spp"],
             r["depth"], r["run"])
        if k in seen:
            dup.append(label(r))
        seen.add(k)
    return dup


def markdown_table(rows):
    """The bars as a Markdown table (standard library only: plot_readme.py writes it into READMEs)."""
    lines = ["| machine, engine, setting | shader cache | process wall s | dominant part | " +
             " | ".join(n for n, _ in parts_of(rows[0])) + " |",
             "|---|---|---|---|" + "---|" * len(parts_of(rows[0]))]
    for r in rows:
        ps = parts_of(r)
        outer = f(r, "outer_s")
        top = max(ps, key=lambda p: p[1])
        lines.append(f"| {label(r)} | {cache_state(r)} | {outer:.3f} | {top[0]} ({100 * top[1] / outer:.0f}%) | " +
                     " | ".join(f"{v:.3f}" if v >= 0.0005 else "0" for _, v in ps) + " |")
    return lines


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("png")
    ap.add_argument("csv", nargs="+")
    ap.add_argument("--md")
    ap.add_argument("--run", type=int)
    args = ap.parse_args()
    rows = []
    for path in args.csv:
        with open(path, newline="") as fh:
            rows += first_processes(list(csv.DictReader(fh)), args.run)
    which = "cold" if args.run is None else "run %d" % args.run
    if not rows:
        sys.exit("plot_cold_start: no ok rows (%s) in %s" % (which, ", ".join(args.csv)))
    dup = duplicates(rows)
    if dup:
        sys.exit("plot_cold_start: two processes recorded as one run: " + "; ".join(dup) +
                 " (record them again with scripts/cold_start.py, which numbers runs after those in the file)")

    if args.md:
        tmp = args.md + ".partial"
        with open(tmp, "w") as fh:
            fh.write("\n".join(markdown_table(rows)) + "\n")
        os.replace(tmp, args.md)

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    n = len(rows)
    fig, axes = plt.subplots(1, 2, figsize=(15, 0.42 * n + 2.2), sharey=True)
    ys = list(range(n))[::-1]
    for ax, share in zip(axes, (False, True)):
        left = [0.0] * n
        for k, (name, _) in enumerate(parts_of(rows[0])):
            vals = []
            for r in rows:
                v = dict(parts_of(r))[name]
                vals.append(v / f(r, "outer_s") if share else v)
            ax.barh(ys, vals, left=left, color=COLORS[k % len(COLORS)], edgecolor="white", linewidth=0.4,
                    label=name if not share else None)
            left = [a + b for a, b in zip(left, vals)]
        ax.set_xlabel("share of the process's wall time" if share else "seconds (one process, %s)" % which)
        ax.grid(axis="x", alpha=0.3)
    axes[0].set_yticks(ys)
    axes[0].set_yticklabels([f"{label(r)} ({cache_state(r)} cache)" for r in rows], fontsize=8)
    axes[1].set_xlim(0, 1)
    fig.legend(loc="lower center", ncol=6, fontsize=8, frameon=False)
    fig.suptitle("Where a render process spends its time (scripts/cold_start.py)")
    fig.tight_layout(rect=(0, 0.07, 1, 0.96))
    tmp = args.png + ".partial.png"
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, args.png)
    print(f"plot_cold_start: wrote {args.png}" + (f" and {args.md}" if args.md else ""))


if __name__ == "__main__":
    main()
