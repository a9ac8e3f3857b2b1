#!/usr/bin/env python3
"""Whether `rtbench target` finds what an exhaustive grid finds, at what fraction of its cost
(a benchmark, not a test).

Per scene it measures the whole fine grid (depth 0..MAX_DEPTH x spp 1..MAX_SPP, every engine given)
into OUT/grid-SCENE, then runs `rtbench target` for each metric and level into a folder of its own
(OUT/target-SCENE-METRIC-LEVEL: nothing is reused from the grid, so its cost is its own). Both grade
against the same reference (the grid's default: spp 4 x MAX_SPP, depth max(32, MAX_DEPTH), the
reference seed of seed 0), so an image of one setting has the same error in both. Levels are given
(--levels) or chosen from the grid: three between the smallest error any engine reaches and the
median, geometrically. It writes OUT/target_check.csv and OUT/target_check.md: per scene, metric,
level and engine, the grid's cheapest passing setting (by the grid's own timings) and the search's,
the search's setting's error as the grid measured it, and both costs (timed renders and wall time).

The grid's points are timed as the search's batches are (one repetition, no pilots, one 1-spp
warm-up per engine: rtbench --warm-up-once), so the two costs compare like for like.

The question part (--parts question) is the user's question at full size: a 48-point grid of
pen-glass at 320x234 (depths QUESTION_DEPTHS x spp QUESTION_SPP, Embree, rtbench's defaults, as a
user would sweep it) against `rtbench target --target-error 0.02 --metric rmse` (its defaults), each
in a folder of its own with its own reference render, wall times side by side.

It writes OUT/target_check.csv, OUT/question.csv (when asked) and OUT/README.md (generated; the
commands, the machine's load before and after each part, and the tables). DEFAULT_SIZE is chosen
so that both parts take about 20-25 minutes on a quiet 2-core machine: the rays of spp 32 over
depths 0..16 at 24x18, counted (13.6M pen-glass, 67.8M glasses), times 65 for spp 1..64 give 0.9G
and 4.4G rays, about 90 s and 440 s at 10 Mrays/s, plus a third for the searches and about 30 s of
per-point overhead: about 13 minutes; the question part about 7 (the grid's 5 minutes). A tiny run
(--size 8x6 --max-depth 2 --max-spp 3 --scenes pen-glass --parts exhaustive) tests the script.
"""

import argparse
import csv
import json
import math
import os
import statistics
import subprocess
import sys
import time

DEFAULT_SIZE = "24x18"
QUESTION_DEPTHS = [0, 2, 4, 6, 8, 10]
QUESTION_SPP = [1, 2, 4, 8, 16, 24, 32, 64]
QUESTION = {"scene": "pen-glass", "size": "320x234", "engine": "embree", "metric": "rmse", "level": 0.02}


def load():
    return " ".join(open("/proc/loadavg").read().split()[:3]) if os.path.exists("/proc/loadavg") else "?"


def run(cmd, log):
    started = time.monotonic()
    with open(log, "a") as f:
        f.write("$ " + " ".join(cmd) + "\n")
        f.flush()
        rc = subprocess.call(cmd, stdout=f, stderr=subprocess.STDOUT)
    if rc not in (0, 1):
        sys.exit(f"target_check: {' '.join(cmd)} exited {rc} (see {log})")
    return time.monotonic() - started


def rows(folder):
    with open(os.path.join(folder, "rtbench.csv"), newline="") as f:
        return [r for r in csv.DictReader(f) if r["status"] == "ok"]


def timed_seconds(rs):
    return sum(float(r["time_ms_mean"]) / 1000 * float(r["iterations"] or 1) for r in rs)


def grid_answer(rs, engine, metric, level):
    """The grid's cheapest passing setting of an engine, by its median time."""
    passing = [r for r in rs if r["engine"] == engine and r[f"ref_{metric}"] and passes(metric, float(r[f"ref_{metric}"]), level)]
    return min(passing, key=lambda r: float(r["time_ms_median"]), default=None)


def passes(metric, value, level):
    return value >= level if metric == "psnr" else value <= level


def choose_levels(rs, metric):
    values = sorted(float(r[f"ref_{metric}"]) for r in rs if r[f"ref_{metric}"])
    if not values:
        return []
    lo, mid = values[0] * 1.2, statistics.median(values)
    if mid <= lo:
        mid = lo * 2
    return sorted({float(f"{lo * (mid / lo) ** k:.2g}") for k in (0.0, 0.5, 1.0)})


def parse_levels(text):
    levels = {}
    for part in text.split(";") if text else []:
        metric, _, values = part.partition("=")
        levels[metric] = [float(v) for v in values.split(",")]
    return levels


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--build", default="build", help="build folder (bench/rtbench in it)")
    ap.add_argument("--out", default="target-check", help="results folder")
    ap.add_argument("--scenes", default="pen-glass,glasses")
    ap.add_argument("--engines", default="embree")
    ap.add_argument("--size", default=DEFAULT_SIZE)
    ap.add_argument("--max-depth", type=int, default=16)
    ap.add_argument("--max-spp", type=int, default=64)
    ap.add_argument("--metrics", default="rmse,flip")
    ap.add_argument("--levels", default="", help='e.g. "rmse=0.02,0.03,0.05;flip=0.05,0.1,0.2" (default: from the grid)')
    ap.add_argument("--repetitions", type=int, default=1)
    ap.add_argument("--parts", default="exhaustive,question", help="exhaustive, question or both")
    ap.add_argument("--machine", default="",
                    help="machine id of every row (default: MACHINE of an --out under results/MACHINE/, else the host name)")
    args = ap.parse_args()
    args.machine = args.machine or machine_of(args.out)
    parts = set(args.parts.split(","))
    if not parts or parts - {"exhaustive", "question"}:
        ap.error(f"--parts: expected exhaustive and/or question, got {args.parts!r}")
    exe = os.path.join(args.build, "bench", "rtbench")
    if not os.access(exe, os.X_OK):
        sys.exit(f"target_check: {exe}: no rtbench binary (build it, or pass --build)")
    os.makedirs(args.out, exist_ok=True)
    log = os.path.join(args.out, "target_check.log")
    given = parse_levels(args.levels)
    common = ["--repetitions", str(args.repetitions), "--min-time", "0", "--max-seconds-per-point", "0", "--no-images"]
    common += machine_flag(args)
    table, loads, question = [], {}, None
    if "exhaustive" in parts:
        loads["exhaustive"] = [load()]
        exhaustive(args, exe, log, given, common, table)
        loads["exhaustive"].append(load())
    if "question" in parts:
        loads["question"] = [load()]
        question = ask(args, exe, log)
        loads["question"].append(load())
    write(args, table, question, loads)


def machine_of(out):
    """MACHINE when OUT lies under results/MACHINE/ (rows there are that machine's), else ""."""
    parts = os.path.normpath(os.path.abspath(out)).split(os.sep)
    return parts[parts.index("results") + 1] if "results" in parts[:-1] else ""


def machine_flag(args):
    return ["--machine", args.machine] if args.machine else []


def exhaustive(args, exe, log, given, common, table):
    for scene in args.scenes.split(","):
        grid = os.path.join(args.out, f"grid-{scene}")
        depths = ",".join(str(d) for d in range(args.max_depth + 1))
        spps = ",".join(str(s) for s in range(1, args.max_spp + 1))
        grid_wall = run([exe, "--scenes", scene, "--sizes", args.size, "--engines", args.engines, "--depths", depths,
                         "--spp", spps, "--out", grid, "--warm-up-once", *common], log)
        grid_rows = rows(grid)
        for metric in args.metrics.split(","):
            for level in given.get(metric) or choose_levels(grid_rows, metric):
                folder = os.path.join(args.out, f"target-{scene}-{metric}-{level:g}")
                wall = run([exe, "target", "--scene", scene, "--size", args.size, "--engines", args.engines,
                            "--metric", metric, "--target-error", repr(level), "--max-depth", str(args.max_depth),
                            "--max-spp", str(args.max_spp), "--out", folder, *common], log)
                report = json.load(open(os.path.join(folder, "target.json")))
                for e in report["engines"]:
                    table.append(compare(scene, metric, level, e, grid_rows, grid_wall, report, wall))


def ask(args, exe, log):
    """The user's question: the 48-point grid and the search, each as a user runs it (defaults)."""
    q = QUESTION
    grid = os.path.join(args.out, "question-grid")
    folder = os.path.join(args.out, "question-target")
    grid_cmd = [exe, "--scenes", q["scene"], "--sizes", q["size"], "--engines", q["engine"],
                "--depths", ",".join(map(str, QUESTION_DEPTHS)), "--spp", ",".join(map(str, QUESTION_SPP)),
                "--out", grid, *machine_flag(args)]
    target_cmd = [exe, "target", "--scene", q["scene"], "--size", q["size"], "--engines", q["engine"],
                  "--metric", q["metric"], "--target-error", repr(q["level"]), "--out", folder, *machine_flag(args)]
    grid_wall = run(grid_cmd, log)
    wall = run(target_cmd, log)
    g = grid_answer(rows(grid), q["engine"], q["metric"], q["level"])
    e = json.load(open(os.path.join(folder, "target.json")))["engines"][0]
    a = e.get("answer") or {}
    row = {"scene": q["scene"], "size": q["size"], "engine": q["engine"], "metric": q["metric"], "level": q["level"],
           "grid_points": len(QUESTION_DEPTHS) * len(QUESTION_SPP),
           "grid_depth": g["max_depth"] if g else "", "grid_spp": g["spp"] if g else "",
           "grid_seconds": float(g["time_ms_median"]) / 1000 if g else "",
           "grid_error": float(g[f"ref_{q['metric']}"]) if g else "",
           "search_depth": a.get("depth", ""), "search_spp": a.get("spp", ""),
           "search_seconds": a.get("median_seconds", ""), "search_error": a.get("error", ""),
           "search_settings": len(e["measured"]), "grid_wall_s": grid_wall, "search_wall_s": wall}
    row["wall_fraction"] = wall / grid_wall if grid_wall > 0 else ""
    row["answer_cost_ratio"] = (row["search_seconds"] / row["grid_seconds"]
                                if g and a and row["grid_seconds"] > 0 else "")
    row["grid_command"] = " ".join(os.path.relpath(c) if c == exe else c for c in grid_cmd)
    row["target_command"] = " ".join(os.path.relpath(c) if c == exe else c for c in target_cmd)
    return row


def compare(scene, metric, level, e, grid_rows, grid_wall, report, wall):
    g = grid_answer(grid_rows, e["engine"], metric, level)
    a = e.get("answer")
    at = [r for r in grid_rows if a and r["engine"] == e["engine"] and int(r["max_depth"]) == a["depth"]
          and int(r["spp"]) == a["spp"]]
    row = {"scene": scene, "metric": metric, "level": level, "engine": e["engine"],
           "grid_depth": g["max_depth"] if g else "", "grid_spp": g["spp"] if g else "",
           "grid_seconds": float(g["time_ms_median"]) / 1000 if g else "",
           "search_depth": a["depth"] if a else "", "search_spp": a["spp"] if a else "",
           "search_seconds": a["seconds"] if a else "",
           "search_error": a["error"] if a else "",
           "search_error_in_grid": float(at[0][f"ref_{metric}"]) if at else "",
           "search_seconds_in_grid": float(at[0]["time_ms_median"]) / 1000 if at else "",
           "same_setting": bool(g and a and int(g["max_depth"]) == a["depth"] and int(g["spp"]) == a["spp"]),
           "certified": e["certified"],
           "search_settings": len(e["measured"]), "grid_settings": sum(r["engine"] == e["engine"] for r in grid_rows),
           "search_timed_s": report["timed_seconds"], "grid_timed_s": timed_seconds(grid_rows),
           "search_wall_s": wall, "grid_wall_s": grid_wall}
    row["wall_fraction"] = wall / grid_wall if grid_wall > 0 else ""
    # The search's setting against the grid's cheapest, both by the grid's timings (1: as cheap).
    row["cost_ratio_in_grid"] = (row["search_seconds_in_grid"] / row["grid_seconds"]
                                 if at and g and row["grid_seconds"] > 0 else "")
    return row


def write_csv(path, table):
    cols = list(table[0]) if table else ["scene"]
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=cols)
        w.writeheader()
        w.writerows(table)


def fmt(v):
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def question_lines(q, loads):
    before, after = loads["question"]
    return ["## The question: the cheapest setting for RMSE <= 0.02 on pen-glass at 320x234 (Embree)", "",
            f"A {q['grid_points']}-point grid (depths {QUESTION_DEPTHS} x spp {QUESTION_SPP}) against the search, "
            f"each in its own folder with its own reference render. Load average before / after: {before} / {after}.", "",
            "| | answer: depth, spp | its seconds a render | its RMSE | renders | wall s |", "|---|---|---|---|---|---|",
            f"| grid: `{q['grid_command']}` | {q['grid_depth']}, {q['grid_spp']} | {fmt(q['grid_seconds'])} | "
            f"{fmt(q['grid_error'])} | {q['grid_points']} | {fmt(q['grid_wall_s'])} |",
            f"| search: `{q['target_command']}` | {q['search_depth']}, {q['search_spp']} | {fmt(q['search_seconds'])} | "
            f"{fmt(q['search_error'])} | {q['search_settings']} | {fmt(q['search_wall_s'])} |", "",
            f"The search took {fmt(q['wall_fraction'])} of the grid's wall time; its answer costs "
            f"{fmt(q['answer_cost_ratio'])} of the grid's a render (its median over seeds against the grid's median).", ""]


def write(args, table, question, loads):
    if "exhaustive" in loads:
        write_csv(os.path.join(args.out, "target_check.csv"), table)
    if question:
        write_csv(os.path.join(args.out, "question.csv"), [question])
    lines = ["<!-- generated by scripts/target_check.py; do not edit -->", "# rtbench target against grids", ""]
    if question:
        lines += question_lines(question, loads)
    if "exhaustive" not in loads:
        return finish(args, lines, table)
    lines += ["## Against the exhaustive grid", "",
             f"Grid: depth 0..{args.max_depth} x spp 1..{args.max_spp} at {args.size}, engines {args.engines}, "
             f"{args.repetitions} repetition(s). The search's wall time includes its reference render, as the grid's does. "
             f"Load average before / after: {loads['exhaustive'][0]} / {loads['exhaustive'][1]}.", "",
             "| scene | metric | level | engine | grid: depth, spp, s | search: depth, spp, s | same | search error (grid's) "
             "| search cost / grid's (grid timings) | settings search / grid | wall s search / grid (fraction) |",
             "|" + "---|" * 11]
    for r in table:
        lines.append(f"| {r['scene']} | {r['metric']} | {fmt(r['level'])} | {r['engine']} | {r['grid_depth']}, {r['grid_spp']}, "
                     f"{fmt(r['grid_seconds'])} | {r['search_depth']}, {r['search_spp']}, {fmt(r['search_seconds'])} | "
                     f"{'yes' if r['same_setting'] else 'no'} | {fmt(r['search_error_in_grid'])} | {fmt(r['cost_ratio_in_grid'])} | "
                     f"{r['search_settings']} / "
                     f"{r['grid_settings']} | {fmt(r['search_wall_s'])} / {fmt(r['grid_wall_s'])} ({fmt(r['wall_fraction'])}) |")
    finish(args, lines, table)


def finish(args, lines, table):
    with open(os.path.join(args.out, "README.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    print(f"target_check: wrote {args.out}/README.md ({len(table)} searches against the exhaustive grid)")


if __name__ == "__main__":
    main()
