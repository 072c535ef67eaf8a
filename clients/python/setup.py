"""Builds tumbler_dem, the Python client of demd, generating its gRPC stubs from ../../proto.

    /usr/bin/python3 -m pip install --no-build-isolation --no-index --target DIR clients/python
    python -m pip install clients/python            (in a venv made with --system-site-packages)
    /usr/bin/python3 setup.py build_py --build-lib DIR   (what CMake runs for the build tree)

The stubs are generated at build time, never committed, by Debian's protoc and grpc_python_plugin
(PROTOC and GRPC_PYTHON_PLUGIN override the paths; DEM_PROTO_DIR the proto folder). There is no
pyproject.toml on purpose: without one, pip builds with the setuptools and wheel already installed
(Debian's), so the install needs no package index.
"""
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = Path(__file__).resolve().parent
PROTO_DIR = Path(os.environ.get("DEM_PROTO_DIR", HERE.parent.parent / "proto"))
# demctl compare's script, which tumbler_dem.compare runs too: one implementation for both.
COMPARE_SCRIPT = HERE.parent.parent / "client" / "plot" / "dem_compare.py"
PROTOC = os.environ.get("PROTOC", "/usr/bin/protoc")
GRPC_PYTHON_PLUGIN = os.environ.get("GRPC_PYTHON_PLUGIN", "/usr/bin/grpc_python_plugin")
# Where the stubs go inside the package.
STUB_PACKAGE = Path("tumbler_dem", "_proto")


def generate_stubs(build_lib: Path) -> None:
    """Writes the messages and stubs of dem/v1/dem.proto and proto_extra/ under build_lib.

    protoc names a generated module's imports after the .proto's path below its -I folder: from
    -I proto/, dem_pb2_grpc.py would `from dem.v1 import dem_pb2`, a top-level package `dem` that
    needs the stub folder on sys.path. So the protos are laid out in a scratch folder at the path
    they take in the package (tumbler_dem/_proto/dem/v1/dem.proto) and compiled from there: the
    generated imports are then `from tumbler_dem._proto.dem.v1 import dem_pb2`, absolute within
    our package, with no sys.path change and no rewriting of generated code.
    """
    dem_proto = PROTO_DIR / "dem" / "v1" / "dem.proto"
    if not dem_proto.is_file():
        raise SystemExit(f"tumbler_dem: {dem_proto} not found; set DEM_PROTO_DIR to the proto "
                         "folder")
    for tool in (PROTOC, GRPC_PYTHON_PLUGIN):
        if not os.access(tool, os.X_OK):
            raise SystemExit(f"tumbler_dem: {tool} not found (Debian: protobuf-compiler, "
                             "protobuf-compiler-grpc)")
    with tempfile.TemporaryDirectory() as scratch:
        stage = Path(scratch) / STUB_PACKAGE
        (stage / "dem" / "v1").mkdir(parents=True)
        shutil.copy(dem_proto, stage / "dem" / "v1")
        extras = []
        for extra in sorted((HERE / "proto_extra").glob("*.proto")):
            shutil.copy(extra, stage)
            extras.append(str(STUB_PACKAGE / extra.name))
        protoc = [PROTOC, f"-I{scratch}", f"--python_out={build_lib}"]
        subprocess.run(protoc + [f"--plugin=protoc-gen-grpc_python={GRPC_PYTHON_PLUGIN}",
                                 f"--grpc_python_out={build_lib}",
                                 str(STUB_PACKAGE / "dem" / "v1" / "dem.proto")], check=True)
        subprocess.run(protoc + extras, check=True)  # messages only: they define no service
    for package in (STUB_PACKAGE, STUB_PACKAGE / "dem", STUB_PACKAGE / "dem" / "v1"):
        (build_lib / package / "__init__.py").touch()


class BuildPyWithStubs(build_py):
    """build_py that also generates the gRPC stubs into the build folder."""

    def run(self):
        super().run()
        generate_stubs(Path(self.build_lib))
        if not COMPARE_SCRIPT.is_file():
            raise SystemExit(f"tumbler_dem: {COMPARE_SCRIPT} not found")
        shutil.copy(COMPARE_SCRIPT, Path(self.build_lib) / "tumbler_dem" / "_compare.py")


setup(
    name="tumbler_dem",
    version="0.1.0",
    description="Python client of demd, the tumbler DEM service (dem.v1 gRPC API)",
    long_description=(HERE / "README.md").read_text(encoding="utf-8"),
    long_description_content_type="text/markdown",
    python_requires=">=3.9",
    packages=["tumbler_dem"],
    # The dependencies (grpcio, protobuf, h5py, numpy, xarray) are Debian's python3-* packages
    # (scripts/install-deps) and are not declared: `pip install --target` ignores the installed
    # ones and would look for them on a package index.
    cmdclass={"build_py": BuildPyWithStubs},
)
