#!/usr/bin/env bash
# Container test: builds the Dockerfile with docker or podman, runs the test
# suite inside the build stage, and checks that the runtime image works.
#
# With podman on a machine without a registry (docs/containers.md):
# sets runc and lower ulimits, and builds a local Debian base image once with
# debootstrap from the mirror apt already uses.
#
# Environment: VANTAGE_CCACHE_DIR (default ~/.cache/vantage-container-ccache),
#              CONTAINER_ENGINE (docker or podman; default: whichever works).
set -euo pipefail
cd "$(dirname "$0")/../.."
log() { echo "container-test: $*"; }

engine="${CONTAINER_ENGINE:-}"
if [ -z "$engine" ]; then
  if command -v docker >/dev/null && docker info >/dev/null 2>&1; then engine=docker; else engine=podman; fi
fi
base_arg=()
if [ "$engine" = podman ]; then
  command -v podman >/dev/null || scripts/install-deps.sh --container
  scripts/install-deps.sh --container >/dev/null
  conf=/etc/containers/containers.conf
  if ! grep -q 'runtime *= *"runc"' "$conf" 2>/dev/null; then
    log "configuring podman ($conf): runc, default ulimits"
    mkdir -p /etc/containers
    printf '[containers]\ndefault_ulimits = ["nofile=10000:10000", "nproc=4096:4096"]\n[engine]\nruntime = "runc"\n' > "$conf"
  fi
  base=localhost/debian:bookworm
  if ! podman image exists "$base"; then
    mirror=$(awk '/^URIs:/{print $2; exit}' /etc/apt/sources.list.d/debian.sources 2>/dev/null || true)
    [ -n "$mirror" ] || mirror=$(awk '/^deb /{print $2; exit}' /etc/apt/sources.list 2>/dev/null || true)
    [ -n "$mirror" ] || { log "cannot find the Debian mirror apt uses"; exit 1; }
    log "building the base image $base with debootstrap (about a minute)"
    rootfs=$(mktemp -d)
    debootstrap --variant=minbase bookworm "$rootfs" "$mirror" >/tmp/vantage-debootstrap.log 2>&1 \
      || { log "debootstrap failed, see /tmp/vantage-debootstrap.log"; exit 1; }
    tar -C "$rootfs" -c . | podman import - "$base" >/dev/null 2>&1
    rm -rf "$rootfs"
  fi
  base_arg=(--build-arg "BASE_IMAGE=$base")
fi

ccache_dir="${VANTAGE_CCACHE_DIR:-${HOME:-/root}/.cache/vantage-container-ccache}"
mkdir -p "$ccache_dir"
build_opts=(--network host "${base_arg[@]}")
[ "$engine" = podman ] && build_opts+=(-v "$ccache_dir:/ccache")

start=$(date +%s)
log "building the build stage with $engine"
$engine build "${build_opts[@]}" --target build -t vantage-build:test . >/tmp/vantage-container-build.log 2>&1 \
  || { tail -50 /tmp/vantage-container-build.log; log "image build failed"; exit 1; }
log "build stage ready in $(( $(date +%s) - start )) s; running the tests inside it"
$engine run --rm --network host vantage-build:test ctest --test-dir /src/build --output-on-failure -j 2

log "building the runtime image"
$engine build "${build_opts[@]}" --target runtime -t vantage:test . >>/tmp/vantage-container-build.log 2>&1 \
  || { tail -50 /tmp/vantage-container-build.log; log "runtime image build failed"; exit 1; }
pass=0; fail=0
if $engine run --rm --network host vantage:test objects list | grep -q '^22 models'; then
  pass=$((pass + 1)); log "ok   runtime image lists the built-in models"
else fail=$((fail + 1)); log "FAIL runtime image: objects list"; fi
out=$(mktemp -d)
if $engine run --rm --network host -v "$out:/out" vantage:test demo --out /out/demo --views 1 >/dev/null \
   && [ -s "$out/demo/overview.png" ]; then
  pass=$((pass + 1)); log "ok   runtime image runs the demo and writes pictures"
else fail=$((fail + 1)); log "FAIL runtime image: demo"; fi
rm -rf "$out"
if $engine run --rm --network host --entrypoint vantage-recognition vantage:test --help | grep -q -- '--listen'; then
  pass=$((pass + 1)); log "ok   runtime image has the recognition server"
else fail=$((fail + 1)); log "FAIL runtime image: vantage-recognition --help"; fi
if $engine run --rm --network host --entrypoint vantage-session vantage:test --help | grep -q -- '--recognition'; then
  pass=$((pass + 1)); log "ok   runtime image has the session server"
else fail=$((fail + 1)); log "FAIL runtime image: vantage-session --help"; fi
# The server in the container, the CLI of this checkout outside it: a small
# database (3 models, 24 views) trains in the container, then a rendered scene
# is sent over loopback and the target must come back.
cli="${VANTAGE_BUILD_DIR:-build}/client/vantage"
if [ -x "$cli" ]; then
  work=$(mktemp -d)
  mkdir -p "$work/models"
  for m in watercan gastank cups; do "$cli" objects export "$m" --out "$work/models/$m.ply" >/dev/null; done
  "$cli" scene generate --seed 4 --objects 2 --candidates gastank cups --target watercan --models "$work/models" \
    --out "$work/scene.json" >/dev/null
  "$cli" render --scene "$work/scene.json" --models "$work/models" --out "$work/view" --azimuth-deg 200 \
    --elevation-deg 35 --distance 1.0 >/dev/null
  port=$(( 52000 + RANDOM % 1000 ))
  name="vantage-ctest-$$"
  $engine run -d --rm --name "$name" --network host -v "$work/models:/models:ro" --entrypoint vantage-recognition \
    vantage:test --listen "127.0.0.1:$port" --metrics-listen "" --models /models --viewpoints 24 >/dev/null
  if "$cli" recognize --server "127.0.0.1:$port" --wait-s 240 --camera-json "$work/view_camera.json" \
       --models "$work/models" "$work/view_depth.png" > "$work/detections.txt" 2>&1 \
     && grep -q watercan "$work/detections.txt"; then
    pass=$((pass + 1)); log "ok   server in the container finds the watercan for the CLI outside it"
  else
    fail=$((fail + 1)); log "FAIL server in the container: no watercan"; sed 's/^/    /' "$work/detections.txt"
    $engine logs "$name" 2>&1 | tail -20
  fi
  $engine stop -t 5 "$name" >/dev/null 2>&1 || true
  rm -rf "$work"
else
  log "skipping the server round trip: build $cli first"
fi
log "runtime image size: $($engine image inspect vantage:test --format '{{.Size}}' | awk '{printf "%.0f MB", $1/1e6}')"
echo "container: $pass passed, $fail failed"
log "done in $(( $(date +%s) - start )) s"
[ "$fail" -eq 0 ]
