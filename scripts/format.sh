#!/usr/bin/env bash
# Applies .clang-format to every tracked C++ source, or with --check lists the files it would
# change and exits 1. GLSL (gpu_tracer/shaders/, common/shading/) is left alone: clang-format does not
# parse it. usage: scripts/format.sh [--check]
set -euo pipefail
cd "$(dirname "$0")/.."
git rev-parse --is-inside-work-tree >/dev/null 2>&1 || { echo "format: not a git checkout (it formats the tracked files)" >&2; exit 77; }
command -v clang-format >/dev/null || exec bash scripts/tool_missing.sh "format: clang-format is not installed (scripts/setup.sh)"
mapfile -t files < <(git ls-files '*.cpp' '*.h' | grep -vE '^(gpu_tracer/shaders|common/shading)/|\.glsl\.h$')
if [ "${1:-}" = --check ]; then
  bad=()
  for f in "${files[@]}"; do
    clang-format --dry-run -Werror "$f" >/dev/null 2>&1 || bad+=("$f")
  done
  [ ${#bad[@]} -eq 0 ] && { echo "format: ${#files[@]} files clean"; exit 0; }
  printf 'format: not formatted (run scripts/format.sh): %s\n' "${bad[@]}" >&2
  exit 1
fi
clang-format -i "${files[@]}"
echo "format: formatted ${#files[@]} files"
