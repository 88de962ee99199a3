"""The sensor geometry ModelInfo gives, and the wire formats of scans and predictions
(core/lidarcast/io/wire_format.h): little-endian float32 points, uint16 range images in 2 mm steps
with 0 for "no point", re-projected through each pixel's centre as the C++ RangeProjector does."""
import dataclasses
import math

import numpy as np

RANGE_SCALE_M = 0.002  # metres per unit of the uint16 range encodings


@dataclasses.dataclass(frozen=True)
class SensorGeometry:
    name: str
    height: int
    width: int
    fov_up_deg: float
    fov_down_deg: float
    min_range_m: float
    max_range_m: float

    @classmethod
    def from_proto(cls, sensor):
        return cls(sensor.name, sensor.height, sensor.width, sensor.fov_up_deg, sensor.fov_down_deg,
                   sensor.min_range_m, sensor.max_range_m)

    def pixel_directions(self):
        """(H * W, 3) float32 unit rays through each pixel's centre, row-major, computed in
        float64 and rounded to float32 as RangeProjector's."""
        deg = math.pi / 180.0
        up, down = self.fov_up_deg * deg, self.fov_down_deg * deg
        fov = abs(up) + abs(down)
        rows = np.arange(self.height, dtype=np.float64)
        cols = np.arange(self.width, dtype=np.float64)
        pitch = (1.0 - (rows + 0.5) / self.height) * fov - (-down)
        yaw = math.pi * (1.0 - 2.0 * (cols + 0.5) / self.width)
        pitch, yaw = np.meshgrid(pitch, yaw, indexing="ij")
        rays = np.stack([np.cos(pitch) * np.cos(yaw), np.cos(pitch) * np.sin(yaw), np.sin(pitch)],
                        axis=-1)
        return rays.reshape(-1, 3).astype(np.float32)


def encode_points(points):
    """(N, 3) or (N, 4) array (x, y, z[, intensity]) to the bytes of a scan, and whether it has
    intensity."""
    points = np.asarray(points)
    if points.ndim != 2 or points.shape[1] not in (3, 4):
        raise ValueError(f"points must be an (N, 3) or (N, 4) array, got shape {points.shape}")
    return np.ascontiguousarray(points, dtype="<f4").tobytes(), points.shape[1] == 4


def decode_points(data):
    """The (N, 3) float32 points of a predicted frame in POINTS_F32."""
    if len(data) % 12:
        raise ValueError(f"a points frame holds a multiple of 12 bytes, not {len(data)}")
    return np.frombuffer(data, dtype="<f4").reshape(-1, 3).astype(np.float32)


def decode_range_image(data, geometry):
    """(H, W) float32 metres of a RANGE_IMAGE_U16 frame, -1 where there is no point."""
    pixels = geometry.height * geometry.width
    if len(data) != 2 * pixels:
        raise ValueError(f"a {geometry.height} x {geometry.width} range image holds {2 * pixels} "
                         f"bytes, not {len(data)}")
    codes = np.frombuffer(data, dtype="<u2")
    ranges = np.where(codes == 0, np.float32(-1.0),
                      codes.astype(np.float32) * np.float32(RANGE_SCALE_M))
    return ranges.reshape(geometry.height, geometry.width).astype(np.float32)


def reproject(ranges, directions):
    """The (N, 3) float32 points of the pixels with a range, in row-major pixel order."""
    flat = np.asarray(ranges, dtype=np.float32).reshape(-1)
    keep = flat > 0
    return (directions[keep] * flat[keep, None]).astype(np.float32)
