"""Builds kneeimu's extension with the project's own CMake build (pyproject.toml has the metadata).

The C++ stages need Eigen, Ceres, HDF5, ... from Debian (scripts/setup.sh installs them and the
npm packages the configure step expects). The build directory is reused between runs; set
KNEEIMU_CMAKE_ARGS for extra configure arguments.
"""

import os
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

HERE = Path(__file__).resolve().parent


class CMakeExtension(Extension):
    def __init__(self, name):
        super().__init__(name, sources=[])


class CMakeBuild(build_ext):
    def build_extension(self, ext):
        build = Path(self.build_temp).resolve() / "cmake"
        configure = ["cmake", "-S", str(HERE), "-B", str(build), "-DCMAKE_BUILD_TYPE=Release",
                     "-DKNEEIMU_BUILD_TESTS=OFF", "-DKNEEIMU_BUILD_BENCH=OFF", "-DKNEEIMU_BUILD_PYTHON=ON",
                     f"-DPython3_EXECUTABLE={sys.executable}"]
        if shutil.which("ccache"):
            configure.append("-DCMAKE_CXX_COMPILER_LAUNCHER=ccache")
        configure += shlex.split(os.environ.get("KNEEIMU_CMAKE_ARGS", ""))
        subprocess.check_call(configure)
        subprocess.check_call(["cmake", "--build", str(build), "--target", "kneeimu_python", "-j",
                               str(os.cpu_count() or 1)])
        built = sorted((build / "python" / "kneeimu").glob("_kneeimu*.so"))
        if not built:
            raise RuntimeError(f"the CMake build left no _kneeimu*.so in {build / 'python' / 'kneeimu'}")
        dest = Path(self.get_ext_fullpath(ext.name))
        dest.parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(built[0], dest)
        # kneeimu's modules (HDF5 reader, calibration fit), which the extension finds beside it.
        for module in sorted((build / "python" / "kneeimu").glob("libkneeimu_*.so")):
            shutil.copy2(module, dest.parent / module.name)


setup(ext_modules=[CMakeExtension("kneeimu._kneeimu")], cmdclass={"build_ext": CMakeBuild})
