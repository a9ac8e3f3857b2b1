#!/usr/bin/env bash
# Everything measured on a GPU node in one lease, from the bundle of scripts/gpu_bundle.sh
# (carried as out/gpu-bundle, with .gl/ holding Debian's libglvnd0 libglx0 libegl1 libgl1 libopengl0
# libgles2 libvulkan1 packages: apt-get download them here): the Vulkan engine's figures (scripts/gpu_vulkan_figures.sh), then
# the GPU sweep (bench/sweeps/gpu.json) into results/MACHINE through scripts/reproduce.sh.
# Packs them into DEST as vulkan.tgz and results.tgz (a lease returns few files).
# usage: scripts/gpu_node_run.sh MACHINE DEST [SWEEP_SECONDS]
# RTB_STAGES picks what runs (default "figures sweep"): figures (scripts/gpu_vulkan_figures.sh),
# probe (the GLSL shading tables, rtb_shading_probe_test), stability (rtbench-stability's GPU rows
# into results/MACHINE/stability), sweep (the rtbench sweep).
set -uo pipefail
cd "$(dirname "$0")/.."
machine=${1:?usage: gpu_node_run.sh MACHINE DEST [SWEEP_SECONDS]}
dest=${2:?usage: gpu_node_run.sh MACHINE DEST [SWEEP_SECONDS]}
budget=${3:-360}
bundle=$PWD/out/gpu-bundle
[ -x "$bundle/run.sh" ] || { echo "gpu_node_run: no bundle at $bundle (scripts/gpu_bundle.sh)" >&2; exit 1; }
nproc; free -g | head -2
# libglvnd for NVIDIA's Vulkan driver, from Debian packages carried in .gl/ (see run.sh).
if [ -d .gl ]; then
  for f in .gl/*.deb; do dpkg -x "$f" /; done
  ldconfig
fi
stages=" ${RTB_STAGES:-figures sweep} "
scratch=$(mktemp -d)
mkdir -p "results/$machine"
if [[ $stages == *" figures "* ]]; then
  scripts/gpu_vulkan_figures.sh "$bundle" "$scratch/vulkan" pipeline
  tar czf "$dest/vulkan.tgz" -C "$scratch" vulkan
fi
if [[ $stages == *" probe "* ]]; then
  "$bundle/run.sh" rtb_shading_probe_test 2>&1 | tee "results/$machine/glsl_shading_probe.txt"
  echo "gpu_node_run: probe exit ${PIPESTATUS[0]}"
fi
if [[ $stages == *" stability "* ]]; then
  engines=${RTB_STABILITY_ENGINES:-embree,vulkan:pipeline}
  "$bundle/run.sh" rtbench-stability --out "results/$machine/stability" --engines "$engines" \
    --only offsets depth convergence min_weight specialize geometry 2>&1 | tee "$scratch/stability.log"
  echo "gpu_node_run: stability exit ${PIPESTATUS[0]}"
  cp "$scratch/stability.log" "results/$machine/stability/log.txt" 2>/dev/null || true
fi
if [[ $stages == *" sweep "* ]]; then
  # rtbench through run.sh, so it finds the NVIDIA Vulkan driver.
  printf '#!/bin/sh\nexec "%s/run.sh" rtbench "$@"\n' "$bundle" >"$scratch/rtbench"
  chmod +x "$scratch/rtbench"
  RTBENCH=$scratch/rtbench RTBENCH_SWEEP=bench/sweeps/gpu.json timeout --signal=INT "$budget" \
    scripts/reproduce.sh "$machine" --no-images
  echo "gpu_node_run: sweep exit $?"
fi
tar czf "$dest/results.tgz" "results/$machine"
ls -la "$dest"
