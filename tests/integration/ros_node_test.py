#!/usr/bin/env python3
"""lidarcast-ros under a real roscore, against a real lidarcast-server, fed by `rosbag play` of a
simulated drive written with Debian's python3-rosbag (sensor_msgs/PointCloud2 in Velodyne's driver
layout, the sensor's pose on /tf).

  /usr/bin/python3 tests/integration/ros_node_test.py BUILD_DIR CASE
CASE: drive (through the launch file: stamps, frames and point counts of every step, `rosnode
info`), odometry (poses from a nav_msgs/Odometry topic), rates (10 and 20 Hz in, the same out),
drops (a stalled server: bounded in flight, oldest dropped, counted), server_restart (killed and
restarted: the node goes on), loop (a bag played in a loop: each loop a new window; range-image
answers), malformed (broken clouds refused with a throttled log line).
Exit 77 (skipped) when roscore, rosbag or rospy is missing.
"""
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

try:
    import numpy as np
    import rosbag
    import rospy
    from diagnostic_msgs.msg import DiagnosticArray
    from genpy import Time as RosTime
    from geometry_msgs.msg import TransformStamped
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import PointCloud2, PointField
    from tf2_msgs.msg import TFMessage
except ImportError as e:
    print(f"the ROS node test needs python3-numpy, python3-rosbag, python3-rospy and the message "
          f"packages: {e}: skipping")
    sys.exit(77)
if not shutil.which("roscore") or not shutil.which("rosbag"):
    print("the ROS node test needs roscore and rosbag (ros-core): skipping")
    sys.exit(77)

BUILD = None  # main's first argument
WORK = None
FRAMES = 40
PERIOD_NS = 100_000_000
T0 = 1_317_022_451
STEPS = 5
WARMUP = 4  # P - 1 scans answered WarmingUp before the first prediction
NODE = "/lidarcast_ros"
PROCESSES = []


def fail(message):
    print("FAIL:", message)
    for name in sorted(os.listdir(WORK)):
        if name.endswith(".log"):
            with open(os.path.join(WORK, name), errors="replace") as f:
                print(f"== {name}\n" + "".join(f.readlines()[-25:]))
    sys.exit(1)


def check(condition, message):
    if not condition:
        fail(message)


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start(name, argv, env=None):
    log = open(os.path.join(WORK, name + ".log"), "w")
    p = subprocess.Popen([str(a) for a in argv], stdout=log, stderr=subprocess.STDOUT, env=env)
    PROCESSES.append(p)
    return p


def stop(p, sig=signal.SIGTERM):
    if p.poll() is None:
        p.send_signal(sig)
        try:
            p.wait(timeout=15)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def cleanup():
    for p in reversed(PROCESSES):
        stop(p, signal.SIGINT)
    shutil.rmtree(WORK, ignore_errors=True)


def stamp(i):
    ns = T0 * 1_000_000_000 + i * PERIOD_NS
    return RosTime(ns // 1_000_000_000, ns % 1_000_000_000)


def velodyne_cloud(points, t):
    """Velodyne's driver layout: x y z intensity (float32) ring (uint16) time (float32)."""
    msg = PointCloud2()
    msg.header.stamp, msg.header.frame_id = t, "velodyne"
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
    rec["ring"] = np.arange(len(points)) % 16
    msg.data = rec.tobytes()
    return msg


def quaternion(r):
    w = np.sqrt(max(1e-12, 1 + r[0, 0] + r[1, 1] + r[2, 2])) / 2
    return [(r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w),
            (r[1, 0] - r[0, 1]) / (4 * w), w]


def pose_message(m, t):
    tf = TransformStamped()
    tf.header.stamp, tf.header.frame_id, tf.child_frame_id = t, "odom", "velodyne"
    r = tf.transform.rotation
    r.x, r.y, r.z, r.w = quaternion(m[:3, :3])
    v = tf.transform.translation
    v.x, v.y, v.z = m[:3, 3]
    return TFMessage(transforms=[tf])


def odometry_message(m, t):
    """The sensor's pose as nav_msgs/Odometry (odom -> velodyne), as a driver gives it."""
    odom = Odometry()
    odom.header.stamp, odom.header.frame_id, odom.child_frame_id = t, "odom", "velodyne"
    q = odom.pose.pose.orientation
    q.x, q.y, q.z, q.w = quaternion(m[:3, :3])
    p = odom.pose.pose.position
    p.x, p.y, p.z = m[:3, 3]
    return odom


def malformed_clouds(good, t):
    """Four ways a PointCloud2 is broken: cut data, no x field, datatype 9, row_step too short."""
    cut = velodyne_cloud(good, t)
    cut.data = cut.data[: len(cut.data) // 2]
    no_x = velodyne_cloud(good, t)
    no_x.fields = no_x.fields[1:]
    bad_type = velodyne_cloud(good, t)
    bad_type.fields[2].datatype = 9
    short_rows = velodyne_cloud(good, t)
    short_rows.row_step = 10
    return [cut, no_x, bad_type, short_rows]


def write_drive_bag(build, work, frames, sensor_flags):
    """A simulated drive (lidarcast-sim) as work/drive.bag: /velodyne_points at 10 Hz, the
    sensor's pose as /tf (odom -> velodyne). Returns the scans."""
    subprocess.run([os.path.join(build, "tools", "lidarcast-sim"), "--out",
                    os.path.join(work, "sim"), "--sequences", "00", "--frames", str(frames),
                    "--seed", "5", *sensor_flags], check=True, capture_output=True)
    sequence = os.path.join(work, "sim", "sequences", "00")
    poses = np.loadtxt(os.path.join(sequence, "poses.txt")).reshape(-1, 3, 4)
    scans = [np.fromfile(os.path.join(sequence, "velodyne", f"{i:06d}.bin"),
                         dtype=np.float32).reshape(-1, 4) for i in range(frames)]
    with rosbag.Bag(os.path.join(work, "drive.bag"), "w") as bag:
        for i, points in enumerate(scans):
            m = np.eye(4)
            m[:3, :] = poses[i]
            bag.write("/tf", pose_message(m, stamp(i)), stamp(i))
            bag.write("/odom", odometry_message(m, stamp(i)), stamp(i))
            bag.write("/velodyne_points", velodyne_cloud(points, stamp(i)), stamp(i))
    return scans


def write_bags():
    subprocess.run([os.path.join(BUILD, "tools", "lidarcast-model"), "init", "--network", "small",
                    "--out", os.path.join(WORK, "small.lcm")], check=True, capture_output=True)
    scans = write_drive_bag(BUILD, WORK, FRAMES, ["--sensor_height", "16", "--sensor_width", "128"])
    # Every fifth scan replaced by a broken one (stamp kept): 4 broken clouds in the drive.
    with rosbag.Bag(os.path.join(WORK, "malformed.bag"), "w") as bag:
        broken = iter(malformed_clouds(scans[0], stamp(0)))
        for i, points in enumerate(scans):
            msg = velodyne_cloud(points, stamp(i))
            if i % 5 == 2 and i < 20:  # within 1.8 s
                msg = next(broken)
                msg.header.stamp = stamp(i)
            bag.write("/velodyne_points", msg, stamp(i))


class Graph:
    """roscore, lidarcast-server and lidarcast-ros, and a recorder of what the node publishes."""

    def __init__(self, node_params=(), launch=False):
        self.ros_port = free_port()
        self.env = dict(os.environ, ROS_MASTER_URI=f"http://127.0.0.1:{self.ros_port}",
                        ROS_HOME=WORK, ROS_LOG_DIR=os.path.join(WORK, "ros_log"),
                        ROS_IP="127.0.0.1")
        os.environ.update({k: self.env[k] for k in ("ROS_MASTER_URI", "ROS_HOME", "ROS_IP")})
        self.roscore = start("roscore", ["roscore", "-p", self.ros_port], self.env)
        self.wait_for(lambda: subprocess.run(["rostopic", "list"], env=self.env,
                                             capture_output=True).returncode == 0,
                      30, "roscore did not start")
        self.server_port = free_port()
        self.server = None
        self.start_server()
        self.lock = threading.Lock()
        self.steps = {k: [] for k in range(1, STEPS + 1)}  # (received, stamp ns, width, frame)
        self.all_steps = []  # (received, stamp ns, points of each step)
        self.diagnostics = []
        rospy.init_node("ros_node_test", anonymous=True, disable_signals=True)
        for k in range(1, STEPS + 1):
            rospy.Subscriber(f"{NODE}/prediction/step_{k}", PointCloud2, self.on_step, k,
                             queue_size=100)
        rospy.Subscriber(f"{NODE}/prediction/all_steps", PointCloud2, self.on_all, queue_size=100)
        rospy.Subscriber("/diagnostics", DiagnosticArray, self.on_diagnostics, queue_size=100)
        if launch:  # the launch file, from the ROS package the build makes
            self.env["ROS_PACKAGE_PATH"] = os.path.join(BUILD, "ros")
            argv = ["roslaunch", "lidarcast", "lidarcast.launch", "points:=/velodyne_points",
                    f"target:=127.0.0.1:{self.server_port}", "diagnostics_period:=0.25",
                    *(p.lstrip("_") for p in node_params)]
        else:
            argv = [os.path.join(BUILD, "client", "lidarcast-ros"), "points:=/velodyne_points",
                    f"__name:={NODE[1:]}", f"_target:=127.0.0.1:{self.server_port}",
                    "_diagnostics_period:=0.25", *node_params]
        self.node = start("node", argv, self.env)
        self.wait_for(lambda: self.latest("connection") is not None, 30,
                      "the node published no /diagnostics")

    def start_server(self):
        self.server = start("server", [os.path.join(BUILD, "server", "lidarcast-server"),
                                       "--model", os.path.join(WORK, "small.lcm"), "--address",
                                       f"127.0.0.1:{self.server_port}", "--metrics_port", "0",
                                       "--threads", "1"], self.env)
        client = os.path.join(BUILD, "client", "lidarcast-client")
        self.wait_for(lambda: subprocess.run([client, "--target",
                                              f"127.0.0.1:{self.server_port}", "--health"],
                                             capture_output=True).returncode == 0,
                      60, "lidarcast-server did not start")

    @staticmethod
    def wait_for(condition, seconds, message):
        end = time.time() + seconds
        while time.time() < end:
            if condition():
                return
            time.sleep(0.1)
        fail(message)

    def on_step(self, msg, k):
        with self.lock:
            self.steps[k].append((time.time(), msg.header.stamp.to_nsec(), msg.width,
                                  msg.header.frame_id))

    def on_all(self, msg):
        names = [f.name for f in msg.fields]
        step_field = msg.fields[names.index("step")]
        rec = np.frombuffer(bytes(msg.data), dtype=np.uint8).reshape(-1, msg.point_step)
        steps = rec[:, step_field.offset:step_field.offset + 2].copy().view("<u2").ravel()
        counts = [int(np.sum(steps == k)) for k in range(1, STEPS + 1)]
        with self.lock:
            self.all_steps.append((time.time(), msg.header.stamp.to_nsec(), counts))

    def on_diagnostics(self, msg):
        for status in msg.status:
            if status.name.startswith("lidarcast_ros"):
                with self.lock:
                    self.diagnostics.append((time.time(), status.level,
                                             {v.key: v.value for v in status.values}))

    def latest(self, key, numeric=False):
        with self.lock:
            if not self.diagnostics:
                return None
            value = self.diagnostics[-1][2][key]
        return float(value) if numeric else value

    def latency_p50s(self):
        """The p50 latency of every report period that had predictions, ms."""
        with self.lock:
            return [float(d["latency_p50_ms"]) for _, _, d in self.diagnostics
                    if int(d["latency_count"]) > 0]

    def counter(self, key):
        return int(self.latest(key, numeric=True))

    def play(self, bag, *flags):
        p = subprocess.run(["rosbag", "play", "-q", os.path.join(WORK, bag), *flags], env=self.env,
                           capture_output=True, text=True, timeout=300)
        check(p.returncode == 0, f"rosbag play failed: {p.stderr}")

    def settle(self):
        """Waits until the node has answered everything it sent and reported it."""
        def idle():
            c = self.diagnostics[-1][2] if self.diagnostics else None
            return c is not None and c["in_flight"] == "0"
        time.sleep(0.5)
        self.wait_for(idle, 20, "scans stayed in flight")
        time.sleep(0.6)  # one more diagnostics period

    def node_alive(self):
        return self.node.poll() is None


def check_every_step(graph, received_stamps):
    """Every published step: stamp = its scan's + k periods, the sensor's frame, and the points
    of step k equal to that step's share of the all-steps cloud of the same scan."""
    all_by_stamp = {s: counts for _, s, counts in graph.all_steps}
    check(set(all_by_stamp) <= set(received_stamps), "an all-steps cloud of no scan")
    for k in range(1, STEPS + 1):
        check(len(graph.steps[k]) == len(graph.all_steps),
              f"step {k}: {len(graph.steps[k])} clouds, {len(graph.all_steps)} all-steps clouds")
        for _, s, width, frame in graph.steps[k]:
            scan = s - k * PERIOD_NS
            check(scan in all_by_stamp, f"step {k} stamped {s}: no scan at {scan}")
            check(frame == "velodyne", f"step {k} in frame '{frame}'")
            check(width == all_by_stamp[scan][k - 1] and width > 0,
                  f"step {k} of scan {scan}: {width} points, {all_by_stamp[scan][k - 1]} in all")


def case_drive(graph):
    graph.play("drive.bag")
    graph.settle()
    stamps = [stamp(i).to_nsec() for i in range(FRAMES)]
    check_every_step(graph, stamps)
    answered = sorted(s for _, s, _ in graph.all_steps)
    check(answered == stamps[WARMUP:],
          f"predictions for {len(answered)} scans, not the {FRAMES - WARMUP} after the warm-up")
    check(graph.counter("scans_received") == FRAMES and graph.counter("scans_dropped") == 0,
          f"counters: {graph.diagnostics[-1][2]}")
    check(graph.counter("warming_up") == WARMUP, "warm-up answers")
    check(graph.counter("scans_without_pose") == 0, "scans sent without their /tf pose")
    info = subprocess.run(["rosnode", "info", NODE], env=graph.env, capture_output=True,
                          text=True).stdout
    for topic in [f"{NODE}/prediction/step_{k}" for k in range(1, STEPS + 1)] + [
            f"{NODE}/prediction/all_steps", "/diagnostics", "/velodyne_points", "/tf"]:
        check(topic in info, f"rosnode info does not list {topic}:\n{info}")
    print(f"drive: {len(answered)} predictions x {STEPS} steps, stamps and point counts right; "
          f"latency p50 per period {min(graph.latency_p50s()):.1f}-"
          f"{max(graph.latency_p50s()):.1f} ms")


def case_odometry(graph):
    """Poses from a nav_msgs/Odometry topic instead of /tf: every scan sent with its pose (the
    player waits 1 s after advertising, so that the node is subscribed to both topics)."""
    graph.play("drive.bag", "-d", "1")
    graph.settle()
    check_every_step(graph, [stamp(i).to_nsec() for i in range(FRAMES)])
    check(len(graph.all_steps) == FRAMES - WARMUP, f"{len(graph.all_steps)} predictions")
    check(graph.counter("scans_without_pose") == 0,
          f"{graph.counter('scans_without_pose')} scans sent without their odometry pose")
    print(f"odometry: {len(graph.all_steps)} predictions, every scan with its /odom pose")


def case_rates(graph):
    for rate in (1, 2):
        with graph.lock:
            first = len(graph.steps[1])
        start_time = time.time()
        graph.play("drive.bag", "-r", str(rate))
        graph.settle()
        with graph.lock:
            times = [t for t, _, _, _ in graph.steps[1][first:]]
        out_hz = (len(times) - 1) / (times[-1] - times[0])
        in_hz = 10 * rate
        print(f"rates: {in_hz} Hz in, {out_hz:.1f} Hz of step_1 out "
              f"({len(times)} clouds, {time.time() - start_time:.1f} s), dropped "
              f"{graph.counter('scans_dropped')}, latency p50 "
              f"{np.median(graph.latency_p50s()):.1f} ms")
        check(abs(out_hz - in_hz) < 0.2 * in_hz, f"{out_hz:.1f} Hz out for {in_hz} Hz in")


def case_drops(graph):
    """The server stalls (SIGSTOP) for 1.2 s mid-drive: the node keeps at most max_in_flight (2)
    scans unanswered and one waiting, drops the older ones and counts them; once the server is
    back, the next scans it predicts are the newest, not the backlog."""
    arrivals = []  # (received, stamp ns) of the input as the test sees it
    rospy.Subscriber("/velodyne_points", PointCloud2,
                     lambda m: arrivals.append((time.time(), m.header.stamp.to_nsec())),
                     queue_size=100)
    time.sleep(0.5)
    player = subprocess.Popen(["rosbag", "play", "-q", os.path.join(WORK, "drive.bag")],
                              env=graph.env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    PROCESSES.append(player)
    graph.wait_for(lambda: graph.counter("predictions") >= 3, 30, "no predictions before the stall")
    graph.server.send_signal(signal.SIGSTOP)
    stalled = time.time()
    stall_first = max(s for _, s in arrivals)
    in_flight_max = 0
    while time.time() < stalled + 1.2:
        in_flight_max = max(in_flight_max, graph.counter("in_flight"))
        time.sleep(0.02)
    newest_at_release = max(s for _, s in arrivals)
    released = time.time()
    graph.server.send_signal(signal.SIGCONT)
    player.wait(timeout=60)
    graph.settle()
    c = graph.diagnostics[-1][2]
    received, sent, dropped = (int(c[k]) for k in ("scans_received", "scans_sent", "scans_dropped"))
    answers = sum(int(c[k]) for k in ("predictions", "warming_up", "superseded", "errors"))
    check(received == FRAMES and sent + dropped == received and answers == sent, f"counters: {c}")
    check(in_flight_max <= 2, f"{in_flight_max} scans in flight, over max_in_flight 2")
    stall_scans = (newest_at_release - stall_first) // PERIOD_NS
    check(dropped >= stall_scans - 3, f"{dropped} dropped of {stall_scans} during the stall")
    later = sorted(s for t, s, _ in graph.all_steps if t > released)
    backlog = [s for s in later if stall_first + 2 * PERIOD_NS < s < newest_at_release]
    check(not backlog, f"predictions of the backlog after the stall: {backlog}")
    check(later and later[-1] == stamp(FRAMES - 1).to_nsec(), "the drive's last scan unpredicted")
    print(f"drops: server stalled 1.2 s ({stall_scans} scans): {received} received, {sent} sent, "
          f"{dropped} dropped, at most {in_flight_max} in flight; after the stall "
          f"{len(later)} predictions, none of the backlog")


def case_server_restart(graph):
    player = subprocess.Popen(["rosbag", "play", "-q", "-l", os.path.join(WORK, "drive.bag")],
                              env=graph.env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    PROCESSES.append(player)
    graph.wait_for(lambda: graph.counter("predictions") > 5, 30, "no predictions before the kill")
    graph.server.send_signal(signal.SIGKILL)
    graph.server.wait()
    killed = time.time()
    graph.wait_for(lambda: graph.latest("connection") == "down", 10, "the node never saw it down")
    time.sleep(2)
    check(graph.node_alive(), "the node died with the server")
    graph.start_server()
    serving = time.time()
    graph.wait_for(lambda: graph.latest("connection") == "up", 30, "the node never reconnected")
    up = time.time() - serving
    with graph.lock:
        before = len(graph.all_steps)
    graph.wait_for(lambda: len(graph.all_steps) > before + 5, 30, "no predictions after restart")
    back = time.time() - killed
    stop(player, signal.SIGINT)
    check(graph.counter("reconnects") == 1, f"reconnects {graph.counter('reconnects')}, not 1")
    with open(os.path.join(WORK, "node.log"), errors="replace") as f:
        log = f.read()
    check(log.count("is down") == 1 and log.count("is answering") == 2,
          "not one line per state change:\n" + log[-3000:])
    print(f"server_restart: answered again {up:.1f} s after the new server served, predictions "
          f"{back:.1f} s after the kill (down 2 s + the new server's start), "
          f"{graph.counter('scans_dropped')} scans dropped meanwhile, 1 reconnect")


def case_loop(graph):
    loops = 3
    player = subprocess.Popen(["rosbag", "play", "-q", "-l", os.path.join(WORK, "drive.bag")],
                              env=graph.env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    PROCESSES.append(player)
    graph.wait_for(lambda: graph.counter("window_restarts") >= loops - 1, 60, "no loop seen")
    time.sleep(FRAMES * 0.1 * 0.5)
    stop(player, signal.SIGINT)
    graph.settle()
    stamps = [stamp(i).to_nsec() for i in range(FRAMES)]
    check_every_step(graph, stamps)
    # rosbag play -l sends a loop's first scan right after the last: that one may still wait, and
    # a new window drops what waits of the old one.
    check(graph.counter("scans_dropped") <= graph.counter("window_restarts"),
          f"scans dropped: {graph.diagnostics[-1][2]}")
    # Each loop starts a new window: the first P - 1 scans after each jump are not predicted.
    order = [s for _, s, _ in sorted(graph.all_steps)]
    runs, run = [], [order[0]]
    for s in order[1:]:
        if s < run[-1]:
            runs.append(run)
            run = []
        run.append(s)
    runs.append(run)
    check(len(runs) >= loops, f"{len(runs)} runs of predictions for {loops} loops")
    for r in runs[1:]:
        check(r[0] == stamps[WARMUP],
              f"a loop's first prediction is for {r[0]}, not {stamps[WARMUP]}")
    print(f"loop: {graph.counter('window_restarts')} window restarts, each loop's predictions "
          f"from its scan {WARMUP + 1} on, {graph.counter('scans_dropped')} dropped at the jumps")


def case_malformed(graph):
    graph.play("malformed.bag")
    graph.settle()
    check(graph.node_alive(), "the node died")
    check(graph.counter("scans_refused") == 4, f"refused {graph.counter('scans_refused')}, not 4")
    check(graph.counter("predictions") > 0, "no predictions around the broken clouds")
    with open(os.path.join(WORK, "node.log"), errors="replace") as f:
        refusals = [line for line in f if "scan refused" in line]
    # The four came within 1.5 s: with log_throttle 5 s, one line.
    check(len(refusals) == 1, f"{len(refusals)} refusal lines, not 1 (throttled)")
    print(f"malformed: 4 broken clouds refused, logged once: {refusals[0].strip()[-120:]}; "
          f"{graph.counter('predictions')} predictions")


CASES = {"drive": case_drive, "odometry": case_odometry, "rates": case_rates, "drops": case_drops,
         "server_restart": case_server_restart, "loop": case_loop, "malformed": case_malformed}


def main():
    global BUILD, WORK, CASE
    if len(sys.argv) != 3 or sys.argv[2] not in CASES:
        print(f"usage: ros_node_test.py BUILD_DIR CASE; CASE is one of {', '.join(CASES)}")
        return 2
    BUILD, CASE = os.path.abspath(sys.argv[1]), sys.argv[2]
    WORK = tempfile.mkdtemp(prefix="lidarcast-ros-")
    try:
        write_bags()
        # The baseline answers real points from the poses; the untrained small model would not.
        params = ["_pose_source:=tf", "_fixed_frame:=odom", "_predictor:=constant_velocity"]
        if CASE == "odometry":
            params = ["_pose_source:=odometry", "odom:=/odom", "_predictor:=constant_velocity"]
        if CASE == "loop":  # and the answers as range images, re-projected by the node
            params += ["_encoding:=range"]
        if CASE == "drops":
            params += ["_max_in_flight:=2", "_max_pending:=1"]
        graph = Graph(params, launch=CASE == "drive")
        CASES[CASE](graph)
        check(graph.node_alive(), "the node died")
    finally:
        rospy.signal_shutdown("done")
        cleanup()
    return 0


if __name__ == "__main__":
    sys.exit(main())
