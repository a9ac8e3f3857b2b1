#!/usr/bin/env bash
# Reproduces results/MACHINE/stability/: every study of rtbench-stability (bench/stability/stability.cpp)
# with the given engines, then the plots and README (scripts/plot_stability.py).
# usage: scripts/reproduce_stability.sh MACHINE [ENGINES]
#   ENGINES  comma-separated (default naive,embree,vulkan:query,vulkan:pipeline; engines this build
#            or machine lacks are skipped with the reason)
#   RTBENCH_STABILITY=path  the binary (default build/bench/rtbench-stability, or bin/ of a bundle)
#   RTB_CALLGRIND=0         skip scripts/callgrind_specialize.sh (about 4 minutes under valgrind)
#   PYTHON=python3          the interpreter for the plots (default: the first with matplotlib and numpy)
set -euo pipefail
machine=${1:?usage: scripts/reproduce_stability.sh MACHINE [ENGINES]}
engines=${2:-naive,embree,vulkan:query,vulkan:pipeline}
root=$(cd "$(dirname "$0")/.." && pwd)
exe=${RTBENCH_STABILITY:-}
for c in "$root/build/bench/rtbench-stability" "$root/bin/rtbench-stability"; do
  if [ -z "$exe" ] && [ -x "$c" ]; then exe=$c; fi
done
[ -n "$exe" ] || { echo "reproduce_stability: no rtbench-stability (build it: cmake --build build --target rtbench-stability)" >&2; exit 1; }
out=$root/results/$machine/stability
mkdir -p "$out"
"$exe" --out "$out" --engines "$engines" 2>&1 | tee "$out/log.txt"
# Instruction counts of the CPU engines with and without specialization (needs valgrind and the
# build/ CPU engines; RTB_CALLGRIND=0 skips it).
if [ "${RTB_CALLGRIND:-1}" != 0 ] && command -v valgrind >/dev/null && [ -x "$root/build/cpu_tracer/embree/rt-embree" ]; then
  "$root/scripts/callgrind_specialize.sh" "$out/specialize_callgrind.csv"
else
  echo "reproduce_stability: callgrind specialization counts skipped (no valgrind, no build/ CPU engines, or RTB_CALLGRIND=0)"
fi
. "$root/scripts/plot_python.sh"
py=$(plot_python)
if [ -n "$py" ]; then "$py" "$root/scripts/plot_stability.py" "$out"; else echo "reproduce_stability: no python3 with matplotlib; CSVs in $out"; fi
