#!/usr/bin/env bash
# Installs the Debian 12 packages owtbuild needs (only those missing). Safe to run repeatedly.
set -euo pipefail
PKGS=(build-essential cmake ninja-build ccache pkg-config
  libopenvdb-dev libboost-iostreams-dev libboost-system-dev libtbb-dev
  libopenmesh-dev libcgal-dev libeigen3-dev libboost-graph-dev
  libembree-dev libopenimageio-dev openimageio-tools
  libgeographiclib-dev libtinygltf-dev libdraco-dev nlohmann-json3-dev libstb-dev libpugixml-dev
  libopenctm-dev libcli11-dev libgtest-dev libgmock-dev libbenchmark-dev
  python3 python3-numpy
  libopenscenegraph-dev openscenegraph chromium)
if [ "${OWT_WITH_FUZZ:-0}" = 1 ]; then PKGS+=(clang libclang-rt-14-dev); fi
# A one-node Slurm cluster for the site batch test (SiteSlurm.*, scripts/slurm_test_cluster.sh).
if [ "${OWT_WITH_SLURM:-0}" = 1 ]; then PKGS+=(slurm-wlm munge); fi
# Node.js + npm for Khronos' gltf-validator (scripts/validate-outputs.sh); keep an existing install.
if ! command -v npm >/dev/null 2>&1; then PKGS+=(nodejs npm); fi
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  SUDO=""
  if [ "$(id -u)" != 0 ]; then SUDO=sudo; fi
  echo "install-deps: installing ${missing[*]}" >&2
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi
# npm packages of the browser test (tests/browser: puppeteer-core, three, 3d-tiles-renderer, proj4;
# versions pinned by its package-lock.json; Chromium itself is Debian's).
browser_dir="$(cd "$(dirname "$0")/.." && pwd)/tests/browser"
if [ ! -d "$browser_dir/node_modules/puppeteer-core" ] || [ ! -d "$browser_dir/node_modules/3d-tiles-renderer" ]; then
  (cd "$browser_dir" && npm ci --no-audit --no-fund --silent) || echo "install-deps: npm ci failed in tests/browser; the browser test will skip" >&2
fi
