#!/usr/bin/env bash
# scripts/slurm/submit.sh against a stand-in sbatch (no cluster): the GPU request for each way a
# sweep can name its engines, a relative OUT with a sweep whose scene file lies beside it, and an
# OUT holding '%'. The stand-in records its arguments and, with RUN=1, runs the array's tasks and
# the merge job at once, expanding --output's patterns as sbatch does (%a, %j, %%).
#
# usage: scripts/slurm/submit_test.sh BUILD_DIR
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=$(realpath "${1:?usage: submit_test.sh BUILD_DIR}")
rtbench=$build/bench/rtbench
work=$(mktemp -d "${TMPDIR:-/tmp}/rtb-submit-test.XXXXXX")
trap 'rm -rf "$work"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

mkdir -p "$work/bin"
cat >"$work/bin/sbatch" <<'FAKE'
#!/usr/bin/env bash
printf '%s\n' "$*" >>"$SBATCH_LOG"
array="" output="" script=""
for a in "$@"; do
  case $a in
    --array=*) array=${a#--array=} ;;
    --output=*) output=${a#--output=} ;;
    -*) ;;
    *) script=$a ;;
  esac
done
expand() { python3 -c 'import re,sys; print(re.sub(r"%(%|a|j|A)", lambda m: {"%": "%", "a": sys.argv[2], "j": "7", "A": "7"}[m.group(1)], sys.argv[1]))' "$1" "$2"; }
if [ "${RUN:-0}" = 1 ]; then
  if [ -n "$array" ]; then
    for k in $(seq 1 "${array#1-}"); do
      SLURM_ARRAY_TASK_ID=$k bash "$script" >>"$(expand "$output" "$k")" 2>&1 || echo "task $k failed" >>"$SBATCH_LOG"
    done
  else
    bash "$script" >>"$(expand "$output" 0)" 2>&1 || echo "merge failed" >>"$SBATCH_LOG"
  fi
fi
echo 7
FAKE
chmod +x "$work/bin/sbatch"
# The stand-in sinfo: the nodes' gres as $SINFO_GRES says (default one GPU).
printf '#!/usr/bin/env bash\necho "${SINFO_GRES:-gpu:1}"\n' >"$work/bin/sinfo"
chmod +x "$work/bin/sinfo"
export PATH=$work/bin:$PATH RTB_PLOT=0

# Which sweeps ask for a GPU per task.
for engines in '"vulkan"' '["all"]' '["naive", "vulkan"]' 'absent' '"naive"' '["naive", "embree"]'; do
  case $engines in
    absent) echo '{"scenes": ["pen-glass"], "sizes": ["8x6"], "depths": [0], "spp": [1]}' >"$work/s.json" ;;
    *) echo "{\"engines\": $engines, \"scenes\": [\"pen-glass\"], \"sizes\": [\"8x6\"], \"depths\": [0], \"spp\": [1]}" >"$work/s.json" ;;
  esac
  export SBATCH_LOG=$work/gpu.log
  rm -f "$SBATCH_LOG"
  bash "$here/submit.sh" "$work/s.json" 2 "$work/gpu-out" --rtbench "$rtbench" >/dev/null
  case $engines in
    *vulkan* | *all* | absent) grep -q -- "--gres=gpu:1" "$SBATCH_LOG" || fail "engines $engines: no --gres=gpu:1" ;;
    *) ! grep -q -- "--gres" "$SBATCH_LOG" || fail "engines $engines: asked for a GPU" ;;
  esac
  rm -rf "$work/gpu-out"
done

# A cluster without a GPU gres: a Vulkan sweep is submitted without one (saying so); --gpu is refused.
echo '{"engines": ["vulkan"], "scenes": ["pen-glass"], "sizes": ["8x6"], "depths": [0], "spp": [1]}' >"$work/s.json"
export SBATCH_LOG=$work/nogpu.log SINFO_GRES="(null)"
rm -f "$SBATCH_LOG"
bash "$here/submit.sh" "$work/s.json" 2 "$work/gpu-out" --rtbench "$rtbench" >/dev/null 2>"$work/nogpu.err" ||
  fail "no GPU gres: a Vulkan sweep was refused"
! grep -q -- "--gres" "$SBATCH_LOG" || fail "no GPU gres: still asked for --gres=gpu:1"
grep -q "submitting without --gres=gpu:1" "$work/nogpu.err" || fail "no GPU gres: dropped without saying so"
rm -f "$SBATCH_LOG"
if bash "$here/submit.sh" "$work/s.json" 2 "$work/gpu-out" --gpu --rtbench "$rtbench" >/dev/null 2>"$work/nogpu.err"; then
  fail "no GPU gres: --gpu was submitted"
fi
grep -q "^submit: --gpu: no node of this cluster declares a GPU gres" "$work/nogpu.err" || fail "no GPU gres: no message for --gpu"
[ ! -f "$SBATCH_LOG" ] || fail "no GPU gres: --gpu reached sbatch"
unset SINFO_GRES
rm -rf "$work/gpu-out"

# A relative OUT, a sweep naming the scene file beside it, and an OUT holding '%': every task runs.
mkdir -p "$work/sweeps" "$work/cwd"
python3 - "$work/sweeps/scene.json" <<'PY'
import json, sys
# The scene's mesh: one quad as a .geo file beside it.
open(sys.argv[1].replace("scene.json", "quad.geo"), "w").write(
    "1 4 0 1 2 3  0 0 0 1 0 0 1 1 0 0 1 0  0 0 1 0 0 1 0 0 1 0 0 1  0 0 1 0 1 1 0 1")
json.dump({"camera": {"eye": [0.5, 0.5, 3], "target": [0.5, 0.5, 0]}, "materials": {"m": {}},
           "meshes": [{"file": "quad.geo", "material": "m"}]}, open(sys.argv[1], "w"))
PY
cat >"$work/sweeps/sweep.json" <<'JSON'
{"engines": ["naive"], "scenes": ["scene.json"], "sizes": ["8x6"], "depths": [0, 1], "spp": [1],
 "repetitions": 1, "min_time": 0}
JSON
for out in rel-out '50%a-of-%j'; do
  export SBATCH_LOG=$work/run.log RUN=1
  rm -f "$SBATCH_LOG"
  (cd "$work/cwd" && bash "$here/submit.sh" ../sweeps/sweep.json 2 "$out" --rtbench "$rtbench" \
    --rtbench-args "--no-reference" >/dev/null) || fail "OUT $out: submit failed"
  o=$work/cwd/$out
  [ -f "$o/logs/shard-1.log" ] && [ -f "$o/logs/shard-2.log" ] || { ls -R "$work/cwd"; fail "OUT $out: logs not in $o/logs"; }
  ! grep -q failed "$SBATCH_LOG" || { cat "$o"/logs/*.log; fail "OUT $out: a task failed"; }
  grep -q "^complete: all 2 shards" "$o/merge-report.txt" || { cat "$o/merge-report.txt"; fail "OUT $out: merge incomplete"; }
  # The keys are those of a run without Slurm on the same sweep file.
  "$rtbench" --sweep "$work/sweeps/sweep.json" --out "$work/single" --no-reference >/dev/null 2>&1 || fail "single run failed"
  cut -d, -f1 "$work/single/rtbench.csv" | sed 's/;machine=.*//' | sort >"$work/k1"
  cut -d, -f1 "$o/merged/rtbench.csv" | sed 's/;machine=.*//' | sort >"$work/k2"
  cmp -s "$work/k1" "$work/k2" || { diff "$work/k1" "$work/k2"; fail "OUT $out: keys differ from a run without Slurm"; }
  rm -rf "$work/single"
done

# A sweep edited after the submit: the task refuses it instead of partitioning other points.
echo '{"engines": ["naive"], "scenes": ["scene.json"], "sizes": ["8x6"], "depths": [0, 1, 2], "spp": [1]}' \
  >"$work/sweeps/sweep.json"
if RTB_RTBENCH=$rtbench RTB_SWEEP=$work/sweeps/sweep.json RTB_OUT=$work/cwd/rel-out RTB_SHARDS=2 SLURM_ARRAY_TASK_ID=1 \
  bash "$here/rtbench_array.sbatch" >"$work/edited.log" 2>&1; then
  fail "a task ran an edited sweep"
fi
grep -q "changed since it was submitted" "$work/edited.log" || { cat "$work/edited.log"; fail "no message for an edited sweep"; }
echo "PASS: submit"
