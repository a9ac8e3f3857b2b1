#!/usr/bin/env bash
# Instructions of one CPU render, counted by callgrind (deterministic, so a 1% change is real
# where timings on shared cores are not): the whole run minus a 1x1 run of the same command, so
# start-up, scene generation and the BVH build drop out; --no-estimate keeps the pilot out.
# usage: scripts/callgrind_render.sh BUILD_DIR [SCENE W H DEPTH]   (default pen-glass 40 30 10)
# prints: engine,scene,width,height,spp,depth,instructions_render   for naive and embree (1 thread)
set -euo pipefail
build=${1:?usage: scripts/callgrind_render.sh BUILD_DIR [SCENE W H DEPTH]}
scene=${2:-pen-glass} w=${3:-40} h=${4:-30} depth=${5:-10}
command -v valgrind >/dev/null || { echo "callgrind_render: valgrind is not installed (scripts/setup.sh)" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
instructions() {
  valgrind --tool=callgrind --callgrind-out-file="$tmp/cg.out" "$@" --out "$tmp/image.pfm" >"$tmp/log" 2>&1 ||
    { echo "callgrind_render: failed: $* ($(tail -1 "$tmp/log"))" >&2; exit 1; }
  sed -n 's/^summary: *//p' "$tmp/cg.out"
}
echo "engine,scene,width,height,spp,depth,instructions_render"
for engine in naive embree; do
  exe=$build/cpu_tracer/$engine/rt-$engine
  [ -x "$exe" ] || { echo "callgrind_render: no $exe (build first)" >&2; exit 1; }
  extra=()
  [ "$engine" = embree ] && extra=(--threads 1)
  args=("$exe" "${extra[@]}" --scene "$scene" --spp 1 --depth "$depth" --no-estimate)
  total=$(instructions "${args[@]}" --width "$w" --height "$h")
  startup=$(instructions "${args[@]}" --width 1 --height 1)
  echo "$engine,$scene,$w,$h,1,$depth,$((total - startup))"
done
