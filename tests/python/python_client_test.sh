#!/usr/bin/env bash
# End-to-end test of the recognition clients: `vantage train` builds a small
# database, vantage-recognition serves it on 127.0.0.1 (OS-chosen port), and
# the C++ CLI (`vantage recognize`, `vantage models`) and the Python example
# client (tests/python/recognize_client.py on /usr/bin/python3) must get the
# same detections for the same depth image. The server is stopped by this
# script (SIGTERM; `timeout` kills it if the script dies).
#
# Usage: python_client_test.sh VANTAGE VANTAGE_RECOGNITION PYTHON_STUBS_DIR OUTDIR
set -u
V="$1"
SERVER="$2"
STUBS="$3"
OUT="$4"
HERE="$(cd "$(dirname "$0")" && pwd)"
PY=/usr/bin/python3
rm -rf "$OUT" && mkdir -p "$OUT/models"
source "$HERE/../lib/checks.sh"
finish() {
  echo
  echo "python client: $pass passed, $fail failed"
  [ "$fail" -eq 0 ]
  exit $?
}

for m in cups gastank watercan; do
  check "export $m" "$V" objects export "$m" --out "$OUT/models/$m.ply"
done
check "vantage train" bash -c "'$V' train --models '$OUT/models' --out '$OUT/db.vdb' --viewpoints 32 --threads 2 > '$OUT/train.log' && grep -q '100%' '$OUT/train.log' && grep -q '96 templates' '$OUT/train.log'"
check "scene generate" "$V" scene generate --seed 101 --objects 2 --candidates cups gastank --target watercan \
  --models "$OUT/models" --out "$OUT/scene.json"
check "render" "$V" render --scene "$OUT/scene.json" --out "$OUT/view" --azimuth-deg 197 --elevation-deg 34 \
  --distance 1.0 --look-at 0 0 0.1

# The server, on a port the OS picks; killed by `timeout` at the latest.
timeout -s TERM 600 "$SERVER" --listen 127.0.0.1:0 --metrics-listen "" --models "$OUT/models" \
  --database "$OUT/db.vdb" --cache-dir "" --port-file "$OUT/port.json" >"$OUT/server.log" 2>&1 &
SERVER_PID=$!
trap 'kill -TERM $SERVER_PID 2>/dev/null' EXIT
for _ in $(seq 300); do [ -s "$OUT/port.json" ] && break; sleep 0.1; done
if [ ! -s "$OUT/port.json" ]; then
  fail=$((fail + 1)); echo "FAIL the server did not start"; sed 's/^/     /' "$OUT/server.log"; finish
fi
ADDR=$($PY -c "import json; print(json.load(open('$OUT/port.json'))['address'])")
echo "     server at $ADDR"

check "vantage models" bash -c "'$V' models --server '$ADDR' --wait-s 120 > '$OUT/models.txt' && grep -q '^3 models, 96 templates' '$OUT/models.txt' && grep -q '^watercan ' '$OUT/models.txt'"
check "vantage recognize (C++ client)" "$V" recognize --server "$ADDR" "$OUT/view_depth.png" \
  --camera-json "$OUT/view_camera.json" --json "$OUT/cpp.json" --out "$OUT/detections.png" --models "$OUT/models"
check "detections picture" test -s "$OUT/detections.png"
check "python client" "$PY" "$HERE/recognize_client.py" --stubs "$STUBS" --server "$ADDR" "$OUT/view_depth.png" \
  --camera-json "$OUT/view_camera.json" --json "$OUT/py.json" --wait-s 30
check "same detections from C++ and Python, watercan found at its pose" "$PY" - "$OUT/cpp.json" "$OUT/py.json" <<'EOF'
import json, math, sys
cpp, py = (json.load(open(p)) for p in sys.argv[1:3])
assert cpp["database_id"] == py["database_id"] != "", (cpp["database_id"], py["database_id"])
assert cpp["detections"] == py["detections"], "the detections differ"
assert cpp["clusters"] == py["clusters"], "the cluster rankings differ"
cans = [d for d in py["detections"] if d["model"] == "watercan"]
assert cans, "no watercan detected"
t = cans[0]["X_WO"]["translation_m"]  # the scene puts the watercan at the world origin, yaw 0
assert math.hypot(t["x"], t["y"]) < 0.02, t
print(len(py["detections"]), "identical detections")
EOF
check "BOP CSV, two images" bash -c "rm -f '$OUT/bop.csv' && for im in 0 1; do '$V' recognize --server '$ADDR' '$OUT/view_depth.png' --camera-json '$OUT/view_camera.json' --bop-csv '$OUT/bop.csv' --bop-scene-id 7 --bop-image-id \$im > /dev/null || exit 1; done"
check "BOP CSV reads back: header, one row per detection, the watercan's X_CM in mm" "$PY" - "$OUT/bop.csv" "$OUT/cpp.json" <<'EOF'
import csv, json, sys
rows = list(csv.DictReader(open(sys.argv[1])))
cpp = json.load(open(sys.argv[2]))
dets = cpp["detections"]
assert list(rows[0].keys()) == ["scene_id", "im_id", "obj_id", "score", "R", "t", "time"], rows[0].keys()
assert len(rows) == 2 * len(dets), (len(rows), len(dets))
assert [r["im_id"] for r in rows] == ["0"] * len(dets) + ["1"] * len(dets)
ids = {"cups": 1, "gastank": 2, "watercan": 3}  # 1 + the index in ListModels
for r, d in zip(rows, dets + dets):
    assert r["scene_id"] == "7" and int(r["obj_id"]) == ids[d["model"]], (r, d["model"])
    R = [float(x) for x in r["R"].split()]
    t = [float(x) for x in r["t"].split()]
    assert len(R) == 9 and len(t) == 3 and float(r["time"]) > 0
    for i in range(3):  # rows of a rotation: unit length, orthogonal
        for j in range(3):
            dot = sum(R[3 * i + k] * R[3 * j + k] for k in range(3))
            assert abs(dot - (i == j)) < 1e-6, (i, j, dot)
    p = d["X_CM"]["translation_m"]
    assert all(abs(a - 1000 * p[k]) < 0.01 for a, k in zip(t, "xyz")), (t, p)
print(len(rows), "rows")
EOF
check "organised .pcd cloud finds the watercan" bash -c "'$V' recognize --server '$ADDR' '$OUT/view_cloud.pcd' --camera-json '$OUT/view_camera.json' | grep -q '] watercan '"
check "unorganised .ply cloud finds the watercan" bash -c "'$V' recognize --server '$ADDR' '$OUT/view_cloud.ply' --camera-json '$OUT/view_camera.json' | grep -q '] watercan '"
check_fails_with "unknown model from the CLI" "NOT_FOUND: model_filter[0]" "$V" recognize --server "$ADDR" \
  "$OUT/view_depth.png" --only teapot
check_fails_with "unknown model from Python" "NOT_FOUND: model_filter[0]" "$PY" "$HERE/recognize_client.py" \
  --stubs "$STUBS" --server "$ADDR" "$OUT/view_depth.png" --only teapot
check "server reflection lists the service" bash -c "$PY -m grpc_tools.protoc -I/usr/share/grpc-proto/grpc/reflection/v1alpha --python_out='$OUT' --grpc_python_out='$OUT' /usr/share/grpc-proto/grpc/reflection/v1alpha/reflection.proto && $PY - '$OUT' '$ADDR' <<'EOF'
import sys
sys.path.insert(0, sys.argv[1])
import grpc, reflection_pb2 as r, reflection_pb2_grpc as g
stub = g.ServerReflectionStub(grpc.insecure_channel(sys.argv[2]))
answers = stub.ServerReflectionInfo(iter([r.ServerReflectionRequest(list_services='')]), timeout=10)
names = [s.name for a in answers for s in a.list_services_response.service]
assert 'vantage.v1.RecognitionService' in names and 'grpc.health.v1.Health' in names, names
EOF"
check_fails_with "no server there" "UNAVAILABLE" "$V" models --server 127.0.0.1:1 --timeout-s 5

kill -TERM $SERVER_PID
code=0
wait $SERVER_PID || code=$?
trap - EXIT
check "server stops on SIGTERM with exit code 0 (got $code)" test "$code" -eq 0
check "server log says SERVING and stopped" bash -c "grep -q 'SERVING: 3 models' '$OUT/server.log' && grep -q 'stopped$' '$OUT/server.log'"
finish
