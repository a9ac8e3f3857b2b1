#!/usr/bin/env bash
# The merge job of an rtbench job array (dependency afterany: it runs however the shards ended):
# merges RTB_OUT/shard-*-of-N into RTB_OUT/merged, draws the plots and README (scripts/plot.py),
# and reports the shards that are missing or did not finish. Writes RTB_OUT/merge-report.txt.
# Exit 0 when every shard finished, 1 otherwise (the merged folder then holds what exists).
# Set by scripts/slurm/submit.sh: RTB_RTBENCH, RTB_OUT, RTB_SHARDS, RTB_REPO; RTB_PLOT=0 skips plots.
#SBATCH --job-name=rtbench-merge
#SBATCH --open-mode=append
set -uo pipefail
n=${RTB_SHARDS:?RTB_SHARDS not set}
out=$RTB_OUT
report=$out/merge-report.txt
inputs=() problems=()
for k in $(seq 1 "$n"); do
  d=$out/shard-$k-of-$n
  if [ ! -f "$d/rtbench.csv" ]; then
    problems+=("shard $k/$n: missing (no $d/rtbench.csv)")
    continue
  fi
  inputs+=("$d")
  # The last run of a finished shard is marked complete in its manifest.
  python3 - "$d/manifest.json" <<'EOF' || problems+=("shard $k/$n: did not finish (resume: rerun its task)")
import json, sys
m = json.load(open(sys.argv[1]))
sys.exit(0 if m.get("runs") and m["runs"][-1].get("complete") else 1)
EOF
done
{
  echo "rtbench merge job ${SLURM_JOB_ID:-?} on $(hostname) at $(date -u +%FT%TZ): $n shard(s) in $out"
  if [ ${#inputs[@]} -eq 0 ]; then
    echo "nothing to merge"
  else
    "$RTB_RTBENCH" merge "$out/merged" "${inputs[@]}" 2>&1 || problems+=("merge failed (see above)")
    if [ "${RTB_PLOT:-1}" != 0 ] && [ -d "$out/merged" ]; then
      # shellcheck source=../plot_python.sh
      . "$RTB_REPO/scripts/plot_python.sh"
      py=$(plot_python)
      if [ -z "$py" ]; then
        problems+=("no python3 with matplotlib and numpy to plot (set PYTHON)")
      else
        "$py" "$RTB_REPO/scripts/plot.py" "$out/merged" --readme 2>&1 || problems+=("plot.py failed (see above)")
      fi
    fi
  fi
  if [ ${#problems[@]} -eq 0 ] && [ ${#inputs[@]} -gt 0 ]; then
    echo "complete: all $n shards merged into $out/merged"
  else
    printf 'INCOMPLETE: %s\n' "${problems[@]}"
  fi
} >"$report.tmp" 2>&1  # a group, not a pipe: problems+= must reach this shell
mv "$report.tmp" "$report"
cat "$report"
[ ${#problems[@]} -eq 0 ] && [ ${#inputs[@]} -gt 0 ]
