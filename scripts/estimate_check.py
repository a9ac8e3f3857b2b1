#!/usr/bin/env python3
"""What rt-naive's estimate before a render costs, and how close it comes (a benchmark, not a test).

1. Cost: rt-naive with default flags (the estimate's pilots, then the render) against the same
   command with --no-estimate, whole processes timed from outside, in pairs A B A B ... (the ratio
   is taken pair by pair, so a drift of the machine's speed cancels). The target: default within
   noise of --no-estimate, the pilots at most 3% of a render over a second.
2. Back-test: for a few settings, the estimate's seconds and rays (--stats: estimate_seconds,
   estimate_rays, estimate_pilot_seconds) against the render's measured render_seconds and rays.

A tiny run (--size 32x24 --runs 1 --tiny) tests the script; the defaults take a few minutes.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

BACKTEST = [  # (width, height, depth, spp): the lesson's size, the demo's, a deeper and a multi-sample one
    (256, 187, 10, 1),
    (400, 292, 10, 1),
    (160, 117, 14, 1),
    (256, 187, 5, 4),
]
TINY = [(32, 24, 10, 1), (32, 24, 4, 2)]


def wall(cmd):
    t0 = time.monotonic()
    code = subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode
    if code != 0:
        raise SystemExit(f"estimate_check: {' '.join(cmd)} exited {code}")
    return time.monotonic() - t0


def cost(exe, scene, size, depth, runs):
    w, h = size.split("x")
    base = [exe, "--scene", scene, "--width", w, "--height", h, "--depth", str(depth), "-q"]
    a_cmd, b_cmd = base, base + ["--no-estimate"]
    print(f"estimate_check: cost: `{' '.join(a_cmd[1:])}` (A: default flags) vs B: the same with --no-estimate")
    wall(a_cmd), wall(b_cmd)  # warm-up: page cache, CPU frequency
    a, b = [], []
    for i in range(runs):
        first, second = (a_cmd, b_cmd) if i % 2 == 0 else (b_cmd, a_cmd)
        t1, t2 = wall(first), wall(second)
        a.append(t1 if first is a_cmd else t2)
        b.append(t2 if first is a_cmd else t1)
    ratios = sorted(x / y for x, y in zip(a, b))
    print(f"  A median {statistics.median(a):.3f} s (min {min(a):.3f}, max {max(a):.3f}); "
          f"B median {statistics.median(b):.3f} s (min {min(b):.3f}, max {max(b):.3f})")
    print(f"  A/B pair by pair: median {statistics.median(ratios):.4f} (min {ratios[0]:.4f}, max {ratios[-1]:.4f}), "
          f"{runs} pairs, wall seconds of the whole process")


def backtest(exe, scene, settings):
    print("estimate_check: back-test (estimate before the render vs the render; rt-naive, default flags)")
    print("  | size | depth | spp | estimate s | measured s | est/meas | estimate rays | measured rays | est/meas "
          "| pilots s | pilots/render |")
    print("  |---|---|---|---|---|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for w, h, depth, spp in settings:
            stats = os.path.join(tmp, "s.json")
            cmd = [exe, "--scene", scene, "--width", str(w), "--height", str(h), "--depth", str(depth),
                   "--spp", str(spp), "-q", "--stats", stats]
            if subprocess.run(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL).returncode != 0:
                raise SystemExit(f"estimate_check: {' '.join(cmd)} failed")
            s = json.load(open(stats))
            t, rays = s["render_seconds"], s["rays"]["total"]
            if "estimate_seconds" not in s:
                print(f"  | {w}x{h} | {depth} | {spp} | (no pilot: the scene's bound is small) | {t:.3f} | | | {rays} "
                      "| | | |")
                continue
            et, er, ep = s["estimate_seconds"], s["estimate_rays"], s["estimate_pilot_seconds"]
            print(f"  | {w}x{h} | {depth} | {spp} | {et:.3g} | {t:.3g} | {et / t:.2f} | {er:.4g} | {rays} "
                  f"| {er / rays:.2f} | {ep:.3g} | {ep / t:.1%} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default="build", help="build folder holding cpu_tracer/naive/rt-naive")
    ap.add_argument("--scene", default="pen-glass")
    ap.add_argument("--size", default="256x187", help="WxH of the cost comparison (default: the lesson's 256x187)")
    ap.add_argument("--depth", type=int, default=10)
    ap.add_argument("--runs", type=int, default=5, help="A/B pairs (default 5)")
    ap.add_argument("--tiny", action="store_true", help="back-test tiny settings only (to test the script)")
    a = ap.parse_args()
    exe = os.path.join(a.build, "cpu_tracer", "naive", "rt-naive")
    if not os.access(exe, os.X_OK):
        raise SystemExit(f"estimate_check: no {exe} (build rt-naive, or give --build)")
    cost(exe, a.scene, a.size, a.depth, a.runs)
    backtest(exe, a.scene, TINY if a.tiny else BACKTEST)
    return 0


if __name__ == "__main__":
    sys.exit(main())
