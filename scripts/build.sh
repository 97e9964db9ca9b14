#!/usr/bin/env bash
# Configures and builds Vantage with Ninja (and ccache when present) into
# ${VANTAGE_BUILD_DIR:-build}. Extra arguments go to cmake, e.g. -DVANTAGE_ASAN=ON.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR="${VANTAGE_BUILD_DIR:-build}"
# ccache keys on paths relative to the checkout, so every clone shares the cache.
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$PWD}"
JOBS="${VANTAGE_JOBS:-$(nproc)}"
if [ ! -f "$BUILD_DIR/build.ninja" ] || [ $# -gt 0 ]; then
  cmake -S . -B "$BUILD_DIR" -G Ninja -DCMAKE_BUILD_TYPE="${CMAKE_BUILD_TYPE:-RelWithDebInfo}" "$@"
fi
ninja -C "$BUILD_DIR" -j "$JOBS"
