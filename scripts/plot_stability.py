#!/usr/bin/env python3
"""Plots and README for the stability study of bench/stability/stability.cpp (rtbench-stability).

usage: scripts/plot_stability.py DIR   (DIR holds offsets.csv, depth.csv, convergence.csv,
min_weight.csv, specialize.csv, specialize_callgrind.csv, watertight.csv, geometry.csv, any of them;
writes DIR/*.png and DIR/README.md)
Every number in the README is read from the CSVs.
"""
import csv
import math
import pathlib
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def rows(d, name):
    p = d / name
    if not p.exists():
        return []
    with p.open() as f:
        return list(csv.DictReader(f))


def finish(fig, ax, out, name, which):
    """Legend, grid, layout; saves out/name and returns name (the README links it)."""
    ax.legend(fontsize=8)
    ax.grid(True, which=which, alpha=0.3)
    fig.tight_layout()
    fig.savefig(out / name, dpi=110)
    plt.close(fig)
    return name


def bad_pixels_plot(r, xkey, xlabel, title, out, name, marks=()):
    """Bad-pixel % per (engine, offset mode) against r[xkey], log-log; marks: (x, y, label) lines."""
    fig, ax = plt.subplots(figsize=(7, 4.5))
    series = {}
    for x in r:
        series.setdefault((x["engine"], x["offset"]), []).append((float(x[xkey]), 100 * float(x["bad_fraction"])))
    for (eng, off), pts in sorted(series.items()):
        pts.sort()
        ax.plot([p[0] for p in pts], [max(p[1], 1e-3) for p in pts], "o-" if off == "bias" else "s--",
                label=f"{eng}, {off}")
    for mx, my, label in marks:
        ax.axvline(mx, color="grey", lw=0.8, ls=":")
        ax.text(mx, my, " " + label, fontsize=8, color="grey")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel("bad pixels (% off the double robust reference by > 0.1)")
    ax.set_title(title + " (0 plotted at 1e-3 %)")
    return finish(fig, ax, out, name, which="both")


def offsets_plot(d, r, out):
    unshifted = [x for x in r if float(x["shift"]) == 0]
    if not unshifted:
        return None
    return bad_pixels_plot(unshifted, "scale", "scene scale (pen-glass scaled about the origin; bias stays 0.001)",
                           "Self-intersection: bias vs robust offsets across scale", out, "offsets_vs_scale.png")


def depth_plot(d, r, out):
    if not r:
        return None
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    by = {}
    for x in r:
        by.setdefault(x["engine"], []).append((int(x["max_depth"]), int(x["reflection"]), int(x["analytic_reflection"])))
    for eng, pts in sorted(by.items()):
        pts.sort()
        ax.plot([p[0] for p in pts], [max(p[1], 1) for p in pts], "o", label=eng, alpha=0.7)
    pts = sorted(next(iter(by.values())))
    ax.plot([p[0] for p in pts], [max(p[2], 1) for p in pts], "k-", label="analytic W*H*depth")
    ax.set_yscale("log")
    ax.set_xlabel("max_depth")
    ax.set_ylabel("reflection rays")
    ax.set_title("mirror-box: every ray reaches max_depth")
    return finish(fig, ax, out, "depth_rays.png", which="major")


def convergence_plot(d, r, out):
    if not r:
        return None
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    by, slopes = {}, {}
    for x in r:
        if x["spp"] == "slope":
            slopes[x["engine"]] = float(x["rmse"])
        else:
            by.setdefault(x["engine"], []).append((int(x["spp"]), float(x["rmse"])))
    for eng, pts in sorted(by.items()):
        pts.sort()
        ax.loglog([p[0] for p in pts], [p[1] for p in pts], "o-", label=f"{eng} (slope {slopes.get(eng, float('nan')):.3f})")
    pts = sorted(next(iter(by.values())))
    ax.loglog([p[0] for p in pts], [pts[0][1] * math.sqrt(pts[0][0] / p[0]) for p in pts], "k:", label="1/sqrt(spp)")
    ax.set_xlabel("spp")
    ax.set_ylabel("RMSE vs high-spp reference")
    ax.set_title("still-life (diffuse only): convergence")
    return finish(fig, ax, out, "convergence.png", which="both")


def min_weight_plot(d, r, out):
    if not r:
        return None
    fig, ax = plt.subplots(figsize=(6.5, 4.2))
    by = {}
    for x in r:
        by.setdefault(x["engine"], []).append((float(x["render_seconds"]), float(x["rmse"]), x["min_weight"]))
    for eng, pts in sorted(by.items()):
        ax.plot([p[0] for p in pts], [max(p[1], 1e-6) for p in pts], "o-", label=eng)
        for t, e, w in pts:
            ax.annotate(w, (t, max(e, 1e-6)), fontsize=6, xytext=(3, 3), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("render seconds")
    ax.set_ylabel("RMSE vs min-weight 0 (0 plotted at 1e-6)")
    ax.set_title("pen-glass: --min-weight as a speed-accuracy knob")
    return finish(fig, ax, out, "min_weight.png", which="both")


def geometry_plot(d, r, out):
    thin = [x for x in r if float(x["lift"]) == 0.01]
    if not thin:
        return None
    ulp256 = 256 * 2.0 ** -22  # 256 float ULPs at the glass's radius 2 (the robust offset's step there)
    return bad_pixels_plot(thin, "wall", "glass wall thickness (pen-glass:wall=W; glass radius 2)",
                           "Thin walls: bias vs robust offsets", out, "thin_walls.png",
                           marks=((0.001, 2e-3, "bias 0.001"), (ulp256, 2e-2, "256 ULP at r=2")))


def specialize_pairs(r):
    """(engine, scene, specialized row, full row) for every engine and scene measured both ways."""
    by = {}
    for x in r:
        by.setdefault((x["engine"], x["scene"]), {})[x["specialize"]] = x
    return [(eng, scene, v["1"], v["0"]) for (eng, scene), v in by.items() if "1" in v and "0" in v]


def ratio(full, specialized):
    return f"{full / specialized:.3f}" if specialized > 0 else "n/a"


def specialize_rows(spec):
    """(engine, scene, size, seconds specialized, seconds full, ratio, same image) per engine and scene."""
    out = []
    for eng, scene, on, off in specialize_pairs(spec):
        t_on, t_off = float(on["render_seconds"]), float(off["render_seconds"])
        out.append([eng, scene, f"{on.get('width', '?')}x{on.get('height', '?')}", f"{t_on:.4g}", f"{t_off:.4g}",
                    ratio(t_off, t_on), {"1": "yes", "0": "NO"}.get(off.get("same_image", ""), "?")])
    return out


def callgrind_rows(cg):
    """(engine, scene, size, render instructions specialized, full, full / specialized) per engine and scene."""
    out = []
    for eng, scene, on, off in specialize_pairs(cg):
        n_on, n_off = int(on["instructions_render"]), int(off["instructions_render"])
        out.append([eng, scene, f"{on['width']}x{on['height']}", f"{n_on:,}", f"{n_off:,}", ratio(n_off, n_on)])
    return out


def table(header, body):
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in body]
    return "\n".join(lines)


def main():
    if len(sys.argv) != 2 or sys.argv[1] in ("-h", "--help"):
        sys.exit(__doc__)
    d = pathlib.Path(sys.argv[1])
    if not d.is_dir():
        sys.exit(f"plot_stability: {d} is not a folder (it should hold the CSVs of rtbench-stability)")
    off, dep, conv, mw, spec, wt, geo = (rows(d, n) for n in
                                         ("offsets.csv", "depth.csv", "convergence.csv", "min_weight.csv", "specialize.csv",
                                          "watertight.csv", "geometry.csv"))
    cg = rows(d, "specialize_callgrind.csv")
    plots = [p for p in (offsets_plot(d, off, d), depth_plot(d, dep, d), convergence_plot(d, conv, d), min_weight_plot(d, mw, d),
                         geometry_plot(d, geo, d)) if p]
    md = ["# Stability at the extremes (generated by scripts/plot_stability.py from the CSVs here)", "",
          "Reproduce with `scripts/reproduce_stability.sh MACHINE` (`rtbench-stability --out DIR`, then "
          "`scripts/plot_stability.py DIR`); `--only STUDY` reruns one study.", ""]
    if off:
        md += ["## Self-intersection: bias vs robust offsets", "",
               "Bad pixels: largest channel off the double-precision naive render with robust offsets at the same scale by more than 0.1.", "",
               table(["scene", "engine", "offset", "bad pixels", "bad %", "rays / reference rays"],
                     [[x["scene"], x["engine"], x["offset"], x["bad_pixels"], f'{100 * float(x["bad_fraction"]):.2f}',
                       f'{int(x["rays"]) / max(1, int(x["reference_rays"])):.3f}'] for x in off]), ""]
    if dep:
        bad = [x for x in dep if x["reflection"] != x["analytic_reflection"]]
        md += ["## Depth extremes (mirror-box)", "",
               f"{len(dep)} renders from depth 0 to 128; reflection rays equal the analytic count in "
               f"{len(dep) - len(bad)} of them.", "",
               table(["engine", "max_depth", "reflection rays", "analytic", "seconds"],
                     [[x["engine"], x["max_depth"], x["reflection"], x["analytic_reflection"], x["render_seconds"]] for x in dep]), ""]
    if conv:
        md += ["## Convergence (still-life, diffuse only)", "",
               table(["engine", "fitted slope of log RMSE vs log spp (1/sqrt(spp): -0.5)"],
                     [[x["engine"], x["rmse"]] for x in conv if x["spp"] == "slope"]), ""]
    if mw:
        md += ["## --min-weight (pen-glass, depth 10)", "",
               table(["engine", "min weight", "rays", "seconds", "RMSE vs 0"],
                     [[x["engine"], x["min_weight"], x["rays"], x["render_seconds"], x["rmse"]] for x in mw]), ""]
    if spec:
        md += ["## Modelling only what the scene requires: specialization", "",
               "Vulkan: specialization constants from the scene's features; CPU engines: the integrator's template "
               "variant for the scene (still-life: diffuse only, mirror-box: no dielectric, pen-glass: all). "
               "Fastest of 3 renders each, ray counters off; speedup = full / specialized. On the CPU engines "
               "pen-glass runs the same variant both ways, so its ratios show the timing noise of the machine.", "",
               table(["engine", "scene", "size", "specialized s", "full s", "speedup", "same image"], specialize_rows(spec)), ""]
    if cg:
        md += ["Instructions the CPU engines execute in the render (callgrind; the run minus a 1x1 run of the same "
               "command, so start-up and the BVH build drop out; one thread, spp 1, depth 10; "
               "`scripts/callgrind_specialize.sh`). Deterministic, unlike the timings above: a 1% difference is real.", "",
               table(["engine", "scene", "size", "specialized", "full", "full / specialized"], callgrind_rows(cg)), ""]
    if geo:
        md += ["## Thin walls and coincident surfaces (pen-glass:wall=W,lift=L)", "",
               "Bad pixels against the double-precision naive render with robust offsets; 'vs naive': pixels where the "
               "engine differs by > 0.1 from the float naive engine with the same offset mode (the engines' triangle "
               "tests disagreeing). lift = 0 puts the glass's bottom on the floor: coincident surfaces.", "",
               table(["wall", "lift", "engine", "offset", "bad pixels", "bad %", "vs naive", "rays / reference rays"],
                     [[x["wall"], x["lift"], x["engine"], x["offset"], x["bad_pixels"], f'{100 * float(x["bad_fraction"]):.2f}',
                       x["bad_vs_naive"], f'{int(x["rays"]) / max(1, int(x["reference_rays"])):.3f}'] for x in geo]), ""]
    if wt:
        md += ["## Watertight triangle test (naive engine)", "",
               table(["scene", "test", "rays", "reflection", "analytic reflection", "seconds"],
                     [[x["scene"], x["test"], x["rays"], x["reflection"], x["analytic_reflection"], x["render_seconds"]] for x in wt]), ""]
    md += [f"![{p}]({p})" for p in plots]
    (d / "README.md").write_text("\n".join(md) + "\n")
    print(f"wrote {d / 'README.md'} and {len(plots)} plots")


if __name__ == "__main__":
    main()
