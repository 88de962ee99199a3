"""The lidarcast Python client. Offline on Debian 12:
  apt install python3-grpcio python3-protobuf python3-numpy protobuf-compiler protobuf-compiler-grpc
  pip install --no-build-isolation ./client/python
The stubs are generated from ../../proto when the package is built."""
import os
import sys

from setuptools import setup
from setuptools.command.build_py import build_py

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import lidarcast_build  # noqa: E402


class BuildWithStubs(build_py):
    def run(self):
        super().run()
        lidarcast_build.generate_stubs(self.build_lib)


setup(
    name="lidarcast",
    version=lidarcast_build.proto_version(),
    description="Client of the lidarcast LiDAR scan prediction service (lidarcast.v1)",
    packages=["lidarcast"],
    py_modules=[],
    python_requires=">=3.9",
    install_requires=["grpcio", "protobuf", "numpy"],
    cmdclass={"build_py": BuildWithStubs},
)
