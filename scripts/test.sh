#!/usr/bin/env bash
# One command for a fresh Debian 12 machine: install dependencies, build, run the whole test
# suite (CTest, the one-node Slurm test included), then run each parser fuzzer briefly
# (scripts/fuzz.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
OWT_WITH_FUZZ=1 OWT_WITH_SLURM=1 scripts/install-deps.sh
scripts/build.sh
BUILD_DIR=${OWT_BUILD_DIR:-build}
ctest --test-dir "$BUILD_DIR" --output-on-failure -j"$(nproc)"
# The sample inset through the whole pipeline (fast settings), outputs validated: GLB with
# Khronos' gltf-validator, CityJSON structure and closed solids.
rm -rf "$BUILD_DIR/ci-sample"
"$BUILD_DIR"/apps/owtbuild/owtbuild run data/samples/tiny-1/production -o "$BUILD_DIR/ci-sample" \
  --voxel 0.1 --texel 0.05 --bare-earth data/samples/tiny-1/bare_earth.obj --quiet
scripts/validate-outputs.sh "$BUILD_DIR/ci-sample"
scripts/fuzz.sh "${OWT_FUZZ_SECONDS:-20}"
