#!/usr/bin/env bash
# A test whose tool is missing skips on a developer's machine and fails under CI=true: the helper
# itself, and scripts/format.sh (Style.ClangFormat) run with a PATH that has git but no clang-format.
set -uo pipefail
here=$(cd "$(dirname "$0")" && pwd)
fail=0
expect() {  # expect CODE WHAT COMMAND...
  local want=$1 what=$2
  shift 2
  "$@" >/dev/null 2>&1
  local got=$?
  [ "$got" = "$want" ] || { echo "FAIL: $what: exit $got, expected $want"; fail=1; }
}
expect 77 "tool_missing.sh without CI" env -u CI bash "$here/tool_missing.sh" x
expect 1 "tool_missing.sh under CI=true" env CI=true bash "$here/tool_missing.sh" x
bin=$(mktemp -d "${TMPDIR:-/tmp}/rtb-tool-missing.XXXXXX")
trap 'rm -rf "$bin"' EXIT
for t in git bash dirname; do ln -s "$(command -v $t)" "$bin/$t"; done
expect 77 "format.sh without clang-format" env -u CI PATH="$bin" bash "$here/format.sh" --check
expect 1 "format.sh without clang-format under CI=true" env CI=true PATH="$bin" bash "$here/format.sh" --check
[ $fail = 0 ] && echo "tool_missing_test: skips outside CI, fails under CI=true"
exit $fail
