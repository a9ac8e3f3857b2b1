#!/usr/bin/env bash
# One task of an rtbench job array: shard K of N of a sweep, K = SLURM_ARRAY_TASK_ID (1..N), into
# its own results folder RTB_OUT/shard-K-of-N. A requeued task (node failure, scontrol requeue)
# runs the same command again, and rtbench resumes the shard where it stopped.
# Submitted by scripts/slurm/submit.sh, which sets:
#   RTB_RTBENCH  the rtbench binary          RTB_SWEEP   the sweep file (as submitted: RTB_OUT/sweep.json)
#   RTB_OUT      the results folder          RTB_SHARDS  N
#   RTB_PLAN     plan JSON (optional)        RTB_ARGS    more rtbench flags (optional, word-split)
#   RTB_MACHINE  machine id of the rows (optional; default CLUSTER-PARTITION)
#SBATCH --job-name=rtbench-shard
#SBATCH --requeue
#SBATCH --open-mode=append
set -euo pipefail
k=${SLURM_ARRAY_TASK_ID:?run as a job array task (scripts/slurm/submit.sh)}
n=${RTB_SHARDS:?RTB_SHARDS not set}
out=$RTB_OUT/shard-$k-of-$n
# The sweep is read where it was submitted (its relative scene paths resolve beside it); one edited
# since would partition other points than the other tasks did.
cmp -s "$RTB_SWEEP" "$RTB_OUT/sweep.json" ||
  { echo "rtbench shard $k/$n: $RTB_SWEEP changed since it was submitted (copy in $RTB_OUT/sweep.json); submit again" >&2; exit 1; }
echo "rtbench shard $k/$n on $(hostname) at $(date -u +%FT%TZ): job ${SLURM_ARRAY_JOB_ID:-?}_$k," \
  "restart ${SLURM_RESTART_COUNT:-0}, GPUs ${SLURM_STEP_GPUS:-${SLURM_JOB_GPUS:-none}}" \
  "(CUDA_VISIBLE_DEVICES=${CUDA_VISIBLE_DEVICES:-unset}, RTB_VULKAN_DEVICE=${RTB_VULKAN_DEVICE:-unset})"
# One machine id for every task of the array (the node type, not the node: nodes of a partition
# are alike); the node itself is in each shard's manifest. RTB_MACHINE overrides it.
args=(--sweep "$RTB_SWEEP" --shard "$k/$n" --out "$out"
  --machine "${RTB_MACHINE:-${SLURM_CLUSTER_NAME:-slurm}-${SLURM_JOB_PARTITION:-default}}")
[ -z "${RTB_PLAN:-}" ] || args+=(--plan "$RTB_PLAN")
# shellcheck disable=SC2206  # RTB_ARGS is a flag list by design
extra=(${RTB_ARGS:-})
# rtbench and rt-vulkan map the GPU Slurm assigned (SLURM_STEP_GPUS, SLURM_JOB_GPUS,
# CUDA_VISIBLE_DEVICES) to a Vulkan device themselves (rtb/slurm_gpu.h); RTB_VULKAN_DEVICE, exported
# by the submitter, overrides it. The device used (name, UUID, PCI) goes into the shard's manifest
# ("gpu": "engine_device_id"), which scripts/slurm/check_devices.py compares across shards.
exec "$RTB_RTBENCH" "${args[@]}" "${extra[@]}"
