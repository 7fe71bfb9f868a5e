"""Builds the package and generates the gRPC stubs from proto/ at build time (grpcio-tools)."""
import pathlib

from setuptools import setup
from setuptools.command.build_py import build_py

HERE = pathlib.Path(__file__).resolve().parent
PROTO_FILE = "hawkmoth/v1/hawkmoth.proto"


def proto_root():
    for candidate in (HERE / "proto", HERE.parent.parent / "proto"):
        if (candidate / PROTO_FILE).exists():
            return candidate
    raise RuntimeError(f"cannot find {PROTO_FILE}: build from the hawkmoth repository (clients/python)")


class BuildWithStubs(build_py):
    def run(self):
        super().run()
        from grpc_tools import protoc
        import grpc_tools

        out = pathlib.Path(self.build_lib)
        root = proto_root()
        include = pathlib.Path(grpc_tools.__file__).parent / "_proto"
        args = [
            "grpc_tools.protoc",
            f"-I{root}",
            f"-I{include}",
            f"--python_out={out}",
            f"--pyi_out={out}",
            f"--grpc_python_out={out}",
            str(root / PROTO_FILE),
        ]
        if protoc.main(args) != 0:
            raise RuntimeError("protoc failed")
        # `hawkmoth` itself stays a namespace package: the in-process package (python/) owns
        # hawkmoth/__init__.py, and the two install side by side.
        init = out / "hawkmoth" / "v1" / "__init__.py"
        init.parent.mkdir(parents=True, exist_ok=True)
        init.touch()


setup(cmdclass={"build_py": BuildWithStubs})
