#!/usr/bin/env python3
"""The Python client against the real lidarcast-server: health and model info, a stream, the
unary calls, tokens, a gap (both policies), decoding equal to the C++ client's, a server drain,
the example of docs/PYTHON.md, and an offline `pip install --no-build-isolation`.

  LIDARCAST_BUILD=build python3 client/python/tests/test_client.py
Exit 77 (skipped) when grpcio, protobuf or numpy is missing.
"""
import glob
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import time
import unittest

try:
    import grpc  # noqa: F401
    import numpy as np
    import google.protobuf  # noqa: F401
except ImportError as e:
    print(f"the Python client needs python3-grpcio, python3-protobuf, python3-numpy: {e}: skipping")
    sys.exit(77)

HERE = os.path.dirname(os.path.abspath(__file__))
PACKAGE_SRC = os.path.dirname(HERE)
ROOT = os.path.dirname(os.path.dirname(PACKAGE_SRC))
BUILD = os.path.abspath(os.environ.get("LIDARCAST_BUILD", os.path.join(ROOT, "build")))
MODEL = os.path.join(ROOT, "models", "tcnet-town-64x512.lcm")  # 64 x 512, P = F = 5, fast
TOKEN = "python-client-test-token-0123456789"

sys.path.insert(0, PACKAGE_SRC)
import lidarcast_build  # noqa: E402

WORK = tempfile.mkdtemp(prefix="lidarcast-py-")
lidarcast_build.build_tree(os.path.join(WORK, "pkg"))  # the package used from the source tree
sys.path.insert(0, os.path.join(WORK, "pkg"))
import lidarcast  # noqa: E402


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Server:
    def __init__(self, *flags):
        self.port = free_port()
        self.log = open(os.path.join(WORK, f"server-{self.port}.log"), "w")
        self.process = subprocess.Popen(
            [os.path.join(BUILD, "server", "lidarcast-server"), "--model", MODEL,
             f"--address=127.0.0.1:{self.port}", "--metrics_port=0", "--drain_grace_s=5", *flags],
            stdout=self.log, stderr=subprocess.STDOUT)
        self.target = f"127.0.0.1:{self.port}"
        deadline = time.time() + 60
        while time.time() < deadline:
            try:
                with lidarcast.Client(self.target, timeout_s=2) as c:
                    if c.health() == "SERVING":
                        return
            except lidarcast.LidarcastError:
                pass
            if self.process.poll() is not None:
                raise RuntimeError(f"lidarcast-server exited: {open(self.log.name).read()[-2000:]}")
            time.sleep(0.2)
        raise RuntimeError("lidarcast-server not SERVING within 60 s")

    def stop(self):
        if self.process.poll() is None:
            self.process.send_signal(signal.SIGTERM)
            return self.process.wait(timeout=30)
        return self.process.returncode


def scans_of(sequence_dir):
    files = sorted(glob.glob(os.path.join(sequence_dir, "velodyne", "*.bin")))
    return [np.fromfile(f, dtype="<f4").reshape(-1, 4) for f in files]


class PythonClientTest(unittest.TestCase):
    @classmethod
    def setUpClass(cls):
        data = os.path.join(WORK, "sim")
        subprocess.run([os.path.join(BUILD, "tools", "lidarcast-sim"), "--out", data,
                        "--sequences", "00", "--frames", "12", "--seed", "3", "--sensor_width", "512"],
                       check=True, capture_output=True)
        cls.sequence = os.path.join(data, "sequences", "00")
        cls.scans = scans_of(cls.sequence)
        cls.server = Server()

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()

    def client(self, **kwargs):
        return lidarcast.Client(self.server.target, **kwargs)

    def test_health_and_model_info(self):
        with self.client() as c:
            self.assertEqual(c.health(), "SERVING")
            info = c.model_info()
        self.assertEqual((info.sensor.height, info.sensor.width), (64, 512))
        self.assertEqual((info.past_frames, info.future_frames), (5, 5))
        self.assertIn("ray_tracing", info.predictors)
        self.assertGreater(info.period_us, 0)
        self.assertTrue(lidarcast.__version__.startswith("1."))  # lidarcast.v1

    def test_stream_answers_every_scan_in_order(self):
        with self.client() as c, c.stream("py-stream", predictor="ray_tracing") as s:
            for i, points in enumerate(self.scans):
                s.send(points, timestamp_us=1_000_000 + 100_000 * i)
            s.close()
            answers = list(s.answers(timeout_s=60))
        self.assertEqual([a.sequence for a in answers], list(range(1, len(self.scans) + 1)))
        self.assertTrue(all(isinstance(a, lidarcast.WarmingUp) for a in answers[:4]))
        predictions = answers[4:]
        self.assertTrue(predictions and all(isinstance(p, lidarcast.Prediction) for p in predictions))
        for p in predictions:
            self.assertEqual(len(p.frames), 5)
            for k, (frame, stamp) in enumerate(zip(p.frames, p.timestamps_us)):
                self.assertEqual(frame.dtype, np.float32)
                self.assertEqual(frame.shape[1], 3)
                self.assertGreater(len(frame), 1000)
                self.assertEqual(stamp, p.timestamp_us + (k + 1) * 100_000)

    def test_decoding_equals_the_cpp_client(self):
        out = os.path.join(WORK, "cpp")
        subprocess.run([os.path.join(BUILD, "client", "lidarcast-client"), "--target",
                        self.server.target, "--sequence", self.sequence, "--out", out, "--rate", "0",
                        "--predictor", "ray_tracing", "--encoding", "range", "--sensor_id", "cpp",
                        "--send_poses=false"],
                       check=True, capture_output=True)
        # The same scans as the C++ client sends them (sequence and time from 0), so that the
        # server gives both the same answers, decoded once by each client.
        with self.client() as c, c.stream("py-equal", predictor="ray_tracing") as s:
            period = c.model_info().period_us
            for i, points in enumerate(self.scans):
                s.send(points, sequence=i, timestamp_us=i * period)
            s.close()
            predictions = list(s.predictions(timeout_s=60))
        compared = 0
        for p in predictions:
            self.assertEqual(len(p.ranges), 5)
            for step, frame in enumerate(p.frames, start=1):
                path = os.path.join(out, f"{p.sequence:06d}_step{step}.bin")
                self.assertTrue(os.path.exists(path), f"the C++ client wrote no {path}")
                cpp = np.fromfile(path, dtype="<f4").reshape(-1, 4)[:, :3]
                self.assertEqual(cpp.shape, frame.shape)
                self.assertLess(float(np.abs(cpp - frame).max()), 1e-3)
                compared += 1
        self.assertGreaterEqual(compared, 5 * 7)

    def test_unary_calls(self):
        with self.client() as c:
            answers = [c.predict_next("py-unary", i + 1, points, predictor="constant_velocity")
                       for i, points in enumerate(self.scans[:6])]
            self.assertIsInstance(answers[0], lidarcast.WarmingUp)
            self.assertEqual(answers[0].scans_needed, 4)
            self.assertIsInstance(answers[5], lidarcast.Prediction)
            self.assertEqual(answers[5].sequence, 6)
            self.assertEqual(c.close_session("py-unary"), 6)
            window = [(points, None, None) for points in self.scans[:5]]
            p = c.predict("py-window", window, predictor="identity", encoding="points")
            self.assertEqual(len(p.frames), 5)
            self.assertEqual(p.ranges, [])  # a points answer has no range images
            with self.assertRaises(lidarcast.LidarcastError) as e:
                c.predict("py-window", window[:3])
            self.assertEqual(e.exception.code, grpc.StatusCode.INVALID_ARGUMENT)
            with self.assertRaises(lidarcast.LidarcastError) as e:
                c.predict_next("py-bad", 1, self.scans[0], predictor="no_such_predictor")
            self.assertEqual(e.exception.code, grpc.StatusCode.INVALID_ARGUMENT)
            self.assertIn("no_such_predictor", e.exception.message)
            with self.assertRaises(ValueError):
                c.predict_next("py-bad", 1, np.zeros((10, 5), np.float32))

    def test_another_sensors_scans_come_with_the_servers_warning(self):
        with self.client() as c:
            window = [(points, None, None) for points in self.scans[:5]]
            self.assertEqual(c.predict("py-fits", window, predictor="identity").sensor_mismatch, [])
            # Every point lifted to 45 degrees up: far above the model's vertical field of view.
            lifted = []
            for points in self.scans[:5]:
                up = points.copy()
                up[:, 2] = np.hypot(points[:, 0], points[:, 1])
                lifted.append((up, None, None))
            p = c.predict("py-other-sensor", lifted, predictor="identity")
            self.assertEqual([reason for reason, _ in p.sensor_mismatch], ["vertical_fov"])
            self.assertIn("vertical field of view", p.sensor_mismatch[0][1])

    def test_a_gap_rewarms_or_fills(self):
        with self.client() as c:
            for policy in ("rewarm", "fill"):
                with c.stream(f"py-gap-{policy}", gap_policy=policy, predictor="ray_tracing") as s:
                    for i, points in enumerate(self.scans):
                        if i != 7:  # scan 8 is lost
                            s.send(points, sequence=i + 1)
                    s.close()
                    after = [a for a in s.answers(timeout_s=60) if a.sequence == 9][0]
                if policy == "rewarm":
                    self.assertIsInstance(after, lidarcast.WarmingUp)
                    self.assertEqual(after.missing_scans, 1)
                else:
                    self.assertIsInstance(after, lidarcast.Prediction)
                    self.assertGreater(after.filled_inputs, 0)

    def test_tokens(self):
        tokens = os.path.join(WORK, "tokens")
        with open(tokens, "w") as f:
            f.write(f"fleet {TOKEN} py-\n")
        server = Server(f"--auth_tokens={tokens}")
        try:
            with lidarcast.Client(server.target) as c:
                with self.assertRaises(lidarcast.LidarcastError) as e:
                    c.predict_next("py-token", 1, self.scans[0])
                self.assertEqual(e.exception.code, grpc.StatusCode.UNAUTHENTICATED)
            with lidarcast.Client(server.target, token=TOKEN) as c:
                self.assertIsInstance(c.predict_next("py-token", 1, self.scans[0]),
                                      lidarcast.WarmingUp)
                with self.assertRaises(lidarcast.LidarcastError) as e:  # outside its prefix
                    c.predict_next("other-sensor", 1, self.scans[0])
                self.assertEqual(e.exception.code, grpc.StatusCode.PERMISSION_DENIED)
                with c.stream("py-token-stream") as s:
                    for points in self.scans[:6]:
                        s.send(points)
                    s.close()
                    self.assertEqual(len(list(s.predictions(timeout_s=60))), 2)
        finally:
            server.stop()

    def test_bounded_in_flight_and_cancel_on_exception(self):
        with self.client() as c:
            with self.assertRaises(RuntimeError):
                with c.stream("py-cancel", max_in_flight=2) as s:
                    for points in self.scans[:3]:
                        s.send(points)
                    raise RuntimeError("the sender fails")
            self.assertEqual(c.health(), "SERVING")  # the cancelled call hurt nothing
            with self.assertRaises(ValueError):
                c.stream("py-x", max_in_flight=0)

    def test_a_draining_server_ends_the_stream(self):
        server = Server()
        with lidarcast.Client(server.target) as c, c.stream("py-drain") as s:
            for points in self.scans[:6]:
                s.send(points)
            self.assertEqual(len([a for a in s.answers(timeout_s=30) if a.sequence == 6]), 1)
            self.assertEqual(server.stop(), 0)  # SIGTERM: drains, exits 0
            with self.assertRaises(lidarcast.LidarcastError):
                for _ in range(100):
                    s.send(self.scans[0])
                    time.sleep(0.05)

    def test_model_repository_versions(self):
        repo = os.path.join(WORK, "repo")
        for version in ("1", "2"):
            os.makedirs(os.path.join(repo, "town", version), exist_ok=True)
            shutil.copy(MODEL, os.path.join(repo, "town", version, "model.lcm"))
        server = Server("--model_repository", repo, "--version_policy", "all",
                        "--repository_poll_s", "0")
        try:
            with lidarcast.Client(server.target) as c:
                info = c.model_info()
                self.assertEqual([(v["version"], v["state"], v["is_default"]) for v in info.versions],
                                 [(1, "READY", False), (2, "READY", True)])
                for pinned, want in ((0, 2), (1, 1)):
                    with c.stream(f"py-v{pinned}", model_version=pinned) as s:
                        for points in self.scans[:6]:
                            s.send(points)
                        s.close()
                        got = list(s.predictions())
                    self.assertEqual([(p.model, p.model_version, p.predictor) for p in got],
                                     [("town", want, f"town/{want}")] * 2)
                with self.assertRaises(lidarcast.LidarcastError) as e:
                    with c.stream("py-v9", model_version=9) as s:
                        s.send(self.scans[0])
                        s.close()
                        list(s.answers())
                self.assertEqual(e.exception.code, grpc.StatusCode.NOT_FOUND)
        finally:
            self.assertEqual(server.stop(), 0)

    def test_the_documented_example_runs(self):
        for page in (os.path.join("docs", "PYTHON.md"), "README.md"):
            doc = open(os.path.join(ROOT, page)).read()
            example = re.search(r"```python\n(.*?)```", doc, re.S).group(1)
            self.assertLessEqual(len(example.strip().splitlines()), 12, page)
            env = dict(os.environ, PYTHONPATH=os.path.join(WORK, "pkg"),
                       LIDARCAST_TARGET=self.server.target, LIDARCAST_SEQUENCE=self.sequence)
            run = subprocess.run([sys.executable, "-c", example], env=env, capture_output=True,
                                 text=True, timeout=120)
            self.assertEqual(run.returncode, 0, page + ": " + run.stderr)
            self.assertIn("step 5", run.stdout, page)

    def test_offline_pip_install(self):
        # Debian 12's Python is externally managed: pip installs into a virtual environment that
        # sees Debian's grpcio, protobuf and numpy (--system-site-packages), without a network.
        venv = os.path.join(WORK, "venv")
        made = subprocess.run([sys.executable, "-m", "venv", "--system-site-packages", venv],
                              capture_output=True, text=True)
        if made.returncode != 0:
            self.skipTest(f"no venv with pip (Debian: python3-venv): {made.stderr.strip()}")
        python = os.path.join(venv, "bin", "python")
        # pip builds in the package's folder (build/, *.egg-info): a copy, beside proto/ as in
        # the repository, keeps the source tree clean.
        source = os.path.join(WORK, "source")
        shutil.copytree(PACKAGE_SRC, os.path.join(source, "client", "python"),
                        ignore=shutil.ignore_patterns("__pycache__", "build", "*.egg-info"))
        shutil.copytree(os.path.join(ROOT, "proto"), os.path.join(source, "proto"))
        run = subprocess.run([python, "-m", "pip", "install", "--no-build-isolation", "--no-index",
                              os.path.join(source, "client", "python")],
                             capture_output=True, text=True, timeout=300,
                             env=dict(os.environ, PIP_FIND_LINKS=""))
        self.assertEqual(run.returncode, 0, run.stdout + run.stderr)
        check = subprocess.run([python, "-c", "import lidarcast, lidarcast.v1.lidarcast_pb2 "
                                "as pb; print(lidarcast.__version__, pb.Scan.DESCRIPTOR.full_name)"],
                               capture_output=True, text=True, cwd=WORK)
        self.assertEqual(check.returncode, 0, check.stderr)
        self.assertIn("lidarcast.v1.Scan", check.stdout)


if __name__ == "__main__":
    try:
        unittest.main(verbosity=2)
    finally:
        shutil.rmtree(WORK, ignore_errors=True)
