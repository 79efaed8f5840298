#!/usr/bin/env bash
# CTest entry of the browser test: runs the bundled sample through `owtbuild run` (fast settings)
# into <out>, then checks report.html and tiles/tileset.json in headless Chromium (run.js).
# Exit 77 (skipped) with a message when node, Chromium or the npm packages are missing.
#   tests/browser/run.sh <owtbuild binary> <output folder>
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
bin=${1:?usage: run.sh <owtbuild> <out>}
out=${2:?usage: run.sh <owtbuild> <out>}
command -v node >/dev/null 2>&1 || { echo "SKIP: node not found (scripts/install-deps.sh installs nodejs)"; exit 77; }
[ -x "${OWT_CHROMIUM:-/usr/bin/chromium}" ] || { echo "SKIP: chromium not found (apt-get install chromium)"; exit 77; }
if [ ! -d "$here/node_modules/puppeteer-core" ] || [ ! -d "$here/node_modules/3d-tiles-renderer" ]; then
  (cd "$here" && npm ci --no-audit --no-fund --silent) || { echo "SKIP: npm ci failed in tests/browser"; exit 77; }
fi
rm -rf "$out"
"$bin" run "$repo/data/samples/tiny-1/production" -o "$out" --voxel 0.1 --texel 0.05 \
  --bare-earth "$repo/data/samples/tiny-1/bare_earth.obj" --quiet
exec node "$here/run.js" "$out"
