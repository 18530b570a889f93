#!/usr/bin/env bash
# Fuzzes the scene parser (tests/fuzz/fuzz_scene.cpp) with libFuzzer under ASan + UBSan. toml++ is
# header-only (src/model/toml.hpp), so the sanitizers instrument the TOML parser too.
#   cmake/fuzz.sh [seconds]     (default 60; CI runs a short pass)
# The corpus in tests/fuzz/corpus grows as the fuzzer finds new paths; crashes land in
# build/fuzz/ and fail this script.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
seconds=${1:-60}
command -v clang++ >/dev/null || { echo "fuzz: installing clang"; apt-get install -y -qq clang libclang-rt-14-dev >/dev/null; }
mkdir -p build/fuzz
# NDEBUG as in the release build: toml++'s asserts are then no-ops (src/model/toml.hpp), as shipped;
# a violated precondition that matters shows as a sanitizer report.
# The parser is src/model (the scene's files, chain, time scales, profile) alone, with model's and
# common's folders its only include path (as the model layer's target has them): no HDF5, no io.
# Given no readers of the files a scene names, it refuses each such key as it would a missing file.
mkdir -p build/fuzz/include
for layer in model common; do ln -sfn "$PWD/src/$layer" "build/fuzz/include/$layer"; done
flags=(-std=c++17 -O1 -g -DNDEBUG -pthread -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined
       -Ibuild/fuzz/include)
sources=(tests/fuzz/fuzz_scene.cpp src/model/scene*.cpp src/model/chain.cpp src/model/time_scales.cpp
         src/model/profile.cpp)
fresh=1
for s in "${sources[@]}" src/model/*.hpp src/common/*.hpp; do [ build/fuzz/fuzz_scene -nt "$s" ] || fresh=0; done
if [ "$fresh" = 0 ]; then  # one compile per source, on every core, then the link
  rm -rf build/fuzz/objects && mkdir -p build/fuzz/objects
  printf '%s\n' "${sources[@]}" |
    xargs -P "$(nproc)" -I{} sh -c 'exec clang++ "$@" -c {} -o "build/fuzz/objects/$(basename {} .cpp).o"' sh "${flags[@]}"
  clang++ "${flags[@]}" build/fuzz/objects/*.o -lfmt -o build/fuzz/fuzz_scene
fi
# Work on a copy: new inputs go to build/fuzz/corpus; the committed seeds stay small.
rm -rf build/fuzz/corpus && cp -r tests/fuzz/corpus build/fuzz/corpus
cd build/fuzz
./fuzz_scene -max_total_time="$seconds" -timeout=5 -rss_limit_mb=2048 -max_len=4096 \
  -dict=../../tests/fuzz/scene.dict corpus 2>&1 | tail -n 5
echo "fuzz: $(ls corpus | wc -l) corpus entries after ${seconds} s"
