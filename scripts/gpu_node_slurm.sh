#!/usr/bin/env bash
# Everything a multi-GPU node does under Slurm, in one bounded call: a local single-host cluster
# (scripts/slurm/local_cluster.sh) with one gres per GPU (nvidia-smi -L), then
#   scaling  the scaling sweep (RTB_SCALING_SWEEP, default bench/sweeps/gpu_scaling.json) as one shard
#            per GPU for N in RTB_SCALING_GPUS (default 1 2 4 8, those the node has), each run fresh;
#            N > 1 balanced by the 1-GPU run's measurements -> slurm-scaling/scale-N/, scaling.log,
#            scaling.csv and scaling.md (scripts/slurm/scaling_table.py), devices_check.txt, and
#            rows_check.txt (scripts/slurm/compare_rows.py: N GPUs' rows against 1 GPU's)
#   sweep    the GPU sweep (RTB_SWEEP, default bench/sweeps/gpu.json) as one shard per GPU, balanced by
#            `rtbench plan` from RTB_PLAN_FROM (default results/h100) where it can read that folder,
#            stopped (SIGINT, the shards resume) at the call's deadline -> slurm-sweep/ (merged/,
#            merge-report.txt, devices_check.txt); run again with results/MACHINE carried to go on
# Each task's device (name, UUID, PCI address) is in its shard's manifest; scripts/slurm/check_devices.py
# fails when two shards shared a GPU. Everything lands in results/MACHINE and is repacked into
# DEST/results.tgz after each run, so a call cut off still returns what finished.
#
# usage: scripts/gpu_node_slurm.sh MACHINE DEST
#   RTB_STAGES        default "scaling sweep"
#   RTB_CALL_SECONDS  the call's limit (default 570): runs are cut to end 40 s before it
#   RTB_SLURM_GPUS    GPUs to declare (default: nvidia-smi -L's count)
#   RTB_BUILD         rehearsal without a bundle: take rtbench and rt-vulkan from this build folder
#   RTB_SWEEP_FLAGS   more rtbench flags for the sweep stage's shards (submit.sh --rtbench-args)
# Rehearsal here (lavapipe, 2 gres on one Vulkan device: check_devices.py then FAILS, as it must):
#   RTB_BUILD=build RTB_SLURM_GPUS=2 RTB_SCALING_GPUS="1 2" RTB_SCALING_SWEEP=bench/sweeps/slurm_rehearsal.json \
#     RTB_SWEEP=bench/sweeps/slurm_rehearsal.json scripts/gpu_node_slurm.sh rehearsal /tmp/dest
# Needs root and Slurm's binaries (slurmctld, slurmd, sbatch, munged); without them it says so and
# exits 3.
set -uo pipefail
cd "$(dirname "$0")/.."
machine=${1:?usage: gpu_node_slurm.sh MACHINE DEST}
dest=${2:?usage: gpu_node_slurm.sh MACHINE DEST}
t0=$(date +%s)
call=${RTB_CALL_SECONDS:-570}
say() { echo "gpu_node_slurm [$(($(date +%s) - t0)) s] $*"; }
missing=()
for b in munged slurmctld slurmd sbatch squeue scancel sinfo; do command -v "$b" >/dev/null || missing+=("$b"); done
if [ ${#missing[@]} -gt 0 ]; then
  echo "gpu_node_slurm: no Slurm on this node (missing ${missing[*]}; the bundle carries none): nothing run" >&2
  exit 3
fi
[ "$(id -u)" = 0 ] || { echo "gpu_node_slurm: needs root (the local cluster's daemons)" >&2; exit 3; }

bundle=$PWD/out/gpu-bundle
[ -x "$bundle/run.sh" ] || [ ! -f "$bundle.tar.xz" ] || tar xJf "$bundle.tar.xz" -C "$(dirname "$bundle")"
scratch=$(mktemp -d)
chmod 755 "$scratch"  # the munge user reaches the cluster's socket through it
# rtbench and rt-vulkan: through the bundle's run.sh (it finds the NVIDIA Vulkan driver), or a build.
for prog in rtbench rt-vulkan; do
  if [ -n "${RTB_BUILD:-}" ]; then
    sub=bench; [ $prog = rt-vulkan ] && sub=gpu_tracer
    printf '#!/bin/sh\nexec "%s" "$@"\n' "$(realpath "$RTB_BUILD/$sub/$prog")" >"$scratch/$prog"
  elif [ -x "$bundle/run.sh" ]; then
    printf '#!/bin/sh\nexec "%s/run.sh" %s "$@"\n' "$bundle" "$prog" >"$scratch/$prog"
  else
    echo "gpu_node_slurm: no bundle at $bundle (scripts/gpu_bundle.sh) and no RTB_BUILD" >&2; exit 1
  fi
  chmod +x "$scratch/$prog"
done
rtbench=$scratch/rtbench

gpus=${RTB_SLURM_GPUS:-$(nvidia-smi -L 2>/dev/null | grep -c '^GPU ')}
[[ "$gpus" =~ ^[1-9][0-9]*$ ]] || { echo "gpu_node_slurm: no GPU found (nvidia-smi -L; or set RTB_SLURM_GPUS)" >&2; exit 1; }
results=results/$machine
mkdir -p "$results" "$dest"
pack() {
  tar czf "$dest/results.tgz.partial" "$results" && mv "$dest/results.tgz.partial" "$dest/results.tgz"
  say "packed $results into $dest/results.tgz: $*"
}
{ "$scratch/rt-vulkan" --list-devices 2>/dev/null; nvidia-smi -L 2>/dev/null; } | tee "$results/slurm_devices.txt"
vk=$(grep -c '^[0-9]*: ' "$results/slurm_devices.txt")
if [ "$vk" -lt "$gpus" ]; then
  # A rehearsal (lavapipe): fewer Vulkan devices than gres, so every task takes device 0.
  export RTB_VULKAN_DEVICE=0
  say "rehearsal: $gpus gres but $vk Vulkan device(s): every task on Vulkan device 0 (check_devices.py will fail)"
fi

state=$scratch/cluster
cleanup() {
  bash scripts/slurm/local_cluster.sh stop "$state" >/dev/null 2>&1 || true
  rm -rf "$scratch"
}
trap cleanup EXIT
trap 'exit 130' INT TERM
RTB_SLURM_GPUS=$gpus bash scripts/slurm/local_cluster.sh start "$state" || exit 1
export SLURM_CONF=$state/slurm.conf
cpus=$(($(nproc) / gpus))
[ "$cpus" -ge 1 ] || cpus=1
. scripts/plot_python.sh
[ -n "$(plot_python)" ] || { export RTB_PLOT=0; say "no python3 with matplotlib here: the merge jobs draw no plots"; }
say "cluster up: $gpus GPU(s) as gres, $cpus core(s) per task"

# Submits SWEEP as N shards into OUT and waits for the merge job, stopping the shards (SIGINT: they
# resume) at DEADLINE (epoch s) and cancelling what is left 40 s later.
run_array() {
  local sweep=$1 n=$2 out=$3 deadline=$4 plan=$5 flags=${6:-} sub array merge stopped=0
  local args=("$sweep" "$n" "$out" --gpu --cpus-per-task "$cpus" --rtbench "$rtbench" --machine "$machine")
  [ -z "$flags" ] || args+=(--rtbench-args "$flags")
  [ -z "$plan" ] || args+=(--plan "$plan")
  sub=$(bash scripts/slurm/submit.sh "${args[@]}") || { echo "$sub"; return 1; }
  echo "$sub"
  array=$(sed -n 's/^array_job=//p' <<<"$sub") merge=$(sed -n 's/^merge_job=//p' <<<"$sub")
  while [ -n "$(squeue -h -j "$array,$merge" -o %i 2>/dev/null)" ]; do
    if [ $stopped = 0 ] && [ "$(date +%s)" -ge "$deadline" ]; then
      say "deadline: stopping the shards of $out (SIGINT; they resume when run again)"
      scancel --signal=INT --batch "$array" 2>/dev/null
      stopped=1
    elif [ $stopped = 1 ] && [ "$(date +%s)" -ge $((deadline + 40)) ]; then
      scancel "$array" "$merge" 2>/dev/null
      break
    fi
    sleep 1
  done
}

# The plan source for N shards of SWEEP: FROM when rtbench can predict from it, else none.
plan_from() {
  [ -n "$3" ] && "$rtbench" plan "$1" --shards "$2" --from "$3" >/dev/null 2>"$scratch/plan.err" && { echo "$3"; return; }
  [ -z "$3" ] || say "no plan from $3 ($(head -1 "$scratch/plan.err")): shards in stable order" >&2
}

stages=" ${RTB_STAGES:-scaling sweep} "
end_by=$((t0 + call - 40))
if [[ $stages == *" scaling "* ]]; then
  sdir=$results/slurm-scaling
  mkdir -p "$sdir"
  for n in ${RTB_SCALING_GPUS:-1 2 4 8}; do
    [ "$n" -le "$gpus" ] || continue
    [ "$(date +%s)" -lt $((end_by - 30)) ] || { say "scaling: no time left for $n GPU(s)"; break; }
    out=$sdir/scale-$n
    rm -rf "$out"
    plan=""
    [ "$n" = 1 ] || plan=$(plan_from "${RTB_SCALING_SWEEP:-bench/sweeps/gpu_scaling.json}" "$n" "$sdir/scale-1/merged")
    start=$(date +%s.%N)
    # No plots in the scaling runs' merge jobs: their wall time is the sweep's, not matplotlib's.
    RTB_PLOT=0 run_array "${RTB_SCALING_SWEEP:-bench/sweeps/gpu_scaling.json}" "$n" "$out" "$end_by" "$plan" >"$sdir/scale-$n.log" 2>&1
    end=$(date +%s.%N)
    report=incomplete
    grep -q '^complete:' "$out/merge-report.txt" 2>/dev/null && report=complete
    echo "run gpus=$n start=$start end=$end report=$report" >>"$sdir/scaling.log"
    { echo "== $n GPU(s)"; python3 scripts/slurm/check_devices.py "$out"; } >>"$sdir/devices_check.txt" 2>&1
    # The rows of N GPUs are the 1-GPU run's apart from timings (keys, rays, image checksums).
    [ "$n" = 1 ] || { echo "== $n GPU(s) vs 1"; python3 scripts/slurm/compare_rows.py "$sdir/scale-1/merged/rtbench.csv" \
      "$out/merged/rtbench.csv"; } >>"$sdir/rows_check.txt" 2>&1
    say "scaling: $n GPU(s) in $(python3 -c "print(round($end - $start, 1))") s, $report; $(tail -1 "$sdir/devices_check.txt")"
    pack "scaling $n"
  done
  python3 scripts/slurm/scaling_table.py "$sdir" && pack "scaling table"
fi
if [[ $stages == *" sweep "* ]]; then
  sweep=${RTB_SWEEP:-bench/sweeps/gpu.json}
  out=$results/slurm-sweep
  plan=$(plan_from "$sweep" "$gpus" "${RTB_PLAN_FROM:-results/h100}")
  # Any time is worth a start: the shards resume on the next call.
  if [ "$(date +%s)" -lt $((end_by - 10)) ]; then
    run_array "$sweep" "$gpus" "$out" "$end_by" "$plan" "${RTB_SWEEP_FLAGS:-}" >>"$results/slurm-sweep.log" 2>&1
    cat "$out/merge-report.txt" 2>/dev/null
    python3 scripts/slurm/check_devices.py "$out" 2>&1 | tee "$out/devices_check.txt" | tail -1
    say "sweep: $(grep -E "^(complete|INCOMPLETE)" "$out/merge-report.txt" 2>/dev/null | head -1) (an incomplete sweep resumes when run again)"
  else
    say "sweep: no time left"
  fi
  pack "sweep"
fi
