#!/usr/bin/env bash
# End-to-end test of `vantage active-demo` against the two servers: a small
# world (3 exported built-in models, 16 training viewpoints, an observation
# model of 16 views x 2 samples), vantage-recognition and vantage-session on
# 127.0.0.1 (OS-chosen ports), the demo driving a simulated robot over gRPC
# until the session says DONE. Checks the step pictures, the printed steps and
# the final decisions, and the demo's errors. The servers are stopped by this
# script (SIGTERM; `timeout` kills them if the script dies).
#
# Usage: active_demo_test.sh VANTAGE VANTAGE_RECOGNITION VANTAGE_SESSION OUTDIR
set -u
V="$1"
RECOGNITION="$2"
SESSION="$3"
OUT="$4"
PY=/usr/bin/python3
rm -rf "$OUT" && mkdir -p "$OUT/models"
source "$(dirname "$0")/../lib/checks.sh"
SUITE="active demo"
source "$(dirname "$0")/../lib/servers.sh"

start_small_world bottles handlebottle vases

check "active-demo runs to DONE" bash -c "'$V' active-demo --recognition '$REC' --session '$SES' --seed 4 \
  --out '$OUT/demo' --models '$OUT/models' --objects 2 --max-measurements 5 --max-steps 40 --wait-s 300 \
  > '$OUT/demo.txt' 2>&1 && grep -q '^DONE after' '$OUT/demo.txt'"
sed 's/^/     /' "$OUT/demo.txt" | grep -v "cluster at" | tail -12
check "a picture per step" bash -c "n=\$(ls '$OUT/demo'/step_*.png | wc -l); \
  steps=\$(grep -c '^step ' '$OUT/demo.txt'); [ \$n -ge 2 ] && [ \$n -eq \$steps ]"
check "step pictures are RGB PNGs" is_png_rgb "$OUT/demo/step_000.png"
check "picture: camera view and belief chart side by side" png_wider_than 1240 480 "$OUT/demo/step_000.png"
check "prints each step's next view or decision" bash -c "grep -q 'next: look at object #' '$OUT/demo.txt' \
  && grep -q 'decision: object #[0-9]* is ' '$OUT/demo.txt'"
check "prints the final decisions against the ground truth" bash -c "grep -q '^decisions vs ground truth:' '$OUT/demo.txt' \
  && grep -Eq 'object #[0-9]+ \((handlebottle)\): decided handlebottle@yaw=[0-9]+ \(p = [0-9.]+\), truth handlebottle@yaw=[0-9]+: (correct|WRONG)' '$OUT/demo.txt' \
  && grep -Eq '^final: [0-9]+ of [0-9]+ objects decided' '$OUT/demo.txt'"
check "the session is closed at the end" bash -c "grep -q 'session [0-9a-f]* closed' '$OUT/session.log'"

check_fails_with "unknown class" "no model 'teapot'" "$V" active-demo --recognition "$REC" --session "$SES" \
  --out "$OUT/x" --models "$OUT/models" --class teapot --wait-s 0
check_fails_with "unknown policy" "unknown policy 'clever'" "$V" active-demo --recognition "$REC" --session "$SES" \
  --out "$OUT/x" --models "$OUT/models" --policy clever --wait-s 0
check_fails_with "no session server" "UNAVAILABLE" "$V" active-demo --recognition "$REC" --session 127.0.0.1:1 \
  --out "$OUT/x" --models "$OUT/models" --wait-s 0 --timeout-s 5
finish
