#!/usr/bin/env bash
# The core, io, bake and C API tests, and the fuzz corpora of the parsers they link, again under
# AddressSanitizer and UndefinedBehaviorSanitizer, in ./build-asan. Part of scripts/test.sh.
# Volumes and the command line are left out to keep CI within its time (OpenVDB's headers
# dominate a build); the corpora of the parsers they hold run in the normal build.
set -euo pipefail
cd "$(dirname "$0")/.."
werror=OFF
if [ -n "${CI:-}" ]; then
  werror=ON
fi
cmake -S . -B build-asan -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DDSM_SANITIZE=ON -DDSM_BUILD_TESTS=ON \
  -DDSM_WITH_VOLUME=OFF -DDSM_BUILD_APPS=OFF -DDSM_WERROR="$werror" > /dev/null
targets=(dsm_core_tests dsm_io_tests dsm_bake_tests dsm_capi_write_maps dsm_capi_test)
# The kept fuzz corpora of the parsers this build has (the scene and export ones need the
# command line, left out here).
for target in dtex merge mipmap stitch ply hair embree_xml; do
  if [ -d "fuzz/corpus/$target" ]; then
    targets+=("dsm_corpus_$target")
  fi
done
cmake --build build-asan --parallel "$(nproc)" --target "${targets[@]}"
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
ctest --test-dir build-asan --output-on-failure --parallel "$(nproc)" --timeout 600 -L 'core|io|bake|capi|fuzz'
