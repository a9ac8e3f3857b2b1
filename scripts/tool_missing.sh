#!/usr/bin/env bash
# A test's tool is not installed: prints why and exits 77 (CTest: skipped) on a developer's
# machine, 1 (failed) where CI=true, since CI installs every tool (scripts/setup.sh) and a skip
# there would pass a test that never ran.
# usage: scripts/tool_missing.sh "spirv-opt not found (scripts/setup.sh installs spirv-tools)"
if [ "${CI:-}" = true ]; then
  echo "FAIL (CI=true): ${1:-a tool this test needs is missing}" >&2
  exit 1
fi
echo "SKIP: ${1:-a tool this test needs is missing}"
exit 77
