#!/usr/bin/env bash
# The test suite under AddressSanitizer + UndefinedBehaviorSanitizer. A report ends the test it
# happens in (UBSan halts, ASan aborts), so a finding is a failed test with the report in its
# output. Kokkos (the openmp preset's, shared) is not instrumented.
#   .ci/asan.sh [ctest args...]          preset asan (build/asan): everything instrumented, the
#                                        kernels at -O1 too (the whole suite: about an hour here)
#   .ci/asan.sh --host [ctest args...]   preset asan-host (build/asan-host): the host code
#                                        instrumented, linked with build/openmp's kernel
#                                        objects (built first; nothing to compile there, the
#                                        kernels run at full speed); CI's stage: the unit and io
#                                        folders (the cli cases, which run the bench's binary too,
#                                        run under the full preset only)
# e.g. .ci/asan.sh -L kernels, .ci/asan.sh --host -L 'unit|io'
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
preset=asan
targets=()
if [ "${1:-}" = --host ]; then
  preset=asan-host
  targets=(--target chainsim chainsim_tests)  # what the host-code labels run (not the bench)
  shift
  [ -f build/openmp/build.ninja ] || { echo "asan: --host links build/openmp's kernels: build the openmp preset first (cmake/workflow.sh build)" >&2; exit 1; }
  cmake --build build/openmp --target chainsim_ensemble
fi
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
cmake/setup-deps.sh openmp
mkdir -p build
cmake --preset "$preset" > "build/$preset.configure.log" 2>&1 || { cat "build/$preset.configure.log"; exit 1; }
t0=$SECONDS
cmake --build --preset "$preset" "${targets[@]}"
t1=$SECONDS
ctest --preset "$preset" -j "${CHAINSIM_TEST_JOBS:-$(nproc)}" "$@"  # (as cmake/workflow.sh test)
echo "asan ($preset): build $((t1 - t0)) s, suite $((SECONDS - t1)) s"
