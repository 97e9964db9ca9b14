# Shared helpers for the shell end-to-end tests. Source it after setting OUT
# (a folder for logs); it defines pass/fail counters and:
#   check NAME COMMAND...                 the command must succeed
#   check_fails_with NAME TEXT COMMAND... it must exit non-zero and print TEXT
pass=0
fail=0
check() {
  local name="$1"; shift
  if "$@" >"$OUT/last.log" 2>&1; then pass=$((pass + 1)); echo "ok   $name"
  else fail=$((fail + 1)); echo "FAIL $name"; sed 's/^/     /' "$OUT/last.log"; fi
}
check_fails_with() {
  local name="$1" text="$2"; shift 2
  if "$@" >"$OUT/last.log" 2>&1; then fail=$((fail + 1)); echo "FAIL $name (succeeded)"
  elif grep -qF -- "$text" "$OUT/last.log"; then pass=$((pass + 1)); echo "ok   $name"
  else fail=$((fail + 1)); echo "FAIL $name (no '$text' in output)"; sed 's/^/     /' "$OUT/last.log"; fi
}
