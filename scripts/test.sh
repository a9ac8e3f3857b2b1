#!/usr/bin/env bash
# Installs what is missing, builds everything, runs every test (CTest, output on failure).
# Usage: scripts/test.sh [--no-setup]   Environment: BUILD_DIR (default build), JOBS (default 2).
set -euo pipefail
cd "$(dirname "$0")/.."
[ "${1:-}" = "--no-setup" ] || bash scripts/setup.sh
build=${BUILD_DIR:-build}
jobs=${JOBS:-2}
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release
cmake --build "$build" -j "$jobs"
# Vulkan tests run on lavapipe with the Khronos validation layer; any message fails them.
export RTB_VALIDATION=${RTB_VALIDATION:-1}
ctest --test-dir "$build" --output-on-failure -j "$jobs" --timeout 900
