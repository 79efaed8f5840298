#!/usr/bin/env bash
# One command for a fresh Debian 12 machine: install dependencies, build, and run the whole
# pipeline on the bundled sample inset (data/samples/tiny-1). Output: out/sample/.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
BUILD_DIR=${OWT_BUILD_DIR:-build}
"$BUILD_DIR"/apps/owtbuild/owtbuild info data/samples/tiny-1/production
"$BUILD_DIR"/apps/owtbuild/owtbuild run data/samples/tiny-1/production -o out/sample
echo "sample: outputs in out/sample (report: out/sample/report.json)"
