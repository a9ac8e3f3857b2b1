#!/usr/bin/env bash
# Everything measured on a GPU node in one lease, from the bundle of scripts/gpu_bundle.sh
# (carried as out/gpu-bundle, with .gl/ holding Debian's libglvnd0 libglx0 libegl1 libgl1 libopengl0
# libgles2 libvulkan1 packages: apt-get download them here): the Vulkan engine's figures (scripts/gpu_vulkan_figures.sh), then
# the GPU sweep (bench/sweeps/gpu.json) into results/MACHINE through scripts/reproduce.sh.
# Packs both into DEST as vulkan.tgz and results.tgz (a lease returns few files).
# usage: scripts/gpu_node_run.sh MACHINE DEST [SWEEP_SECONDS]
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
scratch=$(mktemp -d)
scripts/gpu_vulkan_figures.sh "$bundle" "$scratch/vulkan" pipeline
tar czf "$dest/vulkan.tgz" -C "$scratch" vulkan
# rtbench through run.sh, so it finds the NVIDIA Vulkan driver.
printf '#!/bin/sh\nexec "%s/run.sh" rtbench "$@"\n' "$bundle" >"$scratch/rtbench"
chmod +x "$scratch/rtbench"
RTBENCH=$scratch/rtbench RTBENCH_SWEEP=bench/sweeps/gpu.json timeout --signal=INT "$budget" \
  scripts/reproduce.sh "$machine" --no-images
echo "gpu_node_run: sweep exit $?"
tar czf "$dest/results.tgz" "results/$machine"
ls -la "$dest"
