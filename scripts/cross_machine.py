#!/usr/bin/env python3
"""results/README.md: the seed report's headline across machines, from the committed results.

usage: scripts/cross_machine.py [RESULTS_DIR] [--out FILE] [--check]
Reads every results/MACHINE/rtbench.csv and results/MACHINE/headline/rtbench.csv (rtbench rows)
and results/MACHINE/naive_*.json (rt-naive --stats of a render too long for a sweep), and writes
one table at pen-glass 1024x747, depth 10, 1 and 64 spp: naive (one thread), Embree (all cores),
Vulkan; time per render, Mrays/s, speedup over naive on the same machine and over the reference
machine's naive (cpu-2core), and where each figure comes from. A figure is 'measured' (rtbench's
median of its repetitions, or the --stats render), 'from rate' (the rays of the point, counted by
another engine on that machine, over the engine's Mrays/s measured at the same depth at a smaller
size or spp) or, where no such rate exists, 'predicted' (rtbench's pilot prediction for a point over
its time budget). Nothing is
typed in. --check exits 1 when the file on disk differs from what would be written (for tests).
Standard library only.
"""
import argparse
import csv
import glob
import json
import os
import sys

SCENE, WIDTH, HEIGHT, DEPTH = "pen-glass", 1024, 747, 10
SPPS = (1, 64)
ENGINES = ("naive", "embree", "vulkan")
BASE_MACHINE = "cpu-2core"
# The seed report's figures (the anecdote rtbench grew from), quoted, not measured here.
REPORT = "Scratchapixel's single-threaded CPU program 1537 s, a Vulkan ray-query compute shader on a Tesla T4 3.11 s"


def num(v):
    try:
        return float(v)
    except (TypeError, ValueError):
        return None


def read_rows(results):
    """Every rtbench row with its machine folder and source file."""
    out = []
    for path in sorted(glob.glob(os.path.join(results, "*", "rtbench.csv")) +
                       glob.glob(os.path.join(results, "*", "headline", "rtbench.csv"))):
        machine = os.path.relpath(path, results).split(os.sep)[0]
        with open(path, newline="") as fh:
            for r in csv.DictReader(fh):
                r["_machine"], r["_source"] = machine, os.path.relpath(path, results)
                out.append(r)
    return out


def read_stats(results):
    out = []
    for path in sorted(glob.glob(os.path.join(results, "*", "naive_*.json"))):
        with open(path) as fh:
            j = json.load(fh)
        s = j.get("settings", {})
        out.append({"_machine": os.path.relpath(path, results).split(os.sep)[0], "_source": os.path.relpath(path, results),
                    "engine": j.get("engine", ""), "scene": j.get("scene", ""), "width": s.get("width"),
                    "height": s.get("height"), "spp": s.get("spp"), "max_depth": s.get("max_depth"),
                    "seconds": j.get("render_seconds"), "rays": j.get("rays", {}).get("total"), "threads": j.get("threads")})
    return out


def engine_of(row):
    e = row.get("engine", "")
    return "vulkan" if e.startswith("vulkan") else e


def is_point(r, spp, width=WIDTH, height=HEIGHT, depth=DEPTH):
    return (r.get("scene") == SCENE and str(r.get("width")) == str(width) and str(r.get("height")) == str(height)
            and str(r.get("spp")) == str(spp) and str(r.get("max_depth")) == str(depth))


def figure(machine, engine, spp, rows, stats):
    """(seconds, rays, how, source, extra) for one cell, or None."""
    mine = [r for r in rows if r["_machine"] == machine and engine_of(r) == engine]
    # rtbench's threads column: 0 means all cores (the default); for naive it is 1.
    ok = [r for r in mine if is_point(r, spp) and r.get("status") == "ok" and num(r.get("time_ms_median"))]
    rays_known = [num(r.get("rays_total")) for r in rows
                  if r["_machine"] == machine and is_point(r, spp) and num(r.get("rays_total"))]
    rays = rays_known[0] if rays_known else None
    if ok:
        r = ok[-1]
        return num(r["time_ms_median"]) / 1e3, num(r["rays_total"]), "measured", r["_source"], r
    for s in stats:
        if (s["_machine"] == machine and s["engine"] == engine and is_point(s, spp) and s["seconds"]):
            return float(s["seconds"]), float(s["rays"]), "measured (rt-naive --stats)", s["_source"], s
    # The engine's ray rate at the same depth, measured at its largest smaller point, over the rays:
    # a measurement, so it goes before the pilot's prediction, which is an upper bound (a quarter-size
    # pilot leaves 16 cores part idle: on the H100 host it said 43.5 s where the rate gives 19 s).
    same_depth = [r for r in mine if r.get("scene") == SCENE and str(r.get("max_depth")) == str(DEPTH)
                  and r.get("status") == "ok" and num(r.get("mrays_per_s"))]
    if same_depth and rays:
        r = max(same_depth, key=lambda x: (num(x["width"]) * num(x["height"]) * num(x["spp"])))
        rate = num(r["mrays_per_s"]) * 1e6
        return rays / rate, rays, f"from rate at {r['width']}x{r['height']} spp {r['spp']}", r["_source"], r
    skipped = [r for r in mine if is_point(r, spp) and r.get("status") == "skipped" and num(r.get("predicted_s"))]
    if skipped:
        r = skipped[-1]
        return num(r["predicted_s"]), rays, "predicted (pilot)", r["_source"], r
    return None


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


def build(results):
    rows, stats = read_rows(results), read_stats(results)
    machines = sorted({r["_machine"] for r in rows} | {s["_machine"] for s in stats},
                      key=lambda m: (m != BASE_MACHINE, m))
    cells = {}
    for m in machines:
        for spp in SPPS:
            for e in ENGINES:
                cells[(m, spp, e)] = figure(m, e, spp, rows, stats)
    out = ["# rtbench results across machines", "",
           "Generated by `scripts/cross_machine.py` from the committed results "
           "(`results/MACHINE/rtbench.csv`, `results/MACHINE/headline/rtbench.csv`, `results/MACHINE/naive_*.json`); "
           "do not edit by hand. The seed report's headline, re-measured: pen-glass at the lesson's "
           f"{WIDTH}x{HEIGHT}, depth {DEPTH}. naive runs one thread; Embree all the machine's cores; Vulkan the "
           "machine's device (lavapipe, a CPU driver, on cpu-2core). Times are per render: tracing only for the "
           "CPU engines, GPU timestamps for Vulkan (scene build and process start-up excluded: see each folder's "
           "cold-start breakdown).", "",
           f"The report: {REPORT} (494x).", "",
           "| machine | spp | engine | time per render | Mrays/s | x naive (same machine) "
           f"| x naive on {BASE_MACHINE} | how |",
           "|---|---|---|---|---|---|---|---|"]
    for m in machines:
        for spp in SPPS:
            base_same = cells.get((m, spp, "naive"))
            base_ref = cells.get((BASE_MACHINE, spp, "naive"))
            for e in ENGINES:
                c = cells[(m, spp, e)]
                if c is None:
                    out.append(f"| {m} | {spp} | {e} | — | — | — | — | not measured |")
                    continue
                s, rays, how, src, _ = c
                rate = f"{rays / s / 1e6:.3g}" if rays and s else "—"
                same = f"{base_same[0] / s:,.3g}" if base_same and s else "—"
                ref = f"{base_ref[0] / s:,.3g}" if base_ref and s else "—"
                out.append(f"| {m} | {spp} | {e} | {fmt_s(s)} | {rate} | {same} | {ref} | {how}: `{src}` |")
    out += ["", "Where each folder's figures come from:", ""]
    for m in machines:
        for line in manifest_line(results, m):
            out.append(f"- {line}")
    out += ["", "Rays are counted by the engines (every kind: primary, reflection, refraction, shadow); the "
            "engines trace the same rays, so a 'from rate' or 'predicted' time uses the count another engine "
            "measured at the same point on that machine. Ratios across machines compare different hardware, "
            "as the report's 494x did; the same-machine column is the fair one.", ""]
    return "\n".join(out)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", nargs="?", default=os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "results"))
    ap.add_argument("--out")
    ap.add_argument("--check", action="store_true")
    args = ap.parse_args()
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
