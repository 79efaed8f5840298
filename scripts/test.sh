#!/usr/bin/env bash
# One command for a fresh Debian 12 machine: install dependencies, build, run the whole test
# suite (CTest), then run each parser fuzzer briefly (scripts/fuzz.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
OWT_WITH_FUZZ=1 scripts/install-deps.sh
scripts/build.sh
BUILD_DIR=${OWT_BUILD_DIR:-build}
ctest --test-dir "$BUILD_DIR" --output-on-failure -j"$(nproc)"
scripts/fuzz.sh "${OWT_FUZZ_SECONDS:-20}"
