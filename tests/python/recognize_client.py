#!/usr/bin/python3
"""Example Python client of vantage.v1.RecognitionService.

Sends a 16-bit depth PNG (millimetres, 0 = no return) to a vantage-recognition
server and prints the detections; optionally writes the response as JSON (proto
field names, the same form as `vantage recognize --json`).

Runs on Debian's Python gRPC stack (python3-grpcio, python3-protobuf): use
/usr/bin/python3. The stubs are generated at build time into BUILD/python
(CMake target vantage_python_stubs); pass that directory with --stubs or in
$VANTAGE_PYTHON_STUBS.

  /usr/bin/python3 tests/python/recognize_client.py --stubs build/python \\
      --server 127.0.0.1:50051 view_depth.png --camera-json view_camera.json
"""

import argparse
import json
import os
import struct
import sys
import time
import zlib


def read_depth_png(path):
    """(width, height, bytes of little-endian uint16 millimetres) of a 16-bit grey PNG."""
    with open(path, "rb") as f:
        data = f.read()
    if data[:8] != b"\x89PNG\r\n\x1a\n":
        raise ValueError(f"{path} is not a PNG file")
    pos, idat, header = 8, [], None
    while pos < len(data):
        (length,) = struct.unpack(">I", data[pos:pos + 4])
        kind = data[pos + 4:pos + 8]
        body = data[pos + 8:pos + 8 + length]
        pos += 12 + length
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
    width, height, bits, colour, _, _, interlace = header
    if bits != 16 or colour != 0 or interlace != 0:
        raise ValueError(f"{path} is not a non-interlaced 16-bit grey depth PNG")
    raw = zlib.decompress(b"".join(idat))
    bpp, stride = 2, width * 2
    out = bytearray(height * stride)
    prev = bytearray(stride)
    for v in range(height):
        base = v * (stride + 1)
        ftype = raw[base]
        line = bytearray(raw[base + 1:base + 1 + stride])
        if ftype == 1:  # Sub
            for i in range(bpp, stride):
                line[i] = (line[i] + line[i - bpp]) & 0xFF
        elif ftype == 2:  # Up
            for i in range(stride):
                line[i] = (line[i] + prev[i]) & 0xFF
        elif ftype == 3:  # Average
            for i in range(stride):
                left = line[i - bpp] if i >= bpp else 0
                line[i] = (line[i] + ((left + prev[i]) >> 1)) & 0xFF
        elif ftype == 4:  # Paeth
            for i in range(stride):
                a = line[i - bpp] if i >= bpp else 0
                b = prev[i]
                c = prev[i - bpp] if i >= bpp else 0
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                pred = a if (pa <= pb and pa <= pc) else (b if pb <= pc else c)
                line[i] = (line[i] + pred) & 0xFF
        elif ftype != 0:
            raise ValueError(f"{path}: unknown PNG filter {ftype}")
        out[v * stride:(v + 1) * stride] = line
        prev = line
    # PNG stores 16-bit samples big-endian; the API wants little-endian.
    swapped = bytearray(len(out))
    swapped[0::2] = out[1::2]
    swapped[1::2] = out[0::2]
    return width, height, bytes(swapped)


def wait_for_serving(grpc, health_pb2, health_pb2_grpc, channel, timeout_s):
    stub = health_pb2_grpc.HealthStub(channel)
    end = time.monotonic() + timeout_s
    last = "no answer"
    while True:
        try:
            r = stub.Check(health_pb2.HealthCheckRequest(service="vantage.v1.RecognitionService"), timeout=2)
            if r.status == health_pb2.HealthCheckResponse.SERVING:
                return
            last = health_pb2.HealthCheckResponse.ServingStatus.Name(r.status)
        except grpc.RpcError as e:
            last = f"{e.code().name}: {e.details()}"
        if time.monotonic() >= end:
            raise TimeoutError(f"the server did not report SERVING within {timeout_s} s (last: {last})")
        time.sleep(0.1)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("depth_png", help="16-bit grey depth PNG, millimetres, 0 = no return")
    ap.add_argument("--server", default="127.0.0.1:50051", help="server address HOST:PORT")
    ap.add_argument("--stubs", default=os.environ.get("VANTAGE_PYTHON_STUBS", ""),
                    help="directory of the generated stubs (BUILD/python)")
    ap.add_argument("--camera-json", help="camera file of `vantage render` (intrinsics and X_WC)")
    ap.add_argument("--fx", type=float, help="focal length x, pixels (default: Asus Xtion, 525 at 640 px)")
    ap.add_argument("--fy", type=float)
    ap.add_argument("--cx", type=float)
    ap.add_argument("--cy", type=float)
    ap.add_argument("--only", nargs="*", default=[], help="report only these models (model_filter)")
    ap.add_argument("--json", help="write the response here as JSON (proto field names)")
    ap.add_argument("--wait-s", type=float, default=0, help="first wait for SERVING this long (0 = do not wait)")
    ap.add_argument("--timeout-s", type=float, default=60, help="deadline of the call, seconds")
    args = ap.parse_args()

    if args.stubs:
        sys.path.insert(0, args.stubs)
    try:
        import grpc
        from google.protobuf import json_format
        import health_pb2
        import health_pb2_grpc
        from vantage.v1 import recognition_pb2, recognition_pb2_grpc
    except ImportError as e:
        sys.exit(f"recognize_client: {e} (run with /usr/bin/python3 and --stubs BUILD/python)")

    width, height, depth_mm = read_depth_png(args.depth_png)
    request = recognition_pb2.RecognizeRequest()
    image = request.depth_image
    k = image.intrinsics
    # The Asus Xtion's intrinsics scaled to the image, then the camera file, then the flags.
    k.width_px, k.height_px = width, height
    k.fx_px = k.fy_px = 525.0 * width / 640.0
    k.cx_px, k.cy_px = (width - 1) / 2.0, (height - 1) / 2.0
    if args.camera_json:
        with open(args.camera_json) as f:
            cam = json.load(f)
        i = cam["intrinsics"]
        if (i["width_px"], i["height_px"]) != (width, height):
            sys.exit(f"recognize_client: --camera-json is {i['width_px']}x{i['height_px']}, the image {width}x{height}")
        k.fx_px, k.fy_px, k.cx_px, k.cy_px = i["fx_px"], i["fy_px"], i["cx_px"], i["cy_px"]
        if "X_WC" in cam:
            pose = image.X_WC
            pose.parent_frame, pose.child_frame = "world", "camera"
            p, q = cam["X_WC"]["p_m"], cam["X_WC"]["q_wxyz"]
            pose.translation_m.x, pose.translation_m.y, pose.translation_m.z = p
            pose.rotation.w, pose.rotation.x, pose.rotation.y, pose.rotation.z = q
    for name in ("fx", "fy", "cx", "cy"):
        if getattr(args, name) is not None:
            setattr(k, name + "_px", getattr(args, name))
    image.depth_mm_u16 = depth_mm
    request.model_filter.extend(args.only)

    channel = grpc.insecure_channel(args.server, options=[("grpc.max_receive_message_length", 64 << 20)])
    if args.wait_s > 0:
        try:
            wait_for_serving(grpc, health_pb2, health_pb2_grpc, channel, args.wait_s)
        except TimeoutError as e:
            sys.exit(f"recognize_client: {args.server}: {e}")
    stub = recognition_pb2_grpc.RecognitionServiceStub(channel)
    t0 = time.monotonic()
    try:
        response = stub.Recognize(request, timeout=args.timeout_s if args.timeout_s > 0 else None)
    except grpc.RpcError as e:
        sys.exit(f"recognize_client: Recognize on {args.server}: {e.code().name}: {e.details()}")
    ms = 1000 * (time.monotonic() - t0)

    print(f"{args.depth_png}: {width}x{height}, {ms:.1f} ms round trip")
    print(f"{len(response.detections)} detection(s); table {'found' if response.table_found else 'NOT found'}; "
          f"database {response.database_id}")
    for n, d in enumerate(response.detections):
        t, q = d.X_CO.translation_m, d.X_CO.rotation
        print(f"  [{n}] {d.model:<14} score {d.score:.0f} px  support {d.support_fraction:.2f}  "
              f"vp-tree {d.vp_tree_score:.3f}  cluster {d.cluster}  view {d.view_index}")
        print(f"      X_CO ({d.X_CO.parent_frame} -> {d.X_CO.child_frame}): p = ({t.x:+.4f}, {t.y:+.4f}, {t.z:+.4f}) m, "
              f"q_wxyz = ({q.w:+.4f}, {q.x:+.4f}, {q.y:+.4f}, {q.z:+.4f})")
        # X_CM: the same pose in the frame of the model's own mesh file.
        for name in ("X_WO", "X_CM", "X_WM"):
            if d.HasField(name):
                p = getattr(d, name)
                t, q = p.translation_m, p.rotation
                print(f"      {name} ({p.parent_frame} -> {p.child_frame}): p = ({t.x:+.4f}, {t.y:+.4f}, {t.z:+.4f}) m, "
                      f"q_wxyz = ({q.w:+.4f}, {q.x:+.4f}, {q.y:+.4f}, {q.z:+.4f})")
    if args.json:
        with open(args.json, "w") as f:
            f.write(json_format.MessageToJson(response, preserving_proto_field_name=True,
                                              including_default_value_fields=True))
            f.write("\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
