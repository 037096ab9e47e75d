#!/usr/bin/env bash
# Configures and builds the toolkit in ./build (Release). Extra arguments go to CMake.
# With CI set in the environment, warnings are errors.
set -euo pipefail
cd "$(dirname "$0")/.."
werror=OFF
if [ -n "${CI:-}" ]; then
  werror=ON
fi
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release -DDSM_WERROR="$werror" "$@"
cmake --build build --parallel "$(nproc)"
