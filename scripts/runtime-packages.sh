#!/usr/bin/env bash
# Prints the Debian packages that provide the shared libraries the given
# binaries link (for the runtime stage of the Dockerfile). Fails naming any
# library no package provides.
set -euo pipefail
missing=0
for lib in $(ldd "$@" | awk '/=> \//{print $3}' | sort -u); do
  pkg=""
  real=$(readlink -f "$lib")
  # With merged /usr, ldd may say /lib/... where dpkg knows /usr/lib/... (or the reverse).
  for cand in "$lib" "/usr$lib" "$real" "/usr$real" "${lib#/usr}" "${real#/usr}"; do
    pkg=$(dpkg -S "$cand" 2>/dev/null | head -n 1 | cut -d: -f1) || true
    [ -n "$pkg" ] && break
  done
  if [ -z "$pkg" ]; then echo "runtime-packages: no package provides $lib" >&2; missing=1; continue; fi
  echo "$pkg"
done | sort -u
exit $missing
