#!/usr/bin/env bash
# Builds the session registry's test (the store, per-session locking and
# versions, 8 threads on one session) under ThreadSanitizer and under
# AddressSanitizer + UndefinedBehaviorSanitizer, each in its own build
# directory, and runs it; any report fails the run. Only this library: it
# links no PCL, Embree or Bullet, which are not built with the sanitizers.
set -euo pipefail
cd "$(dirname "$0")/.."
export CCACHE_BASEDIR="${CCACHE_BASEDIR:-$PWD}"
JOBS="${VANTAGE_JOBS:-$(nproc)}"
run() {
  local dir="$1"; shift
  cmake -S . -B "$dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DVANTAGE_BUILD_BENCH=OFF "$@" > "$dir.configure.log" 2>&1 ||
    { cat "$dir.configure.log"; exit 1; }
  ninja -C "$dir" -j "$JOBS" session_registry_test
  "$dir/tests/server/session_registry_test"
}
mkdir -p build-sanitize
TSAN_OPTIONS="halt_on_error=1" run build-sanitize/tsan -DVANTAGE_TSAN=ON
ASAN_OPTIONS="detect_leaks=1:halt_on_error=1" UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1" \
  run build-sanitize/asan -DVANTAGE_ASAN=ON -DVANTAGE_UBSAN=ON
echo "sanitize: session_registry_test clean under TSan and ASan+UBSan"
