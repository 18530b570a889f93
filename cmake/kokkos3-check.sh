#!/usr/bin/env bash
# The oldest supported Kokkos (CI): the Catch2 suite's kernels and physics labels on Kokkos 3.4.01
# (the openmp-kokkos3 preset, build/openmp-kokkos3, which compiles only those two test folders;
# the others test host code, which the test stage runs, and would cost CI minutes for nothing
# here), then the paper's fig-2 scene run
# by it and by the default build (build/openmp, Kokkos 4.6.01: cmake/workflow.sh test made it),
# /peaks/value and /energy/drift compared bitwise (cmake/compare-h5.py). Kokkos 3.4.01 comes from Debian's trilinos source
# (cmake/setup-deps.sh --kokkos 3.4.01), or the prefix an earlier set-up left.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive} OMP_PROC_BIND=false
[ -x build/openmp/chainsim ] || { echo "kokkos3-check: build the openmp preset first (cmake/workflow.sh build)" >&2; exit 1; }
cmake/setup-deps.sh --install --kokkos 3.4.01 openmp
cmake --preset openmp-kokkos3 > build.kokkos3.log 2>&1 || { cat build.kokkos3.log; exit 1; }
grep -E '^--   Kokkos ' build.kokkos3.log
rm -f build.kokkos3.log
cmake --build --preset openmp-kokkos3 --target chainsim chainsim_tests  # (the bench: the test stage's)
OMP_NUM_THREADS=${OMP_NUM_THREADS:-2} ctest --preset openmp-kokkos3 -j1 -L 'kernels|physics' "$@"

out=build/kokkos3-fig2
mkdir -p "$out"
for b in openmp openmp-kokkos3; do
  OMP_NUM_THREADS=2 "build/$b/chainsim" run runs/paper-fig2.toml -q -o "$out/$b.h5" --overwrite
  echo "kokkos3-check: build/$b: Kokkos $(h5dump -a /kokkos_version "$out/$b.h5" 2>/dev/null | sed -n 's/.*(0): "\(.*\)".*/\1/p')"
done
/usr/bin/python3 cmake/compare-h5.py "$out/openmp.h5" "$out/openmp-kokkos3.h5" /peaks/value /energy/drift
