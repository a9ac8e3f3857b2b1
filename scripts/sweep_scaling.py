#!/usr/bin/env python3
"""rtbench's start against sweep size: seconds from launch to the first recorded point, and of
`rtbench plan`, for sweeps of n points (10^4, 10^5, 10^6 by default), each a sweep file of a few KB.

A 10 KB sweep of 10^5 points once recorded no point in 11 minutes (Google Benchmark's filter ".",
quadratic in the points). The times must grow at most as n log n; the last column says how they
grow from the previous size (n log n from 10^4 to 10^5 is 12.5x).

usage: scripts/sweep_scaling.py [--build build] [--sizes 10000,100000,1000000] [--timeout 900]
Run it on a quiet machine: it measures.
"""
import argparse
import json
import math
import os
import signal
import subprocess
import sys
import tempfile
import time


def sweep(n):
    depths = list(range(1000)) if n >= 1000 else list(range(n))
    spp = list(range(1, max(1, n // len(depths)) + 1))
    return {"engines": ["naive"], "scenes": ["mirror-box"], "sizes": ["1x1"], "reference": False,
            "depths": depths, "spp": spp}, len(depths) * len(spp)


def first_point_seconds(rtbench, sweep_file, out, timeout):
    """Seconds until rtbench.csv holds its first row (the run is then stopped with SIGINT)."""
    table = os.path.join(out, "rtbench.csv")
    t0 = time.monotonic()
    p = subprocess.Popen([rtbench, "--sweep", sweep_file, "--out", out, "--max-seconds-per-point", "0",
                          "--repetitions", "1", "--min-time", "0", "--no-images", "--machine", "scaling"],
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        while time.monotonic() - t0 < timeout:
            if p.poll() is not None:
                break
            if os.path.exists(table):
                with open(table) as f:
                    if sum(1 for _ in f) >= 2:
                        return time.monotonic() - t0
            time.sleep(0.05)
        return None
    finally:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
            try:
                p.wait(30)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()


def plan_seconds(rtbench, sweep_file, timeout):
    t0 = time.monotonic()
    subprocess.run([rtbench, "plan", sweep_file, "--shards", "64"], stdout=subprocess.DEVNULL, check=True,
                   timeout=timeout)
    return time.monotonic() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default="build")
    ap.add_argument("--sizes", default="10000,100000,1000000")
    ap.add_argument("--timeout", type=float, default=900)
    args = ap.parse_args()
    rtbench = os.path.join(args.build, "bench", "rtbench")
    print("| points | sweep file bytes | plan s | first point s | growth (first point) | n log n growth |")
    print("|---|---|---|---|---|---|")
    prev = None
    for n in (int(float(s)) for s in args.sizes.split(",")):
        with tempfile.TemporaryDirectory() as d:
            doc, points = sweep(n)
            path = os.path.join(d, "sweep.json")
            with open(path, "w") as f:
                json.dump(doc, f)
            plan = plan_seconds(rtbench, path, args.timeout)
            first = first_point_seconds(rtbench, path, os.path.join(d, "out"), args.timeout)
            shown = f"{first:.2f}" if first is not None else f"none in {args.timeout:.0f}"
            growth = nlogn = ""
            if prev and first and prev[1]:
                growth = f"{first / prev[1]:.1f}x"
                nlogn = f"{points * math.log(points) / (prev[0] * math.log(prev[0])):.1f}x"
            print(f"| {points} | {os.path.getsize(path)} | {plan:.2f} | {shown} | {growth} | {nlogn} |", flush=True)
            prev = (points, first)
    return 0


if __name__ == "__main__":
    sys.exit(main())
