#!/usr/bin/env bash
# Fuzzes one loader with libFuzzer for a bounded time.
# Usage: scripts/fuzz.sh TARGET SECONDS   TARGET: geo_loader | obj_loader | scene_json | sweep_file | image_reader |
#   plan_file | merge_inputs | ray_trace | all
# Seeds come from our own scenes (rtb_fuzz_seeds); the growing corpus lives in out/fuzz/TARGET/;
# crashes are written to out/fuzz/crashes/ and the script exits non-zero. A crash input belongs in
# common/fuzz/regressions/TARGET/ (replayed by rtb_common_test's FuzzRegressions test).
set -euo pipefail
cd "$(dirname "$0")/.."
target=${1:?usage: scripts/fuzz.sh TARGET SECONDS}
seconds=${2:?usage: scripts/fuzz.sh TARGET SECONDS}
build=${FUZZ_BUILD_DIR:-build-fuzz}
command -v clang++-14 >/dev/null || { echo "fuzz: clang++-14 missing (scripts/setup.sh installs it)" >&2; exit 1; }
if [ ! -f "$build/build.ninja" ]; then
  CC=clang-14 CXX=clang++-14 cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DRTB_FUZZ=ON \
    -DRTB_WITH_EMBREE=OFF -DRTB_WITH_VULKAN=OFF -DRTB_WITH_OIIO=ON -DRTB_WITH_BENCH=ON -DRTB_WITH_TESTS=OFF >/dev/null
fi
targets=$target
[ "$target" = all ] && targets="geo_loader obj_loader scene_json sweep_file image_reader plan_file merge_inputs ray_trace"
for t in $targets; do cmake --build "$build" -j "${JOBS:-2}" --target "${t}_fuzz" rtb_fuzz_seeds; done
seeds=out/fuzz/seeds
"$build/common/fuzz/rtb_fuzz_seeds" "$seeds" >/dev/null
mkdir -p "$seeds/sweep" && cp bench/sweeps/*.json "$seeds/sweep/"
# Plans, and the results folders merge reads (a byte picks the file: 1 rtbench.csv, 0 manifest.json).
mkdir -p "$seeds/plan" "$seeds/merge"
printf '%s\n' '{"generator": "rtbench plan", "shards": 2, "partition": "balanced", "predictions_from": "r",' \
  ' "points": [{"index": 0, "key": "scene=pen-glass;engine=naive;size=80x60;spp=1;depth=0;offset=bias;threads=1;bias=0.001;seed=0;reference=none;machine=m", "shard": 1, "predicted_s": 1.5}],' \
  ' "totals": [{"shard": 1, "points": 1, "predicted_s": 1.5}]}' > "$seeds/plan/plan.json"
i=0
for f in results/*/rtbench.csv results/*/*/rtbench.csv; do
  [ -f "$f" ] || continue
  { printf '\001'; head -c 32768 "$f"; } > "$seeds/merge/csv$i"; i=$((i + 1))
done
for f in results/*/manifest.json results/*/*/manifest.json; do
  [ -f "$f" ] || continue
  { printf '\000'; head -c 32768 "$f"; } > "$seeds/merge/manifest$i"; i=$((i + 1))
done
mkdir -p out/fuzz/crashes
for t in $targets; do
  case $t in geo_loader) s=geo ;; obj_loader) s=obj ;; scene_json) s=json ;; sweep_file) s=sweep ;; image_reader) s=image ;;
    plan_file) s=plan ;; merge_inputs) s=merge ;; ray_trace) s=rays ;;
    *) echo "fuzz: unknown target $t" >&2; exit 2 ;; esac
  corpus=out/fuzz/$t
  mkdir -p "$corpus"
  reg=common/fuzz/regressions/$t
  extra=()
  [ -d "$reg" ] && extra=("$reg")
  # bench/harness/fuzz_regressions holds the harness targets' finds, named TARGET-*: replayed as seeds.
  breg=out/fuzz/bench-regressions/$t
  rm -rf "$breg" && mkdir -p "$breg"
  for f in bench/harness/fuzz_regressions/"$t"-*; do [ -f "$f" ] && cp "$f" "$breg/"; done
  extra+=("$breg")
  echo "fuzz: $t for ${seconds}s"
  exe=$(find "$build" -name "${t}_fuzz" -type f -perm -u+x -print -quit)
  ASAN_OPTIONS=detect_leaks=1 "$exe" "$corpus" "$seeds/$s" "${extra[@]}" \
    -max_total_time="$seconds" -rss_limit_mb=2048 -max_len=1048576 -timeout=10 \
    -artifact_prefix=out/fuzz/crashes/"$t"- -print_final_stats=1 2>&1 | grep -E "^(#|Done|stat::|==|SUMMARY|artifact)" | tail -n 12
  st=${PIPESTATUS[0]}
  [ "$st" = 0 ] || { echo "fuzz: $t found a crash (exit $st); see out/fuzz/crashes/" >&2; exit 1; }
done
