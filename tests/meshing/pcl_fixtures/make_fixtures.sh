#!/usr/bin/env bash
# Remakes the PCD fixtures of pcd_test.cpp with PCL's own writer (Debian's
# pcl-tools 1.13, not a dependency of the build: run by hand, results
# committed), so that our reader is checked against files we did not write.
#   tests/meshing/pcl_fixtures/make_fixtures.sh BUILD_DIR
# scan.ply: a 150-point simulator scan (sensor frame), the reference.
# sensor_N.pcd: scan.ply through pcl_ply2pcd, then pcl_convert_pcd_ascii_binary
#   to N = 0 ascii, 1 binary, 2 binary_compressed (x y z float, identity VIEWPOINT).
# site_N.pcd: the points taken into the site frame by the scan's pose, written as
#   ascii PCD with that pose as VIEWPOINT and fields x y z (double) intensity
#   (float) ring (uint16) by the python below, then converted by PCL the same way.
# colour.ply: 40 points with uchar red, green, blue (the python below); PCL
#   packs them into its rgb field: colour_float.pcd is pcl_ply2pcd's binary
#   (rgb as F 4), colour_N.pcd its conversions (N as above; PCL writes the
#   ascii rgb as a uint32); colour_alpha_N.pcd the same from a PLY with an
#   alpha of 255 too (an rgba field, U 4).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
build=${1:?usage: make_fixtures.sh BUILD_DIR}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$build/tools/atlas" simulate --at 4,8,20 --points 150 --out "$work" >/dev/null
cp "$work/scan_000.ply" "$here/scan.ply"
python3 - "$work" <<'PY'
import json, struct, sys
d = sys.argv[1]
b = open(f"{d}/scan_000.ply", "rb").read()
h = b.index(b"end_header\n") + len("end_header\n")
n = int([l for l in b[:h].decode().split("\n") if l.startswith("element vertex")][0].split()[2])
pts = [struct.unpack_from("<3f", b, h + 12 * i) for i in range(n)]
m = json.load(open(f"{d}/scan_000.json"))
t, (w, x, y, z) = m["pose"]["t"], m["pose"]["q"]
R = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
out = ["# .PCD v0.7 - Point Cloud Data file format", "VERSION 0.7",
       "FIELDS x y z intensity ring", "SIZE 8 8 8 4 2", "TYPE F F F F U", "COUNT 1 1 1 1 1",
       f"WIDTH {n}", "HEIGHT 1", "VIEWPOINT " + " ".join(repr(v) for v in t + m["pose"]["q"]),
       f"POINTS {n}", "DATA ascii"]
for i, p in enumerate(pts):
    pw = [sum(R[r][c] * p[c] for c in range(3)) + t[r] for r in range(3)]
    out.append(" ".join(repr(v) for v in pw) + f" {i * 0.5} {i % 16}")
open(f"{d}/site_ascii.pcd", "w").write("\n".join(out) + "\n")
PY
pcl_ply2pcd -format 1 "$work/scan_000.ply" "$work/from_ply.pcd" >/dev/null
for mode in 0 1 2; do
  pcl_convert_pcd_ascii_binary "$work/from_ply.pcd" "$here/sensor_$mode.pcd" "$mode" >/dev/null
  pcl_convert_pcd_ascii_binary "$work/site_ascii.pcd" "$here/site_$mode.pcd" "$mode" >/dev/null
done
python3 - "$work" <<'PY'
import struct, sys
d = sys.argv[1]
for name, alpha in (("rgb", False), ("rgba", True)):
    n = 40
    props = "".join(f"property uchar {c}\n" for c in ("red", "green", "blue") + (("alpha",) if alpha else ()))
    b = (f"ply\nformat binary_little_endian 1.0\nelement vertex {n}\nproperty float x\n"
         f"property float y\nproperty float z\n{props}end_header\n").encode()
    for i in range(n):
        rgb = ((i * 37) % 256, (i * 91) % 256, (255 - i * 5) % 256)
        b += struct.pack("<3f", 2.0 + 0.25 * i, -1.0 + 0.05 * i, -0.5) + bytes(rgb + ((255,) if alpha else ()))
    open(f"{d}/{name}.ply", "wb").write(b)
PY
cp "$work/rgb.ply" "$here/colour.ply"
pcl_ply2pcd -format 1 "$work/rgb.ply" "$here/colour_float.pcd" >/dev/null
pcl_ply2pcd -format 1 "$work/rgba.ply" "$work/rgba.pcd" >/dev/null
for mode in 0 1 2; do
  pcl_convert_pcd_ascii_binary "$here/colour_float.pcd" "$here/colour_$mode.pcd" "$mode" >/dev/null
  pcl_convert_pcd_ascii_binary "$work/rgba.pcd" "$here/colour_alpha_$mode.pcd" "$mode" >/dev/null
done
