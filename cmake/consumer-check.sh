#!/usr/bin/env bash
# The installed package (CI): `cmake --install build/openmp` into a scratch prefix, which is then
# moved (nothing may point back into the build or source tree); tests/consumer configured against
# it with find_package(chainsim), built and run; and the installed chainsim, run from another
# folder, plots the paper's figures through the installed scripts (share/chainsim); the installed
# Python package (lib/python3.X/dist-packages/chainsim) finds that binary and reads the file it wrote.
#   cmake/consumer-check.sh [BUILD]       (default build/openmp)
set -euo pipefail
root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
cd "$root"
build=${1:-build/openmp}
export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive} OMP_PROC_BIND=false OMP_NUM_THREADS=${OMP_NUM_THREADS:-2}
scratch=$(mktemp -d /tmp/chainsim-consumer-XXXXXX)
trap 'rm -rf "$scratch"' EXIT

cmake --install "$build" --prefix "$scratch/staged" > /dev/null
mv "$scratch/staged" "$scratch/prefix"
prefix=$scratch/prefix
for f in bin/chainsim bin/chainsim-bench lib/libchainsim_model.a lib/libchainsim_ensemble.a lib/libchainsim_io.a \
         lib/libchainsim_analysis.a lib/libchainsim_common.a include/chainsim/chainsim_config.hpp \
         include/chainsim/ensemble/run.hpp include/chainsim/detail/kernels/advance.hpp share/chainsim/plot_paper.py \
         share/chainsim/paper-fig2.toml lib/cmake/chainsim/chainsimConfig.cmake lib/cmake/chainsim/chainsimConfigVersion.cmake; do
  [ -e "$prefix/$f" ] || { echo "consumer-check: FAILED: $f not installed" >&2; exit 1; }
done
if grep -rl "$root" "$prefix/lib/cmake/chainsim" "$prefix/include/chainsim/chainsim_config.hpp"; then
  echo "consumer-check: FAILED: the files above name the source or build tree" >&2
  exit 1
fi

# The public headers (PREFIX/include/chainsim outside detail/) include only each other: each
# compiles alone with PREFIX/include/chainsim, and not detail/, on the include path.
hdf5_flags=$(pkg-config --cflags hdf5-serial 2>/dev/null || pkg-config --cflags hdf5 2>/dev/null || true)
public=0
while IFS= read -r header; do
  # shellcheck disable=SC2086
  echo "#include <chainsim/${header#"$prefix/include/chainsim/"}>" |
    c++ -std=c++17 -fsyntax-only -x c++ -I"$prefix/include" -I"$prefix/include/chainsim" $hdf5_flags - ||
    { echo "consumer-check: FAILED: public header $header needs a private one (detail/) or another library" >&2; exit 1; }
  public=$((public + 1))
done < <(find "$prefix/include/chainsim" -path "$prefix/include/chainsim/detail" -prune -o -name '*.hpp' -print | sort)
echo "consumer-check: $public public headers compile alone, without detail/"

t0=$SECONDS
cmake -S tests/consumer -B "$scratch/consumer" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$prefix" \
  > "$scratch/consumer.log" 2>&1 || { cat "$scratch/consumer.log"; echo "consumer-check: FAILED: configure" >&2; exit 1; }
grep -E '^-- chainsim ' "$scratch/consumer.log"
cmake --build "$scratch/consumer" > "$scratch/consumer-build.log" 2>&1 ||
  { cat "$scratch/consumer-build.log"; echo "consumer-check: FAILED: build" >&2; exit 1; }
"$scratch/consumer/consumer" "$prefix/share/chainsim/paper-fig2.toml"
echo "consumer-check: consumer configured, built and run in $((SECONDS - t0)) s"

# The installed binary, from a folder of its own, plots through the installed scripts.
mkdir -p "$scratch/elsewhere"
(cd "$scratch/elsewhere" && "$prefix/bin/chainsim" run "$prefix/share/chainsim/paper-fig2.toml" -q -o fig2.h5 --plot figures > /dev/null)
for f in fig1_snapshots.png fig2a_peak_vs_depth.png fig2b_exponent.png; do
  [ -s "$scratch/elsewhere/figures/$f" ] || { echo "consumer-check: FAILED: installed chainsim run --plot made no $f" >&2; exit 1; }
done
echo "consumer-check: OK: installed, moved, found by find_package(chainsim), consumer ran; installed chainsim run --plot drew $(ls "$scratch/elsewhere/figures" | wc -l) figures"

# The installed Python package, from the moved prefix: it finds the installed binary beside it
# (located.json), not a build tree's or PATH's, and reads the run above with the schema it carries.
pkg=$(cd "$prefix" && compgen -G 'lib/python3*/dist-packages' | head -1 || true)
[ -n "$pkg" ] && [ -f "$prefix/$pkg/chainsim/located.json" ] && [ -f "$prefix/$pkg/chainsim/schema.json" ] ||
  { echo "consumer-check: FAILED: no Python package with located.json and schema.json under $prefix/lib" >&2; exit 1; }
(cd "$scratch/elsewhere" && env -u CHAINSIM_BINARY PATH=/usr/bin:/bin PYTHONPATH="$prefix/$pkg" PYTHONDONTWRITEBYTECODE=1 \
  /usr/bin/python3 -c 'import os, sys
import chainsim
found = chainsim.find_binary()
assert os.path.samefile(found, sys.argv[1]), f"found {found}, not the installed {sys.argv[1]}"
assert os.path.dirname(chainsim.__file__).startswith(sys.argv[2]), chainsim.__file__
ds = chainsim.open_results("fig2.h5")
n = ds.sizes["member"]
assert n == 9 and "peak_value" in ds, ds
print(f"consumer-check: OK: the installed Python package found {found} and read fig2.h5 ({n} members)")' \
  "$prefix/bin/chainsim" "$prefix/$pkg")
