"""Recorded drives as users have them, read into scans for SensorStream.send():

    for scan in lidarcast.open_drive("drive.bag", topic="/velodyne_points", pose_topic="/tf"):
        stream.send(scan.points, pose=scan.pose, timestamp_us=scan.timestamp_us)

A drive is a KITTI sequence folder (velodyne/*.bin, poses.txt, times.txt), a folder of .pcd or
.ply files (one scan each in name order; a KITTI-style poses.txt beside them gives poses; names
that are seconds with a decimal point, as pcl_ros's bag_to_pcd writes them, give timestamps), or a
ROS 1 bag of sensor_msgs/PointCloud2 read with Debian's python3-rosbag. Points are (N, 4) float32
(x, y, z, intensity; intensity 0 where the file has none), found by field name in any order,
point step and byte order; points that are not finite or at (0, 0, 0) (no return) are dropped.
Errors are DriveError naming the file and where reading stopped. The same rules as the C++ tools
(core/lidarcast/drive), which the tests check.
"""
import bisect
import ctypes
import ctypes.util
import math
import os
import re

import numpy as np

__all__ = ["DriveError", "DriveScan", "open_drive", "read_pcd", "read_ply", "read_rosbag"]

_INTENSITY_NAMES = ("intensity", "scalar_intensity", "reflectance")
_MAX_POINTS = 1 << 24


class DriveError(Exception):
    """A drive or file that cannot be read; the message names the file and the place."""


class DriveScan:
    """One scan of a drive: points (N, 4) float32, pose (4 x 4) or None, timestamp_us or None."""

    __slots__ = ("points", "pose", "timestamp_us")

    def __init__(self, points, pose=None, timestamp_us=None):
        self.points, self.pose, self.timestamp_us = points, pose, timestamp_us

    def __repr__(self):
        return (f"DriveScan({len(self.points)} points, pose={'yes' if self.pose is not None else 'no'}"
                f", timestamp_us={self.timestamp_us})")


def _to_points(records, names, where):
    """records: a structured array; the points of its x, y, z and intensity fields."""
    for axis in "xyz":
        if axis not in names:
            raise DriveError(f"{where}: no field '{axis}' (fields: {', '.join(names)})")
    xyz = np.stack([np.asarray(records[a], dtype=np.float64).reshape(-1) for a in "xyz"], axis=1)
    out = np.zeros((len(xyz), 4), dtype=np.float32)
    out[:, :3] = xyz
    for name in _INTENSITY_NAMES:
        if name in names:
            out[:, 3] = np.nan_to_num(np.asarray(records[name], dtype=np.float64).reshape(-1))
            break
    keep = np.isfinite(out[:, :3]).all(axis=1) & (out[:, :3] != 0).any(axis=1)
    return out[keep]


def _structured(fields, itemsize, big_endian):
    """fields: (name, numpy type char, offset, count); a dtype reading them in place."""
    order = ">" if big_endian else "<"
    names, formats, offsets = [], [], []
    for name, char, offset, count in fields:
        if name in names or not name:
            continue  # PCL's padding fields are all named "_"
        base = np.dtype(order + char)
        if count < 1 or offset + base.itemsize * count > itemsize:
            raise DriveError(f"field '{name}' ({count} x {base} at byte {offset}) does not fit a "
                             f"record of {itemsize} bytes")
        names.append(name)
        formats.append((base, (count,)) if count > 1 else base)
        offsets.append(offset)
    return np.dtype({"names": names, "formats": formats, "offsets": offsets, "itemsize": itemsize})


# -- PCD ---------------------------------------------------------------------------------------

_PCD_TYPES = {("F", 4): "f4", ("F", 8): "f8", ("U", 1): "u1", ("U", 2): "u2", ("U", 4): "u4",
              ("U", 8): "u8", ("I", 1): "i1", ("I", 2): "i2", ("I", 4): "i4", ("I", 8): "i8"}


def _lzf_decompress(data, size, where):
    name = ctypes.util.find_library("lzf") or "liblzf.so.1"
    try:
        lib = ctypes.CDLL(name)
    except OSError as e:
        raise DriveError(f"{where}: binary_compressed PCD needs liblzf (Debian's liblzf1): {e}")
    out = ctypes.create_string_buffer(max(size, 1))
    got = lib.lzf_decompress(data, ctypes.c_uint(len(data)), out, ctypes.c_uint(size))
    if got != size:
        raise DriveError(f"{where}: the LZF data ({len(data)} bytes) does not decompress to "
                         f"{size} bytes")
    return out.raw[:size]


def read_pcd(path):
    """The points of a PCD file (DATA ascii, binary or binary_compressed), (N, 4) float32."""
    with open(path, "rb") as f:
        data = f.read()
    header, pos, line_number = {}, 0, 0
    while "DATA" not in header:
        end = data.find(b"\n", pos)
        if end < 0:
            raise DriveError(f"{path}: no DATA line: not a PCD file")
        line = data[pos:end].decode("ascii", "replace").strip()
        pos, line_number = end + 1, line_number + 1
        if not line or line.startswith("#"):
            continue
        words = line.split()
        header[words[0]] = words[1:]
    names = header.get("FIELDS") or header.get("COLUMNS")
    where = str(path)
    if not names:
        raise DriveError(f"{where}: no FIELDS line")
    try:
        sizes = [int(v) for v in header.get("SIZE", [])]
        counts = [int(v) for v in header.get("COUNT", ["1"] * len(names))]
        types = header.get("TYPE", [])
        width = int(header.get("WIDTH", ["0"])[0])
        height = int(header.get("HEIGHT", ["1"])[0])
        points = int(header["POINTS"][0]) if "POINTS" in header else width * max(height, 1)
    except (ValueError, IndexError) as e:
        raise DriveError(f"{where}: a header count: {e}")
    if not (len(sizes) == len(types) == len(counts) == len(names)):
        raise DriveError(f"{where}: FIELDS names {len(names)} fields, SIZE {len(sizes)}, TYPE "
                         f"{len(types)}, COUNT {len(counts)}")
    if points > _MAX_POINTS:
        raise DriveError(f"{where}: POINTS {points} is over {_MAX_POINTS}")
    fields, offset = [], 0
    for name, size, char, count in zip(names, sizes, types, counts):
        if (char, size) not in _PCD_TYPES:
            raise DriveError(f"{where}: TYPE {char} with SIZE {size} is not a PCD field type")
        fields.append((name, _PCD_TYPES[(char, size)], offset, count))
        offset += size * count
    record = offset
    kind = header["DATA"][0] if header["DATA"] else ""
    body = data[pos:]
    if kind == "ascii":
        values = body.decode("ascii", "replace").split()
        per_point = sum(counts)
        if len(values) < points * per_point:
            raise DriveError(f"{where}: at byte {len(data)}: the file ends after "
                             f"{len(values) // per_point} of {points} points")
        try:
            table = np.array(values[:points * per_point], dtype=np.float64).reshape(points, per_point)
        except ValueError as e:
            raise DriveError(f"{where}: at byte {pos}: {e}")
        columns, k = {}, 0
        for name, _, _, count in fields:
            columns.setdefault(name, table[:, k])
            k += count
        return _to_points(columns, list(columns), where)
    dtype = _structured(fields, record, False)
    if kind == "binary":
        if len(body) < points * record:
            raise DriveError(f"{where}: at byte {len(data)}: the file ends after "
                             f"{len(body) // record} of {points} points of {record} bytes")
        records = np.frombuffer(body, dtype=dtype, count=points)
    elif kind == "binary_compressed":
        if len(body) < 8:
            raise DriveError(f"{where}: at byte {pos}: no compressed and uncompressed sizes")
        compressed, uncompressed = np.frombuffer(body[:8], dtype="<u4")
        if uncompressed != points * record:
            raise DriveError(f"{where}: at byte {pos + 4}: uncompressed size {uncompressed} is not "
                             f"{points} points of {record} bytes")
        if compressed > len(body) - 8:
            raise DriveError(f"{where}: at byte {pos + 8}: compressed size {compressed} but "
                             f"{len(body) - 8} bytes follow")
        raw = _lzf_decompress(body[8:8 + int(compressed)], int(uncompressed), f"{where}: at byte "
                              f"{pos + 8}") if uncompressed else b""
        columns, start = {}, 0  # PCL stores the fields one after another
        for name, char, _, count in fields:
            width = np.dtype(char).itemsize * count
            column = np.frombuffer(raw, dtype="<" + char, count=points * count, offset=start)
            columns.setdefault(name, column.reshape(points, count)[:, 0])
            start += points * width
        return _to_points(columns, list(columns), where)
    else:
        raise DriveError(f"{where}: DATA {kind}: not ascii, binary or binary_compressed")
    return _to_points(records, dtype.names, where)


# -- PLY ---------------------------------------------------------------------------------------

_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2",
              "int16": "i2", "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4",
              "uint": "u4", "uint32": "u4", "float": "f4", "float32": "f4", "double": "f8",
              "float64": "f8"}


def read_ply(path):
    """The vertices of a PLY file (ascii, binary_little_endian, binary_big_endian), (N, 4)."""
    with open(path, "rb") as f:
        data = f.read()
    where = str(path)
    if not data.startswith(b"ply"):
        raise DriveError(f"{where}: not a PLY file (no 'ply' line)")
    end = data.find(b"end_header")
    if end < 0:
        raise DriveError(f"{where}: no end_header line")
    body_start = data.find(b"\n", end) + 1
    elements, fmt = [], None
    for number, line in enumerate(data[:end].decode("ascii", "replace").splitlines(), 1):
        words = line.split()
        if not words or words[0] in ("ply", "comment", "obj_info"):
            continue
        if words[0] == "format":
            fmt = words[1]
        elif words[0] == "element":
            elements.append((words[1], int(words[2]), []))
        elif words[0] == "property":
            if len(words) == 5 and words[1] == "list":
                elements[-1][2].append((words[4], _PLY_TYPES[words[3]], _PLY_TYPES[words[2]]))
            elif len(words) == 3 and words[1] in _PLY_TYPES:
                elements[-1][2].append((words[2], _PLY_TYPES[words[1]], None))
            else:
                raise DriveError(f"{where}: line {number}: property '{line}'")
    if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
        raise DriveError(f"{where}: format {fmt} is not a PLY format")
    order = ">" if fmt == "binary_big_endian" else "<"
    pos, tokens = body_start, None
    if fmt == "ascii":
        tokens = data[body_start:].split()
        pos = 0
    for name, count, props in elements:
        if name == "vertex":
            if count > _MAX_POINTS:
                raise DriveError(f"{where}: {count} vertices is over {_MAX_POINTS}")
            if any(p[2] for p in props):
                raise DriveError(f"{where}: a vertex property is a list")
            names = [p[0] for p in props]
            if fmt == "ascii":
                n = count * len(props)
                if len(tokens) - pos < n:
                    raise DriveError(f"{where}: the file ends inside the vertices")
                table = np.array(tokens[pos:pos + n], dtype=np.float64).reshape(count, len(props))
                return _to_points({k: table[:, i] for i, k in enumerate(names)}, names, where)
            dtype = np.dtype([(p[0], order + p[1]) for p in props])
            if len(data) - pos < count * dtype.itemsize:
                raise DriveError(f"{where}: at byte {len(data)}: the file ends inside the vertices")
            return _to_points(np.frombuffer(data, dtype=dtype, count=count, offset=pos), names,
                              where)
        for _ in range(count):  # another element before the vertices: skipped value by value
            for _, item, list_count in props:
                items = 1
                if list_count is not None:
                    if fmt == "ascii":
                        items, pos = int(float(tokens[pos])), pos + 1
                    else:
                        size = np.dtype(list_count).itemsize
                        items = int(np.frombuffer(data, order + list_count, 1, pos)[0])
                        pos += size
                pos += items if fmt == "ascii" else items * np.dtype(item).itemsize
    raise DriveError(f"{where}: no vertex element")


# -- ROS bags ----------------------------------------------------------------------------------

# sensor_msgs/PointField datatypes 1..8
_ROS_TYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}


def decode_point_cloud2(msg, where="PointCloud2"):
    """The points of a sensor_msgs/PointCloud2 message (any field order, step, byte order)."""
    fields = []
    for f in msg.fields:
        if f.datatype not in _ROS_TYPES:
            raise DriveError(f"{where}: field '{f.name}' has datatype {f.datatype} (1 to 8)")
        fields.append((f.name, _ROS_TYPES[f.datatype], f.offset, f.count))
    dtype = _structured(fields, msg.point_step, bool(msg.is_bigendian))
    if msg.width * msg.height > _MAX_POINTS:
        raise DriveError(f"{where}: {msg.width} x {msg.height} points is over {_MAX_POINTS}")
    if msg.row_step < msg.width * msg.point_step:
        raise DriveError(f"{where}: row_step {msg.row_step} is under {msg.width} points of "
                         f"{msg.point_step} bytes")
    data = bytes(msg.data)
    if len(data) < msg.row_step * msg.height:
        raise DriveError(f"{where}: data holds {len(data)} bytes, {msg.height} rows of "
                         f"{msg.row_step} need {msg.row_step * msg.height}")
    rows = [np.frombuffer(data, dtype=dtype, count=msg.width, offset=r * msg.row_step)
            for r in range(msg.height)]
    records = np.concatenate(rows) if rows else np.zeros(0, dtype=dtype)
    return _to_points(records, dtype.names, where)


def _rigid(translation, q):
    """A 4 x 4 transform from a translation (3,) and a quaternion (x, y, z, w)."""
    x, y, z, w = np.asarray(q, dtype=np.float64) / (np.linalg.norm(q) or 1.0)
    m = np.eye(4)
    m[:3, :3] = [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                 [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                 [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]
    m[:3, 3] = translation
    return m


def _matrix(translation, q):
    """A 4 x 4 transform from ROS geometry_msgs (Vector3 or Point, Quaternion)."""
    return _rigid([translation.x, translation.y, translation.z], [q.x, q.y, q.z, q.w])


def _quaternion(r):
    """(x, y, z, w) of a rotation matrix (Shepperd's method)."""
    t = np.trace(r)
    if t > 0:
        s = 2 * math.sqrt(1 + t)
        return np.array([(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s,
                         (r[1, 0] - r[0, 1]) / s, s / 4])
    i = int(np.argmax(np.diag(r)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2 * math.sqrt(1 + r[i, i] - r[j, j] - r[k, k])
    q = np.zeros(4)
    q[i], q[j], q[k] = s / 4, (r[j, i] + r[i, j]) / s, (r[k, i] + r[i, k]) / s
    q[3] = (r[k, j] - r[j, k]) / s
    return q


def _interpolate(a, b, t):
    """Between two rigid transforms: translation linearly, rotation spherically."""
    qa, qb = _quaternion(a[:3, :3]), _quaternion(b[:3, :3])
    if qa @ qb < 0:
        qb = -qb
    angle = math.acos(min(1.0, float(qa @ qb)))
    if angle < 1e-12:
        q = qa
    else:
        q = (math.sin((1 - t) * angle) * qa + math.sin(t * angle) * qb) / math.sin(angle)
    return _rigid((1 - t) * a[:3, 3] + t * b[:3, 3], q)


class TransformBuffer:
    """Frames with one parent each, moving links interpolated (as core/lidarcast/drive)."""

    def __init__(self, tolerance_us=100_000):
        self.links, self.tolerance_us = {}, tolerance_us

    def add(self, parent, child, stamp_us, matrix, is_static):
        link = self.links.setdefault(child, {"parent": parent, "static": is_static, "t": [], "m": []})
        if link["parent"] != parent:
            raise DriveError(f"frame '{child}' has two parents, '{link['parent']}' and '{parent}'")
        if is_static:
            link["static"], link["t"], link["m"] = True, [stamp_us], [matrix]
            return
        i = bisect.bisect_right(link["t"], stamp_us)
        link["t"].insert(i, stamp_us)
        link["m"].insert(i, matrix)

    def _at(self, child, link, stamp_us):
        t, m = link["t"], link["m"]
        if link["static"]:
            return m[0]
        i = bisect.bisect_left(t, stamp_us)
        if i < len(t) and t[i] == stamp_us:
            return m[i]
        if i == 0 or i == len(t):
            j = 0 if i == 0 else len(t) - 1
            if abs(t[j] - stamp_us) <= self.tolerance_us:
                return m[j]
            raise DriveError(f"no transform from '{link['parent']}' to '{child}' at "
                             f"{stamp_us * 1e-6} s: it is known from {t[0] * 1e-6} to "
                             f"{t[-1] * 1e-6} s")
        return _interpolate(m[i - 1], m[i], (stamp_us - t[i - 1]) / (t[i] - t[i - 1]))

    def root(self, frame):
        for _ in range(64):
            if frame not in self.links:
                return frame
            frame = self.links[frame]["parent"]
        return frame

    def _to_root(self, frame, stamp_us):
        pose = np.eye(4)
        for _ in range(64):
            link = self.links.get(frame)
            if link is None:
                return pose, frame
            pose = self._at(frame, link, stamp_us) @ pose
            frame = link["parent"]
        raise DriveError(f"the chain above frame '{frame}' is a loop or over 64 long")

    def lookup(self, fixed, frame, stamp_us):
        frame_pose, frame_root = self._to_root(frame, stamp_us)
        fixed_pose, fixed_root = self._to_root(fixed, stamp_us)
        if frame_root != fixed_root:
            raise DriveError(f"frames '{fixed}' and '{frame}' are not connected (their chains end "
                             f"in '{fixed_root}' and '{frame_root}')")
        return np.linalg.inv(fixed_pose) @ frame_pose


def _us(stamp):
    return int(stamp.secs) * 1_000_000 + int(stamp.nsecs) // 1000


def read_rosbag(path, topic=None, pose_topic=None, fixed_frame=None):
    """The scans of a ROS 1 bag's sensor_msgs/PointCloud2 topic (python3-rosbag), in bag order.

    topic: the cloud topic (None: the bag's only one); pose_topic: a nav_msgs/Odometry or
    tf2_msgs/TFMessage topic (/tf; /tf_static is read with either) giving each scan's sensor pose
    in fixed_frame (None: the Odometry messages' frame, or the top of the sensor's TF tree).
    """
    try:
        import rosbag
    except ImportError as e:
        raise DriveError(f"{path}: reading ROS bags needs Debian's python3-rosbag: {e}")
    where = str(path)
    try:
        bag = rosbag.Bag(str(path))
    except Exception as e:  # rosbag raises its own ROSBagException and others
        raise DriveError(f"{where}: not a readable ROS bag: {e}")
    try:
        info = bag.get_type_and_topic_info().topics
        clouds = sorted(t for t, v in info.items() if v.msg_type == "sensor_msgs/PointCloud2")
        if topic is None:
            if len(clouds) != 1:
                raise DriveError(f"{where}: {len(clouds)} sensor_msgs/PointCloud2 topics "
                                 f"({', '.join(clouds)}); name one with topic=")
            topic = clouds[0]
        elif topic not in clouds:
            raise DriveError(f"{where}: no sensor_msgs/PointCloud2 topic '{topic}' (there are: "
                             f"{', '.join(clouds)})")
        poses = None
        if pose_topic:
            kind = info[pose_topic].msg_type if pose_topic in info else None
            if kind not in ("nav_msgs/Odometry", "tf2_msgs/TFMessage"):
                raise DriveError(f"{where}: the pose topic '{pose_topic}' " +
                                 ("is not in the bag" if kind is None else
                                  f"is {kind}, not nav_msgs/Odometry or tf2_msgs/TFMessage"))
            tf, fixed = TransformBuffer(), fixed_frame
            topics = [pose_topic] + (["/tf_static"] if "/tf_static" in info else [])
            for t, msg, _ in bag.read_messages(topics=topics):
                if t == "/tf_static" or kind == "tf2_msgs/TFMessage":
                    for x in msg.transforms:
                        tf.add(x.header.frame_id, x.child_frame_id, _us(x.header.stamp),
                               _matrix(x.transform.translation, x.transform.rotation),
                               t == "/tf_static")
                else:
                    fixed = fixed or msg.header.frame_id
                    tf.add(msg.header.frame_id, msg.child_frame_id, _us(msg.header.stamp),
                           _matrix(msg.pose.pose.position, msg.pose.pose.orientation), False)
            poses = (tf, fixed)
    except BaseException:
        bag.close()
        raise
    return _bag_scans(bag, where, topic, pose_topic, poses)


def _bag_scans(bag, where, topic, pose_topic, poses):
    with bag:
        for i, (_, msg, _) in enumerate(bag.read_messages(topics=[topic])):
            stamp = _us(msg.header.stamp)
            place = (f"{where}: cloud {i} on '{topic}' (stamp {msg.header.stamp.secs}."
                     f"{msg.header.stamp.nsecs:09d} s)")
            points = decode_point_cloud2(msg, place)
            pose = None
            if poses is not None:
                tf, fixed = poses
                frame = msg.header.frame_id
                target = fixed or tf.root(frame)
                try:
                    if target == frame:
                        raise DriveError(f"the sensor frame '{frame}' has no transform to any other")
                    pose = tf.lookup(target, frame, stamp)
                except DriveError as e:
                    raise DriveError(f"{where}: the pose of cloud {i} on '{topic}' from "
                                     f"'{pose_topic}': {e}") from None
            yield DriveScan(points, pose, stamp)


# -- folders -------------------------------------------------------------------------------------

def _read_poses(path):
    rows = np.loadtxt(path, ndmin=2)
    if rows.shape[1] != 12:
        raise DriveError(f"{path}: a pose is 12 numbers per line (3 x 4), got {rows.shape[1]}")
    poses = np.tile(np.eye(4), (len(rows), 1, 1))
    poses[:, :3, :] = rows.reshape(-1, 3, 4)
    return poses


def _stamp_from_name(stem):
    m = re.fullmatch(r"(\d+)\.(\d+)", stem)
    if not m:
        return None
    return int(m.group(1)) * 1_000_000 + int((m.group(2) + "000000")[:6])


def _kitti_lidar_poses(path, poses):
    """KITTI's poses are camera 0's; with calib.txt's Tr they become the LiDAR's, Tr^-1 T Tr."""
    calib = os.path.join(path, "calib.txt")
    if not os.path.exists(calib):
        return poses
    with open(calib) as f:
        for line in f:
            if line.startswith("Tr:"):
                tr = np.eye(4)
                tr[:3, :] = np.array(line.split()[1:13], dtype=np.float64).reshape(3, 4)
                return np.linalg.inv(tr) @ poses @ tr
    return poses


def _scans(read, files, poses, stamps):
    for i, f in enumerate(files):
        yield DriveScan(read(f), None if poses is None else poses[i],
                        None if stamps is None else stamps[i])


def _read_kitti_bin(path):
    data = np.fromfile(path, dtype="<f4")
    if data.size % 4:
        raise DriveError(f"{path}: {data.size * 4} bytes is not a whole number of 16-byte points")
    return _to_points({k: data[i::4] for i, k in enumerate("xyz")} | {"intensity": data[3::4]},
                      ["x", "y", "z", "intensity"], str(path))


def open_drive(path, topic=None, pose_topic=None, fixed_frame=None):
    """The scans of a drive, in order, as DriveScan (an iterator; each file read when reached).

    path: a KITTI sequence folder (velodyne/; poses.txt moved into the LiDAR frame with
    calib.txt's Tr, times.txt), a folder of .pcd or .ply files, or a ROS bag (read_rosbag's
    topic, pose_topic, fixed_frame).
    """
    path = str(path)
    if os.path.isfile(path):
        if path.lower().endswith(".bag"):
            return read_rosbag(path, topic, pose_topic, fixed_frame)
        raise DriveError(f"{path}: a file that is not a ROS bag (.bag)")
    if not os.path.isdir(path):
        raise DriveError(f"{path}: no such file or folder")
    if os.path.isdir(os.path.join(path, "velodyne")):
        folder = os.path.join(path, "velodyne")
        files = sorted(os.path.join(folder, f) for f in os.listdir(folder) if f.endswith(".bin"))
        stamps = poses = None
        if os.path.exists(os.path.join(path, "times.txt")):
            stamps = [round(t * 1e6) for t in np.loadtxt(os.path.join(path, "times.txt"), ndmin=1)]
            stamps = stamps if len(stamps) == len(files) else None
        if os.path.exists(os.path.join(path, "poses.txt")):
            poses = _kitti_lidar_poses(path, _read_poses(os.path.join(path, "poses.txt")))
            poses = poses[:len(files)] if len(poses) >= len(files) else None
        return _scans(_read_kitti_bin, files, poses, stamps)
    files = sorted(f for f in os.listdir(path) if f.lower().endswith((".pcd", ".ply")))
    if not files:
        raise DriveError(f"{path}: neither a KITTI sequence (velodyne/) nor a folder of .pcd or "
                         f".ply files")
    kinds = {os.path.splitext(f)[1].lower() for f in files}
    if len(kinds) > 1:
        raise DriveError(f"{path}: both .pcd and .ply files; a drive is one kind")
    poses = None
    if os.path.exists(os.path.join(path, "poses.txt")):
        poses = _read_poses(os.path.join(path, "poses.txt"))
        if len(poses) != len(files):
            raise DriveError(f"{path}/poses.txt: {len(poses)} poses for {len(files)} files")
    stamps = [_stamp_from_name(os.path.splitext(f)[0]) for f in files]
    if None in stamps:
        stamps = None
    read = read_pcd if ".pcd" in kinds else read_ply
    return _scans(read, [os.path.join(path, f) for f in files], poses, stamps)
