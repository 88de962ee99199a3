"""Generates the gRPC stubs of lidarcast.v1 from proto/ into the package (never kept by hand).

Used by setup.py (build and install) and by the tests (the package used from the source tree):
  python3 lidarcast_build.py OUT_DIR   writes OUT_DIR/lidarcast/ (the package and its stubs)
Needs protoc (Debian: protobuf-compiler) and grpc_python_plugin (protobuf-compiler-grpc).
"""
import os
import re
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
PROTO_ROOT = os.path.join(os.path.dirname(os.path.dirname(HERE)), "proto")
PROTO = os.path.join("lidarcast", "v1", "lidarcast.proto")


def proto_version(proto_root=PROTO_ROOT):
    """The package version follows the proto package: lidarcast.vN gives N.0.0."""
    with open(os.path.join(proto_root, PROTO)) as f:
        match = re.search(r"^package\s+lidarcast\.v(\d+)\s*;", f.read(), re.M)
    if not match:
        raise RuntimeError(f"{PROTO}: no 'package lidarcast.vN;'")
    return f"{match.group(1)}.0.0"


def generate_stubs(package_parent, proto_root=PROTO_ROOT):
    """Writes package_parent/lidarcast/v1/lidarcast_pb2{,_grpc}.py and lidarcast/_version.py."""
    plugin = shutil.which("grpc_python_plugin")
    protoc = shutil.which("protoc")
    if not plugin or not protoc:
        raise RuntimeError("generating the stubs needs protoc and grpc_python_plugin "
                           "(Debian: apt install protobuf-compiler protobuf-compiler-grpc)")
    os.makedirs(os.path.join(package_parent, "lidarcast", "v1"), exist_ok=True)
    subprocess.run([protoc, f"--plugin=protoc-gen-grpc_python={plugin}", f"-I{proto_root}",
                    f"--python_out={package_parent}", f"--grpc_python_out={package_parent}",
                    os.path.join(proto_root, PROTO)], check=True)
    with open(os.path.join(package_parent, "lidarcast", "v1", "__init__.py"), "w") as f:
        f.write('"""Stubs generated from proto/lidarcast/v1/lidarcast.proto."""\n')
    with open(os.path.join(package_parent, "lidarcast", "_version.py"), "w") as f:
        f.write(f'__version__ = "{proto_version(proto_root)}"\n')


def build_tree(out_dir):
    """The package with its stubs in out_dir, for use without installing (PYTHONPATH=out_dir)."""
    target = os.path.join(out_dir, "lidarcast")
    shutil.copytree(os.path.join(HERE, "lidarcast"), target, dirs_exist_ok=True,
                    ignore=shutil.ignore_patterns("__pycache__", "v1", "_version.py"))
    generate_stubs(out_dir)
    return out_dir


if __name__ == "__main__":
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    print(build_tree(sys.argv[1]))
