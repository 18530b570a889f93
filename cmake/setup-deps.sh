#!/usr/bin/env bash
# Installs chainsim's Debian packages and builds Kokkos 3.4.01 (Debian's trilinos source) into a
# cached prefix. Idempotent: a second run with everything in place takes a second or two.
#
#   cmake/setup-deps.sh [openmp|threads|cuda|cuda-source|mpi]...     (default: openmp)
#
# mpi builds nothing: it adds Open MPI and Debian's parallel HDF5 (for the openmp-mpi preset).
# cuda-source builds nothing either: it only prepares the patched CUDA sources
# ($CHAINSIM_DEPS/src/kokkos-3.4.01-cuda), all that the compile-only check needs
# (cmake/cuda-compile-check.sh: the cuda-compile preset configures them as a subproject).
#
# Prefixes: $CHAINSIM_DEPS/kokkos-<backend>, CHAINSIM_DEPS defaults to ~/.cache/chainsim.
set -euo pipefail
shopt -s inherit_errexit

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
deps=${CHAINSIM_DEPS:-${XDG_CACHE_HOME:-$HOME/.cache}/chainsim}
backends=("$@")
[ ${#backends[@]} -gt 0 ] || backends=(openmp)
mkdir -p "$deps"

sudo_if_needed() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }

packages=(build-essential cmake ninja-build pkg-config dpkg-dev
          libhdf5-dev hdf5-tools catch2 libtomlplusplus-dev libcli11-dev libfmt-dev
          python3-h5py python3-matplotlib python3-numpy)
kokkos_backends=()
for b in "${backends[@]}"; do
  if [ "$b" = mpi ]; then packages+=(openmpi-bin libopenmpi-dev libhdf5-openmpi-dev); else kokkos_backends+=("$b"); fi
done
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup-deps: installing ${missing[*]}"
  sudo_if_needed apt-get update -qq
  sudo_if_needed env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The Kokkos sources: Debian's trilinos source package, fetched through a private apt
# configuration (a deb-src entry of our own) so the system's sources stay untouched.
kokkos_source() {
  local src="$deps/src/kokkos-3.4.01"
  if [ ! -f "$src/CMakeLists.txt" ]; then
    local dl="$deps/download"
    mkdir -p "$dl" "$deps/apt/sources.list.d" "$deps/apt/lists/partial"
    if ! ls "$dl"/trilinos_*.orig.tar.* >/dev/null 2>&1; then
      # The archive apt already uses for this release, asked of apt itself.
      local suite uri
      suite=$(. /etc/os-release && echo "${VERSION_CODENAME:-bookworm}")
      uri=$(apt-get indextargets --format '$(REPO_URI) $(RELEASE) $(IDENTIFIER)' \
            | awk -v s="$suite" '$2 == s && $3 == "Packages" {print $1; exit}')
      [ -n "$uri" ] || { echo "setup-deps: no apt archive for '$suite' found" >&2; exit 1; }
      local key=/usr/share/keyrings/debian-archive-keyring.gpg signed=""
      [ -f "$key" ] && signed="[signed-by=$key] "
      echo "deb-src $signed$uri $suite main" > "$deps/apt/sources.list.d/chainsim-src.list"
      local opts=(-o Dir::Etc::SourceParts="$deps/apt/sources.list.d" -o Dir::Etc::SourceList=/dev/null
                  -o Dir::State::Lists="$deps/apt/lists" -o APT::Sandbox::User=root)
      sudo_if_needed apt-get "${opts[@]}" update -qq >&2
      (cd "$dl" && sudo_if_needed apt-get "${opts[@]}" source --download-only trilinos >&2)
    fi
    local tarball
    tarball=$(ls "$dl"/trilinos_*.orig.tar.* | head -n1)
    mkdir -p "$deps/src/extract"
    tar -xf "$tarball" -C "$deps/src/extract" --wildcards '*/packages/kokkos/*'
    rm -rf "$src"
    mv "$deps"/src/extract/*/packages/kokkos "$src"
    rm -rf "$deps/src/extract"
  fi
  echo "$src"
}

# CUDA: Kokkos 3.4 predates CUDA 13 and Hopper; the series in cmake/patches/ (each file says
# why) is applied to a copy of the sources, kokkos-3.4.01-cuda, so the host backends build from
# the pristine ones. A change to the series (its checksum, kept in the copy and the prefix)
# redoes the copy and the CUDA build.
cuda_patch_stamp() { cat "$here"/patches/kokkos-3.4.01-*.patch | sha256sum | cut -c1-16; }

kokkos_cuda_source() {
  local pristine=$1 src="$deps/src/kokkos-3.4.01-cuda" stamp
  stamp=$(cuda_patch_stamp)
  if [ "$(cat "$src/.chainsim-patches" 2>/dev/null)" != "$stamp" ]; then
    rm -rf "$src" "$src.tmp"
    cp -a "$pristine" "$src.tmp"
    for p in "$here"/patches/kokkos-3.4.01-*.patch; do
      echo "setup-deps: applying $(basename "$p")" >&2
      patch -d "$src.tmp" -p1 --forward --batch --quiet < "$p" >&2 ||
        { echo "setup-deps: $(basename "$p") does not apply" >&2; exit 1; }
    done
    echo "$stamp" > "$src.tmp/.chainsim-patches"
    mv "$src.tmp" "$src"
  fi
  echo "$src"
}

build_kokkos() {
  local backend=$1 prefix="$deps/kokkos-$1"
  if [ "$backend" = cuda ] && [ -d "$prefix" ] &&
     [ "$(cat "$prefix/.chainsim-patches" 2>/dev/null)" != "$(cuda_patch_stamp)" ]; then
    echo "setup-deps: Kokkos (cuda) in $prefix predates the patch series: rebuilding"
    rm -rf "$prefix"
  fi
  if [ -f "$prefix/lib/cmake/Kokkos/KokkosConfig.cmake" ] || [ -f "$prefix/lib64/cmake/Kokkos/KokkosConfig.cmake" ]; then
    echo "setup-deps: Kokkos ($backend) already in $prefix"
    return
  fi
  local src flags=(-DKokkos_ENABLE_SERIAL=ON -DCMAKE_CXX_STANDARD=17 -DCMAKE_BUILD_TYPE=Release
                   -DCMAKE_POSITION_INDEPENDENT_CODE=ON)
  src=$(kokkos_source) || exit 1
  case "$backend" in
    openmp)  flags+=(-DKokkos_ENABLE_OPENMP=ON) ;;
    threads) flags+=(-DKokkos_ENABLE_PTHREAD=ON) ;;
    cuda)
      # nvcc from PATH, else the toolkit's usual place; the patched wrapper's default arch is
      # sm_90 (patch 01), and Kokkos_ARCH_HOPPER90 (patch 02) passes -arch=sm_90 to all builds.
      local nvcc
      nvcc=$(command -v nvcc || true)
      [ -n "$nvcc" ] || [ ! -x /usr/local/cuda/bin/nvcc ] || nvcc=/usr/local/cuda/bin/nvcc
      [ -n "$nvcc" ] || { echo "setup-deps: cuda needs the CUDA toolkit's nvcc (not on PATH, not in /usr/local/cuda/bin)" >&2; exit 1; }
      export PATH="$(dirname "$nvcc"):$PATH" NVCC_WRAPPER_DEFAULT_ARCH=sm_90
      src=$(kokkos_cuda_source "$src") || exit 1
      flags+=(-DKokkos_ENABLE_CUDA=ON -DKokkos_ENABLE_CUDA_LAMBDA=ON -DKokkos_ARCH_HOPPER90=ON
              -DCMAKE_CXX_COMPILER="$src/bin/nvcc_wrapper") ;;
    *) echo "setup-deps: unknown backend '$backend' (openmp, threads, cuda, cuda-source, or mpi for the MPI packages)" >&2; exit 2 ;;
  esac
  local build="$deps/build/kokkos-$backend"
  rm -rf "$build"
  echo "setup-deps: building Kokkos 3.4.01 ($backend) into $prefix"
  cmake -S "$src" -B "$build" -G Ninja -DCMAKE_INSTALL_PREFIX="$prefix" "${flags[@]}" > "$deps/kokkos-$backend.configure.log"
  cmake --build "$build" --parallel "$(nproc)" > "$deps/kokkos-$backend.build.log"
  cmake --install "$build" > /dev/null
  [ "$backend" != cuda ] || cuda_patch_stamp > "$prefix/.chainsim-patches"
  rm -rf "$build"
}

for b in ${kokkos_backends[@]+"${kokkos_backends[@]}"}; do
  if [ "$b" = cuda-source ]; then
    src=$(kokkos_source) || exit 1
    src=$(kokkos_cuda_source "$src") || exit 1
    echo "setup-deps: Kokkos (cuda) patched sources in $src"
  else
    build_kokkos "$b"
  fi
done
