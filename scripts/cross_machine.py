#!/usr/bin/env python3
"""results/README.md: the seed report's headline across machines, from the committed results.

usage: scripts/cross_machine.py [RESULTS_DIR] [--out FILE] [--check]
Reads every results/MACHINE/rtbench.csv and results/MACHINE/headline/rtbench.csv (rtbench rows),
results/MACHINE/*.json written by an rt-ENGINE --stats render, and results/MACHINE/cold_start.csv,
and writes one table at pen-glass 1024x747, depth 10, 1 and 64 spp: naive (one thread), Embree (all
cores), Vulkan; time per render on one basis (the wall time of one render call, every engine),
Mrays/s, speedup over naive on the same machine and over the reference machine's naive (cpu-2core),
and how each figure was obtained: scripts/rtbench_predict.py ranks measured > measured by crops >
measured in one process > the point's ray count times the engine's seconds per ray at a smaller size
> the pilot's prediction, and shows each predicted figure's back-test on that machine beside it.
Nothing is typed in. --check exits 1 when the file on disk differs from what would be written (for
tests). Standard library only.
"""
import argparse
import csv
import glob
import json
import os
import sys

import rtb_engines
import rtbench_predict as rp

SCENE, WIDTH, HEIGHT, DEPTH = "pen-glass", 1024, 747, 10
SPPS = (1, 64)
ENGINES = tuple(rtb_engines.DEFAULT_SET)
BASE_MACHINE = "cpu-2core"
# The seed report's figures (the anecdote rtbench grew from), quoted, not measured here.
REPORT = "Scratchapixel's single-threaded CPU program 1537 s, a Vulkan ray-query compute shader on a Tesla T4 3.11 s"


def machine_of(results, path):
    return os.path.relpath(path, results).split(os.sep)[0]


def read_rows(results):
    """Every rtbench row with its machine folder and source file."""
    out = []
    for path in sorted(glob.glob(os.path.join(results, "*", "rtbench.csv")) +
                       glob.glob(os.path.join(results, "*", "headline", "rtbench.csv"))):
        with open(path, newline="") as fh:
            for r in csv.DictReader(fh):
                r["_machine"], r["_source"] = machine_of(results, path), os.path.relpath(path, results)
                out.append(r)
    return out


def engine_family(engine):
    return rtb_engines.family(engine)


def read_renders(results):
    out = []
    for path in sorted(glob.glob(os.path.join(results, "*", "*.json"))):
        if os.path.basename(path) != "manifest.json":
            r = rp.stats_render(path, machine_of(results, path), os.path.relpath(path, results))
            if r:
                out.append(r)
    # A render that counted its rays first (its point's figure can give Mrays/s).
    out.sort(key=lambda r: not r.get("rays"))
    for path in sorted(glob.glob(os.path.join(results, "*", "cold_start.csv"))):
        out += rp.cold_start_renders(path, machine_of(results, path), os.path.relpath(path, results))
    return out


def headline_point(spp):
    return (SCENE, WIDTH, HEIGHT, spp, DEPTH, "bias")


def manifest_line(results, machine):
    lines = []
    for m in sorted(glob.glob(os.path.join(results, machine, "manifest.json")) +
                    glob.glob(os.path.join(results, machine, "headline", "manifest.json"))):
        with open(m) as fh:
            j = json.load(fh)
        gpu = j.get("gpu", {}).get("engine_device", "")
        host = j.get("host", {})
        # Older manifests carry one git_commit; newer ones an entry per run (the commits of all runs).
        commits = [r.get("commit", "") for r in j.get("runs", []) if r.get("commit")] or [j.get("git_commit", "?")]
        commit = ", ".join(dict.fromkeys(c[:12] + ("-dirty" if c.endswith("-dirty") else "") for c in commits))
        lines.append(f"`{os.path.relpath(m, results)}`: commit {commit}, "
                     f"{host.get('cpu_model', '?')} ({host.get('logical_cores', '?')} logical cores)"
                     + (f", Vulkan device {gpu}" if gpu else "") + f", updated {j.get('updated', '?')}")
    return lines


def fmt_s(s):
    return "—" if s is None else (f"{s:.3g} s" if s < 100 else f"{s:,.0f} s")


def fmt_x(v):
    return f"{v:.3g}" if v < 100 else f"{v:,.0f}"


def tag(fig):
    """Beside a predicted figure: its method and that method's back-test on its machine."""
    return f" ({fig.how()}; {fig.band})" if fig.predicted else ""


def ratio(num_fig, den_fig):
    if not num_fig or not den_fig or not den_fig.seconds:
        return "—"
    if num_fig is den_fig:
        return "1"
    parts = [f"{name} by {f.how()}, {f.band}" for name, f in (("naive", num_fig), (den_fig.engine, den_fig))
             if f.predicted]
    text = fmt_x(num_fig.seconds / den_fig.seconds)
    return text + (" (predicted: " + "; ".join(parts) + ")" if parts else "")


def build(results):
    rows, renders = read_rows(results), read_renders(results)
    machines = sorted({r["_machine"] for r in rows} | {s["_machine"] for s in renders},
                      key=lambda m: (m != BASE_MACHINE, m))
    cells, tests = {}, {}
    for m in machines:
        pred = rp.Predictor([r for r in rows if r["_machine"] == m], [s for s in renders if s["_machine"] == m],
                            engine_of=lambda r: engine_family(r.get("engine", "")))
        tests[m] = pred.backtest()
        for spp in SPPS:
            for e in ENGINES:
                f = pred.figure(e, headline_point(spp))
                if f:
                    f.engine, f.band = e, rp.band_text(tests[m], e, f.method)
                cells[(m, spp, e)] = f
    out = ["# rtbench results across machines", "",
           "Generated by `scripts/cross_machine.py` from the committed results "
           "(`results/MACHINE/rtbench.csv`, `results/MACHINE/headline/rtbench.csv`, `rt-ENGINE --stats` JSON and "
           "`cold_start.csv` in each folder); do not edit by hand. The seed report's headline, re-measured: pen-glass "
           f"at the lesson's {WIDTH}x{HEIGHT}, depth {DEPTH}. naive runs one thread; Embree all the machine's cores; "
           "Vulkan the machine's device (lavapipe, a CPU driver, on cpu-2core). One time basis: the wall time of one "
           "render call as its caller waits for it, for every engine (scene build and process start-up excluded: see "
           "each folder's cold-start breakdown); a GPU's timestamps are shown apart and never divided into a CPU time.",
           "", f"The report: {REPORT} (494x).", "",
           "How a figure was obtained (`scripts/rtbench_predict.py`), best first: *measured* (rtbench, median of its "
           "repetitions), *measured (N crops)* (the sum of N crop renders), *measured (one render)* (an `rt-ENGINE "
           "--stats` render or a `cold_start.py` process), *rays x s/ray* (the point's ray count, counted there by "
           "another engine, times this engine's seconds per ray at the same depth at a smaller size), *pilot* "
           "(rtbench's extrapolation over depth). Beside every predicted figure: predicted/measured of that method "
           "on that machine's measured points (each predicted without itself; each folder's README lists them).", "",
           "| machine | spp | engine | time per render (wall) | GPU timestamps | Mrays/s (wall) "
           f"| x naive, same machine (wall / wall) | x naive on {BASE_MACHINE} (wall / wall) | how |",
           "|---|---|---|---|---|---|---|---|---|"]
    for m in machines:
        for spp in SPPS:
            for e in ENGINES:
                c = cells[(m, spp, e)]
                if c is None:
                    out.append(f"| {m} | {spp} | {e} | — | — | — | — | — | not measured, nothing to predict from |")
                    continue
                gpu = gpu_figure(rows, renders, m, e, spp)
                rate = f"{c.rays / c.seconds / 1e6:.3g}" if c.rays and c.seconds else "—"
                if c.predicted and rate != "—":
                    rate += f" (predicted: {c.method})"
                same = ratio(cells.get((m, spp, "naive")), c)
                ref = ratio(cells.get((BASE_MACHINE, spp, "naive")), c)
                out.append(f"| {m} | {spp} | {e} | {fmt_s(c.seconds)}{tag(c)} | {gpu} | {rate} | {same} | "
                           f"{ref} | {c.how()}: `{c.source}` |")
    out += ["", "Where each folder's figures come from:", ""]
    for m in machines:
        for line in manifest_line(results, m):
            out.append(f"- {line}")
    out += ["", "Rays are counted by the engines (every kind: primary, reflection, refraction, shadow); the "
            "engines trace the same rays, so a predicted time uses the count another engine measured at the same "
            "point on that machine. Ratios across machines compare different hardware, as the report's 494x did; "
            "the same-machine column is the fair one. A ratio with a predicted operand says so and carries that "
            "operand's back-test.", ""]
    return "\n".join(out)


def gpu_figure(rows, renders, machine, engine, spp):
    """The GPU timestamps of the measured point, for the record (never a ratio's operand)."""
    # (the rtbench row's, else a --stats render's)
    if engine != "vulkan":
        return "—"
    p = headline_point(spp)
    for r in rows:
        if r["_machine"] == machine and engine_family(r.get("engine")) == engine and rp.point_of(r) == p \
                and rp.gpu_s(r):
            return fmt_s(rp.gpu_s(r))
    for s in renders:
        if s["_machine"] == machine and s["engine"] == engine and rp.point_of(s) == p and s.get("gpu_seconds"):
            return fmt_s(s["gpu_seconds"])
    return "—"


def with_bundles(args):
    """The table over the results folder plus each bundle's machine (refused in one line: a damaged,
    tampered or incomplete bundle, or one of a machine the folder already has)."""
    import shutil
    import tempfile
    import bundle
    tmp = tempfile.mkdtemp(prefix="rtb-cross-")
    try:
        root = os.path.join(tmp, "results")
        shutil.copytree(args.results, root, ignore=shutil.ignore_patterns("*.exr", "*.pfm", "*.png", "*.html"))
        for b in args.bundle:
            try:
                bundle.extract(b, root)
            except bundle.Refused as e:
                print(f"cross_machine: {b}: refused: {e}", file=sys.stderr)
                return 1
        text = build(root)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if args.out:
        with open(args.out + ".partial", "w") as fh:
            fh.write(text)
        os.replace(args.out + ".partial", args.out)
        print(f"cross_machine: wrote {args.out}")
    else:
        sys.stdout.write(text)
    return 0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", nargs="?", default=os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "results"))
    ap.add_argument("--out")
    ap.add_argument("--check", action="store_true")
    ap.add_argument("--bundle", action="append", default=[],
                    help="a result bundle from another machine (scripts/bundle.py), validated and added to the "
                         "table; the table then goes to --out, or to standard output")
    args = ap.parse_args()
    if args.bundle:
        return with_bundles(args)
    out = args.out or os.path.join(args.results, "README.md")
    text = build(args.results)
    if args.check:
        old = open(out).read() if os.path.exists(out) else ""
        if old != text:
            print(f"cross_machine: {out} is out of date; run scripts/cross_machine.py", file=sys.stderr)
            return 1
        return 0
    tmp = out + ".partial"
    with open(tmp, "w") as fh:
        fh.write(text)
    os.replace(tmp, out)
    print(f"cross_machine: wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
