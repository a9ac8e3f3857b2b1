#!/usr/bin/env bash
# Submits an rtbench sweep to Slurm: a job array of N shards (one `rtbench --shard K/N` per task)
# and a merge job that runs after all of them (afterany), merges, plots and reports missing shards.
# Prints the job ids and where the results will be.
#
# usage: scripts/slurm/submit.sh SWEEP.json N OUT [options] [-- more sbatch options]
#   --partition P     --account A     --time T (each task; e.g. 2:00:00)
#   --plan DIR|JSON   balance the shards by predicted cost: an earlier results folder or a plan
#   --per-core        one task per core (no --exclusive) for points whose timings are not the object
#   --cpus-per-task C C cores per task, no --exclusive: the GPUs of one node in parallel, one task each
#   --gpu | --no-gpu  ask each task for --gres=gpu:1 (default: when the sweep names vulkan or all, and a node has one)
#   --rtbench PATH    the rtbench binary (default: build/bench/rtbench of this checkout)
#   --rtbench-args "FLAGS"  more rtbench flags for every shard (e.g. "--repetitions 5")
#   --machine ID      machine id of the rows (default: CLUSTER-PARTITION of the tasks)
# Writes OUT/sweep.json (a copy of the sweep as submitted: every task checks that SWEEP still equals
# it, so a requeued task reruns the same partition; the tasks read SWEEP itself, so that scene
# paths relative to it and the point keys stay those of a run without Slurm),
# OUT/plan.json and plan.txt, OUT/shard-K-of-N/ per task, OUT/logs/, and (merge job) OUT/merged/
# with plots and README.md, and OUT/merge-report.txt.
set -euo pipefail
repo=$(cd "$(dirname "$0")/../.." && pwd)
usage() { sed -n '6,16p' "$0" >&2; exit 2; }
[ $# -ge 3 ] || usage
sweep=$1 shards=$2 out=$3
shift 3
[ -f "$sweep" ] || { echo "submit: $sweep: no such sweep file" >&2; exit 1; }
[[ "$shards" =~ ^[1-9][0-9]*$ ]] || { echo "submit: N must be a positive integer, got '$shards'" >&2; exit 2; }
rtbench=$repo/build/bench/rtbench plan="" gpu=auto gpu_flag=0 percore=0 rtargs="" common=() extra=()
while [ $# -gt 0 ]; do
  case $1 in
    --partition|--account|--time) [ $# -ge 2 ] || usage; common+=("$1=$2"); shift ;;
    --plan) [ $# -ge 2 ] || usage; plan=$2; shift ;;
    --per-core) percore=1 ;;
    --cpus-per-task)
      [ $# -ge 2 ] || usage
      [[ "$2" =~ ^[1-9][0-9]*$ ]] || { echo "submit: --cpus-per-task must be a positive integer, got '$2'" >&2; exit 2; }
      percore=$2; shift ;;
    --gpu) gpu=1 gpu_flag=1 ;;
    --no-gpu) gpu=0 ;;
    --rtbench) [ $# -ge 2 ] || usage; rtbench=$2; shift ;;
    --rtbench-args) [ $# -ge 2 ] || usage; rtargs=$2; shift ;;
    --machine) [ $# -ge 2 ] || usage; export RTB_MACHINE=$2; shift ;;
    --) shift; extra=("$@"); break ;;
    *) echo "submit: unknown option $1" >&2; usage ;;
  esac
  shift
done
[ -x "$rtbench" ] || { echo "submit: $rtbench: no rtbench binary (build first, or pass --rtbench)" >&2; exit 1; }
command -v sbatch >/dev/null || { echo "submit: sbatch not found (is this a Slurm login node?)" >&2; exit 1; }
rtbench=$(realpath "$rtbench")
sweep=$(realpath "$sweep")
mkdir -p "$out/logs"
out=$(realpath "$out")
if [ "$gpu" = auto ]; then
  # "engines" is a list or one name; "all" (also the default) includes vulkan.
  gpu=$(python3 -c '
import json, sys
s = json.load(open(sys.argv[1]))
def names(v):
    return [v] if isinstance(v, str) else [str(e) for e in v] if isinstance(v, list) else []
engines = names(s.get("engines", ["all"])) + [e for x in s.get("sweeps", []) if isinstance(x, dict) for e in names(x.get("engines", []))]
print(1 if any(e == "all" or e.startswith("vulkan") for e in engines) else 0)' "$sweep")
fi

# Freeze the sweep and the plan in OUT: every task, requeued or not, partitions the same points.
# The plan is made from SWEEP itself, so a sweep whose scenes do not resolve fails here, not in
# every task.
cp "$sweep" "$out/sweep.json"
plan_args=()
[ -z "$plan" ] || plan_args=(--from "$plan")
"$rtbench" plan "$sweep" --shards "$shards" "${plan_args[@]}" --json "$out/plan.json" >"$out/plan.txt"
placement=(--exclusive)
[ $percore = 0 ] || placement=(--cpus-per-task="$percore")
gres=()
[ "$gpu" = 0 ] || gres=(--gres=gpu:1)
# A cluster whose nodes declare no GPU gres (the local one of local_cluster.sh, a CPU partition)
# refuses --gres=gpu:1 in sbatch. A GPU only implied by the sweep's engines is then dropped, saying
# so (the Vulkan engine runs on the node's own device, lavapipe on a CPU); an explicit --gpu fails here.
if [ "$gpu" != 0 ] && command -v sinfo >/dev/null && sinfo_gres=$(sinfo -h -o '%G' 2>/dev/null) &&
  ! grep -q 'gpu' <<<"$sinfo_gres"; then
  [ "$gpu_flag" = 1 ] && { echo "submit: --gpu: no node of this cluster declares a GPU gres (sinfo -o %G: ${sinfo_gres//$'\n'/ })" >&2; exit 1; }
  echo "submit: the sweep names vulkan, but no node of this cluster declares a GPU gres: submitting without --gres=gpu:1 (the tasks use the node's own Vulkan device)" >&2
  gres=() gpu=0
fi

export RTB_RTBENCH=$rtbench RTB_SWEEP=$sweep RTB_OUT=$out RTB_SHARDS=$shards RTB_REPO=$repo
export RTB_ARGS=$rtargs RTB_PLAN=""
[ -z "$plan" ] || RTB_PLAN=$out/plan.json
# sbatch expands %-patterns in --output: a % of OUT itself is written %%.
logs=${out//%/%%}/logs
array=$(sbatch --parsable --array=1-"$shards" --output="$logs/shard-%a.log" "${placement[@]}" \
  "${gres[@]}" "${common[@]}" --export=ALL "${extra[@]}" "$repo/scripts/slurm/rtbench_array.sbatch")
array=${array%%;*}
merge=$(sbatch --parsable --dependency=afterany:"$array" --output="$logs/merge.log" --cpus-per-task=1 \
  "${common[@]}" --export=ALL "${extra[@]}" "$repo/scripts/slurm/rtbench_merge.sbatch")
merge=${merge%%;*}
echo "array_job=$array"
echo "merge_job=$merge"
echo "submitted: $shards shard task(s) as job array $array ($([ $percore = 0 ] && echo exclusive nodes || echo "$percore core(s) each")$([ "$gpu" = 0 ] || echo ', 1 GPU each')), merge job $merge after them"
echo "shards:  $out/shard-K-of-$shards/ (K = 1..$shards); logs in $out/logs/; plan in $out/plan.txt"
echo "merged:  $out/merged/ (rtbench.csv, manifest.json, plots/, README.md); report in $out/merge-report.txt"
