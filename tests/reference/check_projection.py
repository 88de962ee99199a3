#!/usr/bin/env python3
"""Compares lidarcast-project's range images with a NumPy transcription of the reference
implementation's projection (REFERENCE.md: yaw = -atan2(y, x), pitch = asin(z / r), floor,
clamp, points written far to near so the closest wins), on synthetic clouds that include points
on pixel borders and outside the field of view, and on the real KITTI frames when present.

Exit 0: equal; 1: differences; 77: NumPy missing (ctest counts it as skipped).
"""
import argparse
import os
import subprocess
import sys
import tempfile

try:
    import numpy as np
except ImportError:
    print("NumPy is not installed: skipping")
    sys.exit(77)

H, W, FOV_UP, FOV_DOWN = 64, 2048, 3.0, -25.0


def f32(fn, *args):
    """fn correctly rounded to float32: evaluated in float64, then rounded."""
    return fn(*(a.astype(np.float64) for a in args)).astype(np.float32)


def reference_projection(points, exact_functions=True):
    """The reference's range_projection, float32 as in its NumPy code, without a range filter.

    With exact_functions, arctan2 and arcsin are correctly rounded (lidarcast's contract);
    otherwise NumPy's own float32 versions, whose last bit depends on the build and CPU."""
    fov_up = FOV_UP / 180.0 * np.pi
    fov_down = FOV_DOWN / 180.0 * np.pi
    fov = abs(fov_down) + abs(fov_up)
    depth = np.linalg.norm(points[:, :3], 2, axis=1)
    keep = np.isfinite(depth) & (depth > 0)
    points, depth = points[keep], depth[keep]
    index = np.nonzero(keep)[0].astype(np.int32)
    x, y, z = points[:, 0], points[:, 1], points[:, 2]
    if exact_functions:
        yaw = -f32(np.arctan2, y, x)
        pitch = f32(np.arcsin, z / depth)
    else:
        yaw = -np.arctan2(y, x)
        pitch = np.arcsin(z / depth)
    proj_x = 0.5 * (yaw / np.pi + 1.0)
    proj_y = 1.0 - (pitch + abs(fov_down)) / fov
    proj_x *= W
    proj_y *= H
    proj_x = np.maximum(0, np.minimum(W - 1, np.floor(proj_x))).astype(np.int32)
    proj_y = np.maximum(0, np.minimum(H - 1, np.floor(proj_y))).astype(np.int32)
    order = np.argsort(depth, kind="stable")[::-1]
    image = np.full((H, W), -1, dtype=np.float32)
    owner = np.full((H, W), -1, dtype=np.int32)
    image[proj_y[order], proj_x[order]] = depth[order]
    owner[proj_y[order], proj_x[order]] = index[order]
    return image, owner


def synthetic_clouds(rng):
    clouds = {}
    n = 150000
    pts = rng.uniform(-60, 60, size=(n, 4)).astype(np.float32)
    pts[:, 2] *= 0.2
    clouds["uniform"] = pts
    # Points on the reference's pixel corners (column and row borders) at several ranges.
    cols = np.arange(0, W, 3)
    rows = np.arange(0, H + 1)
    cc, rr = np.meshgrid(cols, rows)
    yaw = np.pi * (1.0 - 2.0 * cc.ravel() / W)
    fov = np.deg2rad(FOV_UP - FOV_DOWN)
    pitch = (1.0 - rr.ravel() / H) * fov + np.deg2rad(FOV_DOWN)
    r = rng.uniform(2, 80, size=yaw.shape)
    border = np.stack([r * np.cos(pitch) * np.cos(yaw), r * np.cos(pitch) * np.sin(yaw),
                       r * np.sin(pitch), np.zeros_like(r)], axis=1).astype(np.float32)
    clouds["pixel_borders"] = border
    # Outside the vertical field, straight up and down, at the origin, non-finite.
    odd = rng.uniform(-20, 20, size=(2000, 4)).astype(np.float32)
    odd[:1000, 2] = np.abs(odd[:1000, 2]) * 5
    odd[1000:, 2] = -np.abs(odd[1000:, 2]) * 5
    extra = np.array([[0, 0, 5, 0], [0, 0, -5, 0], [0, 0, 0, 0], [np.nan, 1, 1, 0],
                      [1, np.inf, 1, 0], [-10, 0, 0, 0], [-10, -0.0, 0, 0]], dtype=np.float32)
    clouds["outside_fov"] = np.concatenate([odd, extra])
    return clouds


def compare(name, points, project_bin, workdir):
    scan = os.path.join(workdir, name + ".bin")
    points.astype("<f4").tofile(scan)
    subprocess.run([project_bin, "--input", scan, "--out_dir", workdir, "--png=false",
                    "--json_out", os.path.join(workdir, name + ".json")],
                   check=True, stdout=subprocess.DEVNULL)
    ours = np.load(os.path.join(workdir, name + "_range.npy"))
    ours_index = np.load(os.path.join(workdir, name + "_index.npy"))
    ref, ref_index = reference_projection(points)
    range_diff = int(np.count_nonzero(ours != ref))
    # The owner of a pixel is ambiguous only between points of exactly equal range.
    depth = np.linalg.norm(points[:, :3], 2, axis=1)
    valid = ref_index >= 0
    same_owner = np.where(valid, ours_index == ref_index, ours_index == -1)
    tie = valid & (ours_index >= 0) & (depth[np.maximum(ours_index, 0)] == ref)
    owner_diff = int(np.count_nonzero(~same_owner & ~tie))
    numpy_ref, _ = reference_projection(points, exact_functions=False)
    numpy_diff = int(np.count_nonzero(ours != numpy_ref))
    print(f"{name:16s} points {len(points):7d}  valid pixels {int(valid.sum()):7d}  "
          f"range mismatches {range_diff}  owner mismatches {owner_diff}  "
          f"(against NumPy's float32 atan2/asin: {numpy_diff} pixels)")
    return range_diff + owner_diff


def main():
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--project", required=True, help="path of lidarcast-project")
    parser.add_argument("--shared", default="", help="folder with real KITTI .bin frames")
    args = parser.parse_args()
    rng = np.random.default_rng(7)
    failures = 0
    with tempfile.TemporaryDirectory() as workdir:
        for name, points in synthetic_clouds(rng).items():
            failures += compare(name, points, args.project, workdir)
        if args.shared and os.path.isdir(args.shared):
            for frame in sorted(f for f in os.listdir(args.shared) if f.endswith(".bin")):
                points = np.fromfile(os.path.join(args.shared, frame), dtype="<f4").reshape(-1, 4)
                failures += compare("kitti_" + frame[:-4], points, args.project, workdir)
        else:
            print("real KITTI frames not found: synthetic clouds only")
    print("equal to the reference" if failures == 0 else f"{failures} differences")
    return 0 if failures == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
