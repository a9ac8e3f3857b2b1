#!/usr/bin/env bash
# Tests of the Slurm flow on a real local cluster (scripts/slurm/local_cluster.sh), started and
# stopped within the test; a trap stops every daemon whatever happens.
# usage: scripts/slurm/cluster_test.sh array-merge|requeue|gres BUILD_DIR
#   array-merge  a tiny sweep as a 4-task array plus the merge job gives the rows of a
#                single-process run, apart from timing and node columns; plots are drawn
#   requeue      a task requeued mid-run (scontrol requeue) resumes: no point lost or duplicated
#   gres         2 GPUs declared as gres (RTB_SLURM_GPUS): two --gres=gpu:1 Vulkan tasks run at
#                once, given GPUs 0 and 1; on this host's one Vulkan device check_devices.py fails
# Exit 77 (CTest: skipped) when not root, or when the Slurm or munge binaries are absent (a failure
# under CI=true: scripts/tool_missing.sh).
set -euo pipefail
case_=${1:?usage: cluster_test.sh array-merge|requeue BUILD_DIR}
build=$(realpath "${2:?usage: cluster_test.sh array-merge|requeue BUILD_DIR}")
here=$(cd "$(dirname "$0")" && pwd)
for b in munged slurmctld slurmd sbatch squeue scontrol; do
  command -v "$b" >/dev/null || exec bash "$here/../tool_missing.sh" "$b not found (scripts/setup.sh installs munge and Slurm)"
done
[ "$(id -u)" = 0 ] || { echo "SKIP: the local cluster needs root"; exit 77; }
rtbench=$build/bench/rtbench
work=$(mktemp -d "${TMPDIR:-/tmp}/rtb-slurm-test.XXXXXX")
chmod 755 "$work"  # munged (the munge user) reaches its socket through it
state=$work/cluster
cleanup() {
  bash "$here/local_cluster.sh" stop "$state" >/dev/null 2>&1 || true
  rm -rf "$work"
}
trap cleanup EXIT
trap 'exit 130' INT TERM
fail() { echo "FAIL: $*" >&2; exit 1; }

[ "$case_" != gres ] || export RTB_SLURM_GPUS=2
bash "$here/local_cluster.sh" start "$state"
export SLURM_CONF=$state/slurm.conf

# Waits (bounded) until Slurm has forgotten nothing and runs nothing of ours.
wait_idle() {
  local limit=$1 i
  for i in $(seq "$limit"); do
    [ -z "$(squeue -h -o %i)" ] && return 0
    sleep 1
  done
  squeue
  fail "jobs still queued after ${limit}s"
}

# Prints rows that differ between two rtbench.csv files, ignoring the columns that may differ
# between runs (timing, node, when); exits 1 if any.
compare_rows() {
  RTB_SLURM_SCRIPTS=$here python3 - "$1" "$2" <<'EOF'
import csv, os, sys
sys.path.insert(0, os.environ["RTB_SLURM_SCRIPTS"])
from compare_rows import TIMING
ignore = TIMING | {"key", "image", "heatmap_ref", "heatmap_naive", "machine", "device"}
def rows(p):
    with open(p, newline="") as f:
        r = list(csv.DictReader(f))
    # The key ends in the machine, which differs between the array and the single run (and so do
    # the file names derived from it; image_checksum still compares the pixels).
    keys = [x["key"].rsplit(";machine=", 1)[0] for x in r]
    assert len(keys) == len(set(keys)), f"{p}: duplicate keys"
    return dict(zip(keys, r))
a, b = rows(sys.argv[1]), rows(sys.argv[2])
bad = 0
if set(a) != set(b):
    print("keys differ: only in first", sorted(set(a) - set(b)), "only in second", sorted(set(b) - set(a)))
    bad = 1
for k in sorted(set(a) & set(b)):
    for c in a[k]:
        if c not in ignore and a[k][c] != b[k][c]:
            print(f"{k}: {c}: {a[k][c]!r} vs {b[k][c]!r}")
            bad = 1
print(f"{len(a)} rows compared")
sys.exit(bad)
EOF
}

sweep=$work/sweep.json
case $case_ in
array-merge)
  cat >"$sweep" <<'EOF'
{"engines": ["naive", "embree"], "scenes": ["pen-glass"], "sizes": ["32x24"], "depths": [0, 1, 3],
 "spp": [1, 2], "repetitions": 1, "min_time": 0, "max_seconds_per_point": 60}
EOF
  out=$work/array
  bash "$here/submit.sh" "$sweep" 4 "$out" --time 10 --rtbench "$rtbench" | tee "$work/submit.txt"
  grep -q '^array_job=[0-9]' "$work/submit.txt" || fail "submit printed no array job id"
  wait_idle 300
  cat "$out/merge-report.txt"
  grep -q "^complete: all 4 shards" "$out/merge-report.txt" || fail "the merge job did not report 4 complete shards"
  for k in 1 2 3 4; do [ -s "$out/shard-$k-of-4/rtbench.csv" ] || fail "shard $k wrote no rows"; done
  for p in time_vs_depth speedup_vs_naive error_vs_time; do
    [ -s "$out/merged/plots/$p.png" ] || fail "no $p plot in the merged folder"
  done
  [ -s "$out/merged/README.md" ] || fail "no README in the merged folder"
  python3 - "$out/merged/manifest.json" <<'EOF' || fail "the merged manifest does not list the 4 shards"
import json, sys
m = json.load(open(sys.argv[1]))
shards = sorted(s["shard"]["shard"] for s in m["sources"])
assert shards == ["1/4", "2/4", "3/4", "4/4"], shards
assert all(s["node"] and s["commit"] and s["start"] and s["end"] for s in m["sources"])
assert m["missing"] == {"shards": [], "points": []}, m["missing"]
EOF
  # The same points in one process (shards fix the reference engine to embree: so does this run).
  timeout 120 "$rtbench" --sweep "$sweep" --reference-engine embree --out "$work/single" >"$work/single.log" 2>&1 ||
    { cat "$work/single.log"; fail "the single-process run failed"; }
  compare_rows "$out/merged/rtbench.csv" "$work/single/rtbench.csv" || fail "merged rows differ from a single-process run"
  # Every task reports the array's machine id (cluster-partition), not its node.
  python3 -c 'import csv,sys; m={r["machine"] for r in csv.DictReader(open(sys.argv[1]))}; sys.exit(m!={"rtblocal-local"})' \
    "$out/merged/rtbench.csv" || fail "shards did not share the machine id rtblocal-local"
  ;;
requeue)
  cat >"$sweep" <<'EOF'
{"engines": ["naive"], "scenes": ["pen-glass"], "sizes": ["32x24"], "depths": [0, 1, 2, 3, 4, 5],
 "spp": [1], "repetitions": 1, "min_time": 0, "max_seconds_per_point": 60}
EOF
  out=$work/array
  # 2 s after each point: the task is surely mid-run when it is requeued.
  bash "$here/submit.sh" "$sweep" 2 "$out" --time 10 --per-core --rtbench "$rtbench" \
    --rtbench-args "--no-reference --pause-after-point-ms 2000" | tee "$work/submit.txt"
  array=$(sed -n 's/^array_job=//p' "$work/submit.txt")
  csv=$out/shard-1-of-2/rtbench.csv
  for i in $(seq 300); do
    [ -f "$csv" ] && [ "$(wc -l <"$csv")" -ge 2 ] && break
    sleep 0.2
  done
  [ "$(wc -l <"$csv")" -ge 2 ] || fail "shard 1 recorded no point within 60 s"
  cp "$csv" "$work/before.csv"
  scontrol requeue "${array}_1"
  # A requeued job waits for a begin time Slurm sets (about 2 minutes); start it now.
  for i in $(seq 50); do
    st=$(squeue -h -j "${array}_1" -o %T 2>/dev/null || true)
    [ "$st" = PENDING ] && break
    sleep 0.2
  done
  [ "$st" = PENDING ] || fail "task 1 is not pending after the requeue (state '$st')"
  scontrol update JobId="${array}_1" StartTime=now
  wait_idle 240
  log=$out/logs/shard-1.log
  grep -q "restart 1" "$log" || { cat "$log"; fail "task 1 did not run again after the requeue"; }
  grep -qE "already recorded" "$log" || fail "no resume message in the log"
  python3 - "$work/before.csv" "$csv" "$out/shard-1-of-2/shard.json" <<'EOF' || fail "the requeued shard lost or duplicated a point"
import csv, json, sys
before = list(csv.DictReader(open(sys.argv[1], newline="")))
after = list(csv.DictReader(open(sys.argv[2], newline="")))
keys = [r["key"] for r in after]
assert len(keys) == len(set(keys)), "duplicate rows"
# shard.json names points by their settings (the key less its reference and machine parts).
assert {k.split(";reference=")[0] for k in keys} == set(json.load(open(sys.argv[3]))["keys"]), "rows are not the shard's points"
assert all(r["status"] == "ok" for r in after)
done = {r["key"]: r for r in after}
# Points recorded before the requeue are kept as they were, not measured again.
for r in before:
    assert done[r["key"]]["timestamp"] == r["timestamp"], r["key"] + " was measured again"
print(f"{len(before)} point(s) before the requeue kept, {len(after)} in all")
EOF
  grep -q "^complete: all 2 shards" "$out/merge-report.txt" || { cat "$out/merge-report.txt"; fail "merge incomplete"; }
  n=$(python3 -c 'import csv,sys; print(len(list(csv.DictReader(open(sys.argv[1])))))' "$out/merged/rtbench.csv")
  [ "$n" = 6 ] || fail "merged folder has $n rows, expected 6"
  ;;
gres)
  rtvk=$build/gpu_tracer/rt-vulkan
  [ -x "$rtvk" ] && "$rtvk" --list-devices 2>/dev/null | grep -q ': runs --mode' ||
    { echo "SKIP: no Vulkan device with ray tracing"; exit 77; }
  cat >"$sweep" <<'EOF'
{"engines": ["vulkan"], "scenes": ["pen-glass"], "sizes": ["32x24"], "depths": [0, 1], "spp": [1],
 "repetitions": 1, "min_time": 0, "max_seconds_per_point": 60, "reference": false}
EOF
  out=$work/array
  # One Vulkan device here: both tasks take it (RTB_VULKAN_DEVICE), as a rehearsal does; no plots.
  RTB_PLOT=0 RTB_VULKAN_DEVICE=0 bash "$here/submit.sh" "$sweep" 2 "$out" --time 10 --cpus-per-task 1 --rtbench "$rtbench" \
    --rtbench-args "--pause-after-point-ms 1000" >"$work/submit.txt"
  grep -q '1 GPU each' "$work/submit.txt" || fail "the array did not ask for a GPU per task"
  wait_idle 120
  grep -q "^complete: all 2 shards" "$out/merge-report.txt" || { cat "$out/merge-report.txt"; fail "merge incomplete"; }
  grep -q "GPUs 0 (CUDA_VISIBLE_DEVICES=0" "$out/logs/shard-1.log" && grep -q "GPUs 1 (CUDA_VISIBLE_DEVICES=1" "$out/logs/shard-2.log" ||
    { head -1 "$out"/logs/shard-*.log; fail "the tasks were not given GPUs 0 and 1"; }
  # At once: each task starts before the other ends (a 1 s pause after each of its 2 points).
  python3 - "$out/merged/manifest.json" <<'EOF' || fail "the two GPU tasks did not run at once"
import json, sys
s = json.load(open(sys.argv[1]))["sources"]
assert len(s) == 2 and s[0]["start"] < s[1]["end"] and s[1]["start"] < s[0]["end"], [(x["start"], x["end"]) for x in s]
EOF
  set +e
  python3 "$here/check_devices.py" "$out" >"$work/check.txt" 2>&1
  rc=$?
  set -e
  cat "$work/check.txt"
  [ $rc = 1 ] && grep -q "^FAIL: shards 1/2, 2/2 shared one GPU" "$work/check.txt" ||
    fail "check_devices.py did not fail two tasks on one Vulkan device (exit $rc)"
  ;;
*) fail "unknown case $case_" ;;
esac
echo "PASS: $case_"
