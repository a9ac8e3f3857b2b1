#!/usr/bin/env bash
# Everything measured on a GPU node in one lease, from the bundle of scripts/gpu_bundle.sh (carried
# as out/gpu-bundle, with .gl/ holding Debian's libglvnd0 libglx0 libegl1 libgl1 libopengl0 libgles2
# libvulkan1 packages: apt-get download them here). Rehearse it here first, against lavapipe:
#   RTB_SWEEP=bench/sweeps/gpu_rehearsal.json scripts/gpu_node_run.sh rehearsal /tmp/dest 60
#
# usage: scripts/gpu_node_run.sh MACHINE DEST [SWEEP_SECONDS]
# RTB_STAGES picks what runs, in this order (default "probe coldstart stability sweep"):
#   figures    scripts/gpu_vulkan_figures.sh (vulkan_bench and a few renders) -> DEST/vulkan.tgz
#   probe      the GLSL shading tables on this driver (rtb_shading_probe_test) -> glsl_shading_probe.txt
#   coldstart  scripts/cold_start.py: one process per render, phase by phase -> cold_start.csv
#   stability  rtbench-stability's studies (RTB_STUDIES), each bounded by RTB_STUDY_SECONDS (default 120)
#              -> stability/
#   lock       the behaviour lock's Vulkan cases on this GPU (rtb_render_lock_test: hashes printed,
#              ray counts and images compared with naive's, failing outside the tolerance)
#              -> render_lock_gpu.txt, render_lock_gpu_log.txt
#   vceiling   rtb_vulkan_ceiling_bench: the GPU ceiling and the engine per depth (RTB_VCEILING_ARGS
#              adds flags, e.g. "--benchmark_repetitions=3") -> ceiling/vulkan.txt, vulkan.json
#   gpucold    scripts/gpu_cold_start.py: rt-vulkan exec-to-image at 1 spp against rt-vulkan-probe,
#              cold and warm -> gpu_cold_start.csv, gpu_cold_start.md
#   diagnose   scripts/gpu_diagnose.sh on the two NVIDIA image differences (robust offsets at scale
#              1e4 against Embree; specialized against general pipelines on still-life), and the
#              ceiling's answers on the 1e4 scene against Embree's -> diagnose/
#   ceiling    scripts/ceiling.sh on this host's cores (Embree ceiling and thread scaling) -> ceiling/
#   sweep      the rtbench sweep (RTB_SWEEP, default bench/sweeps/gpu.json), stopped with SIGINT after
#              SWEEP_SECONDS (default 360); it resumes from results/MACHINE when run again (carry that
#              folder); RTB_SWEEP_FLAGS adds rtbench flags (e.g. "--engines vulkan,embree")
# RTB_CALL_SECONDS, when set, is the call's own limit: a study or the sweep is cut to end 45 s
# before it, so the last pack always happens inside the call.
# Every stage adds to results/MACHINE and repacks DEST/results.tgz at once, so a call cut off at its
# limit still returns what finished; each line of progress starts with "gpu_node_run [elapsed s]".
set -uo pipefail
cd "$(dirname "$0")/.."
machine=${1:?usage: gpu_node_run.sh MACHINE DEST [SWEEP_SECONDS]}
dest=${2:?usage: gpu_node_run.sh MACHINE DEST [SWEEP_SECONDS]}
budget=${3:-360}
bundle=$PWD/out/gpu-bundle
if [ ! -x "$bundle/run.sh" ] && [ -f "$bundle.tar.xz" ]; then
  tar xJf "$bundle.tar.xz" -C "$(dirname "$bundle")"
fi
[ -x "$bundle/run.sh" ] || { echo "gpu_node_run: no bundle at $bundle (scripts/gpu_bundle.sh)" >&2; exit 1; }
mkdir -p "$dest"
t0=$(date +%s)
say() { echo "gpu_node_run [$(($(date +%s) - t0)) s] $*"; }
# Seconds a step may take: its own bound, cut so the call keeps 45 s for the last pack.
bounded() {
  local want=$1
  [ -n "${RTB_CALL_SECONDS:-}" ] || { echo "$want"; return; }
  local left=$((RTB_CALL_SECONDS - ($(date +%s) - t0) - 45))
  [ "$left" -lt "$want" ] && want=$left
  [ "$want" -lt 1 ] && want=1
  echo "$want"
}
results=results/$machine
pack() {
  tar czf "$dest/results.tgz.partial" "$results" && mv "$dest/results.tgz.partial" "$dest/results.tgz"
  say "packed $results into $dest/results.tgz ($(du -sh "$dest/results.tgz" | cut -f1)): $*"
}
say "host: $(nproc) cores, $(free -g | awk '/Mem:/ {print $2}') GiB"
# libglvnd for NVIDIA's Vulkan driver, from Debian packages carried in .gl/ (see run.sh).
if [ -d .gl ] && ! ldconfig -p | grep -q 'libGLdispatch.so.0 '; then
  for f in .gl/*.deb; do dpkg -x "$f" /; done
  ldconfig
fi
stages=" ${RTB_STAGES:-probe coldstart stability sweep} "
scratch=$(mktemp -d)
mkdir -p "$results"
"$bundle/run.sh" rt-vulkan --list-devices 2>&1 | tee "$results/devices.txt"
nvidia-smi --query-gpu=name,driver_version,memory.total,clocks.sm,clocks.max.sm --format=csv 2>/dev/null |
  tee -a "$results/devices.txt"

if [[ $stages == *" figures "* ]]; then
  scripts/gpu_vulkan_figures.sh "$bundle" "$scratch/vulkan" pipeline
  tar czf "$dest/vulkan.tgz" -C "$scratch" vulkan
  say "figures done"
fi
if [[ $stages == *" probe "* ]]; then
  # The test turns validation on by itself; the node has no validation layers (it would skip).
  RTB_VALIDATION=0 timeout "$(bounded 120)" "$bundle/run.sh" rtb_shading_probe_test 2>&1 |
    tee "$results/glsl_shading_probe.txt"
  say "probe exit ${PIPESTATUS[0]}"
  pack "probe"
fi
if [[ $stages == *" lock "* ]]; then
  rm -f "$results/render_lock_gpu.txt"
  # Hashes written, not compared (they are lavapipe's); counts and images against naive's compared.
  RTB_VALIDATION=0 RTB_RENDER_LOCK_WRITE=$PWD/$results/render_lock_gpu.txt timeout "$(bounded "${RTB_LOCK_SECONDS:-150}")" \
    "$bundle/run.sh" rtb_render_lock_test --gtest_filter='RenderLock.Vulkan*' >"$results/render_lock_gpu_log.txt" 2>&1
  say "lock exit $? ($(grep -c 'pixels differ from naive' "$results/render_lock_gpu_log.txt") images outside the tolerance)"
  tail -4 "$results/render_lock_gpu_log.txt"
  pack "lock"
fi
if [[ $stages == *" vceiling "* ]]; then
  mkdir -p "$results/ceiling"
  RTB_VALIDATION=0 timeout --signal=INT "$(bounded "${RTB_VCEILING_SECONDS:-200}")" "$bundle/run.sh" rtb_vulkan_ceiling_bench \
    --benchmark_out="$results/ceiling/vulkan.json" --benchmark_out_format=json ${RTB_VCEILING_ARGS:-} 2>&1 |
    tee "$results/ceiling/vulkan.txt" | tail -45
  say "vceiling exit ${PIPESTATUS[0]}"
  python3 scripts/ceiling_readme.py "$results/ceiling"
  pack "vceiling"
fi
if [[ $stages == *" gpucold "* ]]; then
  RTB_VALIDATION=0 timeout "$(bounded "${RTB_GPUCOLD_SECONDS:-90}")" python3 scripts/gpu_cold_start.py "$results/gpu_cold_start.csv" \
    --runner "$bundle/run.sh" --runs "${RTB_GPUCOLD_RUNS:-3}" 2>&1 | tee "$results/gpu_cold_start.md" | tail -8
  say "gpucold exit ${PIPESTATUS[0]}"
  pack "gpucold"
fi
if [[ $stages == *" diagnose "* ]]; then
  d=$results/diagnose
  mkdir -p "$d"
  offsets=(--scene pen-glass:scale=10000,shift=0 --offset robust --width 120 --height 88 --spp 1 --depth 10)
  RTB_VALIDATION=0 timeout "$(bounded 60)" scripts/gpu_diagnose.sh "$bundle/run.sh" "$d" offsets-1e4 0.1 \
    "rt-vulkan --mode pipeline" "rt-embree" "${offsets[@]}" 2>&1 | tee "$d/offsets-1e4.txt"
  RTB_VALIDATION=0 timeout "$(bounded 60)" scripts/gpu_diagnose.sh "$bundle/run.sh" "$d" specialize 0 \
    "rt-vulkan --mode pipeline" "rt-vulkan --mode pipeline --no-specialize" \
    --scene still-life --width 320 --height 234 --spp 4 --depth 10 2>&1 | tee "$d/specialize.txt"
  RTB_VALIDATION=0 timeout --signal=INT "$(bounded 60)" "$bundle/run.sh" rtb_vulkan_ceiling_bench --scene pen-glass:scale=10000,shift=0 \
    --scene pen-glass --offset robust --width 120 --height 88 --spp 1 --depths 10 --benchmark_min_time=0.01 2>&1 |
    tee "$d/ceiling-offsets-1e4.txt" | tail -30
  rm -f "$d"/*.pfm
  say "diagnose done"
  pack "diagnose"
fi
if [[ $stages == *" ceiling "* ]]; then
  timeout --signal=INT "$(bounded 300)" env BENCH="$bundle/bin/rtb_ceiling_bench" NO_PERF=1 REPS="${RTB_CEILING_REPS:-3}" \
    scripts/ceiling.sh "$results/ceiling" 2>&1 | tail -40
  say "ceiling exit ${PIPESTATUS[0]}"
  pack "ceiling"
fi
if [[ $stages == *" coldstart "* ]]; then
  # Per engine the settings it can afford: Vulkan up to depth 16 and 64 spp, Embree to 4 spp, naive
  # (one thread, every triangle per ray) at its own small size.
  rm -f "$results/cold_start.csv"
  size=${RTB_COLD_SIZE:-1024x747}
  for e in ${RTB_COLD_ENGINES:-vulkan embree naive}; do
    case $e in
      vulkan) configs=${RTB_COLD_VULKAN:-0:1,5:1,10:1,16:1,10:64} ;;
      embree) configs=${RTB_COLD_EMBREE:-0:1,5:1,10:1,10:4} ;;
      *) configs=${RTB_COLD_NAIVE:-0:1,5:1} ;;
    esac
    timeout "$(bounded 200)" python3 scripts/cold_start.py "$machine" "$results/cold_start.csv" --append --runner "$bundle/run.sh" \
      --engines "$e" --size "$size" --naive-size 160x117 --configs "$configs" --timeout 60
    say "coldstart $e exit $?"
  done
  pack "coldstart"
fi
if [[ $stages == *" stability "* ]]; then
  engines=${RTB_STABILITY_ENGINES:-embree,vulkan:pipeline}
  mkdir -p "$results/stability"
  for study in ${RTB_STUDIES:-offsets depth convergence min_weight specialize geometry}; do
    timeout --signal=INT "$(bounded "${RTB_STUDY_SECONDS:-120}")" "$bundle/run.sh" rtbench-stability --out "$results/stability" \
      --engines "$engines" --only "$study" 2>&1 | tee -a "$results/stability/log.txt"
    say "stability $study exit ${PIPESTATUS[0]}"
  done
  pack "stability"
fi
if [[ $stages == *" sweep "* ]]; then
  # rtbench through run.sh, so it finds the NVIDIA Vulkan driver.
  printf '#!/bin/sh\nexec "%s/run.sh" rtbench "$@"\n' "$bundle" >"$scratch/rtbench"
  chmod +x "$scratch/rtbench"
  RTBENCH=$scratch/rtbench RTBENCH_SWEEP=${RTB_SWEEP:-bench/sweeps/gpu.json} RTB_NO_PLOT=1 \
    timeout --signal=INT "$(bounded "$budget")" scripts/reproduce.sh "$machine" --no-images ${RTB_SWEEP_FLAGS:-} 2>&1 | tee "$scratch/sweep.log"
  status=${PIPESTATUS[0]}
  cp "$scratch/sweep.log" "$results/sweep_log_$(date -u +%Y%m%dT%H%M%SZ).txt"
  say "sweep exit $status (124 or 130: stopped at the budget; run again to continue)"
  pack "sweep"
fi
ls -la "$dest"
