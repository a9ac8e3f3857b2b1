#!/usr/bin/env bash
# Reproduces results/MACHINE/: runs the canonical sweep with every engine of the rtbench binary,
# then draws the plots and writes README.md from the CSV. Resumable: re-running continues an
# interrupted sweep.
#
# usage: scripts/reproduce.sh MACHINE [rtbench flags...]
#   RTBENCH=path       the rtbench binary (default: bin/rtbench of a bundle, else build*/bench/rtbench,
#                      else it configures and builds build/ with cmake + ninja)
#   RTBENCH_SWEEP=file the sweep (default bench/sweeps/canonical.json)
#   RTB_RESULTS_DIR=d  the output folder (default results/MACHINE)
#   PYTHON=python3     an interpreter with matplotlib and numpy (default: the first that has them)
#   RTB_NO_PLOT=1      skip the plots and README (a GPU node: plot here afterwards with scripts/plot.py)
# Works from a GPU bundle folder (bin/rtbench, scripts/, bench/sweeps/) without OpenImageIO: images
# are then PFM/PPM and plot.py reads those.
set -euo pipefail
if [ $# -lt 1 ] || [ "${1:0:1}" = "-" ]; then
  echo "usage: $0 MACHINE [rtbench flags...]" >&2
  exit 2
fi
machine=$1
shift
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)

rtbench=${RTBENCH:-}
if [ -z "$rtbench" ]; then
  for c in "$root/bin/rtbench" "$root/build/bench/rtbench" "$root"/build*/bench/rtbench; do
    if [ -x "$c" ]; then rtbench=$c; break; fi
  done
fi
if [ -z "$rtbench" ]; then
  echo "reproduce: no rtbench binary; building $root/build" >&2
  cmake -S "$root" -B "$root/build" -G Ninja ${RTB_CMAKE_FLAGS:-}
  ninja -C "$root/build" rtbench
  rtbench=$root/build/bench/rtbench
fi
[ -x "$rtbench" ] || { echo "reproduce: $rtbench is not executable" >&2; exit 1; }

sweep=${RTBENCH_SWEEP:-$root/bench/sweeps/canonical.json}
out=${RTB_RESULTS_DIR:-$root/results/$machine}
mkdir -p "$out"

# The checkout's commit: rows carry the commit the binary was built from; a run whose checkout
# differs from it records this one too (manifest runs[].checkout_commit). A folder with rows of
# another code version, machine or reference settings is refused; pass --remeasure to redo them.
if [ -z "${RTB_GIT_COMMIT:-}" ] && command -v git >/dev/null && git -C "$root" rev-parse HEAD >/dev/null 2>&1; then
  RTB_GIT_COMMIT=$(git -C "$root" rev-parse HEAD)
  # results/ is this script's output, not an input of the binary: changes there do not make it dirty.
  git -C "$root" diff --quiet HEAD -- . ':(exclude)results' 2>/dev/null || RTB_GIT_COMMIT="$RTB_GIT_COMMIT-dirty"
  export RTB_GIT_COMMIT
fi

echo "reproduce: $rtbench --sweep $sweep --out $out --machine $machine $*" >&2
status=0
"$rtbench" --sweep "$sweep" --out "$out" --machine "$machine" "$@" || status=$?

. "$here/plot_python.sh"
py=$(plot_python)
if [ "${RTB_NO_PLOT:-0}" = 1 ]; then
  echo "reproduce: plots skipped (RTB_NO_PLOT=1); draw them with: scripts/plot.py $out --readme" >&2
elif [ -n "$py" ]; then
  "$py" "$here/plot.py" "$out" --readme
else
  echo "reproduce: no python3 with matplotlib and numpy here; plot later with: scripts/plot.py $out --readme" >&2
fi
# results/README.md reads every committed folder: written again with this one (CTest checks it).
if [ "$(basename "$(dirname "$out")")" = results ]; then python3 "$here/cross_machine.py" "$(dirname "$out")"; fi
if [ $status -ne 0 ]; then
  echo "reproduce: rtbench exited with status $status: a refused folder (its message above) or failed points (the 'error' rows of $out/rtbench.csv)" >&2
fi
exit $status
