#!/usr/bin/env bash
# Installs every Debian 12 package that Vantage's build, tests and benchmarks need.
# Idempotent: packages already present are skipped by apt. Run as root (or with sudo).
#
#   scripts/install-deps.sh               build + test + bench dependencies
#   scripts/install-deps.sh --container   also podman & friends for tests/container
set -euo pipefail

BUILD_PKGS=(
  build-essential cmake ninja-build ccache pkg-config git ca-certificates
  libeigen3-dev libembree-dev libbullet-dev libassimp-dev libpng-dev
  libspdlog-dev libfmt-dev libcli11-dev nlohmann-json3-dev
  protobuf-compiler libprotobuf-dev libgrpc++-dev protobuf-compiler-grpc grpc-proto prometheus-cpp-dev
  python3 python3-grpcio python3-grpc-tools python3-protobuf python3-matplotlib python3-yaml
  libpcl-dev libnanoflann-dev libsqlite3-dev
  libgtest-dev libgmock-dev libbenchmark-dev
)
CONTAINER_PKGS=(podman runc uidmap slirp4netns fuse-overlayfs debootstrap)

want=("${BUILD_PKGS[@]}")
for arg in "$@"; do
  case "$arg" in
    --container) want+=("${CONTAINER_PKGS[@]}") ;;
    -h|--help) sed -n '2,7p' "$0"; exit 0 ;;
    *) echo "install-deps: unknown option '$arg' (see --help)" >&2; exit 2 ;;
  esac
done

SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "install-deps: run as root or install sudo" >&2; exit 1; }
  SUDO=sudo
fi

missing=()
for p in "${want[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#want[@]} packages already installed"
  exit 0
fi

echo "install-deps: installing ${#missing[@]} package(s): ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q >/dev/null
if ! $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}" >/tmp/vantage-apt.log 2>&1; then
  # Find out which package(s) failed, one by one, so the message names them.
  failed=()
  for p in "${missing[@]}"; do
    $SUDO apt-get install -y -q --no-install-recommends "$p" >>/tmp/vantage-apt.log 2>&1 || failed+=("$p")
  done
  if [ ${#failed[@]} -gt 0 ]; then
    echo "install-deps: FAILED to install: ${failed[*]} (log: /tmp/vantage-apt.log)" >&2
    exit 1
  fi
fi
echo "install-deps: done"
