#!/usr/bin/env bash
# Reproduces results/MACHINE/headline/: the seed report's headline point (bench/sweeps/headline.json:
# pen-glass 1024x747, depth 10, 1 and 64 spp, every engine) on this machine, then results/README.md
# (scripts/cross_machine.py), the table across machines.
# usage: scripts/reproduce_headline.sh MACHINE [rtbench flags...]   (RTBENCH=path as in reproduce.sh)
set -euo pipefail
machine=${1:?usage: scripts/reproduce_headline.sh MACHINE [rtbench flags...]}
shift
root=$(cd "$(dirname "$0")/.." && pwd)
status=0
RTBENCH_SWEEP=$root/bench/sweeps/headline.json RTB_RESULTS_DIR=$root/results/$machine/headline RTB_NO_PLOT=1 \
  "$root/scripts/reproduce.sh" "$machine" --no-images "$@" || status=$?
python3 "$root/scripts/cross_machine.py" "$root/results"
exit $status
