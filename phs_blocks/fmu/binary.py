"""The FMU's binary: phs_blocks' own FMI 2.0 or 3.0 wrapper (``native/fmi2_python.c``,
``native/fmi3_python.c``), compiled when the FMU is built, or pythonfmu's (pythonfmu3's)
prebuilt one when no C compiler is at hand.

phs_blocks' binary never finalises the Python interpreter (pythonfmu's finalises it when its
library is unloaded, which crashes the host at exit or on re-instantiation once numpy/scipy are
imported), returns each call's own status, always logs errors, finds libpython itself (no
``LD_PRELOAD``) and needs no Python headers to compile: it resolves the stable C API at run time.
"""

from __future__ import annotations

import os
import platform
import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

from ..core.errors import PhsBlocksError

NATIVE = Path(__file__).resolve().parent / "native"
#: The C sources of the FMI 2.0 and 3.0 binaries, what they share, and the Python bridge they
#: load from ``resources/``.
FMI2_SOURCE = NATIVE / "fmi2_python.c"
FMI3_SOURCE = NATIVE / "fmi3_python.c"
EMBED_HEADER = NATIVE / "python_embed.h"
BRIDGE = NATIVE / "phs_fmi_bridge.py"
SOURCES = (FMI2_SOURCE, FMI3_SOURCE, EMBED_HEADER, BRIDGE)
#: What the FMU's binary may be: phs_blocks' ("auto": when a compiler is found) or pythonfmu's.
BINARIES = ("auto", "phs_blocks", "pythonfmu")


def platform_folder(fmi_version: int = 2) -> str | None:
    """The ``binaries/`` folder of this machine, if phs_blocks' binary can be built here."""
    if sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64"):
        return "linux64" if fmi_version == 2 else "x86_64-linux"
    return None


def compiler() -> str | None:
    """A C compiler: ``$CC``, else ``cc``, ``gcc`` or ``clang`` on ``PATH``."""
    for name in filter(None, [os.environ.get("CC"), "cc", "gcc", "clang"]):
        found = shutil.which(name.split()[0])
        if found:
            return found
    return None


def compile_binary(target: Path, fmi_version: int = 2) -> str:
    """Compile the FMI 2.0 or 3.0 binary into ``target`` (a ``.so``); returns the compiler's name.

    Raises
    ------
    PhsBlocksError
        Without a compiler, or if compiling fails (with the compiler's message).
    """
    cc = compiler()
    if cc is None:
        raise PhsBlocksError("no C compiler (cc, gcc, clang or $CC) to build phs_blocks' FMU binary")
    source = FMI2_SOURCE if fmi_version == 2 else FMI3_SOURCE
    command = [cc, "-shared", "-fPIC", "-O2", "-fvisibility=hidden", "-o", str(target), str(source),
               "-ldl", "-lpthread"]
    done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise PhsBlocksError(f"compiling the FMU binary failed: {done.stderr.strip()[-600:]}", str(source))
    return Path(cc).name


def libpython_hint() -> str:
    """``resources/libpython.txt``: the shared libpython of the building interpreter, then its
    soname; the binary tries them when no Python is loaded in the host (a C program)."""
    lines = []
    library, soname = sysconfig.get_config_var("LDLIBRARY"), sysconfig.get_config_var("INSTSONAME")
    libdir = sysconfig.get_config_var("LIBDIR")
    if libdir and library and str(library).endswith(".so") and (Path(libdir) / library).exists():
        lines.append(str(Path(libdir) / library))
    if soname and ".so" in str(soname):
        lines.append(str(soname))
    return "".join(f"{line}\n" for line in lines)
