#!/usr/bin/env python3
"""The Chamfer distance a model pays for its predicted range interval alone.

For scans of a KITTI-layout sequence, every point beyond --cap metres is pulled in to --cap (what
a network whose range output ends there predicts at best) and the Chamfer distance (mean squared
nearest-neighbour distance both ways, m^2, as lidarcast-eval computes it) against the true scan
is printed: the floor a perfect model with that interval cannot go below.

  python3 tools/range_cap_floor.py SEQUENCE_DIR [--cap 85] [--every 30] [--scans 5]
"""
import argparse
import glob
import json
import os

import numpy as np
import torch


def mean_nearest_sq(a, b):
    out = [torch.cdist(a[i:i + 4096], b).min(1).values ** 2 for i in range(0, len(a), 4096)]
    return torch.cat(out).mean().item()


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("sequence", help="folder holding velodyne/*.bin")
    p.add_argument("--cap", type=float, default=85.0, help="end of the predicted range interval")
    p.add_argument("--every", type=int, default=30, help="take every N-th scan")
    p.add_argument("--scans", type=int, default=5, help="scans at most")
    args = p.parse_args()
    torch.set_num_threads(1)
    files = sorted(glob.glob(os.path.join(args.sequence, "velodyne", "*.bin")))
    rows = []
    for f in files[::args.every][:args.scans]:
        xyz = np.fromfile(f, np.float32).reshape(-1, 4)[:, :3].copy()
        truth = torch.from_numpy(xyz)
        r = truth.norm(dim=1, keepdim=True)
        capped = truth * torch.clamp(r, max=args.cap) / r
        rows.append({"scan": os.path.basename(f), "beyond_cap": float((r > args.cap).float().mean()),
                     "chamfer_m2": mean_nearest_sq(capped, truth) + mean_nearest_sq(truth, capped)})
        print(f"{rows[-1]['scan']}  {100 * rows[-1]['beyond_cap']:5.2f}% beyond {args.cap:g} m  "
              f"floor {rows[-1]['chamfer_m2']:.3f} m^2")
    mean = float(np.mean([x["chamfer_m2"] for x in rows]))
    print(f"mean floor {mean:.3f} m^2 over {len(rows)} scans")
    print(json.dumps({"cap_m": args.cap, "scans": rows, "mean_chamfer_m2": mean}))


if __name__ == "__main__":
    main()
