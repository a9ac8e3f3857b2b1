#!/usr/bin/env bash
# Where two renders that should agree differ, one pixel at a time: renders A and B to PFM, lists
# the pixels whose largest channel differs by more than THRESHOLD, and for the first few traces
# the pixel in both (--trace-pixel) and names the first ray that differs (rt-compare --rays), exactly
# and beyond a relative 1e-3.
#   usage: scripts/gpu_diagnose.sh RUN OUT_DIR NAME THRESHOLD "A: prog args" "B: prog args" [COMMON ARGS...]
# RUN: a program runner (a GPU bundle's run.sh, or "" for programs on PATH). Case studies of the
# H100 (robust offsets at scale 1e4 against Embree; specialized against general pipelines):
#   scripts/gpu_diagnose.sh out/gpu-bundle/run.sh /tmp/d offsets-1e4 0.1 "rt-vulkan --mode pipeline" \
#     "rt-embree" --scene pen-glass:scale=10000,shift=0 --offset robust --width 120 --height 88 --spp 1 --depth 10
set -uo pipefail
run=$1 out=$2 name=$3 threshold=$4 a=$5 b=$6
shift 6
mkdir -p "$out"
# shellcheck disable=SC2086
$run $a "$@" --quiet --out "$out/$name.a.pfm" || { echo "gpu_diagnose: A failed" >&2; exit 1; }
# shellcheck disable=SC2086
$run $b "$@" --quiet --out "$out/$name.b.pfm" || { echo "gpu_diagnose: B failed" >&2; exit 1; }
pixels=$(python3 - "$out/$name.a.pfm" "$out/$name.b.pfm" "$threshold" <<'PY'
import struct, sys
def read(path):
    with open(path, "rb") as f:
        data = f.read()
    parts = data.split(b"\n", 3)
    w, h = (int(v) for v in parts[1].split())
    le = float(parts[2]) < 0
    vals = struct.unpack(("<" if le else ">") + "%df" % (3 * w * h), parts[3][: 12 * w * h])
    return w, h, vals
wa, ha, a = read(sys.argv[1])
wb, hb, b = read(sys.argv[2])
assert (wa, ha) == (wb, hb)
t = float(sys.argv[3])
bad = []
for row in range(ha):  # PFM rows bottom first: image row y = h - 1 - row
    for x in range(wa):
        i = 3 * (row * wa + x)
        d = max(abs(a[i + c] - b[i + c]) for c in range(3))
        if d > t:
            bad.append((ha - 1 - row, x, d))
bad.sort()
print("%d pixels over %g of %d; largest %g" % (len(bad), t, wa * ha, max([d for _, _, d in bad], default=0)), file=sys.stderr)
print(" ".join("%d,%d" % (x, y) for y, x, _ in bad[:3]))
PY
)
echo "gpu_diagnose: $name: first differing pixels: ${pixels:-none}"
for p in $pixels; do
  # shellcheck disable=SC2086
  $run $a "$@" --quiet --trace-pixel "$p" >"$out/$name.$p.a.jsonl"
  # shellcheck disable=SC2086
  $run $b "$@" --quiet --trace-pixel "$p" >"$out/$name.$p.b.jsonl"
  echo "gpu_diagnose: $name pixel $p: $(wc -l <"$out/$name.$p.a.jsonl") rays (A), $(wc -l <"$out/$name.$p.b.jsonl") (B)"
  # Exact: the first rounding difference; within 1e-3: the first one that matters.
  for tol in 0 1e-3; do
    echo "gpu_diagnose: rt-compare --rays --tolerance $tol"
    $run rt-compare --rays "$out/$name.$p.a.jsonl" "$out/$name.$p.b.jsonl" --tolerance "$tol" 2>&1 | head -8
  done
done
