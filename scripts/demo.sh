#!/usr/bin/env bash
# Installs what is missing, builds, renders the built-in pen-glass scene with every engine this
# build has, and prints a summary table. Images and stats land in out/demo/.
# Usage: scripts/demo.sh [--no-setup]   Environment: BUILD_DIR (default build), JOBS (default 2).
set -euo pipefail
cd "$(dirname "$0")/.."
[ "${1:-}" = "--no-setup" ] || bash scripts/setup.sh
build=${BUILD_DIR:-build}
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build "$build" -j "${JOBS:-2}"
out=out/demo
mkdir -p "$out"
ext=png
grep -q "RTB_WITH_OIIO:BOOL=ON" "$build/CMakeCache.txt" || ext=ppm

# The naive engine is O(triangles) per ray: 400x292 keeps it to about a minute on 2 cores.
echo "== rt-naive: pen-glass 400x292, 1 spp, depth 10 (about a minute)"
"$build/cpu_tracer/naive/rt-naive" --scene pen-glass --width 400 --height 292 --spp 1 --depth 10 \
  --out "$out/naive.$ext" --stats "$out/naive.json"
if [ -x "$build/cpu_tracer/embree/rt-embree" ]; then
  echo "== rt-embree: pen-glass 400x292 and 1024x747, 1 spp, depth 10"
  "$build/cpu_tracer/embree/rt-embree" --scene pen-glass --width 400 --height 292 --spp 1 --depth 10 \
    --out "$out/embree-400.$ext" --stats "$out/embree-400.json"
  "$build/cpu_tracer/embree/rt-embree" --scene pen-glass --spp 1 --depth 10 \
    --out "$out/embree.$ext" --stats "$out/embree.json"
fi
if [ -x "$build/gpu_tracer/rt-vulkan" ]; then
  echo "== rt-vulkan: pen-glass 400x292, 1 spp, depth 10"
  "$build/gpu_tracer/rt-vulkan" --scene pen-glass --width 400 --height 292 --spp 1 --depth 10 \
    --out "$out/vulkan-400.$ext" --stats "$out/vulkan-400.json" ||
    echo "   (rt-vulkan could not run here: see the line above)"
fi
if [ -x "$build/bench/rtbench" ] && [ -f scripts/demo_sweep.sh ]; then
  bash scripts/demo_sweep.sh "$build"
fi

python3 - "$out" <<'PY'
import json, pathlib, sys
out = pathlib.Path(sys.argv[1])
rows = []
for p in sorted(out.glob("*.json")):
    s = json.loads(p.read_text())
    st = s["settings"]
    rows.append((s["engine"], f'{st["width"]}x{st["height"]}', st["spp"], st["max_depth"], s["triangles"],
                 s["rays"]["total"], s["render_seconds"], s["mrays_per_second"], p.stem))
base = {r[1]: r[6] for r in rows if r[0] == "naive"}
print()
print(f'{"engine":<18}{"size":>10}{"spp":>5}{"depth":>6}{"tris":>7}{"rays":>12}{"render s":>10}{"Mrays/s":>9}{"vs naive":>10}')
for r in rows:
    speed = f'{base[r[1]] / r[6]:.0f}x' if r[1] in base and r[6] > 0 else "-"
    print(f'{r[0]:<18}{r[1]:>10}{r[2]:>5}{r[3]:>6}{r[4]:>7}{r[5]:>12}{r[6]:>10.3f}{r[7]:>9.2f}{speed:>10}')
print(f"\nimages and stats: {out}/")
PY
