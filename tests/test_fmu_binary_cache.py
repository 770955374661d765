"""A standalone FMU's binary depends on the engine's sources, the FMI version and the compiler,
never on the model: the first build compiles it, the next builds copy the same bytes from the
binary cache and compile nothing; ``PHS_BLOCKS_CACHE=off`` compiles every time."""

from __future__ import annotations

import subprocess
import zipfile

import pytest

import phs_blocks as pb
from phs_blocks.fmu import standalone

pytestmark = pytest.mark.fmu


def binaries(path) -> dict[str, bytes]:
    with zipfile.ZipFile(path) as z:
        return {n.split("/")[1]: z.read(n) for n in z.namelist() if n.startswith("binaries/") and n.count("/") == 2}


def compilations(monkeypatch) -> list[list[str]]:
    calls: list[list[str]] = []
    run = subprocess.run

    def counting(command, *args, **kwargs):
        if "-shared" in command:
            calls.append(command)
        return run(command, *args, **kwargs)

    monkeypatch.setattr(standalone.subprocess, "run", counting)
    return calls


def test_the_second_build_compiles_nothing_and_carries_the_same_binary(tmp_path, monkeypatch):
    monkeypatch.setenv("PHS_BLOCKS_CACHE", str(tmp_path / "cache"))
    calls = compilations(monkeypatch)
    paper = pb.load_scenario("paper-6-chambers-pulse")
    first = binaries(pb.build_fmu(paper, tmp_path / "a.fmu", kind="standalone"))
    compiled = len(calls)
    assert compiled == len(first) >= 1  # one compilation per platform
    assert len(list((tmp_path / "cache" / "fmu-binaries").iterdir())) == compiled
    other = pb.load_scenario("paper-6-chambers-tip-load")  # another model: the same binary
    second = binaries(pb.build_fmu(other, tmp_path / "b.fmu", kind="standalone"))
    assert len(calls) == compiled and second == first
    assert standalone.binary_cache() == tmp_path / "cache" / "fmu-binaries"


def test_off_compiles_every_time(tmp_path, monkeypatch):
    monkeypatch.setenv("PHS_BLOCKS_CACHE", "off")
    assert standalone.binary_cache() is None
    linux = [t for t in standalone.toolchains() if t.suffix == ".so"]  # this machine's only: quicker
    monkeypatch.setattr(standalone, "toolchains", lambda: linux)
    calls = compilations(monkeypatch)
    paper = pb.load_scenario("paper-6-chambers-pulse")
    pb.build_fmu(paper, tmp_path / "a.fmu", kind="standalone")
    pb.build_fmu(paper, tmp_path / "b.fmu", kind="standalone")
    assert len(calls) == 2
