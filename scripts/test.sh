#!/usr/bin/env bash
# Sets everything up on a fresh Debian 12 machine and runs the tests:
# installs the Debian packages, builds, and runs ctest (unit tests beside the
# code in core/, end-to-end tests in tests/).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
BUILD_DIR="${VANTAGE_BUILD_DIR:-build}"
ctest --test-dir "$BUILD_DIR" --output-on-failure -j "${VANTAGE_JOBS:-$(nproc)}" --timeout 600
