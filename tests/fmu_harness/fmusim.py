"""Build the Reference-FMUs' ``fmusim`` of tag v0.0.39 (removed from Reference-FMUs in v0.0.40),
the C importer the FMU tests and crash runs use.

    python tools/build_fmusim.py --source REFERENCE_FMUS    # (this module's CLI) a clone or git directory of
                                                            # modelica/Reference-FMUs
    python tools/build_fmusim.py --print                     # where the built fmusim is (or nothing)

The binary goes to ``build/fmusim-v0.0.39/fmusim`` (``build/`` is gitignored; nothing of the
Reference-FMUs is committed) or ``--out``. It links the system's libxml2, minizip, zlib and
sundials' CVODE (Debian: ``apt-get install libxml2-dev libminizip-dev libsundials-dev``;
sundials 6 needs ``-DSUN_COMM_NULL=NULL``, given here). The source: ``--source``, else
``$PHS_BLOCKS_REFERENCE_FMUS``; the tests find the binary through :func:`find_fmusim`:
``$PHS_BLOCKS_FMUSIM``, else the build folder, else they build it when a source is known.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tarfile
import tempfile
from io import BytesIO
from pathlib import Path

TAG = "v0.0.39"
ROOT = Path(__file__).resolve().parents[2]
DEFAULT = ROOT / "build" / f"fmusim-{TAG}" / "fmusim"
FMUSIM_SOURCES = ("csv.c", "FMIUtil.c", "FMIEuler.c", "FMICVode.c", "FMIModelDescription.c", "FMIRecorder.c",
                  "FMIZip.c", "FMISimulation.c", "FMIStaticInput.c", "FMI1CSSimulation.c", "FMI1MESimulation.c",
                  "FMI2CSSimulation.c", "FMI2MESimulation.c", "FMI3CSSimulation.c", "FMI3MESimulation.c",
                  "fmusim.c", "miniunzip.c")
SRC_SOURCES = ("FMI.c", "FMI1.c", "FMI2.c", "FMI3.c", "structured_variable_name.tab.c",
               "structured_variable_name.yy.c")
LIBRARIES = ("-lxml2", "-lminizip", "-lz", "-lsundials_cvode", "-lsundials_nvecserial", "-ldl", "-lm")


def find_fmusim(build: bool = True) -> Path | None:
    """An fmusim 0.0.39 to use: ``$PHS_BLOCKS_FMUSIM``, the build folder's, or one built now from
    ``$PHS_BLOCKS_REFERENCE_FMUS`` (when ``build``); None when there is none."""
    given = os.environ.get("PHS_BLOCKS_FMUSIM")
    if given and Path(given).is_file():
        return Path(given)
    if DEFAULT.is_file():
        return DEFAULT
    source = os.environ.get("PHS_BLOCKS_REFERENCE_FMUS")
    if build and source:
        try:
            return build_fmusim(Path(source), DEFAULT)
        except (OSError, RuntimeError, subprocess.CalledProcessError):
            return None
    return None


def _export(source: Path, folder: Path) -> None:
    """The tag's fmusim/, include/ and src/ from a clone (or a bare git directory) into ``folder``."""
    git_dir = source / ".git" if (source / ".git").exists() else source
    archive = subprocess.run(["git", f"--git-dir={git_dir}", "archive", "--format=tar", TAG, "fmusim", "include",
                              "src"], capture_output=True, check=False)
    if archive.returncode != 0:
        raise RuntimeError(f"cannot read tag {TAG} from {source}: {archive.stderr.decode().strip()[-300:]}")
    with tarfile.open(fileobj=BytesIO(archive.stdout)) as tar:
        tar.extractall(folder, filter="data")


def build_fmusim(source: Path, out: Path = DEFAULT) -> Path:
    """Compile fmusim of :data:`TAG` from ``source`` into ``out``.

    Raises
    ------
    RuntimeError
        Without a C compiler, the tag, or the libraries (with the compiler's message).
    """
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise RuntimeError("no C compiler")
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="fmusim_") as tmp:
        folder = Path(tmp)
        _export(source, folder)
        files = [str(folder / "src" / f) for f in SRC_SOURCES] + [str(folder / "fmusim" / f) for f in FMUSIM_SOURCES]
        command = [cc, "-O2", "-w", '-DFMUSIM_VERSION="0.0.39"', "-DSUN_COMM_NULL=NULL",
                   f"-I{folder / 'fmusim'}", f"-I{folder / 'include'}", "-I/usr/include/libxml2",
                   "-I/usr/include/minizip", "-o", str(out) + ".part", *files, *LIBRARIES]
        done = subprocess.run(command, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise RuntimeError(f"compiling fmusim failed (apt-get install libxml2-dev libminizip-dev "
                               f"libsundials-dev?): {done.stderr.strip()[-800:]}")
    os.replace(str(out) + ".part", out)
    return out


def build_reference_fmu(source: Path, model: str, out: Path) -> Path:
    """The Reference-FMUs' ``model`` (e.g. ``Feedthrough``) of :data:`TAG` as an FMI 2.0
    co-simulation FMU for this machine, at ``out`` (a trivial C FMU: what a master's loop costs
    over an FMU that does next to nothing).

    Raises
    ------
    RuntimeError
        Without a C compiler or the tag.
    """
    import zipfile

    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        raise RuntimeError("no C compiler")
    git_dir = source / ".git" if (source / ".git").exists() else source
    with tempfile.TemporaryDirectory(prefix="reference_fmu_") as tmp:
        folder = Path(tmp)
        archive = subprocess.run(["git", f"--git-dir={git_dir}", "archive", "--format=tar", TAG, model, "include",
                                  "src"], capture_output=True, check=False)
        if archive.returncode != 0:
            raise RuntimeError(f"cannot read {model} of tag {TAG} from {source}")
        with tarfile.open(fileobj=BytesIO(archive.stdout)) as tar:
            tar.extractall(folder, filter="data")
        library = folder / f"{model}.so"
        command = [cc, "-shared", "-fPIC", "-O2", "-w", "-DFMI_VERSION=2", "-DDISABLE_PREFIX", f"-I{folder / 'include'}",
                   f"-I{folder / model}", "-o", str(library), str(folder / "src" / "fmi2Functions.c"),
                   str(folder / "src" / "cosimulation.c"), str(folder / model / "model.c"), "-lm"]
        done = subprocess.run(command, capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise RuntimeError(f"compiling {model} failed: {done.stderr.strip()[-600:]}")
        out.parent.mkdir(parents=True, exist_ok=True)
        with zipfile.ZipFile(out, "w", zipfile.ZIP_DEFLATED) as z:
            z.write(folder / model / "FMI2.xml", "modelDescription.xml")
            z.write(library, f"binaries/linux64/{model}.so")
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--source", help="a clone or git directory of modelica/Reference-FMUs "
                        "(default: $PHS_BLOCKS_REFERENCE_FMUS)")
    parser.add_argument("--out", default=str(DEFAULT), help=f"the binary to write (default: {DEFAULT})")
    parser.add_argument("--print", action="store_true", help="print where a built fmusim is, build nothing")
    args = parser.parse_args(argv)
    if args.print:
        found = find_fmusim(build=False)
        if found:
            print(found)
        return 0 if found else 1
    source = args.source or os.environ.get("PHS_BLOCKS_REFERENCE_FMUS")
    if not source:
        print("build_fmusim: give --source (a clone of modelica/Reference-FMUs) or set PHS_BLOCKS_REFERENCE_FMUS",
              file=sys.stderr)
        return 2
    try:
        path = build_fmusim(Path(source), Path(args.out))
    except RuntimeError as err:
        print(f"build_fmusim: {err}", file=sys.stderr)
        return 2
    version = subprocess.run([str(path), "--version"], capture_output=True, text=True, check=False).stdout.strip()
    print(f"{path}: {version}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
