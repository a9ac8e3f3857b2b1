#!/usr/bin/env bash
# The demo's short sweep (called by scripts/demo.sh; under two minutes on 2 cores): pen-glass at
# 96x70 over depth {0, 3, 10} and spp {1, 4} with every engine of the build, then the headline table
# (engines side by side at depth 10, spp 1) drawn from its CSV.
# usage: scripts/demo_sweep.sh BUILD_DIR
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:-build}
out=out/demo/sweep
"$build/bench/rtbench" --engines all --scenes pen-glass --sizes 96x70 --depths 0,3,10 --spp 1,4 \
  --repetitions 2 --min-time 0 --max-seconds-per-point 20 --reference-spp 16 --reference-depth 16 \
  --out "$out" --machine demo >"$out.log" 2>&1 || { tail -5 "$out.log"; exit 1; }
. scripts/plot_python.sh
py=$(plot_python)
[ -n "$py" ] || { echo "demo: no python3 with matplotlib; the sweep is in $out/rtbench.csv"; exit 0; }
"$py" scripts/plot.py "$out" --readme --default-depth 10 --default-spp 1 >/dev/null
echo
awk '/^## Headline/{p=1} /^## Fastest/{p=0} p' "$out/README.md"
echo "sweep: $out/ (README.md, plots/, rtbench.csv)"
