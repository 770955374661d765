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


def linux_only(monkeypatch) -> None:
    """This machine's toolchain alone (the cross-compiler's binary is cached the same way)."""
    linux = [t for t in standalone.toolchains() if t.suffix == ".so"]
    monkeypatch.setattr(standalone, "toolchains", lambda: linux)


def test_the_second_build_compiles_nothing_and_carries_the_same_binary(tmp_path, monkeypatch):
    monkeypatch.setenv("PHS_BLOCKS_CACHE", str(tmp_path / "cache"))
    linux_only(monkeypatch)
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


def test_off_compiles_and_keeps_nothing(tmp_path, monkeypatch):
    monkeypatch.setenv("PHS_BLOCKS_CACHE", "off")
    assert standalone.binary_cache() is None
    linux_only(monkeypatch)
    calls = compilations(monkeypatch)
    monkeypatch.setattr(standalone.os.path, "expanduser", lambda _: str(tmp_path / "home"))
    pb.build_fmu(pb.load_scenario("paper-6-chambers-pulse"), tmp_path / "a.fmu", kind="standalone")
    assert len(calls) == 1 and not (tmp_path / "home").exists()  # compiled, and kept nowhere
