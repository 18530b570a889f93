#!/usr/bin/env bash
# clang-tidy with .clang-tidy's checks over the project's translation units, from the
# compile_commands.json of build/openmp (configure it first: cmake/workflow.sh build).
#   .ci/tidy-check.sh            the .cpp files changed since the merge base with main (or the
#                                previous commit on main), and those that include a changed header
#                                (.ci/tidy-units.py: the dependency log, or a unity unit's file's -MM)
#   TIDY_LIST_ONLY=1 .ci/tidy-check.sh   print the units it would check, and stop
#   .ci/tidy-check.sh all        every file of src/ and tests/ that the build compiles
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
command -v run-clang-tidy >/dev/null || {
  echo "tidy-check: installing clang-tidy"
  apt-get install -y -qq clang-tidy >/dev/null
}
db=build/openmp
[ -f "$db/compile_commands.json" ] || { echo "tidy-check: no $db/compile_commands.json (run cmake/workflow.sh build)" >&2; exit 1; }
changed=()
if [ "${1:-}" != all ]; then
  base=$(git merge-base HEAD main 2>/dev/null || true)
  if [ -z "$base" ] || [ "$base" = "$(git rev-parse HEAD)" ]; then base=$(git rev-parse -q --verify HEAD~1 || true); fi
  if [ -n "$base" ]; then
    mapfile -t changed < <(git diff --name-only "$base" -- src kernels tests | grep -E '\.(cpp|hpp)$' || true)
    [ "${#changed[@]}" -gt 0 ] || { echo "tidy-check: OK, no translation unit changed"; exit 0; }
  fi
fi
# The files to check, and build/tidy's database: build/openmp's, with each unity unit's files
# (CHAINSIM_UNITY_HOST) in it by name. A changed header checks only the files that include it.
mapfile -t units < <(/usr/bin/python3 .ci/tidy-units.py "$db" build/tidy "${changed[@]}")
if [ "${#units[@]}" -eq 0 ]; then
  echo "tidy-check: OK, no translation unit changed"
  exit 0
fi
echo "tidy-check: ${#units[@]} translation unit(s)"
# GCC's vectorisation pragmas (#pragma GCC ivdep) are unknown to clang: not a finding.
[ -z "${TIDY_LIST_ONLY:-}" ] || { printf "%s\n" "${units[@]}"; exit 0; }
run-clang-tidy -quiet -p build/tidy -j "$(nproc)" -extra-arg=-Wno-unknown-pragmas "${units[@]}" > build/tidy-check.log 2>&1 || true
if grep -E 'error:|warning:' build/tidy-check.log; then
  echo "tidy-check: FAILED (log: build/tidy-check.log)" >&2
  exit 1
fi
echo "tidy-check: OK (log: build/tidy-check.log)"
