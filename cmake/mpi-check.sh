#!/usr/bin/env bash
# The MPI build and its tests (docs/mpi.md): installs Open MPI and Debian's
# parallel HDF5, builds build/openmp-mpi (the chainsim binary only: the Catch2 suite is the
# openmp build's), and runs the mpirun tests (tests/mpi/compare.sh: -np 2 and -np 3 bitwise the
# single-process run, more ranks than members, an unstable member; resume.sh: SIGTERM + --resume
# with simulated-time and wall-clock checkpoints; write_error.sh: a failed write ends every rank
# alike). Written collectively (parallel HDF5). From a clean clone on 2 cores, with build/openmp's
# kernel objects: about 1 min for the build, 40 s of tests (1.7 min in all; 4.5 min compiling its
# own kernels).
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
cmake/setup-deps.sh --install openmp mpi
# The kernels hold no MPI: where build/openmp exists (CI's test stage made it), its two kernel
# objects are linked instead of compiled again (CHAINSIM_KERNEL_OBJECTS; CMake checks that
# compiler and Kokkos agree). Without it, the MPI build compiles its own.
kernels=()
if [ -f build/openmp/build.ninja ]; then
  cmake --build build/openmp --target chainsim_ensemble
  kernels=(-DCHAINSIM_KERNEL_OBJECTS="$PWD/build/openmp")
fi
cmake --preset openmp-mpi -DCHAINSIM_BUILD_TESTS=OFF "${kernels[@]}" > /dev/null
cmake --build build/openmp-mpi --parallel "${CHAINSIM_JOBS:-$(nproc)}" --target chainsim
ctest --test-dir build/openmp-mpi --output-on-failure
