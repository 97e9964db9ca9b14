#!/usr/bin/env bash
# Sets everything up on a fresh Debian 12 machine and runs the demo on the
# built-in object database: a cluttered tabletop scene settled with Bullet,
# rendered with Embree from four views, pictures in ./vantage-demo/.
# Extra arguments go to `vantage demo` (see `vantage demo --help`).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
BUILD_DIR="${VANTAGE_BUILD_DIR:-build}"
"$BUILD_DIR/client/vantage" demo --out vantage-demo "$@"
