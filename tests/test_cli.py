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


@pytest.mark.long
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


@pytest.mark.long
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


@pytest.mark.long
def test_profile_plot_data_equal_the_nodal_deflections():
    from phs_blocks.run_figures import profile_figure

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


# -- a newcomer's commands ------------------------------------------------------------------
def short_scenario(tmp_path, name="paper-6-chambers-pulse", t_end=1.0):
    data = load_yaml_text((ROOT / "scenarios" / f"{name}.yaml").read_text())
    data["simulation"]["t_end"] = t_end
    path = tmp_path / f"{name}-short.yaml"
    path.write_text(dump_yaml(data))
    return path


def test_version(capsys):
    from importlib.metadata import version

    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0
    assert capsys.readouterr().out.strip() == f"phs-blocks {version('phs_blocks')}" == f"phs-blocks {pb.__version__}"


def test_scenarios_lists_every_shipped_one_with_its_description(capsys):
    assert main(["scenarios"]) == 0
    lines = capsys.readouterr().out.splitlines()
    for path in SHIPPED:
        description = load_yaml_text(path.read_text())["description"]
        assert any(line.split()[0] == path.stem and line.endswith(description) for line in lines), path.stem


@pytest.mark.long
def test_simulate_a_shipped_scenario_by_name(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # no file of that name here
    assert main(["simulate", "paper-6-chambers-negative", "--out", "by-name", "--no-plots", "--quiet"]) == 0
    assert "scenario paper-6-chambers-negative" in capsys.readouterr().out
    by_path = tmp_path / "by-path"
    assert main(["simulate", str(ROOT / "scenarios" / "paper-6-chambers-negative.yaml"), "--out", str(by_path),
                 "--no-plots", "--quiet"]) == 0
    assert (tmp_path / "by-name" / "results.csv").read_bytes() == (by_path / "results.csv").read_bytes()
    assert main(["check", "paper-6-chambers-negative.yaml"]) == 0
    capsys.readouterr()
    assert main(["simulate", "paper-6-chambers-negativ", "--out", "typo"]) == 2
    assert "did you mean the shipped 'paper-6-chambers-negative'" in capsys.readouterr().err
    assert not (tmp_path / "typo").exists()


def test_a_file_wins_over_a_shipped_name(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    short_scenario(tmp_path).rename(tmp_path / "paper-6-chambers-pulse")
    assert main(["simulate", "paper-6-chambers-pulse", "--out", "o", "--no-plots", "--quiet"]) == 0
    assert np.genfromtxt(tmp_path / "o" / "results.csv", delimiter=",", names=True)["time"][-1] == 1.0


def test_help_has_examples_that_parse(capsys):
    from phs_blocks.cli import EXAMPLES, build_parser

    with pytest.raises(SystemExit):
        main(["--help"])
    assert "examples:" in capsys.readouterr().out
    import re
    import shlex

    # "  phs-blocks simulate --out x      what it does": the command ends at a run of spaces
    commands = [shlex.split(re.split(r"\s{2,}", line.strip())[0])[1:] for line in EXAMPLES.splitlines()
                if line.strip().startswith("phs-blocks ")]
    assert len(commands) >= 8
    parser = build_parser()
    for argv in commands:
        parser.parse_args(argv)  # exits 2 on a bad example
    for command in ("simulate", "check", "synthesize"):
        with pytest.raises(SystemExit):
            main([command, "--help"])
        assert "examples:" in capsys.readouterr().out


def _never_run(monkeypatch):
    def run(*args, **kwargs):
        raise AssertionError("the simulation ran before --out was checked")

    monkeypatch.setattr(pb.Scenario, "simulate", run)


@pytest.mark.parametrize("case", ["existing file", "below a file"])
def test_a_bad_out_is_refused_before_running(tmp_path, capsys, monkeypatch, case):
    (tmp_path / "taken").write_text("keep me")
    out = tmp_path / "taken" if case == "existing file" else tmp_path / "taken" / "sub"
    _never_run(monkeypatch)
    assert main(["simulate", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(out) in err
    assert "is not a folder" in err if case == "existing file" else "taken is a file" in err
    assert (tmp_path / "taken").read_text() == "keep me"


def test_an_unwritable_out_is_refused_before_running(tmp_path, capsys, monkeypatch):
    if os.geteuid() != 0:
        locked = tmp_path / "locked"
        locked.mkdir()
        locked.chmod(0o500)
        out = locked / "results"
    elif os.path.isdir("/proc"):  # the superuser may write anywhere but in /proc
        out = "/proc/phs-blocks-test/results"
    else:
        pytest.skip("no unwritable folder to try")
    _never_run(monkeypatch)
    assert main(["simulate", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "cannot write there" in err and not os.path.exists(out)


@pytest.mark.long
def test_results_get_normal_permissions_units_and_replacing_is_said(tmp_path, capsys):
    scenario = short_scenario(tmp_path)
    out = tmp_path / "out"
    umask = os.umask(0o022)
    try:
        assert main(["simulate", str(scenario), "--out", str(out), "--quiet"]) == 0
    finally:
        os.umask(umask)
    first = capsys.readouterr().out
    assert "replaced" not in first
    names = {p.name for p in out.iterdir()}
    assert names == {"results.csv", "results.units.json", "tip.png", "profile.png", "energy.png"}
    for path in out.iterdir():
        assert path.stat().st_mode & 0o777 == 0o644, path.name
    import json

    units = json.loads((out / "results.units.json").read_text())
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert list(units) == header
    expected = {"time": "s", "tip_deflection": "m", "tip_rotation": "rad", "tip_velocity": "m/s", "theta_1": "rad",
                "l_p_1": "m", "Q_1": "C", "V_1": "V", "i_L_1": "A", "H": "J", "E_supplied": "J",
                "E_dissipated": "J", "u_H": "V", "tip_force": "N"}
    assert {k: units[k] for k in expected} == expected
    assert all(units[f"theta_{i}"] == "rad" and units[f"i_L_{i}"] == "A" for i in range(1, 7))
    assert main(["simulate", str(scenario), "--out", str(out), "--quiet", "--no-plots"]) == 0
    second = capsys.readouterr().out
    assert f"replaced the earlier results.csv, results.units.json in {out}" in second
    assert "removed the earlier tip.png, profile.png, energy.png" in second  # no plots of another run left
    assert {p.name for p in out.iterdir()} == {"results.csv", "results.units.json"}


@pytest.mark.long
def test_an_interrupted_write_leaves_the_earlier_set_and_no_temporaries(tmp_path, capsys, monkeypatch):
    from matplotlib.figure import Figure

    scenario = short_scenario(tmp_path)
    out = tmp_path / "out"
    assert main(["simulate", str(scenario), "--out", str(out), "--quiet"]) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    saved = Figure.savefig
    calls = []

    def interrupted(self, *args, **kwargs):
        calls.append(args)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return saved(self, *args, **kwargs)

    monkeypatch.setattr(Figure, "savefig", interrupted)
    negative = short_scenario(tmp_path, "paper-6-chambers-negative")
    assert main(["simulate", str(negative), "--out", str(out), "--quiet"]) == 130
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before  # hidden files included
    calls.clear()
    fresh = tmp_path / "new" / "deeper"
    assert main(["simulate", str(negative), "--out", str(fresh), "--quiet"]) == 130
    assert not (tmp_path / "new").exists()
    assert "interrupted" in capsys.readouterr().err


@pytest.mark.long
def test_sigint_during_a_run_leaves_a_whole_set_or_nothing(tmp_path):
    import signal
    import time

    scenario = short_scenario(tmp_path, t_end=3.0)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    whole = {"results.csv", "results.units.json", "tip.png", "profile.png", "energy.png"}

    def run(out, interrupt_after=None):
        proc = subprocess.Popen([sys.executable, "-m", "phs_blocks.cli", "simulate", str(scenario), "--out", str(out),
                                 "--quiet"], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env)
        if interrupt_after is not None:
            time.sleep(interrupt_after)
            proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=300)
        return proc.returncode, err.decode(), {p.name for p in out.iterdir()} if out.exists() else set()

    start = time.perf_counter()
    assert run(tmp_path / "full")[::2] == (0, whole)
    wall = time.perf_counter() - start
    for k, fraction in enumerate((0.6, 0.8, 0.95)):  # during the run, the plots, the writing
        code, err, names = run(tmp_path / f"out{k}", fraction * wall)
        assert names in (set(), whole), err
        assert code in (0, 130, -signal.SIGINT), err  # -2: interrupted while importing, or at exit
        if code == 130:
            assert err.strip().endswith("interrupted") and "Traceback" not in err
    assert not any(tmp_path.glob("**/.phs-blocks-*")) and not any(tmp_path.glob("**/*.tmp"))


@pytest.mark.long
def test_energy_plot_title_fits_and_the_residual_is_also_relative(tmp_path):
    from phs_blocks.run_figures import run_figures, energy_figure

    data = paper_data()
    data["simulation"]["t_end"] = 1.0
    data["name"] = "a-rather-long-scenario-name-from-a-parameter-study-of-curling-hasel-actuators-v2"
    sc = pb.Scenario.from_dict(data)
    result = sc.simulate()
    fig, plotted = energy_figure(sc, result)
    residual = result["H"] - result["H"][0] - (result["E_supplied"] - result["E_dissipated"])
    assert np.allclose(plotted["relative_residual"], residual / np.max(np.abs(result["E_supplied"])), rtol=1e-12,
                       atol=0)
    assert 0 < np.max(np.abs(plotted["relative_residual"])) < 1e-9
    right = [a for a in fig.axes[1].child_axes]
    assert right and "E_supplied" in right[0].get_ylabel()
    lo, hi = fig.axes[1].get_ylim()
    assert np.allclose(right[0].get_ylim(), np.array([lo, hi]) / np.max(np.abs(result["E_supplied"])))
    for name, figure in run_figures(sc, result):
        figure.canvas.draw()
        box = figure.bbox
        for ax in figure.axes:
            for text in (ax.title, ax.xaxis.label, ax.yaxis.label):
                if text.get_text():
                    extent = text.get_window_extent()
                    assert box.x0 <= extent.x0 and extent.x1 <= box.x1 and extent.y1 <= box.y1, (name, text.get_text())
