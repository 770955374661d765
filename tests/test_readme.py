"""The README works as written: its Python examples run, and its commands run literally, in order,
in a copy of the repository with a fresh virtual environment, as a newcomer would run them."""

import json
import os
import re
import shutil
import subprocess

import numpy as np
import pytest

from conftest import ROOT

README = (ROOT / "README.md").read_text()

#: What a clone does not have (or what the README's commands make).
NOT_IN_A_CLONE = shutil.ignore_patterns(".git", ".venv", "__pycache__", "*.egg-info", ".pytest_cache", "build",
                                        "dist", "results*", "identification", "*.fmu", "measured.csv", "other.csv")


def sections(text: str) -> dict[str, str]:
    """``{"## title": body}`` of the README's second-level sections."""
    parts = re.split(r"^(## .*)$", text, flags=re.M)
    return dict(zip(parts[1::2], parts[2::2]))


def shell_blocks(text: str) -> list[str]:
    """The README's command blocks (fenced without a language), lines joined at a final ``\\``."""
    blocks, language, lines = [], None, []
    for line in text.splitlines():
        if line.startswith("```"):
            if language is None:
                language, lines = line[3:].strip(), []
            else:
                if language == "":
                    blocks.append("\n".join(lines).replace("\\\n", " "))
                language = None
        elif language is not None:
            lines.append(line)
    return blocks


def test_readme_python_snippets_run(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README, re.S)
    assert len(blocks) >= 3
    (tmp_path / "scenarios").symlink_to(ROOT / "scenarios")  # "from the repository root"
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "README.md", "exec"), namespace)
    assert namespace["system"].n_states > 0
    written = np.genfromtxt(tmp_path / "results" / "paper-pulse.csv", delimiter=",", names=True)
    assert np.allclose(written["tip_deflection"], namespace["result"]["tip_deflection"], rtol=1e-15, atol=0)


def newcomer_commands() -> list[str]:
    """Every command of the README from the start on, in order, except the test suite's (this
    test runs in it) and the sections of the FMU and speed (their own tests and tools run those)."""
    commands = []
    for title, body in sections(README).items():
        if title.startswith(("## FMU", "## Speed")):
            continue
        for block in shell_blocks(body):
            commands += [line.strip() for line in block.splitlines() if line.strip() and "pytest" not in line]
    return commands


def test_the_readme_commands_run_literally_in_a_fresh_venv(tmp_path):
    commands = newcomer_commands()
    assert commands[0].startswith("python3 -m venv .venv && .venv/bin/pip install -q -e .")
    assert any("synthesize" in c for c in commands) and any(" identify " in c for c in commands)
    clone = tmp_path / "clone"
    shutil.copytree(ROOT, clone, symlinks=True, ignore=NOT_IN_A_CLONE)
    env = {k: v for k, v in os.environ.items() if not k.startswith(("VIRTUAL_ENV", "PYTHON"))}
    log = []
    for command in commands:
        proc = subprocess.run(["bash", "-c", command], cwd=clone, env=env, capture_output=True, text=True,
                              timeout=900)
        log.append(f"$ {command}\n{proc.stdout[-1500:]}{proc.stderr[-1500:]}")
        assert proc.returncode == 0, "\n".join(log)
        assert "Traceback" not in proc.stderr, "\n".join(log)
    # what the README says these commands leave behind
    results = clone / "results"
    assert {p.name for p in results.iterdir()} == {"results.csv", "results.units.json", "tip.png", "profile.png",
                                                   "energy.png"}
    tip = np.genfromtxt(results / "results.csv", delimiter=",", names=True)["tip_deflection"]
    assert 5e-3 < tip.max() < 2e-2  # millimetres, as the README and docs/model.md say
    report = json.loads((clone / "identification" / "report.json").read_text())
    assert report["params"]["L_ind"] == pytest.approx(100.0, rel=0.05)  # the synthetic truth
    assert report["fit_validation"] > 90
    assert {"identified.yaml", "identification.png", "validation.png"} <= {
        p.name for p in (clone / "identification").iterdir()}
    assert (clone / "results-negative" / "results.csv").exists()


def test_no_run_output_is_committed():
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    proc = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip("git cannot read this checkout")
    tracked = proc.stdout.split()
    assert tracked and "README.md" in tracked
    outputs = [f for f in tracked if f.endswith((".csv", ".png", ".fmu", ".units.json")) or f.startswith("results")]
    assert outputs == []
