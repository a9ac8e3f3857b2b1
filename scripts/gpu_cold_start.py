#!/usr/bin/env python3
"""Cold start of rt-vulkan against its floor: exec-to-image of a 1 spp render and exec-to-exit of
rt-vulkan-probe (device, the same pipeline, one pixel, exit), each with every cache cold and warm.

States, each a fresh process per run:
  cold         rtbench's pipeline cache and the driver's shader caches in new, empty folders
  warm         the same folders again after a run filled them
  own-only     rtbench's pipeline cache warm, the driver's caches empty (what our cache alone gives)
  driver-only  rtbench's cache off (RTB_PIPELINE_CACHE_DIR=off), the driver's caches warm
The driver caches are pointed at a folder per state with __GL_SHADER_DISK_CACHE_PATH (NVIDIA) and
MESA_SHADER_CACHE_DIR (Mesa, lavapipe).

usage: scripts/gpu_cold_start.py OUT.csv [--runner RUN.sh | --bin-dir DIR] [--scene S] [--size WxH]
                                 [--depth D] [--mode M] [--runs N] [--timeout S]
Writes OUT.csv (program,state,run,seconds,status) and prints a markdown table of medians with the
ratio render / probe. Exit 1 when a run failed. Standard library only (GPU nodes).
"""
import argparse
import csv
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
STATES = ["cold", "warm", "own-only", "driver-only"]


def program(args, name, build_path):
    if args.runner:
        return [args.runner, name]
    for cand in ([os.path.join(args.bin_dir, name)] if args.bin_dir else []) + [os.path.join(ROOT, "build", build_path)]:
        if os.access(cand, os.X_OK):
            return [cand]
    sys.exit(f"gpu_cold_start: {name} not found (--runner or --bin-dir)")


def env_for(own, driver):
    env = dict(os.environ)
    env["RTB_PIPELINE_CACHE_DIR"] = own
    env["__GL_SHADER_DISK_CACHE"] = "1"
    env["__GL_SHADER_DISK_CACHE_PATH"] = driver
    env["__GL_SHADER_DISK_CACHE_SKIP_CLEANUP"] = "1"
    env["MESA_SHADER_CACHE_DIR"] = driver
    return env


def timed(cmd, env, timeout):
    t0 = time.perf_counter()
    try:
        p = subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, timeout=timeout)
    except subprocess.TimeoutExpired:
        return time.perf_counter() - t0, "timeout"
    status = "ok" if p.returncode == 0 else f"exit {p.returncode}: {p.stderr.decode(errors='replace').strip()[-200:]}"
    return time.perf_counter() - t0, status


def one_run(cmd, scratch, timeout):
    """The four states for one program, from empty folders; returns {state: (seconds, status)}."""
    own, driver, empty_driver = (tempfile.mkdtemp(dir=scratch) for _ in range(3))
    out = {}
    out["cold"] = timed(cmd, env_for(own, driver), timeout)
    out["warm"] = timed(cmd, env_for(own, driver), timeout)
    out["own-only"] = timed(cmd, env_for(own, empty_driver), timeout)
    out["driver-only"] = timed(cmd, env_for("off", driver), timeout)
    for d in (own, driver, empty_driver):
        shutil.rmtree(d, ignore_errors=True)
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("out")
    ap.add_argument("--runner")
    ap.add_argument("--bin-dir")
    ap.add_argument("--scene", default="pen-glass")
    ap.add_argument("--size", default="1024x747")
    ap.add_argument("--depth", type=int, default=10)
    ap.add_argument("--mode", default="pipeline", choices=["auto", "query", "pipeline"])
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--timeout", type=float, default=60)
    args = ap.parse_args()
    try:
        w, h = (int(v) for v in args.size.lower().split("x"))
    except ValueError:
        sys.exit(f"gpu_cold_start: --size {args.size}: expected WIDTHxHEIGHT")
    scratch = tempfile.mkdtemp(prefix="rtb_cold_")
    image = os.path.join(scratch, "image.pfm")
    common = ["--mode", args.mode, "--scene", args.scene, "--depth", str(args.depth)]
    cmds = {
        "probe": program(args, "rt-vulkan-probe", "gpu_tracer/rt-vulkan-probe") + common,
        "render": program(args, "rt-vulkan", "gpu_tracer/rt-vulkan") + common +
        ["--width", str(w), "--height", str(h), "--spp", "1", "--quiet", "--no-estimate", "--out", image],
    }
    rows, failed = [], False
    # Rows are written as they come: a call cut off at its limit keeps the runs that finished.
    with open(args.out, "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=["program", "state", "run", "seconds", "status"])
        wr.writeheader()
        for run in range(1, args.runs + 1):
            for name, cmd in cmds.items():
                for state, (seconds, status) in one_run(cmd, scratch, args.timeout).items():
                    row = {"program": name, "state": state, "run": run, "seconds": f"{seconds:.4f}", "status": status}
                    rows.append(row)
                    wr.writerow(row)
                    f.flush()
                    failed |= status != "ok"
                    print(f"gpu_cold_start: {name} {state} run {run}: {seconds:.3f} s {status}", flush=True)
    shutil.rmtree(scratch, ignore_errors=True)
    med = {}
    for name in cmds:
        for state in STATES:
            v = [float(r["seconds"]) for r in rows if r["program"] == name and r["state"] == state and r["status"] == "ok"]
            med[name, state] = statistics.median(v) if v else float("nan")
    print(f"\n{args.scene} {w}x{h}, depth {args.depth}, 1 spp, --mode {args.mode}; medians of {args.runs} runs, seconds\n")
    print("| state | rt-vulkan exec to image | probe exec to exit (floor) | render / probe |\n|---|---:|---:|---:|")
    for state in STATES:
        r, p = med["render", state], med["probe", state]
        print(f"| {state} | {r:.3f} | {p:.3f} | {r / p:.2f} |")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
