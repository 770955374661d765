"""A Python-hosted FMU built by this Python opened in a host of another CPython minor version: the
engine is one C library loaded through ctypes, so it runs there as it does here (no extension
module of one CPython, no silent slower path)."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from conftest import bare_environment

OTHER = ["3.12"]

SCRIPT = """
import json, sys
import numpy as np
from fmpy import simulate_fmu
messages = []
result = simulate_fmu(sys.argv[1], stop_time=2.0, output_interval=0.01, output=["tip_deflection"],
                      logger=lambda c, name, status, category, message: messages.append(message.decode()))
print(json.dumps(dict(python=sys.version.split()[0], tip=result["tip_deflection"].tolist(), messages=messages)))
"""


def other_python(version: str) -> Path | None:
    """A CPython of ``version`` (pyenv's, or on the PATH), or None."""
    for candidate in sorted(Path.home().glob(f".pyenv/versions/{version}.*/bin/python{version}")):
        return candidate
    found = shutil.which(f"python{version}")
    return Path(found) if found else None


@pytest.fixture(scope="module")
def paper_fmu(tmp_path_factory) -> Path:
    pytest.importorskip("pythonfmu")
    out = tmp_path_factory.mktemp("fmu") / "paper.fmu"
    done = subprocess.run([sys.executable, "-m", "phs_blocks.cli", "fmu", "build", "--python", "-o", str(out)],
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    return out


def requirements(fmu: Path) -> list[str]:
    """What the FMU's resources/requirements.txt asks of the host's Python."""
    with zipfile.ZipFile(fmu) as archive:
        text = archive.read("resources/requirements.txt").decode()
    return [line.strip() for line in text.splitlines() if line.strip() and not line.startswith("#")]


def host(python: Path, folder: Path, fmu: Path) -> Path:
    """A fresh venv of ``python`` with fmpy (and its own needs) and what the FMU's requirements.txt lists."""
    done = subprocess.run([str(python), "-m", "venv", str(folder)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    exe = folder / "bin" / "python"
    packages = ["lxml", "attrs", "msgpack", *requirements(fmu)]
    for args in (["--no-deps", "fmpy"], packages):
        done = subprocess.run([str(exe), "-m", "pip", "install", "-q", "--disable-pip-version-check", *args],
                              capture_output=True, text=True, env=bare_environment(), timeout=900)
        assert done.returncode == 0, done.stderr[-2000:]
    return exe


@pytest.mark.fresh_venv
@pytest.mark.fmu
@pytest.mark.parametrize("version", OTHER)
def test_the_fmu_runs_on_the_c_engine_in_another_python(paper_fmu, tmp_path, version):
    python = other_python(version)
    if python is None:
        pytest.skip(f"no CPython {version} here")
    runs = {}
    for name, exe in (("this", None), ("other", None)):
        exe = Path(sys.executable) if name == "this" else host(python, tmp_path / "venv", paper_fmu)
        done = subprocess.run([str(exe), "-c", SCRIPT, str(paper_fmu)], capture_output=True, text=True,
                              env=bare_environment() if name == "other" else None, timeout=600, cwd=tmp_path)
        assert done.returncode == 0, done.stderr[-3000:]
        runs[name] = json.loads(done.stdout.strip().splitlines()[-1])
    assert runs["other"]["python"].startswith(version)
    # the same engine: the same numbers, to the bit; and nothing said about a slower path
    assert runs["other"]["tip"] == runs["this"]["tip"]
    assert not [m for m in runs["other"]["messages"] if "numpy" in m or "slower" in m or "warning" in m.lower()]
