"""The README and docs/getting-started.md work as written: the README's Python example runs, CI
runs the README's two commands exactly as written, and every command of the getting-started page
runs literally, in order, in a copy of the repository, as a newcomer would run them."""

import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from conftest import ROOT

README = (ROOT / "README.md").read_text()
GETTING_STARTED = (ROOT / "docs" / "getting-started.md").read_text()

#: What a clone does not have (or what the commands make).
NOT_IN_A_CLONE = shutil.ignore_patterns(".git", ".venv", "__pycache__", "*.egg-info", ".pytest_cache", "build",
                                        "dist", "site", "results*", "identification", "*.fmu", "measured.csv", "other.csv",
                                        ".mypy_cache", ".ruff_cache")


def sections(text: str) -> dict[str, str]:
    """``{"## title": body}`` of a page's second-level sections."""
    parts = re.split(r"^(## .*)$", text, flags=re.M)
    return dict(zip(parts[1::2], parts[2::2]))


def shell_blocks(text: str) -> list[str]:
    """The command blocks (fenced without a language), lines joined at a final ``\\``."""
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


def commands(block: str) -> list[str]:
    return [line.strip() for line in block.splitlines() if line.strip()]


def test_readme_python_snippets_run(tmp_path, monkeypatch):
    blocks = re.findall(r"```python\n(.*?)```", README, re.S)
    assert len(blocks) == 1 and len(commands(blocks[0])) == 5  # five lines of Python
    (tmp_path / "scenarios").symlink_to(ROOT / "scenarios")  # "from the repository root"
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "README.md", "exec"), namespace)
    assert namespace["system"].n_states > 0
    written = np.genfromtxt(tmp_path / "results" / "paper-pulse.csv", delimiter=",", names=True)
    assert np.allclose(written["tip_deflection"], namespace["result"]["tip_deflection"], rtol=1e-15, atol=0)


def test_ci_runs_the_readme_commands_as_written():
    """.ci/run's first commands are the README's two, in order, and it stops at the first that
    fails (so a failing test fails CI); the fresh-venv install is verified there, not here."""
    readme = [c for block in shell_blocks(sections(README)["## Two commands"]) for c in commands(block)]
    assert len(readme) == 2 and readme[1].endswith(".venv/bin/python -m pytest -q -n auto")
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert "set -euo pipefail" in ci
    run = [line for line in ci if line and not line.startswith(("#", "set ", "cd "))]
    assert run[:2] == readme


def getting_started_commands() -> list[str]:
    """Every command of docs/getting-started.md, in order, but the FMU section's (the FMU tests
    run those) and the installs of extras (the test environment has them: checked apart)."""
    out = []
    for title, body in sections(GETTING_STARTED).items():
        if title.startswith("## FMU"):
            continue
        for block in shell_blocks(body):
            out += [c for c in commands(block) if not c.startswith(".venv/bin/pip install")]
    return out


def test_the_extras_the_docs_install_are_in_the_test_environment():
    extras = re.findall(r"\.venv/bin/pip install -q -e '\.\[(\w+)\]'", GETTING_STARTED)
    declared = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    assert extras and all(e in declared for e in extras)
    included = re.search(r"phs_blocks\[([\w,]+)\]", " ".join(declared["test"])).group(1).split(",")
    assert set(extras) <= set(included)
    assert importlib.util.find_spec("distributed") is not None  # the sweep extra, which the commands use


@pytest.mark.long
def test_the_getting_started_commands_run_literally(tmp_path):
    """In a copy of the repository whose ``.venv`` is this test's environment (CI made it with the
    README's commands), every command runs as written; then what the page says they leave behind."""
    todo = getting_started_commands()
    assert todo[0] == ".venv/bin/phs-blocks simulate --out results"
    assert any("synthesize" in c for c in todo) and any(" identify " in c for c in todo)
    assert any(" sweep " in c for c in todo) and any("tip-control" in c for c in todo)
    clone = tmp_path / "clone"
    shutil.copytree(ROOT, clone, symlinks=True, ignore=NOT_IN_A_CLONE)
    (clone / ".venv").symlink_to(Path(sys.prefix))
    env = {k: v for k, v in os.environ.items() if not k.startswith(("VIRTUAL_ENV", "PYTHON"))}
    log = []
    for command in todo:
        proc = subprocess.run(["bash", "-c", command], cwd=clone, env=env, capture_output=True, text=True,
                              timeout=900)
        log.append(f"$ {command}\n{proc.stdout[-1500:]}{proc.stderr[-1500:]}")
        assert proc.returncode == 0, "\n".join(log)
        assert "Traceback" not in proc.stderr, "\n".join(log)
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
    assert (clone / "eq" / "equilibrium.csv").exists() and (clone / "curl" / "shape.gif").exists()
    assert (clone / "sweep" / "sweep.csv").exists() and (clone / "curve" / "sweep.csv").exists()
    assert (clone / "results-control" / "control.png").exists()


def test_no_run_output_is_committed():
    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    proc = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if proc.returncode != 0:
        pytest.skip("git cannot read this checkout")
    tracked = proc.stdout.split()
    assert tracked and "README.md" in tracked
    outputs = [f for f in tracked if f.endswith((".csv", ".png", ".fmu", ".units.json", ".whl")) or f.startswith("results")]
    assert outputs == []
