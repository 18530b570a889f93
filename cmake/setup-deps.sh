#!/usr/bin/env bash
# Checks chainsim's Debian packages and builds Kokkos into a cached prefix. Idempotent: a second
# run with everything in place takes a second or two.
#
#   cmake/setup-deps.sh [--install] [--kokkos VERSION] [openmp|threads|cuda|cuda-source|mpi|ccache]...
#                                                                        (default: openmp)
# --install     apt-get installs the missing Debian packages (as root, or through sudo); without
#               it a missing package is named and the script exits 1 (the README's two commands,
#               cmake/workflow.sh, pass it).
# --kokkos V    build Kokkos V (4.6.01 or 3.4.01) instead of the newest one a source is found for
#               (also CHAINSIM_KOKKOS_VERSION).
# mpi builds nothing: it adds Open MPI and Debian's parallel HDF5 (for the openmp-mpi preset);
# ccache only adds the compiler cache (CI shares objects between its stages with it).
# cuda-source builds nothing either: it only prepares the patched CUDA sources
# ($CHAINSIM_DEPS/src/kokkos-4.6.01-cuda), all that the compile-only check needs
# (cmake/cuda-compile-check.sh: the cuda-compile preset configures them as a subproject).
#
# Kokkos 4.6.01 is the default. Its source, in this order (each step says in one line what it
# found): $CHAINSIM_KOKKOS_ARCHIVE (a path to a release tarball); ../shared/deps/kokkos-4.6.01.tar.gz
# beside the checkout (its sha256 checked against the one its README records); the release
# tarball downloaded from $CHAINSIM_KOKKOS_URL when that is set and the machine is online; last,
# Debian's trilinos source package (Kokkos 3.4.01), which needs nothing but the Debian archive.
#
# Prefixes carry the version, so versions live side by side:
# $CHAINSIM_DEPS/kokkos-<version>-<backend> (CHAINSIM_DEPS defaults to ~/.cache/chainsim). A 3.4.01
# prefix of an earlier version of this script ($CHAINSIM_DEPS/kokkos-<backend>) is used as it is.
# CMake (cmake/kokkos.cmake) takes the newest Kokkos below 5 it finds there for the preset's
# backend, and says which, unless you point it at one (-DKokkos_ROOT=...).
#
# Run without root it writes nothing root-owned: the Debian source is fetched by apt-get running
# as you, with its lists and cache in $CHAINSIM_DEPS/apt.
set -euo pipefail
shopt -s inherit_errexit

here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
root=$(cd "$here/.." && pwd)
deps=${CHAINSIM_DEPS:-${XDG_CACHE_HOME:-$HOME/.cache}/chainsim}
# The tarball in ../shared/deps, byte for byte upstream's tag (its README gives origin and sha256).
release=4.6.01
release_sha256=d8a8a5e15331c46b900d3f75d2b62b0b32f067b126a4a75d465224c899765084
debian_version=3.4.01

install=0
want=${CHAINSIM_KOKKOS_VERSION:-}
backends=()
while [ $# -gt 0 ]; do
  case "$1" in
    --install) install=1 ;;
    --kokkos) want=${2:?--kokkos needs a version}; shift ;;
    --kokkos=*) want=${1#--kokkos=} ;;
    -*) echo "setup-deps: unknown option '$1'" >&2; exit 2 ;;
    *) backends+=("$1") ;;
  esac
  shift
done
[ ${#backends[@]} -gt 0 ] || backends=(openmp)
case "$want" in
  ""|"$release"|"$debian_version") ;;
  *) echo "setup-deps: --kokkos $want: this script builds $release or $debian_version (any 3.4 <= version < 5: build it yourself and pass -DKokkos_ROOT)" >&2; exit 2 ;;
esac
mkdir -p "$deps"
say() { echo "setup-deps: $*" >&2; }
sudo_if_needed() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }

# ---- Debian packages ------------------------------------------------------------------------
packages=(build-essential cmake ninja-build pkg-config dpkg-dev patch
          libhdf5-dev hdf5-tools catch2 libtomlplusplus-dev libcli11-dev libfmt-dev
          python3-h5py python3-matplotlib python3-numpy python3-xarray python3-pytest python3-tomli-w)
kokkos_backends=()
for b in "${backends[@]}"; do
  case "$b" in
    mpi) packages+=(openmpi-bin libopenmpi-dev libhdf5-openmpi-dev) ;;
    ccache) packages+=(ccache) ;;
    *) kokkos_backends+=("$b") ;;
  esac
done
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  if [ "$install" -eq 0 ]; then
    say "missing Debian packages: ${missing[*]} (install them: sudo apt-get install ${missing[*]}; or run again with --install)"
    exit 1
  fi
  say "installing ${missing[*]}"
  sudo_if_needed apt-get update -qq
  sudo_if_needed env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# ---- Kokkos sources -------------------------------------------------------------------------
# The version in a Kokkos tarball: its top folder is kokkos-X.Y.ZZ.
archive_version() { tar -tzf "$1" 2>/dev/null | head -n1 | sed -n 's#^kokkos-\([0-9][0-9.]*\)/.*#\1#p'; }

extract_archive() {  # tarball version -> prints the source folder
  local tarball=$1 version=$2 src="$deps/src/kokkos-$2"
  if [ ! -f "$src/CMakeLists.txt" ] || [ "$(cat "$src/.chainsim-archive" 2>/dev/null)" != "$tarball" ]; then
    rm -rf "$src" "$deps/src/extract"
    mkdir -p "$deps/src/extract"
    tar -xzf "$tarball" -C "$deps/src/extract"
    mv "$deps/src/extract/kokkos-$version" "$src"
    rm -rf "$deps/src/extract"
    echo "$tarball" > "$src/.chainsim-archive"
  fi
  echo "$src"
}

# Finds Kokkos $release's source, saying one line per place looked at. Prints
# "VERSION<TAB>TARBALL<TAB>ORIGIN" and succeeds, or fails when none has it.
find_release_archive() {
  local a=${CHAINSIM_KOKKOS_ARCHIVE:-} v
  if [ -n "$a" ]; then
    [ -f "$a" ] || { say "Kokkos source: CHAINSIM_KOKKOS_ARCHIVE=$a does not exist"; exit 1; }
    v=$(archive_version "$a")
    [ -n "$v" ] || { say "Kokkos source: CHAINSIM_KOKKOS_ARCHIVE=$a is not a Kokkos release tarball (no top folder kokkos-X.Y.ZZ)"; exit 1; }
    a=$(realpath "$a")
    say "Kokkos source: CHAINSIM_KOKKOS_ARCHIVE=$a (Kokkos $v, sha256 $(sha256sum "$a" | cut -c1-16)...)"
    printf '%s\t%s\t%s\n' "$v" "$a" "CHAINSIM_KOKKOS_ARCHIVE=$a"
    return 0
  fi
  say "Kokkos source: CHAINSIM_KOKKOS_ARCHIVE unset"
  local shared="$root/../shared/deps/kokkos-$release.tar.gz"
  if [ -f "$shared" ]; then
    shared=$(realpath "$shared")
    if [ "$(sha256sum "$shared" | cut -d' ' -f1)" != "$release_sha256" ]; then
      say "Kokkos source: $shared has not the sha256 its README records ($release_sha256): refused"
      exit 1
    fi
    say "Kokkos source: $shared (sha256 verified)"
    printf '%s\t%s\t%s\n' "$release" "$shared" "../shared/deps/kokkos-$release.tar.gz (sha256 verified)"
    return 0
  fi
  say "Kokkos source: no ../shared/deps/kokkos-$release.tar.gz beside the checkout"
  local url=${CHAINSIM_KOKKOS_URL:-} dl="$deps/download/kokkos-$release.tar.gz"
  if [ -f "$dl" ] && [ "$(sha256sum "$dl" | cut -d' ' -f1)" = "$release_sha256" ]; then
    say "Kokkos source: $dl (downloaded earlier, sha256 verified)"
    printf '%s\t%s\t%s\n' "$release" "$dl" "download (sha256 verified)"
    return 0
  fi
  if [ -z "$url" ]; then
    say "Kokkos source: no download (CHAINSIM_KOKKOS_URL, the release tarball's address, is unset)"
    return 1
  fi
  mkdir -p "$deps/download"
  if ! curl -fsSL --connect-timeout 10 --max-time 300 -o "$dl.part" "$url" 2>/dev/null; then
    rm -f "$dl.part"
    say "Kokkos source: $url not reachable (offline?)"
    return 1
  fi
  if [ "$(sha256sum "$dl.part" | cut -d' ' -f1)" != "$release_sha256" ]; then
    rm -f "$dl.part"
    say "Kokkos source: $url has not the recorded sha256 of Kokkos $release: not used"
    return 1
  fi
  mv "$dl.part" "$dl"
  say "Kokkos source: downloaded $url (sha256 verified)"
  printf '%s\t%s\t%s\n' "$release" "$dl" "download of $url (sha256 verified)"
}

# Kokkos 3.4.01 from Debian's trilinos source package, fetched through a private apt
# configuration (a deb-src entry of our own) so the system's sources stay untouched. apt-get
# runs as the caller: its lists and cache live in $deps/apt, owned by whoever runs this.
debian_source() {
  local src="$deps/src/kokkos-$debian_version"
  if [ ! -f "$src/CMakeLists.txt" ]; then
    local dl="$deps/download"
    mkdir -p "$dl" "$deps/apt/sources.list.d" "$deps/apt/lists/partial" "$deps/apt/cache/archives/partial"
    if ! ls "$dl"/trilinos_*.orig.tar.* >/dev/null 2>&1; then
      # The archive apt already uses for this release, asked of apt itself.
      local suite uri
      suite=$(. /etc/os-release && echo "${VERSION_CODENAME:-bookworm}")
      uri=$(apt-get indextargets --format '$(REPO_URI) $(RELEASE) $(IDENTIFIER)' \
            | awk -v s="$suite" '$2 == s && $3 == "Packages" {print $1; exit}')
      [ -n "$uri" ] || { say "no apt archive for '$suite' found"; exit 1; }
      local key=/usr/share/keyrings/debian-archive-keyring.gpg signed=""
      [ -f "$key" ] && signed="[signed-by=$key] "
      echo "deb-src $signed$uri $suite main" > "$deps/apt/sources.list.d/chainsim-src.list"
      local opts=(-o Dir::Etc::SourceParts="$deps/apt/sources.list.d" -o Dir::Etc::SourceList=/dev/null
                  -o Dir::State::Lists="$deps/apt/lists" -o Dir::Cache="$deps/apt/cache")
      if [ "$(id -u)" -eq 0 ]; then opts+=(-o APT::Sandbox::User=root); else opts+=(-o Debug::NoLocking=1); fi
      apt-get "${opts[@]}" update -qq >&2
      (cd "$dl" && apt-get "${opts[@]}" source --download-only trilinos >&2)
    fi
    local tarball
    tarball=$(ls "$dl"/trilinos_*.orig.tar.* | head -n1)
    rm -rf "$deps/src/extract"
    mkdir -p "$deps/src/extract"
    tar -xf "$tarball" -C "$deps/src/extract" --wildcards '*/packages/kokkos/*'
    rm -rf "$src"
    mv "$deps"/src/extract/*/packages/kokkos "$src"
    rm -rf "$deps/src/extract"
  fi
  echo "$src"
}

# CUDA: Kokkos 4.6.01 predates CUDA 13; the series in cmake/patches/ (each file says why) is
# applied to a copy of the sources, kokkos-4.6.01-cuda, so the host backends build from the
# pristine ones. A change to the series (its checksum, kept in the copy and the prefix) redoes
# the copy and the CUDA build. (The 3.4.01 CUDA build is no longer supported: docs/building.md.)
cuda_patch_stamp() { cat "$here"/patches/kokkos-$release-*.patch | sha256sum | cut -c1-16; }

cuda_source() {
  local pristine=$1 src="$deps/src/kokkos-$release-cuda" stamp
  stamp=$(cuda_patch_stamp)
  if [ "$(cat "$src/.chainsim-patches" 2>/dev/null)" != "$stamp" ]; then
    rm -rf "$src" "$src.tmp"
    cp -a "$pristine" "$src.tmp"
    for p in "$here"/patches/kokkos-$release-*.patch; do
      say "applying $(basename "$p")"
      patch -d "$src.tmp" -p1 --forward --batch --quiet < "$p" >&2 ||
        { say "$(basename "$p") does not apply"; exit 1; }
    done
    echo "$stamp" > "$src.tmp/.chainsim-patches"
    mv "$src.tmp" "$src"
  fi
  echo "$src"
}

# A prefix is whole once setup-deps wrote its .chainsim-source (the last step of a build).
installed() { [ -f "$1/.chainsim-source" ] && { [ -f "$1/lib/cmake/Kokkos/KokkosConfig.cmake" ] || [ -f "$1/lib64/cmake/Kokkos/KokkosConfig.cmake" ]; }; }
# The prefix an earlier version of this script made: 3.4.01, unversioned name, never touched.
legacy_prefix() {
  local p="$deps/kokkos-$1" f
  f=$(ls "$p"/lib*/cmake/Kokkos/KokkosConfigVersion.cmake 2>/dev/null | head -n1 || true)
  [ -n "$f" ] && grep -q "PACKAGE_VERSION \"$debian_version\"" "$f" && echo "$p"
}

nvcc_path() {
  local nvcc
  nvcc=$(command -v nvcc || true)
  [ -n "$nvcc" ] || [ ! -x /usr/local/cuda/bin/nvcc ] || nvcc=/usr/local/cuda/bin/nvcc
  [ -n "$nvcc" ] || { say "cuda needs the CUDA toolkit's nvcc (not on PATH, not in /usr/local/cuda/bin)"; exit 1; }
  echo "$nvcc"
}

build_kokkos() {  # version source backend origin
  local version=$1 src=$2 backend=$3 origin=$4 prefix="$deps/kokkos-$1-$3"
  local major=${version%%.*}
  local flags=(-DKokkos_ENABLE_SERIAL=ON -DCMAKE_CXX_STANDARD=17 -DCMAKE_BUILD_TYPE=Release
               -DCMAKE_POSITION_INDEPENDENT_CODE=ON)
  case "$backend" in
    openmp) flags+=(-DKokkos_ENABLE_OPENMP=ON) ;;
    threads)  # the option's name changed in Kokkos 4
      if [ "$major" -ge 4 ]; then flags+=(-DKokkos_ENABLE_THREADS=ON); else flags+=(-DKokkos_ENABLE_PTHREAD=ON); fi ;;
    cuda)
      # The patched wrapper's default arch is sm_90 (patch 01); Kokkos_ARCH_HOPPER90 passes
      # -arch=sm_90 to all builds. Device lambdas are always on in Kokkos 4 (the option is deprecated).
      local nvcc
      nvcc=$(nvcc_path)
      export PATH="$(dirname "$nvcc"):$PATH" NVCC_WRAPPER_DEFAULT_ARCH=sm_90
      flags+=(-DKokkos_ENABLE_CUDA=ON -DKokkos_ARCH_HOPPER90=ON -DCMAKE_CXX_COMPILER="$src/bin/nvcc_wrapper")
      [ "$major" -ge 4 ] || flags+=(-DKokkos_ENABLE_CUDA_LAMBDA=ON) ;;
  esac
  local build="$deps/build/kokkos-$version-$backend" log="$deps/kokkos-$version-$backend"
  rm -rf "$build" "$prefix"
  say "building Kokkos $version ($backend) into $prefix (logs: $log.*.log)"
  cmake -S "$src" -B "$build" -G Ninja -DCMAKE_INSTALL_PREFIX="$prefix" "${flags[@]}" > "$log.configure.log" 2>&1 ||
    { tail -n 20 "$log.configure.log" >&2; say "Kokkos $version ($backend): configure failed"; exit 1; }
  cmake --build "$build" --parallel "${CHAINSIM_JOBS:-$(nproc)}" > "$log.build.log" 2>&1 ||
    { tail -n 20 "$log.build.log" >&2; say "Kokkos $version ($backend): build failed"; exit 1; }
  cmake --install "$build" > /dev/null
  [ "$backend" != cuda ] || cuda_patch_stamp > "$prefix/.chainsim-patches"
  echo "$origin" > "$prefix/.chainsim-source"
  rm -rf "$build"
}

# The release's pristine source (found once per run): "VERSION<TAB>SRC<TAB>ORIGIN", or nothing.
release_source=""
release_looked=0
release_source() {
  if [ "$release_looked" -eq 0 ]; then
    release_looked=1
    local found
    if found=$(find_release_archive); then
      local v a o
      IFS=$'\t' read -r v a o <<< "$found"
      release_source=$(printf '%s\t%s\t%s' "$v" "$(extract_archive "$a" "$v")" "$o")
    fi
  fi
  [ -n "$release_source" ]
}

setup_backend() {
  local backend=$1 p
  case "$backend" in openmp|threads|cuda) ;; *)
    say "unknown backend '$backend' (openmp, threads, cuda, cuda-source, or mpi for the MPI packages)"; exit 2 ;;
  esac
  if [ -n "${Kokkos_ROOT:-}" ]; then
    say "Kokkos from Kokkos_ROOT=$Kokkos_ROOT (building none)"
    return
  fi
  # Already built: the release unless 3.4.01 was asked for.
  if [ "$want" != "$debian_version" ] && installed "$deps/kokkos-$release-$backend" &&
     { [ "$backend" != cuda ] || [ "$(cat "$deps/kokkos-$release-$backend/.chainsim-patches")" = "$(cuda_patch_stamp)" ]; }; then
    say "Kokkos $release ($backend) already in $deps/kokkos-$release-$backend ($(cat "$deps/kokkos-$release-$backend/.chainsim-source"))"
    return
  fi
  if [ "$want" != "$debian_version" ] && release_source; then
    local v src origin
    IFS=$'\t' read -r v src origin <<< "$release_source"
    if [ "$backend" = cuda ]; then
      [ "$v" = "$release" ] || { say "cuda: the CUDA 13 patches are for Kokkos $release, not $v"; exit 1; }
      src=$(cuda_source "$src")
      origin="$origin, patched for CUDA 13"
    fi
    if installed "$deps/kokkos-$v-$backend" && [ "$backend" != cuda ]; then
      say "Kokkos $v ($backend) already in $deps/kokkos-$v-$backend ($(cat "$deps/kokkos-$v-$backend/.chainsim-source"))"
    else
      build_kokkos "$v" "$src" "$backend" "$origin"
    fi
    return
  fi
  [ "$want" != "$release" ] || { say "--kokkos $release: no source of it found (above)"; exit 1; }
  if [ "$backend" = cuda ]; then
    say "cuda needs Kokkos $release (the 3.4.01 CUDA build is no longer supported): give its source (above)"
    exit 1
  fi
  say "Kokkos source: Debian's trilinos source package (Kokkos $debian_version)"
  if installed "$deps/kokkos-$debian_version-$backend"; then
    say "Kokkos $debian_version ($backend) already in $deps/kokkos-$debian_version-$backend"
  elif p=$(legacy_prefix "$backend"); then
    say "Kokkos $debian_version ($backend) already in $p (an earlier set-up's prefix, used as it is)"
  else
    build_kokkos "$debian_version" "$(debian_source)" "$backend" "Debian trilinos source package (Kokkos $debian_version)"
  fi
}

for b in ${kokkos_backends[@]+"${kokkos_backends[@]}"}; do
  if [ "$b" = cuda-source ]; then
    release_source || { say "cuda-source needs Kokkos $release's source (above)"; exit 1; }
    IFS=$'\t' read -r v src origin <<< "$release_source"
    [ "$v" = "$release" ] || { say "cuda-source: the CUDA 13 patches are for Kokkos $release, not $v"; exit 1; }
    say "Kokkos $release (cuda) patched sources in $(cuda_source "$src")"
  else
    setup_backend "$b"
  fi
done
