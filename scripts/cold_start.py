#!/usr/bin/env python3
"""Cold-start breakdown of the render CLIs: where one `rt-ENGINE` process spends its wall time.

Runs each engine's CLI as a user would (a fresh process per render), reads the phases that
--stats records (rtb/cli.h: startup = exec to main, parse, scene, engine_create, flatten, build,
render, image_write; the Vulkan engine adds device creation, uploads, BLAS/TLAS build, pipeline
compilation and read-back inside them) and writes one CSV row per run with the outer wall time as
this script saw it. Each configuration runs --runs times with its own shader cache, which the
script controls: run 1 starts from a fresh empty cache folder (XDG_CACHE_HOME,
__GL_SHADER_DISK_CACHE_PATH and MESA_SHADER_CACHE_DIR all pointed into it, so neither NVIDIA's nor
Mesa's driver finds a compiled pipeline): shader_cache "cold"; runs 2.. the same command again with
the cache run 1 left: "warm". Run numbers continue after the rows already in OUT.csv (--append), so
no two rows of one setting share one. scripts/plot_cold_start.py stacks the phases.

usage: scripts/cold_start.py MACHINE OUT.csv [--runner RUN.sh] [--bin-dir DIR] [--engines LIST]
                            [--size WxH] [--naive-size WxH] [--configs DEPTH:SPP,...] [--timeout S]
  --runner    a GPU bundle's run.sh: programs run as `run.sh rt-vulkan ...` (else build/ binaries)
  --configs   the (max depth, spp) settings, default 0:1,5:1,10:1,10:64
  --append    add to the rows already in OUT.csv (e.g. other configs for another engine)
Standard library only (GPU nodes may lack matplotlib). Exit 1 when no run succeeded.
"""
import argparse
import csv
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time

import rtb_engines

# The variables that point the drivers' on-disk shader caches somewhere (NVIDIA, Mesa, and the XDG
# base both fall back to).
CACHE_VARS = ("XDG_CACHE_HOME", "__GL_SHADER_DISK_CACHE_PATH", "MESA_SHADER_CACHE_DIR")

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# Where CMake puts each backend's binary in a build folder (its CMakeLists.txt's folder).
BUILD_DIRS = {"rt-naive": "cpu_tracer/naive", "rt-embree": "cpu_tracer/embree", "rt-vulkan": "gpu_tracer"}
CLI_PHASES = ["startup", "parse", "scene", "engine_create", "flatten", "build", "render", "image_write"]
ENGINE_PHASES = ["device", "upload", "blas", "compact", "tlas", "pipeline", "readback"]
COLUMNS = (["machine", "engine", "engine_name", "device", "scene", "width", "height", "spp", "depth", "run",
            "shader_cache", "status", "outer_s"] + [p + "_s" for p in CLI_PHASES] + [p + "_s" for p in ENGINE_PHASES] +
           ["trace_s", "rays_total", "note"])


def command_for(engine, args):
    prog = rtb_engines.binary(engine)
    if args.runner:
        return [args.runner, prog]
    for base in ([args.bin_dir] if args.bin_dir else []) + [os.path.join(ROOT, "build")]:
        for cand in (os.path.join(base, BUILD_DIRS.get(prog, ""), prog), os.path.join(base, prog)):
            if os.access(cand, os.X_OK):
                return [cand]
    return None


def setting_of(row):
    return tuple(str(row.get(k, "")) for k in ("machine", "engine", "scene", "width", "height", "spp", "depth"))


def next_runs(rows):
    """The last run number recorded per setting (rows appended to keep numbering after them)."""
    last = {}
    for r in rows:
        try:
            last[setting_of(r)] = max(last.get(setting_of(r), 0), int(r.get("run") or 0))
        except ValueError:
            continue
    return last


def cache_env(folder):
    env = dict(os.environ)
    for v in CACHE_VARS:
        env[v] = folder
    env["__GL_SHADER_DISK_CACHE"] = "1"
    return env


def parse_size(text, flag):
    try:
        w, h = (int(v) for v in text.lower().split("x"))
        if w < 1 or h < 1:
            raise ValueError
        return w, h
    except ValueError:
        sys.exit(f"cold_start: {flag} {text}: expected WIDTHxHEIGHT")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("machine")
    ap.add_argument("out")
    ap.add_argument("--runner")
    ap.add_argument("--bin-dir")
    ap.add_argument("--engines", default="vulkan,embree,naive")
    ap.add_argument("--scene", default="pen-glass")
    ap.add_argument("--size", default="1024x747")
    ap.add_argument("--naive-size", default="160x117", help="the naive engine is O(triangles) per ray")
    ap.add_argument("--configs", default="0:1,5:1,10:1,10:64")
    ap.add_argument("--vulkan-args", default="", help="extra rt-vulkan flags, e.g. '--mode pipeline'")
    ap.add_argument("--timeout", type=float, default=120)
    ap.add_argument("--runs", type=int, default=2)
    ap.add_argument("--append", action="store_true", help="keep the rows already in OUT.csv")
    args = ap.parse_args()
    size = parse_size(args.size, "--size")
    naive_size = parse_size(args.naive_size, "--naive-size")
    try:
        configs = [tuple(int(v) for v in c.split(":")) for c in args.configs.split(",")]
    except ValueError:
        sys.exit(f"cold_start: --configs {args.configs}: expected DEPTH:SPP,...")

    rows = []
    if args.append and os.path.exists(args.out):
        with open(args.out, newline="") as fh:
            rows = list(csv.DictReader(fh))
    tmp = tempfile.mkdtemp(prefix="rtb_cold_")
    last_run = next_runs(rows)
    for engine in [e for e in args.engines.split(",") if e]:
        if engine not in rtb_engines.DEFAULT_SET:
            sys.exit(f"cold_start: unknown engine {engine} (expected {', '.join(rtb_engines.DEFAULT_SET)})")
        cmd = command_for(engine, args)
        if cmd is None:
            print(f"cold_start: {engine}: no rt-{engine} binary; skipped", file=sys.stderr)
            continue
        w, h = naive_size if engine == "naive" else size
        for depth, spp in configs:
            first = last_run.get(setting_of({"machine": args.machine, "engine": engine, "scene": args.scene,
                                             "width": w, "height": h, "spp": spp, "depth": depth}), 0) + 1
            cache = os.path.join(tmp, f"cache_{engine}_{depth}_{spp}")
            shutil.rmtree(cache, ignore_errors=True)
            os.makedirs(cache)
            for run in range(first, first + args.runs):
                stats = os.path.join(tmp, f"{engine}_{depth}_{spp}_{run}.json")
                out = os.path.join(tmp, f"{engine}.pfm")
                # --no-estimate: the pilots would add a phase and compile the pipeline before "render".
                argv = cmd + ["--scene", args.scene, "--width", str(w), "--height", str(h), "--spp", str(spp),
                              "--depth", str(depth), "--quiet", "--no-estimate", "--out", out, "--stats", stats]
                if engine == "vulkan" and args.vulkan_args:
                    argv += args.vulkan_args.split()
                row = {"machine": args.machine, "engine": engine, "scene": args.scene, "width": w, "height": h,
                       "spp": spp, "depth": depth, "run": run, "shader_cache": "cold" if run == first else "warm"}
                t0 = time.perf_counter()
                try:
                    p = subprocess.run(argv, capture_output=True, text=True, timeout=args.timeout, env=cache_env(cache))
                    row["outer_s"] = f"{time.perf_counter() - t0:.6f}"
                    if p.returncode != 0:
                        row["status"] = "error"
                        row["note"] = (p.stderr.strip().splitlines() or ["exit %d" % p.returncode])[-1]
                except subprocess.TimeoutExpired:
                    row["status"] = "timeout"
                    row["note"] = f"over {args.timeout:g} s"
                if "status" not in row:
                    with open(stats) as f:
                        j = json.load(f)
                    row["status"] = "ok"
                    row["engine_name"] = j.get("engine", "")
                    row["device"] = j.get("device", "")
                    for k in CLI_PHASES:
                        row[k + "_s"] = f"{j['phases_seconds'].get(k, 0.0):.6f}"
                    for k in ENGINE_PHASES:
                        v = j.get(f"phase_{k}_seconds")
                        row[k + "_s"] = "" if v is None else f"{v:.6f}"
                    row["trace_s"] = f"{j['render_seconds']:.6f}"
                    row["rays_total"] = j["rays"]["total"]
                rows.append(row)
                print(f"cold_start: {engine} {w}x{h} depth {depth} spp {spp} run {run} ({row['shader_cache']} shader "
                      f"cache): {row['status']} "
                      f"{row.get('outer_s', '-')} s{(' (' + row['note'] + ')') if row.get('note') else ''}",
                      flush=True)
                if row["status"] == "timeout":
                    break
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    part = args.out + ".partial"
    with open(part, "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        wr.writeheader()
        for r in rows:
            wr.writerow(r)
    os.replace(part, args.out)
    shutil.rmtree(tmp, ignore_errors=True)
    ok = sum(r["status"] == "ok" for r in rows)
    print(f"cold_start: wrote {args.out}: {ok} of {len(rows)} runs ok")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
