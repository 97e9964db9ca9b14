#!/usr/bin/env bash
# End-to-end test of `vantage interactive-demo` against the two servers: the
# world of the demo (the impact wrench and the clutter and occluder models
# client/active_demo_world.cpp draws from, exported from the built-in
# database; 16 training viewpoints, an observation model of 16 views x 2
# samples), vantage-recognition and vantage-session on 127.0.0.1 (OS-chosen
# ports), the demo pushing 3 times with a small filter (100 particles, 8
# candidates). Checks the step pictures, the plot, steps.json, the printed
# steps, and an error. The servers are stopped by this script (SIGTERM;
# `timeout` kills them if the script dies).
#
# Usage: interactive_demo_test.sh VANTAGE VANTAGE_RECOGNITION VANTAGE_SESSION OUTDIR
set -u
V="$1"
RECOGNITION="$2"
SESSION="$3"
OUT="$4"
PY=/usr/bin/python3
PUSHES=3
rm -rf "$OUT" && mkdir -p "$OUT/models"
source "$(dirname "$0")/../lib/checks.sh"
SUITE="interactive demo"
source "$(dirname "$0")/../lib/servers.sh"

# MakeInteractiveDemoWorld: the target, its clutter candidates (the occluders are among them).
start_small_world impactwrench bottles cups vases bathroomkit brush glasses heavyranch spraybottle apples

# The policy is checked before anything is connected to.
check_fails_with "unknown policy" "--policy: unknown policy 'nonsense'" "$V" interactive-demo --recognition "$REC" \
  --session "$SES" --out "$OUT/x" --models "$OUT/models" --policy nonsense --wait-s 0

check "interactive-demo runs $PUSHES pushes" bash -c "'$V' interactive-demo --recognition '$REC' --session '$SES' \
  --seed 2 --pushes $PUSHES --particles 100 --candidates 8 --out '$OUT/demo' --models '$OUT/models' --wait-s 300 \
  > '$OUT/demo.txt' 2>&1"
sed 's/^/     /' "$OUT/demo.txt" | tail -24
check "a picture per step" bash -c "n=\$(ls '$OUT/demo'/step_*.png | wc -l); \
  steps=\$(grep -c '^step ' '$OUT/demo.txt'); [ \$n -eq $((PUSHES + 1)) ] && [ \$n -eq \$steps ]"
check "step pictures are RGB PNGs" is_png_rgb "$OUT/demo/step_000.png"
check "picture: camera view and top view side by side" png_wider_than 1040 480 "$OUT/demo/step_000.png"
check "pose_error.png is an RGB PNG" is_png_rgb "$OUT/demo/pose_error.png"
check "steps.json: a step per view, an entry per push, errors against the truth" "$PY" - "$OUT/demo/steps.json" "$PUSHES" <<'PYEOF'
import json, math, sys
d = json.load(open(sys.argv[1]))
pushes = int(sys.argv[2])
assert d["policy"] == "information-gain" and d["rollout_world"] == "scene model", d
assert len(d["steps"]) == pushes + 1, len(d["steps"])
assert len(d["pushes"]) == pushes, len(d["pushes"])
for s in d["steps"]:
    for k in ("position_error_cm", "orientation_error_deg", "core_position_sd_m"):
        assert math.isfinite(s[k]) and s[k] >= 0, (k, s)
for p in d["pushes"]:
    assert abs(math.hypot(*p["direction_W"]) - 1) < 1e-6, p
    assert p["evaluated"] >= 1 and p["candidates"] == 8, p
PYEOF
check "prints each push and the belief after it" bash -c "
  [ \$(grep -Ec '^push +[0-9]+: contact \([-+0-9., ]+\) m, direction .*expected gain [0-9.]+ nats, [0-9]+ of 8 candidates evaluated' '$OUT/demo.txt') -eq $PUSHES ] \
  && [ \$(grep -Ec 'belief: mean at .* error [0-9.]+ cm, [0-9.]+ deg; core sd .* converged (yes|no)' '$OUT/demo.txt') -eq $((PUSHES + 1)) ] \
  && [ \$(grep -c 'executed on the ground truth' '$OUT/demo.txt') -eq $PUSHES ] \
  && grep -Eq '^final: position error [0-9.]+ -> [0-9.]+ cm, orientation error [0-9.]+ -> [0-9.]+ deg after $PUSHES pushes' '$OUT/demo.txt'"
check "the session is closed at the end" bash -c "grep -q 'session [0-9a-f]* closed' '$OUT/session.log'"
finish
