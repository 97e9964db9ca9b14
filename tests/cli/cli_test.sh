#!/usr/bin/env bash
# End-to-end test of the `vantage` CLI: every command of the foundation, and
# its errors. Usage: cli_test.sh PATH/TO/vantage OUTDIR
set -u
V="$1"
OUT="$2"
rm -rf "$OUT" && mkdir -p "$OUT"
source "$(dirname "$0")/../lib/checks.sh"
is_png16_grey() { [ "$(od -An -tx1 -j24 -N2 "$1" | tr -d ' ')" = "1000" ]; }   # bit depth 16, colour type 0
is_png_rgb() { [ "$(od -An -tx1 -j24 -N2 "$1" | tr -d ' ')" = "0802" ]; }

check "objects list shows 22 models" bash -c "'$V' objects list | grep -q '^22 models'"
check "objects list has the watercan" bash -c "'$V' objects list | grep -q '^watercan '"
for ext in ply obj stl; do
  check "objects export watercan .$ext" "$V" objects export watercan --out "$OUT/watercan.$ext"
  check "exported .$ext is not empty" test -s "$OUT/watercan.$ext"
done
check "user meshes as a database" bash -c "mkdir -p '$OUT/models' && cp '$OUT/watercan.ply' '$OUT/models/mycan.ply' && '$V' objects list --models '$OUT/models' | grep -q '^mycan '"

check "scene generate" "$V" scene generate --seed 3 --objects 6 --target watercan --target-yaw-deg 40 --occluders 1 --out "$OUT/a.json"
check "scene generate again" "$V" scene generate --seed 3 --objects 6 --target watercan --target-yaw-deg 40 --occluders 1 --out "$OUT/b.json"
check "same seed, identical scene file" cmp "$OUT/a.json" "$OUT/b.json"
check "scene from user meshes" "$V" scene generate --seed 1 --objects 3 --models "$OUT/models" --out "$OUT/user.json"

check "render" "$V" render --scene "$OUT/a.json" --out "$OUT/view" --noise structured-light --threads 2
for f in depth.png depth_preview.png label.png label_preview.png cloud.pcd cloud.ply camera.json; do
  check "render wrote $f" test -s "$OUT/view_$f"
done
check "depth PNG is 16-bit grey" is_png16_grey "$OUT/view_depth.png"
check "label PNG is 16-bit grey" is_png16_grey "$OUT/view_label.png"
check "preview is RGB" is_png_rgb "$OUT/view_depth_preview.png"
check "PCD is organised 640x480" bash -c "grep -a -q '^WIDTH 640' '$OUT/view_cloud.pcd' && grep -a -q '^HEIGHT 480' '$OUT/view_cloud.pcd'"
check "render with intrinsics and a camera pose" "$V" render --scene "$OUT/a.json" --out "$OUT/small" --width 160 --height 120 --camera-pose -1 0 0.8 0.6 -0.6 0.37 -0.37
check "render of a user-mesh scene" "$V" render --scene "$OUT/user.json" --out "$OUT/user"

check_fails_with "unknown model" "no object model named 'teapot'" "$V" objects export teapot --out "$OUT/t.ply"
check_fails_with "bad export extension" ".ply, .obj or .stl" "$V" objects export pan --out "$OUT/pan.xyz"
check_fails_with "missing scene file" "does not exist" "$V" render --scene "$OUT/none.json" --out "$OUT/x"
echo '{"format":"vantage.scene","version":1,"objects":[{"model":"pan"}]}' > "$OUT/corrupt.json"
check_fails_with "corrupt scene file" "corrupt.json" "$V" render --scene "$OUT/corrupt.json" --out "$OUT/x"
echo '{"format":"vantage.scene","version":1,"objects":[]}' > "$OUT/empty.json"
check_fails_with "empty scene" "scene has no objects" "$V" render --scene "$OUT/empty.json" --out "$OUT/x"
check_fails_with "zero focal length" "camera.fx_px" "$V" render --scene "$OUT/a.json" --out "$OUT/x" --fx 0
check_fails_with "zero image size" "camera.width_px" "$V" render --scene "$OUT/a.json" --out "$OUT/x" --width 0
check_fails_with "unknown noise model" "unknown noise model" "$V" render --scene "$OUT/a.json" --out "$OUT/x" --noise pink
check_fails_with "missing mesh directory" "does not exist" "$V" objects list --models "$OUT/nowhere"
printf 'ply\nformat ascii 1.0\nelement vertex 3\ngarbage\n' > "$OUT/models/broken.ply"
check_fails_with "corrupt mesh file" "broken.ply" "$V" objects list --models "$OUT/models"

check "objects gallery" bash -c "'$V' objects gallery --out '$OUT/gallery.png' --size 64 && test -s '$OUT/gallery.png'"
check "demo" "$V" demo --out "$OUT/demo" --views 2 --seed 5
check "demo overview" is_png_rgb "$OUT/demo/overview.png"

echo
echo "cli: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
