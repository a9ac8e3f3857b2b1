#!/usr/bin/env bash
# Normal renders pay nothing for --trace-pixel and --cost-image on the GPU: specialized with
# kSpecTracePixel and kSpecCostImage false (their ids read from the shader's SpecId decorations,
# which common/shading/host_device.h numbers after the scene features), the optimized
# shaders keep neither debug buffer (spirv-opt removes the variables once no code is left that uses
# them), and specialized true they keep both (so the check can fail). A driver specializes and folds
# the same way when it compiles the pipeline.
# usage: scripts/check_debug_paths.sh [glslangValidator] [spirv-opt] [spirv-dis]
set -euo pipefail
glslang=${1:-glslangValidator} opt=${2:-spirv-opt} dis=${3:-spirv-dis}
root=$(cd "$(dirname "$0")/.." && pwd)
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
status=0
for shader in trace_query.comp trace_pipeline.rgen; do
  "$glslang" --target-env vulkan1.2 -V --quiet "$root/gpu_tracer/shaders/$shader" -o "$tmp/s.spv"
  # The constants' names survive in the unoptimized module: OpDecorate %kTracePixel SpecId N.
  ids=()
  for name in kTracePixel kCostImage; do
    id=$("$dis" "$tmp/s.spv" | sed -n "s/^ *OpDecorate %$name SpecId \([0-9]*\)$/\1/p")
    [ -n "$id" ] || { echo "check_debug_paths: $shader has no specialization constant $name" >&2; exit 1; }
    ids+=("$id")
  done
  for on in false true; do
    "$opt" --target-env=vulkan1.2 --scalar-block-layout --set-spec-const-default-value "${ids[0]}:$on ${ids[1]}:$on" \
      --freeze-spec-const --fold-spec-const-op-composite -O "$tmp/s.spv" -o "$tmp/o.spv"
    kept=$("$dis" "$tmp/o.spv" | grep -cE 'OpVariable %_ptr_StorageBuffer_(TraceBlock|CostBlock)' || true)
    want=$([ "$on" = true ] && echo 2 || echo 0)
    echo "$shader, debug constants $on: $kept of the 2 debug buffers kept (want $want)"
    [ "$kept" = "$want" ] || status=1
  done
done
exit $status
