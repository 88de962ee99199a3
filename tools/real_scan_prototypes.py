#!/usr/bin/env python3
"""NumPy prototypes of baseline variants on real KITTI windows at 64 x 2048, as measured for the
docs/TRAINING.md, "Real scans": constant velocity, ray tracing, hole filling and two oracles that bound
what a better mask alone could give, hole filling and its oracle.
Needs NumPy and SciPy (python3-scipy).

  python3 tools/real_scan_prototypes.py [--sequence DIR] [--windows 14-41:3]
  python3 tools/real_scan_prototypes.py --ring_spread [--sequence DIR]

DIR is a KITTI sequence folder (velodyne/, poses.txt, calib.txt). Windows are first past frames
(P = F = 5), "a-b:step". Prints the mean Chamfer distance (m^2) per step and method.
"""
import argparse

import numpy as np
from scipy.spatial import cKDTree

H, W = 64, 2048
UP, DOWN = np.radians(3.0), np.radians(-25.0)
FOV = abs(UP) + abs(DOWN)


def project(points):
    """Range image, closest point per pixel; points outside the vertical field of view dropped."""
    r = np.linalg.norm(points[:, :3], axis=1)
    ok = r > 0
    points, r = points[ok], r[ok]
    yaw = -np.arctan2(points[:, 1], points[:, 0])
    pitch = np.arcsin(np.clip(points[:, 2] / r, -1, 1))
    u = np.floor(0.5 * (yaw / np.pi + 1) * W)
    v = np.floor((1 - (pitch + abs(DOWN)) / FOV) * H)
    keep = (v >= 0) & (v < H)
    u = np.clip(u[keep], 0, W - 1).astype(int)
    v = v[keep].astype(int)
    r = r[keep]
    image = np.full((H, W), -1.0, np.float32)
    order = np.argsort(-r)
    image[v[order], u[order]] = r[order]
    return image


def directions():
    yaw = np.pi * (1 - 2 * (np.arange(W) + 0.5) / W)
    pitch = (1 - (np.arange(H) + 0.5) / H) * FOV - abs(DOWN)
    y, p = np.meshgrid(yaw, pitch)
    return np.stack([np.cos(p) * np.cos(y), np.cos(p) * np.sin(y), np.sin(p)], -1)


DIRS = directions()


def reproject(image):
    m = image > 0
    return DIRS[m] * image[m][:, None]


def moved(t, points):
    return points @ t[:3, :3].T + t[:3, 3]


def chamfer(a, b):
    da, _ = cKDTree(b).query(a)
    db, _ = cKDTree(a).query(b)
    return (da ** 2).mean() + (db ** 2).mean()


def fill_between(image, axis, rel=0.1):
    """Fills an empty pixel whose two neighbours along axis hold ranges within rel of each other."""
    a = np.roll(image, 1, axis)
    b = np.roll(image, -1, axis)
    if axis == 0:
        a[0], b[-1] = -1, -1
    hole = (image <= 0) & (a > 0) & (b > 0) & (np.abs(a - b) < rel * np.minimum(a, b))
    out = image.copy()
    out[hole] = 0.5 * (a[hole] + b[hole])
    return out


def ground_ranges(newest, max_range=10.0):
    """Range of each pixel's ray to a flat ground at the median height of the newest scan's low
    points 4-15 m away; -1 above the horizon or beyond max_range."""
    horizontal = np.linalg.norm(newest[:, :2], axis=1)
    low = newest[(horizontal > 4) & (horizontal < 15) & (newest[:, 2] < -1.2), 2]
    height = np.median(low) if len(low) > 50 else -1.73
    sin_elevation = DIRS[..., 2]
    ranges = np.where(sin_elevation < -0.02, height / np.minimum(sin_elevation, -1e-3), -1)
    return np.where((ranges > 0) & (ranges < max_range), ranges, -1)


def ring_spread(sequence, frames=(5, 20, 35), min_range=8.0):
    """How far a KITTI laser's returns stray from its ring's median elevation (rings split where
    the azimuth wraps, as KITTI's scans are ordered), beyond min_range where parallax is small."""
    median_dev, p90_dev = [], []
    for f in frames:
        p = np.fromfile(f"{sequence}/velodyne/{f:06d}.bin", np.float32).reshape(-1, 4)
        az = np.arctan2(p[:, 1], p[:, 0])
        ring = np.zeros(len(p), int)
        ring[np.where((az[:-1] < 0) & (az[1:] >= 0))[0] + 1] = 1
        ring = np.cumsum(ring)
        r = np.linalg.norm(p[:, :3], axis=1)
        el = np.degrees(np.arcsin(p[:, 2] / np.maximum(r, 1e-6)))
        for i in range(ring.max() + 1):
            m = (ring == i) & (r > min_range)
            if m.sum() > 100:
                dev = np.abs(el[m] - np.median(el[m]))
                median_dev.append(np.median(dev))
                p90_dev.append(np.percentile(dev, 90))
    print(f"{len(median_dev)} rings of frames {list(frames)} beyond {min_range} m: "
          f"|elevation - ring median| median {np.median(median_dev):.3f} deg, "
          f"90th percentile {np.median(p90_dev):.3f} deg (medians over rings)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--sequence", default="../shared/data/kitti_odometry_00_0-50/sequences/00")
    ap.add_argument("--windows", default="14-41:3")
    ap.add_argument("--ring_spread", action="store_true",
                    help="only the spread of each laser ring's elevations")
    args = ap.parse_args()
    if args.ring_spread:
        ring_spread(args.sequence)
        return
    span, step = (args.windows.split(":") + ["1"])[:2]
    first, last = (int(x) for x in span.split("-"))
    starts = list(range(first, last + 1, int(step)))
    tr = np.eye(4)
    for line in open(f"{args.sequence}/calib.txt"):
        if line.startswith("Tr:"):
            tr[:3] = np.array(line.split()[1:], float).reshape(3, 4)
    poses = []
    for line in open(f"{args.sequence}/poses.txt"):
        cam = np.eye(4)
        cam[:3] = np.array(line.split(), float).reshape(3, 4)
        poses.append(np.linalg.inv(tr) @ cam @ tr)
    cache = {}

    def cloud(i):
        if i not in cache:
            pts = np.fromfile(f"{args.sequence}/velodyne/{i:06d}.bin", np.float32).reshape(-1, 4)
            cache[i] = reproject(project(pts))
        return cache[i]

    results = {}
    for n, t in enumerate(starts):
        past = list(range(t, t + 5))
        newest = past[-1]
        motion = np.linalg.inv(poses[newest - 1]) @ poses[newest]
        raw = project(cloud(newest))
        ground = ground_ranges(cloud(newest))
        for k in range(1, 6):
            truth = cloud(newest + k)
            truth_image = project(truth)
            to_future = np.linalg.inv(np.linalg.matrix_power(motion, k))
            cv = project(moved(to_future, cloud(newest)))
            scans = [moved(to_future @ np.linalg.inv(poses[newest]) @ poses[j], cloud(j))
                     for j in past]
            rt = project(np.concatenate(scans))
            recent = np.full((H, W), -1.0, np.float32)
            for s in reversed(scans):
                img = project(s)
                take = (recent <= 0) & (img > 0)
                recent[take] = img[take]
            rt_points = reproject(rt)
            far = cKDTree(truth).query(rt_points)[0] >= 1.0
            seen_now = raw > 0
            methods = {
                "constant_velocity": cv,
                "ray_tracing": rt,
                "cv_holes_from_rt": np.where(cv > 0, cv, rt),
                "newest_scan_first": recent,
                "rt_filled_along_rows": fill_between(rt, 1),
                "rt_filled_rows_then_columns": fill_between(fill_between(rt, 1), 0),
                "rt_holes_from_newest_scan_unmoved": np.where((rt <= 0) & seen_now, raw, rt),
                "cv_holes_on_flat_ground": np.where((cv <= 0) & seen_now & (ground > 0), ground, cv),
                "oracle: rt where the truth has a point": np.where(truth_image > 0, rt, -1),
                "oracle: cv, its empty pixels from the truth": np.where(cv > 0, cv, truth_image),
            }
            for name, image in methods.items():
                results.setdefault(name, {}).setdefault(k, []).append(
                    chamfer(reproject(image), truth))
            results.setdefault("oracle: rt without points 1 m from the truth", {}).setdefault(
                k, []).append(chamfer(rt_points[~far], truth))
        print(f"window {n + 1}/{len(starts)}", flush=True)
    print(f"\nChamfer distance [m^2], {len(starts)} windows, 64 x 2048, poses\n")
    print("| method | step 1 | step 2 | step 3 | step 4 | step 5 | mean |")
    print("|---|---|---|---|---|---|---|")
    for name, steps in results.items():
        means = [np.mean(steps[k]) for k in sorted(steps)]
        print(f"| {name} | " + " | ".join(f"{m:.3f}" for m in means) + f" | {np.mean(means):.3f} |")


if __name__ == "__main__":
    main()
