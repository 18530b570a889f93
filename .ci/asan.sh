#!/usr/bin/env bash
# The test suite under AddressSanitizer + UndefinedBehaviorSanitizer. A report ends the test it
# happens in (UBSan halts, ASan aborts), so a finding is a failed test with the report in its
# output. Kokkos (the openmp preset's, shared) is not instrumented.
#   .ci/asan.sh [ctest args...]          preset asan (build/asan): everything instrumented, the
#                                        kernels at -O1 too (the whole suite: about an hour here)
#   .ci/asan.sh --host [ctest args...]   preset asan-host (build/asan-host): the two kernel units
#                                        uninstrumented, so they build and run at -O1 speed; CI's
#                                        stage, with the host-code labels (unit, io, cli)
# e.g. .ci/asan.sh -L kernels, .ci/asan.sh --host -L 'unit|io|cli'
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
preset=asan
if [ "${1:-}" = --host ]; then
  preset=asan-host
  shift
fi
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
cmake/setup-deps.sh openmp
mkdir -p build
cmake --preset "$preset" > "build/$preset.configure.log" 2>&1 || { cat "build/$preset.configure.log"; exit 1; }
t0=$SECONDS
cmake --build --preset "$preset"
t1=$SECONDS
ctest --preset "$preset" -j1 "$@"
echo "asan ($preset): build $((t1 - t0)) s, suite $((SECONDS - t1)) s"
