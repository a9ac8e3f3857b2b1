#!/usr/bin/env python3
"""Whether a render measured by crops costs what it costs whole (a benchmark, not a test).

rtbench measures a naive point over its time budget by N crops rendered concurrently, one
single-threaded crop per core, and records the SUM of the crops' render times as the point's time.
This checks that sum against one whole render: pen-glass with rt-naive at one size, rendered whole
(alone on the machine), then as --crops bands of rows, one rt-naive process each, all at once; the
pairs alternate --repeat times. It prints every render time (render_seconds of --stats), the medians
and sum/whole (the target: within 3%), and checks exactly that the stitched crops are the whole
image bit for bit and that their rays per kind sum to the whole render's (exit 1 otherwise).

The default size takes about 45 s whole on a 2-core machine of 2020s vintage; a run of the defaults
takes about 3 minutes per repeat. A tiny run (--size 32x24 --depth 3 --repeat 1) tests the script.
"""

import argparse
import json
import os
import statistics
import struct
import subprocess
import sys
import tempfile


def read_pfm(path):
    with open(path, "rb") as f:
        data = f.read()
    head, dims, scale, pixels = data.split(b"\n", 3)
    if head != b"PF":
        raise SystemExit(f"crop_check: {path}: not an RGB PFM")
    width, height = map(int, dims.split())
    little = float(scale) < 0
    values = struct.unpack(("<" if little else ">") + f"{width * height * 3}f", pixels[: width * height * 12])
    return width, height, values


def render(exe, args, crop, out, stats):
    cmd = [exe, *args, "--no-estimate", "-q", "--out", out, "--stats", stats]
    if crop:
        cmd += ["--crop", ",".join(map(str, crop))]
    return subprocess.Popen(cmd)


def bands(height, n, width):
    return [(0, width, height * b // n, height * (b + 1) // n) for b in range(n)]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--build", default="build", help="build folder holding cpu_tracer/naive/rt-naive")
    ap.add_argument("--scene", default="pen-glass")
    ap.add_argument("--size", default="400x292", help="WxH (default 400x292)")
    ap.add_argument("--depth", type=int, default=10)
    ap.add_argument("--spp", type=int, default=1)
    ap.add_argument("--crops", type=int, default=2)
    ap.add_argument("--repeat", type=int, default=3, help="whole/crops pairs (default 3)")
    a = ap.parse_args()
    exe = os.path.join(a.build, "cpu_tracer", "naive", "rt-naive")
    if not os.access(exe, os.X_OK):
        raise SystemExit(f"crop_check: no {exe} (build rt-naive, or give --build)")
    width, height = map(int, a.size.split("x"))
    args = ["--scene", a.scene, "--width", str(width), "--height", str(height), "--depth", str(a.depth),
            "--spp", str(a.spp)]
    windows = bands(height, a.crops, width)
    print(f"crop_check: rt-naive {' '.join(args)}: whole, then {a.crops} concurrent crops of rows; "
          f"{a.repeat} pairs; times are render_seconds")
    wholes, sums, ok = [], [], True
    with tempfile.TemporaryDirectory() as tmp:
        path = lambda name: os.path.join(tmp, name)  # noqa: E731
        for rep in range(a.repeat):
            if render(exe, args, None, path("whole.pfm"), path("whole.json")).wait() != 0:
                raise SystemExit("crop_check: the whole render failed")
            procs = [render(exe, args, w, path(f"crop{k}.pfm"), path(f"crop{k}.json")) for k, w in enumerate(windows)]
            if any(p.wait() != 0 for p in procs):
                raise SystemExit("crop_check: a crop render failed")
            whole = json.load(open(path("whole.json")))
            crops = [json.load(open(path(f"crop{k}.json"))) for k in range(len(windows))]
            times = [c["render_seconds"] for c in crops]
            wholes.append(whole["render_seconds"])
            sums.append(sum(times))
            print(f"  pair {rep + 1}: whole {whole['render_seconds']:.3f} s; crops "
                  + " + ".join(f"{t:.3f}" for t in times) + f" = {sums[-1]:.3f} s; sum/whole {sums[-1] / wholes[-1]:.4f}")
            # Exact: the stitched image and the rays per kind.
            w, h, full = read_pfm(path("whole.pfm"))
            for k, (x0, x1, y0, y1) in enumerate(windows):
                cw, ch, part = read_pfm(path(f"crop{k}.pfm"))
                for j in range(ch):  # PFM rows run bottom to top
                    a_row = full[((h - 1 - (y0 + j)) * w + x0) * 3:((h - 1 - (y0 + j)) * w + x1) * 3]
                    b_row = part[(ch - 1 - j) * cw * 3:(ch - j) * cw * 3]
                    if a_row != b_row:
                        ok = False
            for kind in ("primary", "reflection", "refraction", "shadow"):
                if sum(c["rays"][kind] for c in crops) != whole["rays"][kind]:
                    ok = False
    med_whole, med_sum = statistics.median(wholes), statistics.median(sums)
    print(f"crop_check: median whole {med_whole:.3f} s, median sum of crops {med_sum:.3f} s, "
          f"sum/whole {med_sum / med_whole:.4f} (target within 3%: 0.97-1.03); pair ratios "
          + ", ".join(f"{s / w:.4f}" for s, w in zip(sums, wholes)))
    print(f"crop_check: stitched image and rays per kind {'equal' if ok else 'DIFFER FROM'} the whole render's")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
