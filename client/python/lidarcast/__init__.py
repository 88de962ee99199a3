"""Python client of lidarcast-server, the LiDAR scan prediction service (lidarcast.v1).

    import lidarcast
    with lidarcast.Client("localhost:50051") as client:
        with client.stream("car-1") as stream:
            stream.send(points)            # (N, 4) float32: x, y, z, intensity
            ...
            stream.close()
            for p in stream.predictions():
                p.frames                   # F arrays (N, 3), p.timestamps_us

docs/PYTHON.md has the whole API.
"""
from ._version import __version__
from .client import (Client, LidarcastError, ModelInfo, Prediction, SensorStream, TlsConfig,
                     WarmingUp, make_scan)
from .drives import DriveError, DriveScan, open_drive, read_pcd, read_ply, read_rosbag
from .geometry import SensorGeometry

__all__ = ["Client", "DriveError", "DriveScan", "LidarcastError", "ModelInfo", "Prediction",
           "SensorGeometry", "SensorStream", "TlsConfig", "WarmingUp", "make_scan", "open_drive",
           "read_pcd", "read_ply", "read_rosbag", "__version__"]
