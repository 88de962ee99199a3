#!/usr/bin/env python3
"""Recorded drives: PCD and PLY files written by PCL (tests/data/drives) and a ROS bag written by
Debian's python3-rosbag, read by the Python package (lidarcast.drives) and by the C++ tools.
A simulated drive as a KITTI sequence, as a bag (with a second cloud topic, extra fields, /tf and
/tf_static) and as a folder of PCD files gives the same lidarcast-eval windows; lidarcast-client
and lidarcast-loadtest stream the bag through a real lidarcast-server, and so does the Python
client; malformed bags are refused with the file named.

  LIDARCAST_BUILD=build python3 client/python/tests/test_drives.py
Exit 77 (skipped) when numpy, python3-rosbag or its message packages are missing.
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile
import unittest

try:
    import numpy as np
    import rosbag
    from genpy import Time as RosTime  # python3-rosbag's time type
    from geometry_msgs.msg import TransformStamped
    from sensor_msgs.msg import PointCloud2, PointField
    from tf2_msgs.msg import TFMessage
except ImportError as e:
    print(f"the drive test needs python3-numpy, python3-rosbag, python3-sensor-msgs, "
          f"python3-tf2-msgs, python3-geometry-msgs: {e}: skipping")
    sys.exit(77)

HERE = os.path.dirname(os.path.abspath(__file__))
PACKAGE_SRC = os.path.dirname(HERE)
ROOT = os.path.dirname(os.path.dirname(PACKAGE_SRC))
BUILD = os.path.abspath(os.environ.get("LIDARCAST_BUILD", os.path.join(ROOT, "build")))
FIXTURES = os.path.join(ROOT, "tests", "data", "drives")
sys.path.insert(0, HERE)
sys.path.insert(0, PACKAGE_SRC)
import test_client as support  # noqa: E402  (the package from the tree, Server)

lidarcast = support.lidarcast
WORK = tempfile.mkdtemp(prefix="lidarcast-drives-")
FRAMES = 12


def tool(*path):
    return os.path.join(BUILD, *path)


def run(*argv, ok=True):
    p = subprocess.run([str(a) for a in argv], capture_output=True, text=True, timeout=600)
    if ok and p.returncode != 0:
        raise AssertionError(f"{argv[0]} failed ({p.returncode}):\n{p.stdout[-3000:]}\n"
                             f"{p.stderr[-3000:]}")
    return p


def mount():
    """The LiDAR 1.8 m above base_link, pitched by 0.05 rad."""
    c, s = np.cos(0.05), np.sin(0.05)
    m = np.eye(4)
    m[:3, :3] = [[c, 0, s], [0, 1, 0], [-s, 0, c]]
    m[:3, 3] = [0.3, 0.0, 1.8]
    return m


def transform(parent, child, stamp, m):
    t = TransformStamped()
    t.header.stamp, t.header.frame_id, t.child_frame_id = stamp, parent, child
    q = lidarcast.drives._quaternion(m[:3, :3])
    t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z, t.transform.rotation.w = q
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = m[:3, 3]
    return t


def velodyne_cloud(points, stamp):
    """Velodyne's driver layout: x y z intensity (float32) ring (uint16) time (float32)."""
    msg = PointCloud2()
    msg.header.stamp, msg.header.frame_id = stamp, "velodyne"
    msg.height, msg.width = 1, len(points)
    names = [("x", 0, 7), ("y", 4, 7), ("z", 8, 7), ("intensity", 12, 7), ("ring", 16, 4),
             ("time", 18, 7)]
    msg.fields = [PointField(name=n, offset=o, datatype=d, count=1) for n, o, d in names]
    msg.is_bigendian, msg.point_step, msg.is_dense = False, 22, True
    msg.row_step = 22 * len(points)
    rec = np.zeros(len(points), dtype=np.dtype({"names": ["p", "ring", "time"],
                                                "formats": [("<f4", (4,)), "<u2", "<f4"],
                                                "offsets": [0, 16, 18], "itemsize": 22}))
    rec["p"] = points
    rec["ring"] = np.arange(len(points)) % 64
    rec["time"] = np.linspace(0, 0.1, len(points), dtype=np.float32)
    msg.data = rec.tobytes()
    return msg


def write_binary_pcd(path, points):
    header = ("# .PCD v0.7\nVERSION 0.7\nFIELDS x y z intensity\nSIZE 4 4 4 4\nTYPE F F F F\n"
              f"COUNT 1 1 1 1\nWIDTH {len(points)}\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\n"
              f"POINTS {len(points)}\nDATA binary\n")
    with open(path, "wb") as f:
        f.write(header.encode() + np.ascontiguousarray(points, dtype="<f4").tobytes())


class DriveTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        run(tool("tools", "lidarcast-sim"), "--out", os.path.join(WORK, "sim"), "--sequences", "00",
            "--frames", FRAMES, "--seed", 4, "--sensor_width", 512)
        cls.kitti = os.path.join(WORK, "sim", "sequences", "00")
        cls.scans = list(lidarcast.open_drive(cls.kitti))
        # The bag: the sensor's pose as /tf (odom -> base_link, 20 Hz, interpolated between) and
        # /tf_static (base_link -> velodyne), a second cloud topic, and 100 ms stamps.
        cls.bag = os.path.join(WORK, "drive.bag")
        t0 = 1_317_022_451.0
        with rosbag.Bag(cls.bag, "w") as bag:
            static = TFMessage(transforms=[transform("base_link", "velodyne", RosTime(t0), mount())])
            bag.write("/tf_static", static, RosTime(t0))
            inverse_mount = np.linalg.inv(mount())
            for i, scan in enumerate(cls.scans):
                stamp = RosTime(int(t0) + i // 10, (i % 10) * 100_000_000)
                base = scan.pose @ inverse_mount
                bag.write("/tf", TFMessage(transforms=[transform("odom", "base_link", stamp, base)]),
                          stamp)
                bag.write("/velodyne_points", velodyne_cloud(scan.points, stamp), stamp)
                bag.write("/velodyne_points_far", velodyne_cloud(scan.points[::7] * 2, stamp),
                          stamp)
        # The PCD folder: one binary PCD per scan, named by stamp, poses.txt beside.
        cls.pcd = os.path.join(WORK, "pcd")
        os.makedirs(cls.pcd)
        for i, scan in enumerate(cls.scans):
            write_binary_pcd(os.path.join(cls.pcd, f"{int(t0) + i // 10}.{i % 10}00000.pcd"),
                             scan.points)
        np.savetxt(os.path.join(cls.pcd, "poses.txt"),
                   np.array([s.pose[:3, :].reshape(-1) for s in cls.scans]))

    def test_pcl_fixtures_read_alike(self):
        first = None
        for name in sorted(os.listdir(FIXTURES)):
            if not name.endswith((".pcd", ".ply")):
                continue
            path = os.path.join(FIXTURES, name)
            points = (lidarcast.read_pcd if name.endswith(".pcd") else lidarcast.read_ply)(path)
            self.assertEqual(points.shape, (238, 4), name)
            self.assertEqual(points[9, 3], 11.0, name)
            first = points if first is None else first
            np.testing.assert_allclose(points, first, atol=1e-5, err_msg=name)
        cut = os.path.join(WORK, "cut.pcd")
        with open(os.path.join(FIXTURES, "velodyne_binary_compressed.pcd"), "rb") as f:
            data = f.read()
        with open(cut, "wb") as f:
            f.write(data[:len(data) // 2])
        with self.assertRaisesRegex(lidarcast.DriveError, "cut.pcd: at byte"):
            lidarcast.read_pcd(cut)

    def test_the_bag_reads_as_the_kitti_drive(self):
        with self.assertRaisesRegex(lidarcast.DriveError, "2 sensor_msgs/PointCloud2 topics"):
            lidarcast.read_rosbag(self.bag)
        scans = list(lidarcast.open_drive(self.bag, topic="/velodyne_points", pose_topic="/tf"))
        self.assertEqual(len(scans), FRAMES)
        for i, (got, want) in enumerate(zip(scans, self.scans)):
            np.testing.assert_array_equal(got.points, want.points)
            np.testing.assert_allclose(got.pose, want.pose, atol=1e-9, err_msg=str(i))
            self.assertEqual(got.timestamp_us, 1_317_022_451_000_000 + 100_000 * i)
        folder = list(lidarcast.open_drive(self.pcd))
        self.assertEqual(folder[11].timestamp_us, 1_317_022_452_100_000)
        np.testing.assert_array_equal(folder[3].points, self.scans[3].points)
        with self.assertRaisesRegex(lidarcast.DriveError, "'/odom' is not in the bag"):
            lidarcast.read_rosbag(self.bag, "/velodyne_points", pose_topic="/odom")

    def eval_windows(self, name, *dataset_flags):
        out = os.path.join(WORK, "eval-" + name)
        run(tool("tools", "lidarcast-eval"), "--sensor", "hdl64e", "--sensor_width", 512,
            "--samples", 10, "--out_dir", out, *dataset_flags)
        with open(os.path.join(out, "windows.json")) as f:
            return json.load(f)

    def test_eval_reads_every_kind_of_drive_alike(self):
        want = self.eval_windows("kitti", "--dataset", os.path.join(WORK, "sim") + ":00")
        self.assertEqual(len(want), FRAMES - 9)
        for name, flags in [("bag", ["--dataset", self.bag, "--topic", "/velodyne_points",
                                     "--pose_topic", "/tf"]),
                            ("pcd", ["--dataset", self.pcd])]:
            got = self.eval_windows(name, *flags)
            self.assertEqual(len(got), len(want), name)
            for g, w in zip(got, want):
                self.assertTrue(g["with_poses"], name)
                self.assertEqual(g["first_frame"], w["first_frame"])
                for method, steps in w["chamfer"].items():
                    np.testing.assert_allclose(g["chamfer"][method], steps, rtol=1e-5,
                                               err_msg=f"{name} {method}")
        p = run(tool("tools", "lidarcast-eval"), "--sensor", "hdl64e", "--dataset", self.bag,
                "--out_dir", os.path.join(WORK, "eval-none"), ok=False)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("name one with --topic", p.stderr)

    def test_malformed_bags_are_refused_with_the_file_named(self):
        with open(self.bag, "rb") as f:
            data = f.read()
        cut = os.path.join(WORK, "cut.bag")
        with open(cut, "wb") as f:
            f.write(data[:len(data) // 3])
        p = run(tool("tools", "lidarcast-eval"), "--sensor", "hdl64e", "--dataset", cut,
                "--topic", "/velodyne_points", "--out_dir", os.path.join(WORK, "eval-cut"), ok=False)
        self.assertNotEqual(p.returncode, 0)
        self.assertIn("cut.bag", p.stderr)
        self.assertNotIn("Segmentation", p.stderr)
        with self.assertRaisesRegex(lidarcast.DriveError, "cut.bag"):
            list(lidarcast.open_drive(cut, topic="/velodyne_points"))

    def test_the_bag_streams_through_the_server(self):
        server = support.Server()
        try:
            summary = os.path.join(WORK, "client.json")
            run(tool("client", "lidarcast-client"), "--target", server.target, "--sequence",
                self.bag, "--topic", "/velodyne_points", "--pose_topic", "/tf", "--rate", 0,
                "--json_out", summary)
            with open(summary) as f:
                s = json.load(f)
            self.assertEqual(s["predictions"], FRAMES - 4, s)
            load = os.path.join(WORK, "load.json")
            run(tool("client", "lidarcast-loadtest"), "--target", server.target, "--dataset",
                self.bag + "," + self.pcd, "--topic", "/velodyne_points", "--sensors", 2,
                "--rate", 5, "--duration_s", 3, "--warmup_s", 1, "--json_out", load)
            with lidarcast.Client(server.target) as client, client.stream("bag-1") as stream:
                for scan in lidarcast.open_drive(self.bag, topic="/velodyne_points",
                                                 pose_topic="/tf"):
                    stream.send(scan.points, pose=scan.pose, timestamp_us=scan.timestamp_us)
                stream.close()
                predictions = list(stream.predictions())
            self.assertEqual(len(predictions), FRAMES - 4)
            self.assertEqual(predictions[0].timestamps_us[0],
                             1_317_022_451_000_000 + 4 * 100_000 + 100_000)
        finally:
            self.assertEqual(server.stop(), 0)


if __name__ == "__main__":
    try:
        unittest.main(verbosity=2)
    finally:
        shutil.rmtree(WORK, ignore_errors=True)
        shutil.rmtree(support.WORK, ignore_errors=True)
