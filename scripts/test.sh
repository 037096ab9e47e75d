#!/usr/bin/env bash
# The whole test suite: install what is missing, build from scratch, run every test.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh -DDSM_BUILD_TESTS=ON
ctest --test-dir build --output-on-failure --parallel "$(nproc)" --timeout 600
# The core, io and bake tests again under AddressSanitizer and UndefinedBehaviorSanitizer.
scripts/test-sanitize.sh
