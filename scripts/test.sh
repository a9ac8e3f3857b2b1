#!/usr/bin/env bash
# Installs what is missing, builds everything, runs every test (CTest, output on failure).
# Usage: scripts/test.sh [--no-setup] [--sanitize] [--fuzz SECONDS]
#   --sanitize      also build the CPU engines, loaders and harness with AddressSanitizer and
#                   UndefinedBehaviorSanitizer (preset asan-ubsan) and run their tests (all but
#                   five large render comparisons, which the release build runs: CMakePresets.json)
#   --fuzz SECONDS  also run each libFuzzer target for SECONDS (scripts/fuzz.sh)
# Environment: BUILD_DIR (default build), JOBS (default 2).
set -euo pipefail
cd "$(dirname "$0")/.."
setup=1 sanitize=0 fuzz=0
while [ $# -gt 0 ]; do
  case $1 in
    --no-setup) setup=0 ;;
    --sanitize) sanitize=1 ;;
    --fuzz) fuzz=${2:?--fuzz needs SECONDS}; shift ;;
    *) echo "test.sh: unknown option $1" >&2; exit 2 ;;
  esac
  shift
done
[ $setup = 0 ] || bash scripts/setup.sh
build=${BUILD_DIR:-build}
jobs=${JOBS:-2}
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build "$build" -j "$jobs"
# Vulkan tests run on lavapipe with the Khronos validation layer; any message fails them.
export RTB_VALIDATION=${RTB_VALIDATION:-1}
ctest --test-dir "$build" --output-on-failure -j "$jobs" --timeout 900
if [ $sanitize = 1 ]; then
  echo "== sanitizers: AddressSanitizer + UndefinedBehaviorSanitizer (preset asan-ubsan)"
  cmake --preset asan-ubsan >/dev/null
  cmake --build --preset asan-ubsan
  ctest --preset asan-ubsan
fi
if [ "$fuzz" != 0 ]; then
  bash scripts/fuzz.sh all "$fuzz"
fi
