#!/usr/bin/env bash
# A build of one kernel family (CI): configures build/families-paper with
# -DCHAINSIM_FAMILIES=paper (the openmp preset otherwise), builds the chainsim binary, and checks
# that it runs the paper's fig-2 scene bitwise as the full build does (build/openmp: the test
# stage made it; every dataset, cmake/compare-h5.py) and refuses a Toda chain before any work:
# exit 2, one line naming the family and the CMake option, no output file.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive} OMP_PROC_BIND=false OMP_NUM_THREADS=${OMP_NUM_THREADS:-2}
[ -x build/openmp/chainsim ] || { echo "families-check: build the openmp preset first (cmake/workflow.sh build)" >&2; exit 1; }
b=build/families-paper
cmake --preset openmp -B "$b" -DCHAINSIM_FAMILIES=paper -DCHAINSIM_BUILD_TESTS=OFF > "$b.log" 2>&1 ||
  { cat "$b.log"; exit 1; }
rm -f "$b.log"
cmake --build "$b" --target chainsim

out=$b/out
rm -rf "$out" && mkdir -p "$out"
for build in build/openmp "$b"; do
  "$build/chainsim" run runs/paper-fig2.toml -q -o "$out/$(basename "$build").h5" --overwrite
done
/usr/bin/python3 cmake/compare-h5.py "$out/openmp.h5" "$out/families-paper.h5"

status=0
"$b/chainsim" run runs/models/toda.toml -q -o "$out/toda.h5" 2> "$out/toda.err" || status=$?
cat "$out/toda.err"
if [ "$status" -ne 2 ] || [ "$(wc -l < "$out/toda.err")" -ne 1 ] || ! grep -q "'toda'.*CHAINSIM_FAMILIES" "$out/toda.err" ||
   [ -e "$out/toda.h5" ] || compgen -G "$out/toda.h5*" > /dev/null; then
  echo "families-check: FAILED: a Toda scene in a paper-only build must be refused (exit 2, one line), got exit $status" >&2
  exit 1
fi
echo "families-check: OK: the paper family alone runs fig-2 bitwise; a Toda scene is refused (exit 2)"
