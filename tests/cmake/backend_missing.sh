#!/usr/bin/env bash
# ctest: each preset whose backend the given Kokkos lacks stops configuring with one line that
# names the option it needs (cmake/kokkos.cmake). Run against the build's own Kokkos (OpenMP +
# Serial): the threads and cuda presets must fail so, and the serial preset must get past it.
#   backend_missing.sh SOURCE_DIR KOKKOS_DIR SCRATCH
set -uo pipefail
src=$1 kokkos_root=$(cd "$2/../../.." && pwd) scratch=$3
rm -rf "$scratch" && mkdir -p "$scratch"
fail=0
configure() {  # preset -> output in $scratch/$1.log, status returned
  # A g++ build whatever the preset's compiler: the check comes before anything is compiled.
  cmake --preset "$1" -S "$src" -B "$scratch/$1" -DKokkos_ROOT="$kokkos_root" -DCMAKE_CXX_COMPILER=g++ -DCMAKE_CXX_COMPILER_LAUNCHER= \
        -DCMAKE_CXX_FLAGS= -DCHAINSIM_BUILD_TESTS=OFF > "$scratch/$1.log" 2>&1
}
for case in threads:Kokkos_ENABLE_THREADS cuda:Kokkos_ENABLE_CUDA; do
  preset=${case%%:*} option=${case#*:}
  if configure "$preset"; then
    echo "FAIL: preset $preset configured against a Kokkos without $option"; fail=1; continue
  fi
  # Kokkos 3 spells the threads option Kokkos_ENABLE_PTHREAD.
  line=$(grep -E "^ +chainsim: CHAINSIM_BACKEND=$preset needs a Kokkos with (${option}|Kokkos_ENABLE_PTHREAD), but Kokkos " "$scratch/$preset.log")
  if [ "$(printf '%s\n' "$line" | grep -c .)" -ne 1 ] || ! grep -q "cmake/setup-deps.sh" <<< "$line"; then
    echo "FAIL: preset $preset: no one-line reason naming $option:"; cat "$scratch/$preset.log"; fail=1; continue
  fi
  echo "ok: $preset: $line"
done
if ! configure serial; then echo "FAIL: the serial preset does not configure:"; cat "$scratch/serial.log"; fail=1; else echo "ok: serial configures"; fi
exit $fail
