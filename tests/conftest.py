"""Shared fixtures: the paper actuator and an irregular multi-chamber layout."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))

import phs_blocks as pb  # noqa: E402
from phs_blocks.simulate import state_scales  # noqa: E402
from reference_hasel import PAPER_BEAM, PAPER_ETA, PAPER_NODES, TABLE1  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
PAPER_SCENARIO = ROOT / "scenarios" / "paper-6-chambers-pulse.yaml"


#: The slow tiers (markers registered in pyproject.toml); a test in any of them is also ``slow``, so
#: ``pytest -m "not slow"`` is the quick loop and plain ``pytest`` runs everything.
SLOW_TIERS = ("fresh_venv", "fmu", "cluster", "long")


#: pytest-xdist group (``--dist loadgroup``) of the tests that share session fixtures too costly
#: to build on every worker: the bare venv (``bare_python``) and the FMU files' built FMUs.
FMU_GROUP = "fmu_and_bare_venv"


#: The longest test, run first: on several processes (-n) it then does not finish last, alone.
LONGEST = "test_readme.py::test_the_getting_started_commands_run_literally"


def pytest_collection_modifyitems(config, items):
    # the longest test first, then the FMU group (one process's share), then the rest in file order
    items.sort(key=lambda item: 0 if item.nodeid.endswith(LONGEST) else 1 if item.nodeid.startswith(
        ("tests/test_fmu.py", "tests/test_fmu_user_blocks.py")) else 2)
    for item in items:
        if "bare_python" in getattr(item, "fixturenames", ()):
            item.add_marker(pytest.mark.fresh_venv)
            item.add_marker(pytest.mark.xdist_group(FMU_GROUP))
        if any(item.get_closest_marker(tier) for tier in SLOW_TIERS):
            item.add_marker(pytest.mark.slow)


def paper_chamber_dicts() -> list[dict]:
    return [dict(TABLE1, start=0.02 * i, eta=e, input="u_H") for i, e in enumerate(PAPER_ETA)]


def irregular_chamber_dicts() -> list[dict]:
    """Three chambers at irregular positions on a 0.2 m beam, two voltages, varied parameters."""
    return [
        dict(TABLE1, start=0.013, eta=0.3, input="u_A", K_f=2.0),
        dict(TABLE1, start=0.071, eta=0.7, input="u_B", L_p=0.016, alpha=25.0),
        dict(TABLE1, start=0.152, eta=1.0, input="u_A", r=15.0, L_ind=90.0),
    ]


IRREGULAR_NODES = [0.0, 0.01, 0.028, 0.04, 0.055, 0.086, 0.1, 0.13, 0.167, 0.18, 0.2]


def chambers_from(dicts: list[dict]) -> list[pb.Chamber]:
    return [pb.Chamber(**d) for d in dicts]


@pytest.fixture(scope="session")
def bare_python(tmp_path_factory) -> Path:
    """A fresh venv's python with fmpy (the host) and what an FMU's requirements.txt lists, and
    neither phs_blocks nor any module of the tests (built once per session)."""
    import subprocess
    import venv

    from phs_blocks.fmu.build import ENTRY, PACKAGE, package_files, requirements

    pytest.importorskip("fmpy")
    folder = tmp_path_factory.mktemp("venv")
    venv.create(folder / "env", with_pip=True)
    python = folder / "env" / "bin" / "python"
    root = ROOT / PACKAGE
    pip = [str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    for args in (["--no-deps", "fmpy"], ["lxml", "attrs", "msgpack", *requirements(root, package_files(root, ENTRY))]):
        done = subprocess.run(pip + args, capture_output=True, text=True, env=bare_environment(), timeout=600)
        assert done.returncode == 0, done.stderr
    return python


def bare_environment() -> dict[str, str]:
    """The environment without PYTHONPATH (a bare venv sees only its own packages)."""
    import os

    return {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}


@pytest.fixture(scope="session")
def paper_beam() -> pb.EulerBernoulliBeam:
    return pb.EulerBernoulliBeam(nodes=tuple(PAPER_NODES), **PAPER_BEAM)


@pytest.fixture(scope="session")
def paper_system(paper_beam) -> pb.PortHamiltonianSystem:
    return pb.curling_actuator(paper_beam, chambers_from(paper_chamber_dicts())).assemble()


@pytest.fixture(scope="session")
def irregular_system() -> pb.PortHamiltonianSystem:
    beam = pb.EulerBernoulliBeam(nodes=tuple(IRREGULAR_NODES), **PAPER_BEAM)
    return pb.curling_actuator(beam, chambers_from(irregular_chamber_dicts())).assemble()


def random_state(system: pb.PortHamiltonianSystem, seed: int, spread: float = 1.0) -> np.ndarray:
    """A momentum-form state with every component near its natural scale."""
    rng = np.random.default_rng(seed)
    scales = state_scales(system, {name: 1000.0 for name in system.input_names})
    xt = system.x0 + spread * scales * rng.uniform(-1, 1, system.n_states)
    return system.from_descriptor(xt)


def fmutool_check(fmu: Path) -> tuple[int, str]:
    """``fmutool -input FMU -check`` (fmu-manipulation-toolbox) in a fresh process: its exit
    status and everything it printed."""
    import subprocess

    script = "import sys; from fmu_manipulation_toolbox.cli.fmutool import fmutool; sys.exit(fmutool())"
    done = subprocess.run([sys.executable, "-c", script, "-input", str(fmu), "-check"], capture_output=True,
                          text=True, timeout=120)
    return done.returncode, done.stdout + done.stderr
