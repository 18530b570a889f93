#!/usr/bin/env bash
# The lines a change touches follow .clang-format; untouched lines are never checked (several
# people edit the tree at once, and a whole-file reformat would bury their changes).
#   .ci/format-check.sh [BASE]   BASE default: the merge base with main, or the previous commit
#                                when HEAD is main itself (CI's clean clone)
# Fix what it reports with the command it prints (clang-format-diff -i on the same diff).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
command -v clang-format-diff >/dev/null || {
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
# clang-format-diff formats only the lines of the diff; -M keeps a moved file's lines its own
# (a rename is no change of its lines: git clang-format would count every line of it).
out=$(git diff -M -U0 --no-color "$base" -- src kernels tests |
      clang-format-diff -p1 -regex '.*\.(cpp|hpp|h|cc)' || true)
if [ -z "$out" ]; then
  echo "format-check: OK, the lines changed since $(git rev-parse --short "$base") follow .clang-format"
else
  printf '%s\n' "$out"
  echo "format-check: FAILED: format them with: git diff -M -U0 $(git rev-parse --short "$base") | clang-format-diff -p1 -i" >&2
  exit 1
fi
