"""phs_blocks' C engine, built by ``pip install`` (everything else is in pyproject.toml).

The engine (``phs_blocks/engine/*.c``) is plain C99 without Python.h: it is built into one
shared library (``libphs_engine.so`` / ``.dylib`` / ``phs_engine.dll``) that every CPython 3.11+
loads through ctypes, so the wheel is tagged for any Python 3 on the platform. The build needs
a C compiler; without one, installing fails with a message saying what to install (phs_blocks
has no slower fallback and compiles nothing at run time).
"""

import os
import sys

from setuptools import Extension, setup
from setuptools.command.build_ext import build_ext

try:
    from setuptools.command.bdist_wheel import bdist_wheel
except ImportError:  # setuptools < 70
    try:
        from wheel.bdist_wheel import bdist_wheel
    except ImportError:  # an editable or legacy install without wheel: no wheel is tagged
        bdist_wheel = None

ENGINE = "phs_blocks/engine"
SOURCES = sorted(os.path.join(ENGINE, f) for f in os.listdir(ENGINE) if f.endswith(".c"))
LIBRARY = ("phs_engine.dll" if sys.platform == "win32" else
           "libphs_engine.dylib" if sys.platform == "darwin" else "libphs_engine.so")

NO_COMPILER = (
    "phs_blocks needs a C compiler to build its engine (plain C99). Install one and run pip again: "
    "Debian/Ubuntu `apt install gcc`, Fedora `dnf install gcc`, macOS `xcode-select --install`, "
    "Windows the Visual Studio Build Tools (C++ workload)."
)


class BuildEngine(build_ext):
    """Build the engine as a plain shared library (no Python module, no libpython)."""

    def get_ext_filename(self, fullname):
        return os.path.join(*fullname.split(".")[:-1], LIBRARY)

    def get_export_symbols(self, ext):
        return []  # the PHS_API functions export themselves; there is no PyInit_

    def get_libraries(self, ext):
        return list(ext.libraries)  # never libpython

    def build_extension(self, ext):
        try:
            super().build_extension(ext)
        except Exception as err:  # CompileError, LinkError, a missing compiler executable
            raise SystemExit(f"{NO_COMPILER}\n(the build said: {err})") from None

    def run(self):
        try:
            super().run()
        except SystemExit:
            raise
        except Exception as err:  # no compiler found at all (DistutilsPlatformError)
            raise SystemExit(f"{NO_COMPILER}\n(the build said: {err})") from None


COMMANDS = {"build_ext": BuildEngine}
if bdist_wheel is not None:
    class AnyPython(bdist_wheel):
        """The library does not link against Python: one wheel per platform serves every CPython 3."""

        def get_tag(self):
            _, _, platform = super().get_tag()
            return "py3", "none", platform

    COMMANDS["bdist_wheel"] = AnyPython


if sys.platform == "win32":
    FLAGS, LIBS = ["/O2"], []
else:
    # no debug information (every FMU carries the library); no FMA contraction, so that results
    # do not depend on the machine's instruction set
    FLAGS, LIBS = ["-std=c99", "-O2", "-g0", "-fvisibility=hidden", "-ffp-contract=off"], ["m"]

ENGINE_LIBRARY = Extension("phs_blocks.engine._library", SOURCES, extra_compile_args=FLAGS, libraries=LIBS,
                           depends=sorted(os.path.join(ENGINE, f) for f in os.listdir(ENGINE) if f.endswith(".h")))

setup(ext_modules=[ENGINE_LIBRARY], cmdclass=COMMANDS)
