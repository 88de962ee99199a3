#!/usr/bin/env python3
"""Writes the seed corpora of the fuzz targets into tests/fuzz/corpus/<target>/.

Run from the repository root after a build (it uses protoc and build/tools/lidarcast-model):
  /usr/bin/python3 tests/fuzz/make_seeds.py [--build build]
"""
import argparse
import pathlib
import struct
import subprocess

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[2]
PROTO = "lidarcast/v1/lidarcast.proto"
KITTI = ROOT.parent / "shared/data/kitti_odometry_00_0-50/sequences/00"


def encode(message, text):
    return subprocess.run(["protoc", f"--encode=lidarcast.v1.{message}", f"-I{ROOT / 'proto'}", PROTO],
                          input=text.encode(), capture_output=True, check=True).stdout


def escaped(raw):
    """Bytes as FuzzedDataProvider.ConsumeRandomLengthString reads them, then its terminator."""
    return raw.replace(b"\\", b"\\\\") + b"\\x"


def octal(raw):
    return "".join(f"\\{b:03o}" for b in raw)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--build", default=str(ROOT / "build"))
    args = parser.parse_args()
    out = ROOT / "tests/fuzz/corpus"
    seeds = {}

    points = np.array([[10.0, 0.5, -1.2], [-4.0, 3.0, 0.1], [30.0, -20.0, 2.0]], np.float32)
    xyzi = np.concatenate([points, np.full((3, 1), 0.3, np.float32)], axis=1)
    codes = (np.arange(64 * 512) % 4000).astype(np.uint16)
    pose = " ".join(f"matrix: {v}" for v in [1, 0, 0, 2.5, 0, 1, 0, 0, 0, 0, 1, 0])
    scans = {
        "xyz": f'sensor_id: "car-1" sequence: 7 encoding: SCAN_ENCODING_POINTS_XYZ_F32 '
               f'data: "{octal(points.tobytes())}" pose {{ {pose} }}',
        "xyzi": f'sensor_id: "car-2" sequence: 1 encoding: SCAN_ENCODING_POINTS_XYZI_F32 '
                f'data: "{octal(xyzi.tobytes())}"',
        "u16": f'sensor_id: "car-3" sequence: 2 encoding: SCAN_ENCODING_RANGE_IMAGE_U16 '
               f'data: "{octal(codes.tobytes())}"',
        "f32": f'sensor_id: "car-4" sequence: 3 encoding: SCAN_ENCODING_RANGE_IMAGE_F32 '
               f'data: "{octal((codes[:64 * 512].astype(np.float32) * 0.01).tobytes())}"',
    }
    for name, text in scans.items():
        # The harness reads its mode from the input's last byte: odd = a serialized Scan.
        seeds[f"scan_decode_fuzzer/{name}"] = encode("Scan", text) + b"\x01"

    model = encode("ModelInfo", 'sensor { name: "hdl64e" height: 64 width: 512 fov_up_deg: 3 '
                                'fov_down_deg: -25 min_range_m: 1 max_range_m: 85 } '
                                'past_frames: 5 future_frames: 5 range_scale_m: 0.002')
    prediction_points = encode("Prediction", f'sensor_id: "car-1" sequence: 9 frames {{ step: 1 '
                                             f'data: "{octal(points.tobytes())}" point_count: 3 }} '
                                             f'frames {{ step: 2 }}')
    prediction_image = encode("Prediction", f'encoding: PREDICTION_ENCODING_RANGE_IMAGE_U16 '
                                            f'frames {{ step: 1 data: "{octal(codes.tobytes())}" }}')
    seeds["prediction_decode_fuzzer/points"] = escaped(model) + prediction_points
    seeds["prediction_decode_fuzzer/image"] = escaped(model) + prediction_image

    for name, array in {"f32": np.full((2, 3, 4), -1, np.float32),
                        "u16": np.arange(12, dtype=np.uint16).reshape(3, 4),
                        "f64": np.zeros((5,), np.float64)}.items():
        path = out / f"npy_fuzzer/{name}"
        path.parent.mkdir(parents=True, exist_ok=True)
        np.save(path.with_suffix(".npy"), array)
        path.with_suffix(".npy").rename(path)

    scan = (KITTI / "velodyne/000000.bin").read_bytes()[:16 * 64]
    seeds["kitti_fuzzer/bin"] = b"\x00" + scan
    seeds["kitti_fuzzer/poses"] = b"\x01" + b"".join((KITTI / "poses.txt").read_bytes().splitlines(True)[:3])
    seeds["kitti_fuzzer/times"] = b"\x02" + b"".join((KITTI / "times.txt").read_bytes().splitlines(True)[:3])
    seeds["kitti_fuzzer/calib"] = b"\x03" + (KITTI / "calib.txt").read_bytes()

    drives = ROOT / "tests/data/drives"  # written by PCL (make_fixtures.sh there)
    for name in ["velodyne_ascii.pcd", "velodyne_binary.pcd", "velodyne_binary_compressed.pcd"]:
        seeds[f"point_cloud_file_fuzzer/{name}"] = b"\x00" + (drives / name).read_bytes()
    for name in ["velodyne_ascii.ply", "velodyne_binary.ply"]:
        seeds[f"point_cloud_file_fuzzer/{name}"] = b"\x01" + (drives / name).read_bytes()
    # PointCloud2: FuzzedDataProvider takes the layout's numbers from the end of the input, so
    # a seed is points' data followed by bytes the fuzzer turns into layouts.
    seeds["point_cloud_file_fuzzer/point_cloud2"] = (b"\x02" + struct.pack("<8f", 1, 2, 3, 4, 5, 6, 7, 8)
                                                     + bytes(range(64)))

    seeds["model_metadata_fuzzer/network"] = b"\x00" + (ROOT / "models/tcnet-town-64x512.network.json").read_bytes()
    seeds["model_metadata_fuzzer/sensor"] = (
        b"\x01" + b'{"name": "hdl64e", "height": 64, "width": 512, "fov_up_deg": 3.0, '
        b'"fov_down_deg": -25.0, "min_range_m": 1.0, "max_range_m": 85.0}')
    seeds["model_metadata_fuzzer/metadata"] = (
        b'\x02{"network": ' + (ROOT / "models/tcnet-town-64x512.network.json").read_bytes() +
        b', "sensor": {"name": "hdl64e", "height": 64, "width": 512, "fov_up_deg": 3.0, '
        b'"fov_down_deg": -25.0, "min_range_m": 1.0, "max_range_m": 85.0}, "provenance": '
        b'{"data": "town", "epochs": 3, "losses": "range 1", "code_version": "0.1.0", "notes": ""}}')

    model_path = out / "model_file_fuzzer/small-untrained"
    model_path.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run([f"{args.build}/tools/lidarcast-model", "init", "--network", "small",
                    "--out", str(model_path)], check=True, capture_output=True)

    for name, data in seeds.items():
        path = out / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(data)
    print(f"wrote {len(seeds) + 4} seeds into {out}")


if __name__ == "__main__":
    main()
