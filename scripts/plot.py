#!/usr/bin/env python3
"""Plots and the README of an rtbench results folder, all drawn from its rtbench.csv.

usage: plot.py RESULTS_DIR [--readme] [--default-depth D] [--default-spp S]

Writes RESULTS_DIR/plots/*.png:
  time_vs_depth.png     render time vs max depth per engine, one panel per spp (log y)
  time_vs_spp.png       render time vs spp per engine, one panel per depth (log-log)
  speedup_vs_naive.png  naive time / engine time at equal settings
  error_vs_time.png     error against the reference vs time, Pareto front per engine, points (depth,spp)
  mrays_vs_triangles.png  Mrays/s vs triangle count over the tessellation ladder (pen-glass:tess=N)
  grid_<engine>.png     renders and difference-to-reference heatmaps across depth x spp
Points skipped by the time budget are drawn hollow at their predicted time, never as measurements.
With --readme, also writes RESULTS_DIR/README.md: the headline table (engines side by side at the
default settings) and the fastest configuration per error level, generated from the CSV.
"""
import argparse
import csv
import json
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

ENGINE_ORDER = ["naive", "naive-double", "embree", "vulkan", "vulkan:query", "vulkan:pipeline"]
MARKERS = {"naive": "o", "naive-double": "D", "embree": "s", "vulkan": "^", "vulkan:query": "^", "vulkan:pipeline": "v"}


def fnum(row, key):
    v = row.get(key, "")
    if v in ("", None):
        return None
    try:
        return float(v)
    except ValueError:
        return None


def engine_sort(engines):
    return sorted(engines, key=lambda e: (ENGINE_ORDER.index(e) if e in ENGINE_ORDER else 99, e))


def colors(engines):
    cmap = plt.get_cmap("tab10")
    return {e: cmap(i % 10) for i, e in enumerate(engine_sort(engines))}


def reference_seed_note(rows):
    """Whether the references drew their own samples (rows from before ref_seed shared the images' seed)."""
    with_ref = [r for r in rows if r.get("ref_hash")]
    if with_ref and all(r.get("ref_seed") for r in with_ref):
        return ("References are rendered from their own sample stream (`ref_seed`), so the error against them "
                "estimates the error against the truth.")
    return ("These rows predate `ref_seed`: their references used the images' own seed, so an image's samples are "
            "among its reference's and every `ref_*` figure is too flattering (on pen-glass 160x117 an spp-2 image "
            "showed RMSE 0.0751 against a same-seed spp-8 reference, 0.0915 against an independent one, 0.0843 "
            "against spp 256; see the top-level README).")


def load(results):
    with open(os.path.join(results, "rtbench.csv"), newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k in ("width", "height", "spp", "max_depth", "threads", "triangles"):
            r[k] = int(r[k]) if r.get(k) else None
    return rows


def main_config(rows):
    """The (scene, size, offset, threads-insensitive) group with the most points: the depth x spp grid."""
    counts = {}
    for r in rows:
        if ":tess=" in r["scene"]:
            continue
        k = (r["scene"], r["width"], r["height"], r["offset"])
        counts[k] = counts.get(k, 0) + 1
    if not counts:
        return None
    return max(counts, key=counts.get)


def select(rows, cfg):
    if cfg is None:
        return []
    scene, w, h, off = cfg
    out = [r for r in rows if r["scene"] == scene and r["width"] == w and r["height"] == h and r["offset"] == off]
    # One thread setting per engine: the largest requested (0 = all cores counts as largest).
    best = {}
    for r in out:
        t = r["threads"] if r["threads"] != 0 else 10**6
        best[r["engine"]] = max(best.get(r["engine"], -1), t)
    return [r for r in out if (r["threads"] if r["threads"] != 0 else 10**6) == best[r["engine"]]]


def time_s(r):
    """Measured seconds per render, or None."""
    t = fnum(r, "time_ms_mean")
    return t / 1e3 if (r["status"] == "ok" and t is not None) else None


def predicted_s(r):
    return fnum(r, "predicted_s") if r["status"] == "skipped" else None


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


def error_plot(rows, results, name):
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
    rows = [r for r in all_rows if ":tess=" in r["scene"] and r["status"] == "ok" and r["triangles"]]
    if not rows:
        return None
    engines = engine_sort({r["engine"] for r in rows})
    col = colors(engines)
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for e in engines:
        pts = sorted((r["triangles"], fnum(r, "mrays_per_s")) for r in rows if r["engine"] == e)
        ax.plot(*zip(*pts), marker=MARKERS.get(e, "o"), color=col[e], label=e)
    skipped = [r for r in all_rows if ":tess=" in r["scene"] and r["status"] == "skipped"]
    for r in skipped:
        if r["triangles"] and fnum(r, "predicted_s"):
            ax.annotate(f"{r['engine']} skipped", (r["triangles"], ax.get_ylim()[0]), fontsize=6, rotation=90)
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("triangles (pen-glass:tess=N)")
    ax.set_ylabel("Mrays/s")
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


# ---- README -------------------------------------------------------------------------------------


def fmt(v, digits=3):
    if v is None:
        return "n/a"
    if isinstance(v, float) and math.isinf(v):
        return "inf"
    return f"{v:.{digits}g}"


def headline(rows, depth, spp):
    naive = next((r for r in rows if r["engine"] == "naive" and r["max_depth"] == depth and r["spp"] == spp), None)
    naive_t = time_s(naive) if naive else None
    lines = ["| engine | status | time per render (s) | Mrays/s | speedup over naive | PSNR vs ref (dB) | FLIP vs ref | RMSE vs naive |",
             "|---|---|---|---|---|---|---|---|"]
    for e in engine_sort({r["engine"] for r in rows}):
        r = next((r for r in rows if r["engine"] == e and r["max_depth"] == depth and r["spp"] == spp), None)
        if r is None:
            continue
        t = time_s(r)
        if t is None:
            lines.append(f"| {e} | {r['status']} (predicted {fmt(fnum(r, 'predicted_s'))} s) | n/a | n/a | n/a | n/a | n/a | n/a |")
            continue
        speed = naive_t / t if naive_t else None
        lines.append(f"| {e} | ok | {fmt(t)} | {fmt(fnum(r, 'mrays_per_s'))} | {fmt(speed)} | "
                     f"{fmt(fnum(r, 'ref_psnr'))} | {fmt(fnum(r, 'ref_flip'))} | "
                     f"{'(itself)' if e == 'naive' else fmt(fnum(r, 'naive_rmse'))} |")
    return lines


def best_per_error(rows, metric="ref_flip", levels=(0.3, 0.2, 0.15, 0.1, 0.05, 0.02)):
    engines = engine_sort({r["engine"] for r in rows})
    lines = ["| FLIP vs ref <= | " + " | ".join(engines) + " |", "|---|" + "---|" * len(engines)]
    for lv in levels:
        cells = []
        for e in engines:
            ok = [r for r in rows if r["engine"] == e and time_s(r) and fnum(r, metric) is not None and fnum(r, metric) <= lv]
            if ok:
                b = min(ok, key=time_s)
                cells.append(f"depth {b['max_depth']}, spp {b['spp']}: {fmt(time_s(b))} s (FLIP {fmt(fnum(b, metric))})")
            else:
                cells.append("none measured")
        lines.append(f"| {lv} | " + " | ".join(cells) + " |")
    return lines


def other_results(results):
    """Sections for what the other scripts left in the folder (each generated by its own script)."""
    out = []
    cold = os.path.join(results, "cold_start.md")
    if os.path.exists(cold):
        out += ["## Cold start: where one render process spends its time", "",
                "One process per render (`scripts/cold_start.py`; run 1 of each setting, the first process; "
                "`scripts/plot_cold_start.py` draws the bars):", "", open(cold).read().strip(), ""]
        if os.path.exists(os.path.join(results, "plots", "cold_start.png")):
            out += ["![cold_start.png](plots/cold_start.png)", ""]
    probe = os.path.join(results, "glsl_shading_probe.txt")
    if os.path.exists(probe):
        out += ["## GLSL shading tables on this device", "",
                "`glsl_shading_probe.txt`: `rtb_shading_probe_test` (the shaders' Fresnel, refraction, offsets and "
                "PCG evaluated on the device against the C++ float and double tables).", ""]
        with open(probe) as fh:
            lines = fh.read().splitlines()
        table = [l for l in lines if l.startswith(("GLSL vs", "ior ", "transmittedCos2")) or l[:1].isdigit()]
        if table:
            out += ["```", *table, "```", ""]
    if os.path.exists(os.path.join(results, "node_runs.md")):
        out += ["## How this folder was measured", "",
                "[node_runs.md](node_runs.md): the node calls, their commands, and what to know when reading "
                "the tables.", ""]
    if os.path.exists(os.path.join(results, "micro_benchmarks.md")):
        out += ["## Micro-benchmarks", "", "[micro_benchmarks.md](micro_benchmarks.md): `vulkan_bench` and "
                "`rtb_engines_bench` figures measured on this machine before the harness ran here.", ""]
    if os.path.exists(os.path.join(results, "stability", "README.md")):
        out += ["## Stability", "", "[stability/README.md](stability/README.md): `rtbench-stability` on this machine.", ""]
    if os.path.exists(os.path.join(results, "cost_images.md")):
        out += ["## Cost images", "", "[cost_images.md](cost_images.md): where the rays and the time go (pen-glass at depth 1, 5 "
                "and 16) and two engine disagreements traced to their rays (`scripts/cost_images.py`).", ""]
    return out


def write_readme(results, all_rows, rows, cfg, plots, depth, spp):
    manifest = {}
    mpath = os.path.join(results, "manifest.json")
    if os.path.exists(mpath):
        with open(mpath) as f:
            manifest = json.load(f)
    host = manifest.get("host", {})
    machine = manifest.get("machine", os.path.basename(os.path.abspath(results)))
    out = [f"# rtbench results: {machine}", "",
           "Generated by `scripts/plot.py --readme` from `rtbench.csv` and `manifest.json` (do not edit by hand;",
           "re-run `scripts/reproduce.sh " + machine + "`).", ""]
    out += ["## Machine and build", "",
            f"- CPU: {host.get('cpu_model', '?')}, {host.get('logical_cores', '?')} logical cores, "
            f"{fmt((host.get('memory_bytes') or 0) / 2**30)} GiB memory; {host.get('os', '')}"]
    gpu = manifest.get("gpu")
    if gpu:
        devs = gpu.get("devices") or []
        desc = "; ".join(f"{d.get('deviceName', '?')} (driver {d.get('driverVersion', '?')} {d.get('driverInfo', '')}, "
                         f"Vulkan {d.get('apiVersion', '?')})" for d in devs) or gpu.get("engine_device", "?")
        out.append(f"- GPU: {desc}")
    b = manifest.get("build", {})
    commits = sorted({(r.get("commit"), r.get("code_version")) for r in rows if r.get("commit")})
    if commits:
        built = "; ".join(f"commit `{c}` (code version `{v}`)" for c, v in commits)
    else:  # folders from before per-row provenance: one commit for the folder
        built = f"commit `{manifest.get('git_commit', b.get('commit', '?'))}`"
    out.append(f"- Build: {b.get('compiler', '?')}, {b.get('build_type', '?')}; {built}")
    libs = manifest.get("libraries", {})
    if libs:
        out.append("- Libraries: " + ", ".join(f"{k} {v}" for k, v in sorted(libs.items())))
    runs = manifest.get("runs", [])
    if runs:
        out.append(f"- Runs: {len(runs)}, first {runs[0].get('started', '?')}, last finished {runs[-1].get('finished', 'not finished')}")
    notes = [f"{k}: {v['note']}" for k, v in sorted(manifest.get("engines", {}).items()) if v.get("note")]
    if notes:
        out += ["- Engines not measured here: " + "; ".join(notes)]
    out.append("")
    if cfg:
        scene, w, h, off = cfg
        refs = sorted({(r["ref_engine"], r["ref_spp"], r["ref_depth"]) for r in rows if r.get("ref_hash")})
        ref_mw = {v.get("min_weight") for v in manifest.get("references", {}).values() if v.get("scene") == scene}
        out += [f"## Headline: {scene}, {w}x{h}, depth {depth}, spp {spp}, offset {off}", ""]
        out += headline(rows, depth, spp)
        out += ["", "Time is the mean over the repetitions of one render (build excluded, CPU: wall clock of the "
                "render call, GPU: timestamp queries). Speedup is naive time / engine time at the same settings. "
                "Error is against the reference image: " +
                "; ".join(f"{e} at spp {s}, depth {d}" for e, s, d in refs) +
                (f", branches below path weight {', '.join(f'{m:g}' for m in sorted(x for x in ref_mw if x))} pruned" if any(ref_mw) else "") + ".",
                "", reference_seed_note(rows), ""]
        out += ["## Fastest configuration per error level", ""]
        out += best_per_error(rows)
        n_ok = sum(1 for r in rows if r["status"] == "ok")
        n_skip = sum(1 for r in rows if r["status"] == "skipped")
        n_err = sum(1 for r in rows if r["status"] == "error")
        out += ["", f"{n_ok} points measured, {n_skip} skipped because a pilot render predicted they would exceed the "
                f"per-point time budget (drawn hollow at the predicted time in the plots), {n_err} failed.", ""]
    ladder = [r for r in all_rows if ":tess=" in r["scene"]]
    if ladder:
        out += ["## Tessellation ladder", "", "| scene | triangles | engine | status | s per render | Mrays/s |",
                "|---|---|---|---|---|---|"]
        for r in sorted(ladder, key=lambda r: (r["triangles"] or 0, r["engine"])):
            out.append(f"| {r['scene']} | {r['triangles']} | {r['engine']} | {r['status']} | {fmt(time_s(r))} | "
                       f"{fmt(fnum(r, 'mrays_per_s'))} |")
        out.append("")
    out += other_results(results)
    out += ["## Plots", ""]
    for p in plots:
        if p:
            rel = os.path.relpath(p, results)
            out += [f"![{os.path.basename(p)}]({rel})", ""]
    path = os.path.join(results, "README.md")
    with open(path + ".tmp", "w") as f:
        f.write("\n".join(out) + "\n")
    os.replace(path + ".tmp", path)
    print("plot.py: wrote", path)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("results")
    ap.add_argument("--readme", action="store_true", help="also write RESULTS/README.md")
    ap.add_argument("--default-depth", type=int, default=10, help="depth of the headline table (scene default 10)")
    ap.add_argument("--default-spp", type=int, default=1, help="spp of the headline table (scene default 1)")
    args = ap.parse_args()
    if not os.path.exists(os.path.join(args.results, "rtbench.csv")):
        sys.exit(f"plot.py: {args.results}/rtbench.csv not found (run rtbench --out {args.results} first)")
    all_rows = load(args.results)
    cfg = main_config(all_rows)
    rows = select(all_rows, cfg)
    plots = []
    if rows:
        title = f"{cfg[0]} {cfg[1]}x{cfg[2]}, offset {cfg[3]}"
        plots.append(line_panels(rows, args.results, "spp", "max_depth", "time_vs_depth.png",
                                 f"Render time vs max depth ({title})", False))
        plots.append(line_panels(rows, args.results, "max_depth", "spp", "time_vs_spp.png",
                                 f"Render time vs spp ({title})", True))
        plots.append(speedup_plot(rows, args.results, "speedup_vs_naive.png"))
        plots.append(error_plot(rows, args.results, "error_vs_time.png"))
    plots.append(ladder_plot(all_rows, args.results, "mrays_vs_triangles.png"))
    for e in engine_sort({r["engine"] for r in rows}):
        plots.append(grid_plot(rows, args.results, e, f"grid_{e.replace(':', '_')}.png"))
    if args.readme:
        write_readme(args.results, all_rows, rows, cfg, plots, args.default_depth, args.default_spp)


if __name__ == "__main__":
    main()
