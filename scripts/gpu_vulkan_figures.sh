#!/usr/bin/env bash
# The Vulkan engine's figures on a GPU node, from a bundle made by scripts/gpu_bundle.sh:
# device list, pen-glass renders (pipeline mode on GPUs without ray query) with and without ray
# counters, and vulkan_bench (GPU time from timestamp queries, Mrays/s, BLAS/TLAS build ms vs
# triangles). Writes everything into OUT_DIR; compare the images with rt-naive's here
# (scripts/gpu_compare.sh).
# usage: scripts/gpu_vulkan_figures.sh BUNDLE_DIR OUT_DIR [MODE]
set -uo pipefail
bundle=${1:?usage: gpu_vulkan_figures.sh BUNDLE_DIR OUT_DIR [MODE]}
out=${2:?usage: gpu_vulkan_figures.sh BUNDLE_DIR OUT_DIR [MODE]}
mode=${3:-pipeline}
mkdir -p "$out"
run() { "$bundle/run.sh" "$@"; }
{
  echo "== devices"; run rt-vulkan --list-devices
  nvidia-smi --query-gpu=name,driver_version,clocks.sm,clocks.max.sm --format=csv 2>/dev/null
} 2>&1 | tee "$out/devices.txt"
for spp in 1 64; do
  # With ray counters (and the image), then without them (the timing run); no estimate's pilots.
  run rt-vulkan --scene pen-glass --mode "$mode" --width 1024 --height 747 --spp $spp --depth 10 --quiet --no-estimate \
    --out "$out/pen-glass-$mode-spp$spp.pfm" --stats "$out/pen-glass-$mode-spp$spp-count.json" 2>&1 | tee -a "$out/renders.txt"
  run rt-vulkan --scene pen-glass --mode "$mode" --width 1024 --height 747 --spp $spp --depth 10 --no-count-rays --quiet --no-estimate \
    --stats "$out/pen-glass-$mode-spp$spp-nocount.json" 2>&1 | tee -a "$out/renders.txt"
done
# The image to check against rt-naive here: 320x234, spp 4.
run rt-vulkan --scene pen-glass --mode "$mode" --width 320 --height 234 --spp 4 --depth 10 --quiet --no-estimate \
  --out "$out/pen-glass-$mode-320.pfm" --stats "$out/pen-glass-$mode-320.json" 2>&1 | tee -a "$out/renders.txt"
run vulkan_bench --size=1024x747 --spp=1,64 --depth=10 --modes="$mode" --scenes=pen-glass,still-life,mirror-box \
  --tess=1,4,16,32 --benchmark_repetitions=3 --benchmark_out="$out/vulkan_bench.json" --benchmark_out_format=json \
  2>&1 | tee "$out/vulkan_bench.txt"
