#!/usr/bin/env bash
# Sets everything up on a fresh Debian 12 machine and runs the demo on the
# built-in object database: active recognition of a cluttered tabletop scene,
# then interactive recognition. A simulated robot with a depth camera is
# driven over gRPC by the two servers — vantage-recognition (the VP-Tree) and
# vantage-session (beliefs, the next best view and the next best push) — until
# every object is decided; then it pushes clutter until it has found the
# impact wrench hidden behind it (10 pushes). Pictures of every step in
# ./vantage-demo/active/ (camera view, object under evaluation, its belief)
# and ./vantage-demo/interactive/ (particles, next push, pose error), the
# settled scene from four views in ./vantage-demo/scene/.
#
# First run: the recognition database is trained (~1 min) and the observation
# model learned in simulation (VANTAGE_DEMO_OBS_VIEWS x VANTAGE_DEMO_OBS_SAMPLES
# detector runs per model: 64 x 2, ~10 min on 2 cores; the dissertation's
# 128 x 20 takes hours), both cached in $VANTAGE_CACHE_DIR (~/.cache/vantage).
# Extra arguments go to `vantage active-demo` (see `vantage active-demo --help`).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
BUILD_DIR="${VANTAGE_BUILD_DIR:-build}"
OUT=vantage-demo
CACHE="${VANTAGE_CACHE_DIR:-${HOME:-/root}/.cache/vantage}"
mkdir -p "$OUT" "$CACHE"

"$BUILD_DIR/client/vantage" demo --out "$OUT/scene"

PIDS=()
trap 'for p in "${PIDS[@]}"; do kill -TERM "$p" 2>/dev/null; done; wait' EXIT
# start NAME BINARY ARGS...: a server on a free loopback port; sets ADDR.
start() {
  local name="$1" bin="$2"; shift 2
  rm -f "$OUT/$name.port.json"
  "$bin" --listen 127.0.0.1:0 --metrics-listen "" --cache-dir "$CACHE" --port-file "$OUT/$name.port.json" "$@" \
    >"$OUT/$name.log" 2>&1 &
  PIDS+=($!)
  for _ in $(seq 600); do [ -s "$OUT/$name.port.json" ] && break; sleep 0.1; done
  [ -s "$OUT/$name.port.json" ] || { echo "$name did not start; see $OUT/$name.log" >&2; exit 1; }
  ADDR=$(/usr/bin/python3 -c "import json; print(json.load(open('$OUT/$name.port.json'))['address'])")
  echo "$name listening on $ADDR (log: $OUT/$name.log)"
}
start recognition "$BUILD_DIR/server/vantage-recognition"
REC="$ADDR"
# The session server loads the same database: let the recognition server
# train (or load) it into the shared cache first.
echo "waiting for the recognition server (first run: training, ~2 min)..."
until "$BUILD_DIR/client/vantage" models --server "$REC" --timeout-s 5 >/dev/null 2>&1; do
  kill -0 "${PIDS[0]}" 2>/dev/null || { echo "vantage-recognition stopped; see $OUT/recognition.log" >&2; exit 1; }
  sleep 2
done
start session "$BUILD_DIR/server/vantage-session" --recognition "$REC" \
  --obs-views "${VANTAGE_DEMO_OBS_VIEWS:-64}" --obs-samples "${VANTAGE_DEMO_OBS_SAMPLES:-2}"
SES="$ADDR"
echo "waiting for the session server (first run: the observation model, ~10 min; progress in $OUT/session.log)..."
"$BUILD_DIR/client/vantage" active-demo --recognition "$REC" --session "$SES" --seed 3 --out "$OUT/active" \
  --wait-s 7200 "$@"
"$BUILD_DIR/client/vantage" interactive-demo --recognition "$REC" --session "$SES" --seed 2 --out "$OUT/interactive"
