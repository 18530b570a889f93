#!/usr/bin/env bash
# The lines a change touches follow .clang-format; untouched lines are never checked (several
# people edit the tree at once, and a whole-file reformat would bury their changes).
#   .ci/format-check.sh [BASE]   BASE default: the merge base with main, or the previous commit
#                                when HEAD is main itself (CI's clean clone)
# Fix what it reports with: git clang-format BASE
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
command -v git-clang-format >/dev/null || {
  echo "format-check: installing clang-format"
  apt-get install -y -qq clang-format >/dev/null
}
base=${1:-}
if [ -z "$base" ]; then
  base=$(git merge-base HEAD main 2>/dev/null || true)
  if [ -z "$base" ] || [ "$base" = "$(git rev-parse HEAD)" ]; then base=$(git rev-parse -q --verify HEAD~1 || true); fi
fi
if [ -z "$base" ]; then
  echo "format-check: skipped: no commit to compare with (a clone of one commit)"
  exit 0
fi
# --diff prints what clang-format would change in the touched lines (working tree against BASE).
out=$(git clang-format --diff --extensions cpp,hpp,h,cc "$base" -- src kernels tests || true)
case "$out" in
  "" | "no modified files to format" | "clang-format did not modify any files")
    echo "format-check: OK, the lines changed since $(git rev-parse --short "$base") follow .clang-format" ;;
  *)
    printf '%s\n' "$out"
    echo "format-check: FAILED: format them with: git clang-format $(git rev-parse --short "$base")" >&2
    exit 1 ;;
esac
