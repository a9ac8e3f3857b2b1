#!/usr/bin/python3
"""Where the rays and the time go, and where two engines part: writes results/cpu-2core/cost_images.md.

1. --cost-image of pen-glass (320x234, 1 spp, Embree, one thread) at depth 1, 5 and 16, drawn as
   false-colour heatmaps of rays per pixel and microseconds per pixel (R and G of the cost image).
2. Two disagreements found with the tools: the pixels whose ray counts differ between two engines
   (the difference of their cost images), each traced in both (--trace-pixel) and compared
   (rt-compare --rays); the first ray that differs is quoted.

usage: /usr/bin/python3 scripts/cost_images.py [--bin-dir build] [--out results/cpu-2core]
Needs numpy and matplotlib (Debian's python3-matplotlib) and the built rt-embree, rt-naive,
rt-vulkan (a Vulkan device with ray tracing; lavapipe will do) and rt-compare.
"""
import argparse
import json
import os
import shlex
import subprocess
import sys
import tempfile

import numpy as np

DEPTHS = (1, 5, 16)
SIZE = (320, 234)


def read_pfm(path):
    """A PFM as a float array of shape (height, width, channels), top row first."""
    with open(path, "rb") as f:
        kind = f.readline().strip()
        width, height = map(int, f.readline().split())
        scale = float(f.readline())
        channels = 3 if kind == b"PF" else 1
        data = np.frombuffer(f.read(), dtype="<f4" if scale < 0 else ">f4")
    # float64: per-pixel counts are exact in float32, but their sums over an image are not
    return data.reshape(height, width, channels)[::-1].astype(np.float64)


def run(cmd, **kw):
    print("+", " ".join(shlex.quote(c) for c in cmd), file=sys.stderr)
    return subprocess.run(cmd, check=True, text=True, **kw)


def binary(bin_dir, program):
    return os.path.join(bin_dir, {"rt-naive": "cpu_tracer/naive", "rt-embree": "cpu_tracer/embree",
                                  "rt-vulkan": "gpu_tracer", "rt-compare": "bench"}[program], program)


def render(bin_dir, program, args, tmp, tag):
    cost, stats = os.path.join(tmp, tag + ".pfm"), os.path.join(tmp, tag + ".json")
    run([binary(bin_dir, program), "-q", *args, "--cost-image", cost, "--stats", stats])
    with open(stats) as f:
        return read_pfm(cost), json.load(f)


def heatmap(cost, stats, depth, png):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    fig, axes = plt.subplots(1, 2, figsize=(10, 3.9))
    for ax, channel, title in ((axes[0], 0, "rays per pixel"), (axes[1], 1, "microseconds per pixel")):
        v = cost[..., channel]
        im = ax.imshow(np.maximum(v, 1e-3 if channel else 1), cmap="inferno",
                       norm=LogNorm(vmin=max(v[v > 0].min(), 1e-3 if channel else 1), vmax=v.max()))
        ax.set_title(f"{title} (max {v.max():.0f})")
        ax.axis("off")
        fig.colorbar(im, ax=ax, fraction=0.035)
    fig.suptitle(f"pen-glass {SIZE[0]}x{SIZE[1]}, 1 spp, depth {depth}, Embree 1 thread: "
                 f"{stats['rays']['total']:,} rays, {stats['render_seconds'] * 1e3:.0f} ms")
    fig.tight_layout()
    fig.savefig(png, dpi=80)
    plt.close(fig)


def share_in_top(values, fraction):
    """The share of the total held by the costliest `fraction` of the pixels."""
    v = np.sort(values.ravel())[::-1]
    return v[: max(1, int(len(v) * fraction))].sum() / max(v.sum(), 1e-30)


def disagreement(bin_dir, tmp, a, b, settings, lines):
    """Renders with engines a and b (program, extra flags, label), traces the first pixel whose ray
    counts differ in both, and appends what rt-compare --rays says to `lines`."""
    (pa, fa, la), (pb, fb, lb) = a, b
    ca, sa = render(bin_dir, pa, settings + fa, tmp, "dis_" + la)
    cb, sb = render(bin_dir, pb, settings + fb, tmp, "dis_" + lb)
    diff = cb[..., 0] - ca[..., 0]
    ys, xs = np.nonzero(diff)
    lines.append(f"`{' '.join(settings)}`: {la} {sa['rays']['total']:,} rays, {lb} {sb['rays']['total']:,}; "
                 f"the cost images differ in {len(xs)} pixel(s): " +
                 ", ".join(f"({x}, {y}): {ca[y, x, 0]:.0f} vs {cb[y, x, 0]:.0f}" for x, y in zip(xs, ys)) + ".")
    lines.append("")
    if len(xs) == 0:
        return
    x, y = int(xs[0]), int(ys[0])
    trees = []
    for program, flags, label in (a, b):
        out = os.path.join(tmp, f"{label}_{x}_{y}.jsonl")
        with open(out, "w") as f:
            run([binary(bin_dir, program), "-q", *settings, *flags, "--trace-pixel", f"{x},{y}"], stdout=f)
        trees.append(out)
    cmp = subprocess.run([binary(bin_dir, "rt-compare"), "--rays", *trees, "--tolerance", "1e-4"],
                         text=True, capture_output=True)
    lines.append("```")
    for program, flags, label in (a, b):
        lines.append(" ".join([program, *settings, *flags, "--trace-pixel", f"{x},{y}", ">", f"{label}.jsonl"]))
    lines.append(f"rt-compare --rays {la}.jsonl {lb}.jsonl --tolerance 1e-4   # exit {cmp.returncode}")
    lines.append("```")
    lines.append("")
    lines.append("```")
    lines.extend(cmp.stdout.replace(tmp + "/", "").rstrip().splitlines())
    lines.append("```")
    lines.append("")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin-dir", default="build")
    ap.add_argument("--out", default="results/cpu-2core")
    args = ap.parse_args()
    figures = os.path.join(args.out, "cost_images")
    os.makedirs(figures, exist_ok=True)
    md = ["<!-- Generated by scripts/cost_images.py; run it again rather than editing. -->",
          "# Where the rays and the time go: cost images",
          "",
          "`--cost-image FILE` (every engine) writes a float image (.pfm or .exr): **R** = rays traced in the",
          "pixel (every kind, all samples), **G** = microseconds spent on the pixel (CPU engines, each pixel",
          "timed on its thread; 0 on the GPU), **B** = 0. The sum of R equals the render's ray total",
          "(tests `NaiveCostImage.*`, `EmbreeCostImage.*`, `VulkanCostImage.*`). Below: pen-glass at",
          f"{SIZE[0]}x{SIZE[1]}, 1 spp, Embree on one thread, log colour scales.",
          "",
          "| depth | rays | render ms | max rays / pixel | rays in the costliest 10% of pixels | median µs / pixel | pixels over 1 ms |",
          "|---:|---:|---:|---:|---:|---:|---:|"]
    with tempfile.TemporaryDirectory() as tmp:
        for depth in DEPTHS:
            cost, stats = render(args.bin_dir, "rt-embree", ["--scene", "pen-glass", "--width", str(SIZE[0]), "--height",
                                                             str(SIZE[1]), "--spp", "1", "--depth", str(depth),
                                                             "--threads", "1"], tmp, f"d{depth}")
            assert int(cost[..., 0].astype("float64").sum() + cost[..., 2].astype("float64").sum()) == stats["rays"]["total"], "cost image does not sum to the ray total"
            png = os.path.join(figures, f"pen-glass_d{depth}.png")
            heatmap(cost, stats, depth, png)
            md.append(f"| {depth} | {stats['rays']['total']:,} | {stats['render_seconds'] * 1e3:.0f} | "
                      f"{cost[..., 0].max():.0f} | {100 * share_in_top(cost[..., 0], 0.1):.0f}% | "
                      f"{np.median(cost[..., 1]):.2f} | {int((cost[..., 1] > 1000).sum())} |")
        md.append("")
        for depth in DEPTHS:
            md.append(f"![pen-glass cost at depth {depth}](cost_images/pen-glass_d{depth}.png)")
            md.append("")
        md += ["At depth 1 the cost is flat: a primary ray and a shadow ray per lit pixel, a few more on the",
               "glass. With depth the glass takes over: every dielectric hit spawns a refraction and a",
               "reflection, so the pixels seen through the glass grow geometrically until max depth cuts",
               "them, while the backdrop stays at two rays (one where it faces away from the light, and one",
               "above it, the sky). Time follows the rays; the isolated bright pixels of the time panels",
               "(milliseconds for a few rays) are the thread being preempted on a shared 2-core machine:",
               "the clock per pixel measures wall time, so a cost image's G channel is for where time goes",
               "on a quiet machine, and its R channel (exact) for where the rays go.",
               "",
               "## Where two engines part",
               "",
               "The pixels whose ray counts differ are where the cost images of two engines differ;",
               "`--trace-pixel X,Y` prints that pixel's ray tree in each (JSON lines, one ray per line, in the",
               "canonical order of docs/DESIGN.md §7) and `rt-compare --rays` names the first ray that",
               "differs.",
               ""]
        disagreement(args.bin_dir, tmp, ("rt-embree", [], "embree"), ("rt-vulkan", ["--mode", "query"], "vulkan"),
                     ["--scene", "pen-glass", "--width", "400", "--height", "292", "--spp", "1", "--depth", "10"], md)
        disagreement(args.bin_dir, tmp, ("rt-naive", [], "naive"), ("rt-embree", [], "embree"),
                     ["--scene", "pen-glass", "--width", "160", "--height", "117", "--spp", "4", "--depth", "10"], md)
    with open(os.path.join(args.out, "cost_images.notes.md")) as f:
        md += ["## What the traces show", ""] + [l for l in f.read().rstrip().splitlines() if not l.startswith("<!--")]
    with open(os.path.join(args.out, "cost_images.md") + ".tmp", "w") as f:
        f.write("\n".join(md) + "\n")
    os.replace(os.path.join(args.out, "cost_images.md") + ".tmp", os.path.join(args.out, "cost_images.md"))


if __name__ == "__main__":
    main()
