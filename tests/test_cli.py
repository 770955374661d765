"""The command line: bad input exits 2 with the key path and writes nothing; scenarios run."""

import os
import subprocess
import sys

import numpy as np
import pytest

import phs_blocks as pb
from conftest import PAPER_SCENARIO, ROOT
from phs_blocks.cli import main
from phs_blocks.scenario import dump_yaml
from phs_blocks.scenario.yaml_io import load_yaml_text


def paper_data() -> dict:
    return load_yaml_text(PAPER_SCENARIO.read_text())


def edit(data, path, value):
    keys = path.split(".")
    target = data
    for k in keys[:-1]:
        target = target[int(k)] if k.isdigit() else target[k]
    last = keys[-1]
    if value is DELETE:
        del target[last]
    else:
        target[int(last) if last.isdigit() else last] = value
    return data


DELETE = object()

BAD = [
    ("beam.youngs_modulos", 2.66e7, "beam.youngs_modulos", "did you mean 'youngs_modulus'"),
    ("beam.density", "heavy", "beam.density", "expected a number, got a string"),
    ("beam.youngs_modulus", -1.0, "beam.youngs_modulus", "must be positive"),
    ("chambers.2.K_f", 0.0, "chambers[2].K_f", "must be positive"),
    ("chambers.1.start", 0.01, "chambers[1].start", "overlaps chambers[0]"),
    ("chambers.5.start", 0.11, "chambers[5].start", "outside the beam"),
    ("beam.nodes", [0, 0.015, 0.021, 0.035, 0.041, 0.061, 0.075, 0.081, 0.095, 0.101, 0.115, 0.12],
     "chambers[2]", "no mesh node at the coupling point 0.055"),
    ("chambers.3.input", "u_X", "chambers[3].input", "input 'u_X' is not defined"),
    ("simulation.t_end", 0.0, "simulation.t_end", "must be positive"),
    ("simulation.output_interval", -0.01, "simulation.output_interval", "must be positive"),
    ("inputs.u_H.kind", "puls", "inputs.u_H.kind", "did you mean 'pulse'"),
    ("chamber_defaults.L_ind", [1, 2], "chamber_defaults.L_ind", "expected a number, got a list"),
    ("beam.length", DELETE, "beam.length", "missing required key"),
]


@pytest.mark.parametrize("path, value, key_path, reason", BAD, ids=[b[2] for b in BAD])
def test_bad_scenario_exits_2_names_the_key_and_writes_nothing(tmp_path, capsys, path, value, key_path, reason):
    scenario = tmp_path / "bad.yaml"
    scenario.write_text(dump_yaml(edit(paper_data(), path, value)))
    out = tmp_path / "out"
    assert main(["simulate", str(scenario), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "Traceback" not in err
    assert f"{key_path}:" in err and reason in err
    assert str(scenario) + ":" in err  # the file and the line
    assert not out.exists()


def test_yaml_syntax_error_gives_its_line(tmp_path, capsys):
    scenario = tmp_path / "broken.yaml"
    lines = PAPER_SCENARIO.read_text().splitlines()
    lines[20] = "  L_p: [0.015"
    scenario.write_text("\n".join(lines))
    assert main(["check", str(scenario)]) == 2
    err = capsys.readouterr().err
    assert "YAML syntax error" in err and f"{scenario}:2" in err


def test_missing_file(tmp_path, capsys):
    assert main(["simulate", str(tmp_path / "nope.yaml"), "--out", str(tmp_path / "o")]) == 2
    assert "file not found" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_console_script_prints_one_line_without_traceback(tmp_path):
    scenario = tmp_path / "bad.yaml"
    scenario.write_text(dump_yaml(edit(paper_data(), "simulation.t_end", -1.0)))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    proc = subprocess.run([sys.executable, "-m", "phs_blocks.cli", "check", str(scenario)],
                          capture_output=True, text=True, cwd=tmp_path, env=env)
    assert proc.returncode == 2
    assert proc.stdout == "" and proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr


def test_check_prints_graph_layout_and_structure(capsys):
    assert main(["check"]) == 0  # the paper scenario shipped in the package
    out = capsys.readouterr().out
    assert "13 blocks, 66 states" in out and "beam.psi[11]" in out
    assert "state layout (66 states" in out and "J = -J^T and R = R^T >= 0: yes" in out


SHIPPED = sorted((ROOT / "scenarios").glob("*.yaml"))


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_every_shipped_scenario_runs(tmp_path, capsys, path):
    data = load_yaml_text(path.read_text())
    data["simulation"]["t_end"] = min(data["simulation"]["t_end"], 2.5)  # shortened
    short = tmp_path / path.name
    short.write_text(dump_yaml(data))
    out = tmp_path / "out"
    assert main(["simulate", str(short), "--out", str(out), "--quiet"]) == 0
    printed = capsys.readouterr().out
    assert "energy-balance residual" in printed
    result = np.genfromtxt(out / "results.csv", delimiter=",", names=True)
    assert result["time"][-1] == pytest.approx(data["simulation"]["t_end"])
    residual = np.abs(result["H"] - result["H"][0] - result["E_supplied"] + result["E_dissipated"])
    assert residual.max() <= 1e-6 * max(result["E_supplied"].max(), 1.0)
    pngs = {p.name for p in out.glob("*.png")}
    assert "energy.png" in pngs and ({"tip.png", "profile.png"} <= pngs or "angles.png" in pngs)
    assert len(SHIPPED) >= 5


def test_profile_plot_data_equal_the_nodal_deflections():
    from phs_blocks.plots import profile_figure

    data = paper_data()
    data["simulation"]["t_end"] = 1.0
    sc = pb.Scenario.from_dict(data)
    result = sc.simulate()
    fig, plotted = profile_figure(sc, result, instants=np.array([0, 30, 68, 100]))
    nodes, q = result.beam
    at_nodes = np.searchsorted(plotted["zeta"], nodes)
    assert np.allclose(plotted["zeta"][at_nodes], nodes, rtol=0, atol=1e-15)
    expected = np.column_stack([np.zeros(4), q[[0, 30, 68, 100]][:, 0::2]])
    assert np.allclose(plotted["v"][:, at_nodes], expected, rtol=1e-12, atol=1e-18)
    assert np.allclose(plotted["v"][:, -1], result["tip_deflection"][[0, 30, 68, 100]], rtol=1e-12)
    assert sum(line.get_label().startswith("t = ") for line in fig.axes[0].get_lines()) == 4
