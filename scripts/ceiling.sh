#!/usr/bin/env bash
# Reproduces results/cpu-2core/ceiling: the Embree ceiling benchmark (the engine's own
# rays traced with no shading, by single rays, packets and streams) side by side with the engine's
# single, packet and wavefront paths, then where the engine's time goes (perf).
#
# usage: scripts/ceiling.sh [OUT]           (default OUT: results/cpu-2core/ceiling)
#   BENCH=path        rtb_ceiling_bench (default build/bench/rtb_ceiling_bench, built if missing)
#   CORE=1            the core the one-thread run is pinned to (taskset)
#   REPS=5            repetitions, interleaved at random over all figures of a run
#   SIZE=512x374      image size (1 spp, depth 10 ray dump; engines at depths 0 and 10)
#   SCENES=pen-glass,pen-glass:tess=8
#   NO_PERF=1         skip the profile
#   THREADS=1,all     the thread counts of run (2)
#   ONLY_THREADS=1    run (2) alone
# Three runs: (1) one thread pinned to CORE, every ray kind and method, rates per CPU-second;
# (2) 1 and all threads unpinned, rates per wall second (thread scaling); (3) perf profiles of the
# engine on one pinned thread. Each run prints Markdown tables at its end; README.md is written by
# hand from them.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:-$root/results/cpu-2core/ceiling}
bench=${BENCH:-$root/build/bench/rtb_ceiling_bench}
core=${CORE:-1}
reps=${REPS:-5}
size=${SIZE:-512x374}
scenes=${SCENES:-pen-glass,pen-glass:tess=8}
threads=${THREADS:-1,all}
w=${size%x*}
h=${size#*x}
if [ ! -x "$bench" ]; then
  cmake --preset release -S "$root" >/dev/null
  ninja -C "$root/build" rtb_ceiling_bench
fi
mkdir -p "$out"
common=(--width "$w" --height "$h" --scenes "$scenes" --benchmark_repetitions="$reps"
        --benchmark_enable_random_interleaving=true --benchmark_min_time=0.2 --benchmark_color=false)

if [ -z "${ONLY_THREADS:-}" ]; then
  echo "== one thread, pinned to core $core" >&2
  taskset -c "$core" "$bench" "${common[@]}" --threads 1 \
    --benchmark_out="$out/one_thread.json" --benchmark_out_format=json >"$out/one_thread.txt"
fi

echo "== threads $threads" >&2
"$bench" "${common[@]}" --threads "$threads" \
  --benchmark_filter='engine/|ceiling/.*/(single|packet16|streamNp)/' \
  --benchmark_out="$out/threads.json" --benchmark_out_format=json >"$out/threads.txt"

if [ -z "${NO_PERF:-}" ] && command -v perf >/dev/null; then
  echo "== profiles" >&2
  : >"$out/profile.txt"
  IFS=, read -ra list <<<"$scenes"
  for scene in "${list[@]}"; do
    for depth in 0 10; do
      for trace in single packet; do
        data=$(mktemp)
        taskset -c "$core" perf record -q -F 2000 -o "$data" "$bench" --width "$w" --height "$h" --scenes "$scene" \
          --threads 1 --depths "$depth" --benchmark_filter="engine/.*trace:$trace/" --benchmark_min_time=3 \
          >/dev/null 2>&1
        {
          echo "### $scene depth $depth trace $trace"
          perf report -i "$data" --no-children --sort dso,sym --stdio 2>/dev/null | grep -E '^ +[0-9]' | head -5000
          echo
        } >>"$out/profile.txt"
        rm -f "$data"
      done
    done
  done
  python3 "$root/scripts/ceiling_profile.py" "$out/profile.txt" >"$out/profile.md"
fi
python3 "$root/scripts/ceiling_readme.py" "$out"
echo "wrote $out" >&2
