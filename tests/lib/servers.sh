# Shared helpers for the end-to-end tests that start servers. Source it after
# tests/lib/checks.sh, with OUT (a folder for logs), PY (python3) and SUITE
# (the name in the summary line) set. It defines:
#   start NAME BINARY ARGS...  runs a server on 127.0.0.1 port 0 (killed after
#                              900 s by `timeout`, and by SIGTERM when the
#                              script exits) and sets ADDR from its port file
#   start_small_world MODEL... exports the models to $OUT/models and starts a
#                              recognition and a session server on them with
#                              small, fast settings; sets REC and SES (needs
#                              V, RECOGNITION, SESSION)
#   finish                     prints the summary and exits (0: no failure)
#   is_png_rgb FILE            an 8-bit RGB PNG
is_png_rgb() { [ "$(od -An -tx1 -j24 -N2 "$1" | tr -d ' ')" = "0802" ]; }   # bit depth 8, colour type 2
#   png_wider_than W H FILE    a PNG more than W pixels wide and exactly H high
png_wider_than() {
  local w h
  w=$((16#$(od -An -tx1 -j16 -N4 "$3" | tr -d ' \n')))
  h=$((16#$(od -An -tx1 -j20 -N4 "$3" | tr -d ' \n')))
  [ "$w" -gt "$1" ] && [ "$h" -eq "$2" ] || { echo "     $3 is ${w}x${h}"; return 1; }
}
finish() {
  echo
  echo "$SUITE: $pass passed, $fail failed"
  [ "$fail" -eq 0 ]
  exit $?
}
PIDS=()
trap 'for p in "${PIDS[@]}"; do kill -TERM "$p" 2>/dev/null; done' EXIT
start() {
  local name="$1" bin="$2"; shift 2
  timeout -s TERM 900 "$bin" --listen 127.0.0.1:0 --metrics-listen "" --port-file "$OUT/$name.port.json" "$@" \
    >"$OUT/$name.log" 2>&1 &
  PIDS+=($!)
  for _ in $(seq 300); do [ -s "$OUT/$name.port.json" ] && break; sleep 0.1; done
  if [ ! -s "$OUT/$name.port.json" ]; then
    fail=$((fail + 1)); echo "FAIL $name did not start"; sed 's/^/     /' "$OUT/$name.log"; finish
  fi
  ADDR=$($PY -c "import json; print(json.load(open('$OUT/$name.port.json'))['address'])")
  echo "     $name at $ADDR"
}
start_small_world() {
  for m in "$@"; do
    check "export $m" "$V" objects export "$m" --out "$OUT/models/$m.ply"
  done
  local world=(--models "$OUT/models" --viewpoints 16 --cache-dir "$OUT/cache" --threads 2)
  start recognition "$RECOGNITION" "${world[@]}"
  REC="$ADDR"
  start session "$SESSION" "${world[@]}" --recognition "$REC" --obs-views 16 --obs-samples 2 --pomdp-backups 1500
  SES="$ADDR"
}
