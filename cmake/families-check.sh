#!/usr/bin/env bash
# A build of one kernel family in one precision (CI): configures build/families-paper with
# -DCHAINSIM_FAMILIES=paper -DCHAINSIM_PRECISIONS=double (the openmp preset otherwise), builds the
# chainsim binary, and checks that it runs the paper's fig-2 scene bitwise as the full build does
# (build/openmp: the test stage made it; every dataset, cmake/compare-h5.py) and refuses a Toda
# chain and a float member before any work: exit 2, one line naming the family or precision and
# the CMake option, no output file.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive} OMP_PROC_BIND=false OMP_NUM_THREADS=${OMP_NUM_THREADS:-2}
[ -x build/openmp/chainsim ] || { echo "families-check: build the openmp preset first (cmake/workflow.sh build)" >&2; exit 1; }
b=build/families-paper
cmake --preset openmp -B "$b" -DCHAINSIM_FAMILIES=paper -DCHAINSIM_PRECISIONS=double -DCHAINSIM_BUILD_TESTS=OFF > "$b.log" 2>&1 ||
  { cat "$b.log"; exit 1; }
rm -f "$b.log"
cmake --build "$b" --target chainsim

out=$b/out
rm -rf "$out" && mkdir -p "$out"
for build in build/openmp "$b"; do
  "$build/chainsim" run runs/paper-fig2.toml -q -o "$out/$(basename "$build").h5" --overwrite
done
/usr/bin/python3 cmake/compare-h5.py "$out/openmp.h5" "$out/families-paper.h5"

# refused NAME PATTERN ARGS...: `chainsim run ARGS` must stop before any work: exit 2, one line
# matching PATTERN, no output file.
refused() {
  local name=$1 pattern=$2 status=0
  shift 2
  "$b/chainsim" run "$@" -q -o "$out/$name.h5" 2> "$out/$name.err" || status=$?
  cat "$out/$name.err"
  if [ "$status" -ne 2 ] || [ "$(wc -l < "$out/$name.err")" -ne 1 ] || ! grep -q "$pattern" "$out/$name.err" ||
     [ -e "$out/$name.h5" ] || compgen -G "$out/$name.h5*" > /dev/null; then
    echo "families-check: FAILED: $name in a paper-only double build must be refused (exit 2, one line), got exit $status" >&2
    exit 1
  fi
}
refused toda "'toda'.*CHAINSIM_FAMILIES" runs/models/toda.toml
refused float 'integrator.precision = "float".*CHAINSIM_PRECISIONS' runs/paper-fig2.toml --set integrator.precision=float
echo "families-check: OK: the paper family in double alone runs fig-2 bitwise; a Toda scene and a float one are refused (exit 2)"
