#!/usr/bin/env bash
# The README's commands. Each sets up everything it needs (Debian packages, Kokkos), builds,
# then does its job:
#   cmake/workflow.sh main     the paper's figure-2 ensemble: HDF5 file, analysis, figures in out/
#   cmake/workflow.sh test     the whole test suite (what CI runs): ctest, then pytest (tests/python)
#   cmake/workflow.sh build [preset]
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

job=${1:-main}
# Shared 2-core machines: OpenMP threads that spin while waiting lose their time slices to other
# jobs (up to 5x slower measured); passive waiting costs nothing measurable when the machine is idle.
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
preset=${2:-openmp}

# build [TARGET...]: every target of the preset, or only those named.
build() {
  case "$preset" in
    openmp|serial) cmake/setup-deps.sh --install openmp ;;
    openmp-kokkos3) cmake/setup-deps.sh --install --kokkos 3.4.01 openmp ;;
    openmp-mpi) cmake/setup-deps.sh --install openmp mpi ;;
    *) cmake/setup-deps.sh --install "$preset" ;;
  esac
  cmake --preset "$preset" > build.configure.log 2>&1 || { cat build.configure.log; exit 1; }
  # The configure summary's Kokkos line: which version, and where it came from.
  sed -n 's/^--   \(Kokkos .*\)/workflow: \1/p' build.configure.log
  rm -f build.configure.log
  cmake --build --preset "$preset" ${1:+--target "$@"}
}

case "$job" in
  build) build ;;
  test)
    build
    # Two cases at a time on 2 cores: many wait on a process or a file, and the docs' commands
    # (a minute) run beside the rest; the cli cases, which time a process, run alone (PROCESSORS).
    OMP_NUM_THREADS=${OMP_NUM_THREADS:-2} ctest --preset "$preset" -j "${CHAINSIM_TEST_JOBS:-$(nproc)}"
    # The Python package (python/chainsim) with this build's binary, then the docs' example.
    # pytest exits 5 when it collects no test: a failure here, as any other non-zero status.
    export CHAINSIM_BINARY="$PWD/build/$preset/chainsim" PYTHONPATH="$PWD/python" PYTHONDONTWRITEBYTECODE=1
    OMP_NUM_THREADS=${OMP_NUM_THREADS:-2} /usr/bin/python3 -m pytest -q -p no:cacheprovider tests/python
    /usr/bin/python3 docs/python-example.py "build/$preset/python-example" > /dev/null
    ;;
  main)
    build chainsim  # the user binary alone: the tests' and the bench's units are half the build
    mkdir -p out
    "build/$preset/chainsim" run runs/paper-fig2.toml -o out/fig2.h5 --overwrite
    "build/$preset/chainsim" analyze out/fig2.h5 --plot out
    echo "figures and data in out/"
    ;;
  *) echo "usage: cmake/workflow.sh main|test|build [preset]" >&2; exit 2 ;;
esac
