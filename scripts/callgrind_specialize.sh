#!/usr/bin/env bash
# Instructions executed by the CPU engines' render with and without template specialization,
# counted by callgrind: deterministic, so unlike timings on a shared machine a 1% difference is real.
# The render's count is the whole run's minus a 1x1 run's of the same command (start-up, scene
# generation, BVH build), so start-up (about 1.0 G instructions, most of it the dynamic linker
# binding the 263 shared libraries OpenImageIO pulls in) drops out.
# usage: scripts/callgrind_specialize.sh OUT.csv   (needs valgrind; takes about 4 minutes)
#   BUILD=dir        the build tree (default build)
#   CASES="scene w h;..."  default "still-life 80 60;mirror-box 80 60;pen-glass 40 30"
#   VARIANTS="1 0"   specialized (1) and not (0)
#   EXTRA=flags      added to every render, e.g. --no-estimate (keeps the cost pilot out of the count)
set -euo pipefail
out=${1:?usage: scripts/callgrind_specialize.sh OUT.csv}
root=$(cd "$(dirname "$0")/.." && pwd)
command -v valgrind >/dev/null || { echo "callgrind_specialize: valgrind is not installed (apt-get install valgrind)" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# Instructions of one run (callgrind's total), the command's own output discarded.
instructions() {
  valgrind --tool=callgrind --callgrind-out-file="$tmp/cg.out" "$@" --out "$tmp/image.pfm" >"$tmp/log" 2>&1 ||
    { echo "callgrind_specialize: failed: $* ($(tail -1 "$tmp/log"))" >&2; exit 1; }
  sed -n 's/^summary: *//p' "$tmp/cg.out"
}

echo "engine,scene,width,height,spp,depth,specialize,instructions_total,instructions_startup,instructions_render" >"$tmp/rows.csv"
build=${BUILD:-$root/build}
IFS=';' read -ra cases <<<"${CASES:-still-life 80 60;mirror-box 80 60;pen-glass 40 30}"
read -ra extraFlags <<<"${EXTRA:-}"
for engine in naive embree; do
  exe=$build/cpu_tracer/$engine/rt-$engine
  [ -x "$exe" ] || { echo "callgrind_specialize: no $exe (build first)" >&2; exit 1; }
  extra=()
  [ "$engine" = embree ] && extra=(--threads 1)
  for spec in "${cases[@]}"; do
    read -r scene w h <<<"$spec"
    for specialize in ${VARIANTS:-1 0}; do
      flag=()
      [ "$specialize" = 0 ] && flag=(--no-specialize)
      args=("$exe" "${extra[@]}" "${extraFlags[@]}" --scene "$scene" --spp 1 --depth 10 "${flag[@]}")
      total=$(instructions "${args[@]}" --width "$w" --height "$h")
      startup=$(instructions "${args[@]}" --width 1 --height 1)
      echo "$engine,$scene,$w,$h,1,10,$specialize,$total,$startup,$((total - startup))" | tee -a "$tmp/rows.csv" >&2
    done
  done
done
mv "$tmp/rows.csv" "$out.tmp" && mv "$out.tmp" "$out"
echo "wrote $out" >&2
