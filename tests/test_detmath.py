"""The engine's elementary functions (engine/detmath_*.c, from musl) give the same bits whatever
compiles them and wherever they run: gcc at -O2 and at -O3 -march=native, and mingw-w64's
Windows build under wine, all print the same hash of a million results; each result is within one
unit in the last place of the C library's, and the IEEE special cases are the standard's."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
from pathlib import Path

import pytest

ENGINE = Path(__file__).resolve().parents[1] / "phs_blocks" / "engine"
CHECK = Path(__file__).parent / "c" / "detmath_check.c"
SOURCES = sorted(map(str, ENGINE.glob("detmath_*.c")))


def compile_and_run(tmp: Path, compiler: str, flags: list[str], run: list[str] | None = None) -> dict:
    exe = tmp / ("check" + str(abs(hash((compiler, *flags)))) + (".exe" if "mingw" in compiler else ""))
    done = subprocess.run([compiler, "-std=c99", "-Wall", "-Wextra", "-Werror", *flags, f"-I{ENGINE}", str(CHECK),
                           *SOURCES, "-o", str(exe), "-lm"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    env = dict(os.environ, WINEDEBUG="-all")
    done = subprocess.run([*(run or []), str(exe)], capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 0, done.stderr
    out: dict = {"hash": {}, "differ": {}, "ulps": {}, "cases": {}}
    for line in done.stdout.replace("\r", "").splitlines():
        words = line.split()
        if words[0] == "case":
            out["cases"][words[1]] = float(words[-1])
        else:
            out["hash"][words[0]], out["differ"][words[0]], out["ulps"][words[0]] = words[1], int(words[2]), float(words[3])
    return out


@pytest.fixture(scope="module")
def native(tmp_path_factory) -> dict:
    compiler = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        pytest.skip("no C compiler")
    return compile_and_run(tmp_path_factory.mktemp("detmath"), compiler, ["-O2", "-ffp-contract=off"])


def test_every_result_within_one_ulp_of_the_c_library(native):
    for name in ("sin", "cos", "atan2", "pow", "log"):
        assert native["ulps"][name] <= 1.0, name
    # they are not a copy of the host's libm: at least one function differs somewhere
    assert sum(native["differ"].values()) > 0


def test_special_cases_are_the_standards(native):
    c = native["cases"]
    assert c["sin(0,"] == 0.0 and math.copysign(1, c["sin(-0,"]) == -1
    assert math.isnan(c["sin(inf,"]) and math.isnan(c["cos(nan,"]) and c["cos(0,"] == 1.0
    assert c["atan2(0,"] == math.pi and c["atan2(-0,"] == -math.pi and c["atan2(1,"] == math.pi / 2
    assert c["atan2(-1,"] == -math.pi
    assert c["pow(0,"] == math.inf and math.isnan(c["pow(-8,"]) and c["pow(2,"] == math.inf and c["pow(1,"] == 1.0
    assert c["log(0,"] == -math.inf and math.isnan(c["log(-1,"]) and c["log(1,"] == 0.0 and c["log(inf,"] == math.inf


@pytest.mark.slow
def test_the_same_bits_at_any_optimisation_and_on_windows(native, tmp_path):
    compiler = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    assert compiler is not None
    tuned = compile_and_run(tmp_path, compiler, ["-O3", "-march=native"])
    assert tuned["hash"] == native["hash"]
    mingw, wine = shutil.which("x86_64-w64-mingw32-gcc"), shutil.which("wine")
    if mingw is None or wine is None:
        pytest.skip("no mingw-w64 and wine (apt-get install mingw-w64 wine)")
    windows = compile_and_run(tmp_path, mingw, ["-O2", "-ffp-contract=off", "-static-libgcc"], run=[wine])
    assert windows["hash"] == native["hash"]
