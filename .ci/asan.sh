#!/usr/bin/env bash
# The whole test suite under AddressSanitizer + UndefinedBehaviorSanitizer (preset asan,
# build/asan): the library, the binary the CLI tests run and the test binary are instrumented;
# Kokkos (the openmp preset's, shared) is not. A report ends the test it happens in (UBSan halts,
# ASan aborts), so a finding is a failed test with the report in its output.
#   .ci/asan.sh [ctest args...]     e.g. .ci/asan.sh -L kernels
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
cmake/setup-deps.sh openmp
mkdir -p build
cmake --preset asan > build/asan.configure.log 2>&1 || { cat build/asan.configure.log; exit 1; }
t0=$SECONDS
cmake --build --preset asan
t1=$SECONDS
ctest --preset asan -j1 "$@"
echo "asan: build $((t1 - t0)) s, suite $((SECONDS - t1)) s"
