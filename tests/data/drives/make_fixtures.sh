#!/usr/bin/env bash
# Makes the PCD and PLY fixtures of tests/drive with the Point Cloud Library's own writers
# (Debian's pcl-tools, which the build does not need): a Velodyne-like cloud with x, y, z,
# intensity, ring (uint16) and time fields, some points NaN and some at (0, 0, 0) (no return),
# written by PCL as ascii, binary and binary_compressed PCD and as ascii and binary PLY.
#   apt-get install pcl-tools && bash tests/data/drives/make_fixtures.sh
set -euo pipefail
cd "$(dirname "$0")"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
/usr/bin/python3 - "$tmp/source.pcd" <<'PY'
import math, sys
rows = []
for ring in range(4):
    for k in range(60):
        a = 2 * math.pi * k / 60
        r = 5.0 + ring + 0.25 * math.sin(3 * a)
        rows.append((r * math.cos(a), r * math.sin(a), -1.0 + 0.2 * ring, (ring * 60 + k) % 256,
                     ring, 1e-4 * k))
rows[7] = (float("nan"),) * 3 + rows[7][3:]
rows[8] = (0.0, 0.0, 0.0) + rows[8][3:]
with open(sys.argv[1], "w") as f:
    f.write("# .PCD v0.7 - Point Cloud Data file format\nVERSION 0.7\n"
            "FIELDS x y z intensity ring time\nSIZE 4 4 4 4 2 4\nTYPE F F F F U F\n"
            "COUNT 1 1 1 1 1 1\nWIDTH %d\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS %d\n"
            "DATA ascii\n" % (len(rows), len(rows)))
    for x, y, z, i, ring, t in rows:
        f.write("%.6f %.6f %.6f %d %d %.6f\n" % (x, y, z, i, ring, t))
PY
pcl_convert_pcd_ascii_binary "$tmp/source.pcd" velodyne_ascii.pcd 0 6 >/dev/null 2>&1
pcl_convert_pcd_ascii_binary "$tmp/source.pcd" velodyne_binary.pcd 1 >/dev/null 2>&1
pcl_convert_pcd_ascii_binary "$tmp/source.pcd" velodyne_binary_compressed.pcd 2 >/dev/null 2>&1
pcl_pcd2ply -format 0 velodyne_binary.pcd velodyne_ascii.ply >/dev/null
pcl_pcd2ply -format 1 velodyne_binary.pcd velodyne_binary.ply >/dev/null
ls -l velodyne_*
