"""Hostile input on the command line (issue 24): exit status 2, one line naming what is wrong
(key path, file, line where known), no traceback, nothing written. The commands run in-process
(``phs_blocks.cli.main``, as the ``phs-blocks`` script calls it) to keep the suite fast."""

from __future__ import annotations

import csv
import os
from pathlib import Path

import pytest

from phs_blocks.cli import main
from phs_blocks.control.spec import MAX_FAMILY_POINTS
from phs_blocks.scenario import dump_yaml, load_scenario, shipped_scenario
from phs_blocks.sweeps.values import MAX_VARIANTS

PAPER = shipped_scenario()

#: A bare geometrically exact strip of three elements (EI = 1.33e-6 N m^2), a tip moment input.
BARE = {"name": "bare", "beam": {"length": 0.12, "width": 0.075, "thickness": 0.2e-3, "density": 2000,
                                 "youngs_modulus": 2.66e7, "rayleigh": {"a_M": 5e-6, "a_K": 2.28e-2},
                                 "theory": "geometrically_exact", "max_element_length": 0.04},
        "chambers": [], "inputs": {"tip_moment": {"kind": "constant", "value": 0.0}},
        "simulation": {"t_end": 0.01, "output_interval": 0.005}}


def fails(capsys, *args: str) -> str:
    """Run the CLI; it must exit 2 with one line on stderr, which is returned."""
    status = main([str(a) for a in args])
    out, err = capsys.readouterr()
    assert status == 2, (status, out, err)
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), err
    assert "Traceback" not in err
    return lines[0]


def scenario_file(folder: Path, name: str, change=None, text: str | None = None) -> Path:
    path = folder / name
    if text is None:
        data = load_scenario(PAPER).to_dict()
        if change:
            change(data)
        text = dump_yaml(data)
    path.write_text(text)
    return path


# -- files that are no scenario ------------------------------------------------------------------
def test_a_fifo_as_the_scenario_is_refused_at_once(tmp_path, capsys):
    fifo = tmp_path / "f.yaml"
    os.mkfifo(fifo)
    line = fails(capsys, "simulate", fifo, "--out", tmp_path / "out")
    assert str(fifo) in line and "FIFO" in line and not (tmp_path / "out").exists()


def test_an_empty_scenario_name_is_no_default(tmp_path, capsys):
    line = fails(capsys, "simulate", "", "--out", tmp_path / "out")
    assert "empty" in line and not (tmp_path / "out").exists()


def test_a_folder_as_the_scenario(tmp_path, capsys):
    assert "is a folder" in fails(capsys, "check", tmp_path)


def test_yaml_a_list_as_a_key_and_a_5000_digit_integer_name_their_line(tmp_path, capsys):
    text = PAPER.read_text()
    complex_key = scenario_file(tmp_path, "key.yaml", text="? [a, b]\n: 1\n" + text)
    assert f"{complex_key}:1:" in fails(capsys, "check", complex_key)
    line_of_t_end = next(i for i, line in enumerate(text.splitlines(), 1) if "t_end:" in line)
    huge = scenario_file(tmp_path, "huge.yaml", text=text.replace("t_end: ", "t_end: " + "9" * 5000 + " #", 1))
    line = fails(capsys, "check", huge)
    assert f"{huge}:{line_of_t_end}:" in line and "5000-digit" in line and len(line) < 300


# -- counts without a bound ------------------------------------------------------------------------
def test_a_sweep_of_a_hundred_million_variants_is_refused_before_anything_runs(tmp_path, capsys):
    line = fails(capsys, "sweep", "--vary", "K_f=1:2:100000000", "--out", tmp_path / "sw")
    assert "K_f" in line and str(MAX_VARIANTS) in line and not (tmp_path / "sw").exists()


@pytest.mark.parametrize("points, words", [(10_000_000, str(MAX_FAMILY_POINTS)), (10**400, "401-digit")])
def test_family_points_beyond_the_bound_name_key_and_line(tmp_path, capsys, points, words):
    source = shipped_scenario("paper-6-chambers-tip-control")
    text = source.read_text()
    assert "family_points" not in text
    path = scenario_file(tmp_path, "fp.yaml", text=text.replace("controller:\n", f"controller:\n  family_points: {points}\n"))
    line = fails(capsys, "simulate", path, "--out", tmp_path / "out")
    assert "controller.family_points" in line and words in line and f"{path}:" in line
    assert not (tmp_path / "out").exists() and len(line) < 300


def test_an_equilibrium_under_a_huge_tip_moment_stops_at_the_continuation_bound(tmp_path, capsys):
    """M/EI = 7.5e8 1/m: the strip would wind 1.4e7 times round. The continuation forecasts its
    steps from its pace and stops (at 50 steps here) instead of running for hours."""
    path = scenario_file(tmp_path, "bare.yaml", text=dump_yaml(BARE))
    line = fails(capsys, "equilibrium", path, "--set", "tip_moment=-1e3", "--out", tmp_path / "eq", "--no-plots")
    assert "continuation steps" in line and not (tmp_path / "eq").exists()


# -- silent wrong results --------------------------------------------------------------------------
def test_a_name_given_twice_to_set_is_refused(tmp_path, capsys):
    line = fails(capsys, "equilibrium", "--set", "u_H=5,u_H=6", "--out", tmp_path / "eq")
    assert "--set" in line and "u_H" in line and "twice" in line and not (tmp_path / "eq").exists()
    line = fails(capsys, "synthesize", "paper-6-chambers-pulse", "-o", tmp_path / "m.csv", "--set", "K_f=2,K_f=3")
    assert "--set" in line and "K_f" in line and not (tmp_path / "m.csv").exists()


def test_a_user_module_that_calls_sys_exit_on_import_is_an_error(tmp_path, capsys):
    (tmp_path / "exiting.py").write_text("import sys\nsys.exit(0)\n")

    def add(data):
        data["blocks"] = {"thing": {"class": "exiting:Thing"}}

    path = scenario_file(tmp_path, "exits.yaml", add)
    line = fails(capsys, "simulate", path, "--out", tmp_path / "out")
    assert "sys.exit(0)" in line and "blocks.thing.class" in line and not (tmp_path / "out").exists()


def test_equilibrium_csv_leaves_the_time_integrals_empty(tmp_path, capsys):
    """docs/scenario-reference.md: an equilibrium's E_supplied and E_dissipated are empty cells.
    The strip under a tip moment of 1e-8 N m rests at the rotation M L / EI (pure bending)."""
    path = scenario_file(tmp_path, "bare.yaml", text=dump_yaml(BARE))
    assert main(["equilibrium", str(path), "--set", "tip_moment=1e-8", "--out", str(tmp_path / "eq"),
                 "--no-plots"]) == 0
    capsys.readouterr()
    header, row = list(csv.reader((tmp_path / "eq" / "equilibrium.csv").open()))
    cells = dict(zip(header, row))
    assert cells["E_supplied"] == "" and cells["E_dissipated"] == ""
    EI = 2.66e7 * 0.075 * 0.2e-3**3 / 12
    assert float(cells["tip_rotation"]) == pytest.approx(1e-8 * 0.12 / EI, rel=1e-6)


def test_the_run_summary_of_a_bare_strip_says_so(tmp_path, capsys):
    path = scenario_file(tmp_path, "bare.yaml", text=dump_yaml(BARE))
    assert main(["simulate", str(path), "--out", str(tmp_path / "out"), "--no-plots", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "a strip without chambers" in out and "large-scale model" not in out


# -- FMU builds ------------------------------------------------------------------------------------
def test_fmu_build_to_a_folder_that_does_not_exist_is_refused_before_building(tmp_path, capsys):
    line = fails(capsys, "fmu", "build", "-o", tmp_path / "missing" / "a.fmu")
    assert str(tmp_path / "missing") in line and "no such folder" in line
    assert not (tmp_path / "missing").exists()


def test_fmu_build_into_an_unwritable_folder_is_refused_before_building(tmp_path, capsys):
    if os.geteuid() == 0:
        target = Path("/proc/a.fmu")  # no file can be created there, not even by root
    else:
        locked = tmp_path / "locked"
        locked.mkdir()
        locked.chmod(0o500)
        target = locked / "a.fmu"
    line = fails(capsys, "fmu", "build", "-o", target)
    assert str(target) in line and not target.exists()


def test_fmu_build_of_a_scenario_with_a_controller_says_how_to_build_the_pair(tmp_path, capsys):
    line = fails(capsys, "fmu", "build", "paper-6-chambers-tip-control", "-o", tmp_path / "a.fmu")
    assert "controller" in line and "--actuator" in line and "--controller" in line
    assert not (tmp_path / "a.fmu").exists()
    line = fails(capsys, "fmu", "build", "--actuator", "-o", tmp_path / "a.fmu")
    assert "--actuator" in line and "no controller" in line
