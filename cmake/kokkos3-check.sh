#!/usr/bin/env bash
# The oldest supported Kokkos (CI): the Catch2 suite's kernels label on Kokkos 3.4.01 (the
# openmp-kokkos3 preset, build/openmp-kokkos3, which compiles only tests/kernels, on OpenMP
# against its host evaluation; no Serial kernels there, the same host code, compared with
# OpenMP in the test stage on 4.6.01), then every reference scene (runs/paper-fig2,
# runs/horizontal-soliton, runs/models/*) run by it and by the default build (build/openmp,
# Kokkos 4.6.01: cmake/workflow.sh test made it), compared dataset by dataset, bitwise
# (cmake/compare-h5.py). Bitwise outputs on both Kokkos versions stand for the physics label,
# which the test stage runs on 4.6.01: it took 3 minutes more here, and 20 more units to compile.
# The kernel families compiled: the cover (every law, bond and variant once: an API that Kokkos
# 3.4 lacks fails in one of them) and those the reference scenes' members take, as
# build/openmp's `chainsim info` names them (14 of 26 families: the cover holds all but three),
# in double only (-DCHAINSIM_PRECISIONS=double: every reference scene is double, and the kernel
# tests leave out their float members there). Float's kernels are the same templates, compiled on
# 4.6.01 in the test stage; the float force laws, bonds and steps still run here in kernels of
# their own (tests/kernels/test_device_math.cpp).
# Kokkos 3.4.01 comes from Debian's trilinos source (cmake/setup-deps.sh --kokkos 3.4.01), or the
# prefix an earlier set-up left.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive} OMP_PROC_BIND=false
[ -x build/openmp/chainsim ] || { echo "kokkos3-check: build the openmp preset first (cmake/workflow.sh build)" >&2; exit 1; }
out=build/kokkos3-scenes
rm -rf "$out" && mkdir -p "$out"
scenes=(runs/paper-fig2.toml runs/horizontal-soliton.toml runs/models/*.toml)
for scene in "${scenes[@]}"; do
  OMP_NUM_THREADS=2 build/openmp/chainsim run "$scene" -q -o "$out/$(basename "$scene" .toml).openmp.h5" --overwrite
done
# The families of info's member table (its "kernel family" column), each once.
families=$(for f in "$out"/*.openmp.h5; do
             build/openmp/chainsim info "$f" |
               awk 'c { print substr($0, c) } !c && i = index($0, "kernel family") { c = i }' | awk 'NF { print $1 }'
           done | sort -u | paste -sd, -)
[ -n "$families" ] || { echo "kokkos3-check: no kernel family in build/openmp's info of the reference scenes" >&2; exit 1; }
echo "kokkos3-check: families: cover + the reference scenes' ($families)"

cmake/setup-deps.sh --install --kokkos 3.4.01 openmp
cmake --preset openmp-kokkos3 -DCHAINSIM_FAMILIES="cover,$families" -DCHAINSIM_PRECISIONS=double > build.kokkos3.log 2>&1 ||
  { cat build.kokkos3.log; exit 1; }
grep -E '^--   Kokkos ' build.kokkos3.log
rm -f build.kokkos3.log
cmake --build --preset openmp-kokkos3 --target chainsim chainsim_tests  # (the bench: the test stage's)
OMP_NUM_THREADS=${OMP_NUM_THREADS:-2} ctest --preset openmp-kokkos3 -j1 -L kernels "$@"

for scene in "${scenes[@]}"; do
  name=$(basename "$scene" .toml)
  OMP_NUM_THREADS=2 build/openmp-kokkos3/chainsim run "$scene" -q -o "$out/$name.openmp-kokkos3.h5" --overwrite
  /usr/bin/python3 cmake/compare-h5.py "$out/$name.openmp.h5" "$out/$name.openmp-kokkos3.h5" > "$out/$name.log" ||
    { cat "$out/$name.log"; echo "kokkos3-check: FAILED: $scene differs between Kokkos 4.6.01 and 3.4.01" >&2; exit 1; }
  echo "kokkos3-check: $scene: $(wc -l < "$out/$name.log") datasets bitwise on Kokkos 4.6.01 and 3.4.01"
done
