#!/usr/bin/env python3
"""Plots and the README of an rtbench results folder, all drawn from its rtbench.csv.

usage: plot.py RESULTS_DIR [--readme | --check] [--default-depth D] [--default-spp S]

Writes RESULTS_DIR/plots/*.png:
  time_vs_depth.png     render time vs max depth per engine, one panel per spp (log y)
  time_vs_spp.png       render time vs spp per engine, one panel per depth (log-log)
  speedup_vs_naive.png  naive time / engine time at equal settings
  error_vs_time.png     error against the reference vs time, Pareto front per engine, points (depth,spp);
                        a target given for the folder (target.json) as a dashed line
  mrays_vs_triangles.png  Mrays/s vs triangle count over the tessellation ladder (pen-glass:tess=N)
  grid_<engine>.png     renders and difference-to-reference heatmaps across depth x spp
Points skipped by the time budget are drawn hollow at their predicted time, never as measurements.
With --readme, also writes RESULTS_DIR/README.md: the headline table (engines side by side at the
default settings, measured or predicted with the method and its back-test), the back-test, and the
fastest configuration per error level, generated from the folder's raw files. --check draws nothing
and exits 1 when README.md differs from what --readme would write (standard library only; CI).
"""
import argparse
import math
import os
import sys


def _plotting_modules_or_exit():
    """matplotlib and numpy, or the interpreter that has them (as scripts/plot_python.sh finds it:
    $PYTHON, else /usr/bin/python3), or one line saying what to install."""
    try:
        import matplotlib  # noqa: F401
        import numpy  # noqa: F401
        return
    except ModuleNotFoundError as e:
        missing = e.name
    # A python3 first on PATH (pyenv, a venv) often lacks them where the system's has them. At most
    # one re-exec (RTB_PLOT_REEXEC), so an interpreter that lacks them too ends here with the message.
    if not os.environ.get("RTB_PLOT_REEXEC"):
        for candidate in [os.environ.get("PYTHON"), "/usr/bin/python3"]:
            if candidate and os.path.exists(candidate) and os.access(candidate, os.X_OK):
                os.environ["RTB_PLOT_REEXEC"] = "1"
                os.execv(candidate, [candidate] + sys.argv)
    sys.exit(f"plot.py: {sys.executable} has no module '{missing}', and neither has $PYTHON or /usr/bin/python3; "
             "install matplotlib and numpy (Debian: apt install python3-matplotlib python3-numpy; "
             "otherwise: python3 -m pip install matplotlib numpy), or name an interpreter that has them with PYTHON=...")


plt = np = None  # matplotlib.pyplot and numpy, imported by load_plotting() (--check needs neither)


def load_plotting():
    global plt, np
    _plotting_modules_or_exit()
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot
    import numpy
    plt, np = matplotlib.pyplot, numpy


from plot_readme import folder_target, readme_text, write_readme  # noqa: E402
from rtbench_csv import engine_sort, fnum, load, main_config, predicted_s, select, time_s  # noqa: E402

import rtb_engines  # noqa: E402

# One marker per engine, in the registry's order.
MARKERS = dict(zip(rtb_engines.NAMES, "oDsPX^<v>phH*"))


def colors(engines):
    cmap = plt.get_cmap("tab10")
    return {e: cmap(i % 10) for i, e in enumerate(engine_sort(engines))}


def save(fig, results, name):
    os.makedirs(os.path.join(results, "plots"), exist_ok=True)
    path = os.path.join(results, "plots", name)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    print("plot.py: wrote", path)
    return path


def line_panels(rows, results, panel_key, x_key, name, title, xlog):
    engines = engine_sort({r["engine"] for r in rows})
    col = colors(engines)
    panels = sorted({r[panel_key] for r in rows})
    n = len(panels)
    cols = min(4, n)
    nr = math.ceil(n / cols)
    fig, axes = plt.subplots(nr, cols, figsize=(4.2 * cols, 3.4 * nr), squeeze=False, sharey=True)
    for ax, pv in zip(axes.flat, panels):
        for e in engines:
            pts = sorted((r for r in rows if r["engine"] == e and r[panel_key] == pv), key=lambda r: r[x_key])
            meas = [(r[x_key], time_s(r)) for r in pts if time_s(r) is not None]
            pred = [(r[x_key], predicted_s(r)) for r in pts if predicted_s(r) is not None]
            if meas:
                ax.plot(*zip(*meas), marker=MARKERS.get(e, "o"), color=col[e], label=e)
            if pred:
                ax.plot(*zip(*pred), linestyle="none", marker=MARKERS.get(e, "o"), markerfacecolor="none",
                        color=col[e], label=f"{e} (skipped, predicted)")
        ax.set_yscale("log")
        if xlog:
            ax.set_xscale("log", base=2)
        ax.set_title(f"{panel_key.replace('max_', '')} = {pv}")
        ax.set_xlabel(x_key.replace("max_", "max "))
        ax.grid(True, which="both", alpha=0.3)
    for ax in axes.flat[n:]:
        ax.axis("off")
    axes[0][0].set_ylabel("seconds per render")
    handles, labels = {}, []
    for ax in axes.flat:
        for h, l in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(l, h)
    fig.legend(list(handles.values()), list(handles.keys()), loc="lower center", ncol=min(6, len(handles)),
               bbox_to_anchor=(0.5, -0.02 - 0.03 * (len(handles) > 6)))
    fig.suptitle(title)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return save(fig, results, name)


def speedup_plot(rows, results, name):
    naive = {(r["spp"], r["max_depth"]): time_s(r) for r in rows if r["engine"] == "naive" and time_s(r)}
    engines = [e for e in engine_sort({r["engine"] for r in rows}) if e != "naive"]
    if not naive or not engines:
        return None
    col = colors(engine_sort({r["engine"] for r in rows}))
    spps = sorted({r["spp"] for r in rows})
    fig, ax = plt.subplots(figsize=(7, 4.5))
    styles = ["-", "--", ":", "-."]
    for e in engines:
        for i, s in enumerate(spps):
            pts = sorted((r["max_depth"], naive[(s, r["max_depth"])] / time_s(r)) for r in rows
                         if r["engine"] == e and r["spp"] == s and time_s(r) and (s, r["max_depth"]) in naive)
            if pts:
                ax.plot(*zip(*pts), marker=MARKERS.get(e, "o"), color=col[e], linestyle=styles[i % 4],
                        label=f"{e}, spp {s}")
    ax.set_yscale("log")
    ax.axhline(1, color="gray", linewidth=0.8)
    ax.set_xlabel("max depth")
    ax.set_ylabel("speedup over naive (same settings)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, ncol=2)
    ax.set_title("Speedup over the naive engine (only where both were measured)")
    return save(fig, results, name)


def pareto(points):
    """Lower-left front of (time, error) points: no other point is both faster and more accurate."""
    front, best = [], float("inf")
    for p in sorted(points, key=lambda p: (p[0], p[1])):
        if p[1] < best:
            front.append(p)
            best = p[1]
    return front


def error_plot(rows, results, name, target=None):
    """target: (metric, value) given for the folder (plot_readme.folder_target), drawn as a line on its panel."""
    engines = engine_sort({r["engine"] for r in rows})
    col = colors(engines)
    metrics = [("ref_flip", "FLIP mean vs reference"), ("ref_rmse", "RMSE vs reference")]
    fig, axes = plt.subplots(1, 2, figsize=(13, 5.2))
    drew = False
    for ax, (metric, label) in zip(axes, metrics):
        for e in engines:
            pts = [(time_s(r), fnum(r, metric), r["max_depth"], r["spp"]) for r in rows
                   if r["engine"] == e and time_s(r) and fnum(r, metric) is not None]
            if not pts:
                continue
            drew = True
            ax.scatter([p[0] for p in pts], [p[1] for p in pts], color=col[e], marker=MARKERS.get(e, "o"),
                       s=22, alpha=0.7, label=e)
            front = pareto(pts)
            ax.step([p[0] for p in front], [p[1] for p in front], where="post", color=col[e], linewidth=1.5)
            for p in pts:
                ax.annotate(f"{p[2]},{p[3]}", (p[0], p[1]), fontsize=6, xytext=(2, 2), textcoords="offset points",
                            color=col[e])
        if target and "ref_" + target[0] == metric:
            ax.axhline(target[1], color="black", linestyle="--", linewidth=1, label=f"target {target[1]:g}")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("seconds per render")
        ax.set_ylabel(label)
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    if not drew:
        plt.close(fig)
        return None
    fig.suptitle("Error vs time; lines: Pareto front per engine; labels: depth,spp")
    fig.tight_layout()
    return save(fig, results, name)


def ladder_plot(all_rows, results, name):
    rows = [r for r in all_rows if ":tess=" in r["scene"] and time_s(r) and r["triangles"]]
    if not rows:
        return None
    engines = engine_sort({r["engine"] for r in rows})
    col = colors(engines)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for e in engines:
        pts = sorted((r["triangles"], fnum(r, "rays_total") / time_s(r) / 1e6) for r in rows
                     if r["engine"] == e and time_s(r) and fnum(r, "rays_total"))
        ax.plot(*zip(*pts), marker=MARKERS.get(e, "o"), color=col[e], label=e)
    skipped = [r for r in all_rows if ":tess=" in r["scene"] and r["status"] == "skipped"]
    for r in skipped:
        if r["triangles"] and fnum(r, "predicted_s"):
            ax.annotate(f"{r['engine']} skipped", (r["triangles"], ax.get_ylim()[0]), fontsize=6, rotation=90)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("triangles (pen-glass:tess=N)")
    ax.set_ylabel("Mrays/s (render call's wall time)")
    settings = sorted({(r["width"], r["height"], r["spp"], r["max_depth"]) for r in rows})
    ax.set_title("Throughput vs scene size " + ", ".join(f"{w}x{h} spp {s} depth {d}" for w, h, s, d in settings))
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    return save(fig, results, name)


def read_pfm(path):
    with open(path, "rb") as f:
        data = f.read()
    parts = data.split(b"\n", 3)
    w, h = map(int, parts[1].split())
    scale = float(parts[2])
    img = np.frombuffer(parts[3][: w * h * 12], dtype="<f4" if scale < 0 else ">f4").reshape(h, w, 3)
    return np.flipud(img)


def read_ppm(path):
    with open(path, "rb") as f:
        data = f.read()
    parts = data.split(b"\n", 3)
    w, h = map(int, parts[1].split())
    return np.frombuffer(parts[3][: w * h * 3], dtype=np.uint8).reshape(h, w, 3) / 255.0


def read_view(results, rel):
    """An 8-bit view of an image path from the CSV: its PNG (sRGB) twin, or the PFM tone-mapped."""
    if not rel:
        return None
    base, ext = os.path.splitext(os.path.join(results, rel))
    for cand in (base + ".png", base + ".ppm"):
        if os.path.exists(cand):
            return plt.imread(cand) if cand.endswith(".png") else read_ppm(cand)
    if ext == ".pfm" and os.path.exists(base + ".pfm"):
        v = np.clip(read_pfm(base + ".pfm"), 0, 1)
        return np.where(v <= 0.0031308, 12.92 * v, 1.055 * np.power(v, 1 / 2.4) - 0.055)
    return None


def grid_plot(rows, results, engine, name):
    pts = [r for r in rows if r["engine"] == engine]
    depths = sorted({r["max_depth"] for r in pts})
    spps = sorted({r["spp"] for r in pts})
    if not pts or not any(r["image"] for r in pts):
        return None
    by = {(r["max_depth"], r["spp"]): r for r in pts}
    fig, axes = plt.subplots(len(depths), 2 * len(spps), figsize=(1.9 * 2 * len(spps), 1.6 * len(depths)),
                             squeeze=False)
    for i, d in enumerate(depths):
        for j, s in enumerate(spps):
            r = by.get((d, s))
            for k, (key, label) in enumerate((("image", "render"), ("heatmap_ref", "|diff| vs ref"))):
                ax = axes[i][2 * j + k]
                ax.set_xticks([])
                ax.set_yticks([])
                img = read_view(results, r[key]) if r else None
                if img is not None:
                    ax.imshow(img, interpolation="nearest")
                else:
                    ax.text(0.5, 0.5, "skipped" if r and r["status"] == "skipped" else "-", ha="center",
                            va="center", fontsize=8, transform=ax.transAxes)
                if i == 0:
                    ax.set_title(f"spp {s}: {label}", fontsize=7)
                if j == 0 and k == 0:
                    ax.set_ylabel(f"depth {d}", fontsize=8)
    fig.suptitle(f"{engine}: renders and difference to the reference (heatmap)", fontsize=10)
    fig.tight_layout()
    return save(fig, results, name)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results")
    ap.add_argument("--readme", action="store_true", help="also write RESULTS/README.md")
    ap.add_argument("--check", action="store_true", help="draw nothing; exit 1 if RESULTS/README.md is not current")
    ap.add_argument("--default-depth", type=int, default=10, help="depth of the headline table (scene default 10)")
    ap.add_argument("--default-spp", type=int, default=1, help="spp of the headline table (scene default 1)")
    args = ap.parse_args()
    if not os.path.exists(os.path.join(args.results, "rtbench.csv")):
        sys.exit(f"plot.py: {args.results}/rtbench.csv not found (run rtbench --out {args.results} first)")
    all_rows = load(args.results)
    cfg = main_config(all_rows)
    rows = select(all_rows, cfg)
    if args.check:
        path = os.path.join(args.results, "README.md")
        old = open(path).read() if os.path.exists(path) else ""
        if old != readme_text(args.results, all_rows, rows, cfg, args.default_depth, args.default_spp):
            print(f"plot.py: {path} is out of date; run scripts/plot.py {args.results} --readme", file=sys.stderr)
            return 1
        return 0
    load_plotting()
    draw(args.results, all_rows, rows, cfg)
    if args.readme:
        write_readme(args.results, readme_text(args.results, all_rows, rows, cfg, args.default_depth,
                                               args.default_spp))
    return 0


def draw(results, all_rows, rows, cfg):
    if rows:
        title = f"{cfg[0]} {cfg[1]}x{cfg[2]}, offset {cfg[3]}"
        line_panels(rows, results, "spp", "max_depth", "time_vs_depth.png", f"Render time vs max depth ({title})", False)
        line_panels(rows, results, "max_depth", "spp", "time_vs_spp.png", f"Render time vs spp ({title})", True)
        speedup_plot(rows, results, "speedup_vs_naive.png")
        error_plot(rows, results, "error_vs_time.png", folder_target(results))
    ladder_plot(all_rows, results, "mrays_vs_triangles.png")
    for e in engine_sort({r["engine"] for r in rows}):
        grid_plot(rows, results, e, f"grid_{e.replace(':', '_')}.png")


if __name__ == "__main__":
    sys.exit(main())
