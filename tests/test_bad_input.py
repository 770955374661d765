"""Hostile scenarios: every one gets one line naming the key and the reason, exit status 2, before
anything runs; limits on outputs, elements and steps are stated in the error."""

import copy
import json

import numpy as np
import pytest

import phs_blocks as pb
from conftest import PAPER_SCENARIO
from phs_blocks.cli import main
from phs_blocks.scenario import SimulationSpec, dump_yaml
from phs_blocks.scenario.sections import MAX_ELEMENTS, MAX_OUTPUTS, MAX_STEPS
from phs_blocks.scenario.yaml_io import load_yaml_text


def paper() -> dict:
    return load_yaml_text(PAPER_SCENARIO.read_text())


def check_fails(tmp_path, capsys, text: str, key_path: str, *reasons: str) -> str:
    """``phs-blocks check`` of ``text`` exits 2 with one line naming ``key_path`` and ``reasons``."""
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    assert main(["check", str(path)]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert captured.out == "" and err.count("\n") == 0 and "Traceback" not in err
    assert f"{key_path}:" in err and f"{path}:" in err, err
    for reason in reasons:
        assert reason in err, err
    return err


def edited(section: str, key: str, value) -> str:
    data = paper()
    if section:
        data[section][key] = value
    else:
        data[key] = value
    return dump_yaml(data)


def test_a_400_digit_integer(tmp_path, capsys):
    text = PAPER_SCENARIO.read_text().replace("length: 0.12", "length: " + "7" * 400)
    check_fails(tmp_path, capsys, text, "beam.length", "400-digit integer", "1e+100")


def test_a_non_utf8_table_file(tmp_path, capsys):
    (tmp_path / "u.csv").write_bytes(b"time,value\n0,0\n1,\xff\xfe\n")
    text = edited("inputs", "u_H", {"kind": "table", "file": "u.csv"})
    check_fails(tmp_path, capsys, text, "inputs.u_H.file", "not UTF-8", "0xff")


@pytest.mark.parametrize("interval, reason", [(5e-324, "below the smallest supported magnitude 1e-100"),
                                               (1e-300, "below the smallest supported magnitude 1e-100"),
                                               (1e-9, f"at most {MAX_OUTPUTS}")])
def test_output_interval_bounds_the_number_of_outputs(tmp_path, capsys, interval, reason):
    data = paper()
    data["simulation"].update(t_end=1000.0, output_interval=interval)
    check_fails(tmp_path, capsys, dump_yaml(data), "simulation.output_interval", reason)


def test_max_step_bounds_the_number_of_steps(tmp_path, capsys):
    check_fails(tmp_path, capsys, edited("simulation", "max_step", 1e-300), "simulation.max_step", "1e-100")
    err = check_fails(tmp_path, capsys, edited("simulation", "max_step", 1e-6), "simulation.max_step",
                      f"at most {MAX_STEPS}")
    assert "1e+07 steps" in err  # t_end 10 s / 1e-6 s


def test_input_edges_and_sine_periods_count_as_steps(tmp_path, capsys):
    check_fails(tmp_path, capsys, edited("inputs", "u_H", {"kind": "square", "amplitude": 1000.0, "period": 1e-6}),
                "inputs.u_H.period", "2e+07 edges", f"at most {MAX_STEPS}")
    check_fails(tmp_path, capsys, edited("inputs", "u_H", {"kind": "sine", "amplitude": 1000.0, "frequency": 1e6}),
                "inputs.u_H.frequency", "2e+07 steps", f"at most {MAX_STEPS}")
    square = {"kind": "square", "amplitude": 1000.0, "period": 4e-5}  # 5e5 edges: alone allowed
    data = paper()
    data["inputs"]["u_H"] = square
    data["simulation"]["max_step"] = 1.6e-5  # 6.25e5 steps: alone allowed, not together
    check_fails(tmp_path, capsys, dump_yaml(data), "simulation.t_end", "1.12e+06 steps", f"at most {MAX_STEPS}")


def test_element_limit(tmp_path, capsys):
    data = paper()
    del data["beam"]["nodes"]
    data["beam"]["max_element_length"] = 1e-9
    check_fails(tmp_path, capsys, dump_yaml(data), "beam.max_element_length", "1.2e+08 elements",
                f"at most {MAX_ELEMENTS}")
    data["beam"]["max_element_length"] = 0.12 / (MAX_ELEMENTS - 1)  # fine, but the chamber nodes add some
    check_fails(tmp_path, capsys, dump_yaml(data), "beam.max_element_length", "generated mesh has",
                f"at most {MAX_ELEMENTS}")
    del data["beam"]["max_element_length"]
    data["beam"]["nodes"] = list(np.linspace(0, 0.12, MAX_ELEMENTS + 2))
    check_fails(tmp_path, capsys, dump_yaml(data), "beam.nodes", f"{MAX_ELEMENTS + 1} elements")


@pytest.mark.parametrize("section, key, value", [("chamber_defaults", "L_ind", 1e-300),
                                                 ("beam", "density", 1e-300),
                                                 ("beam", "youngs_modulus", 1e101),
                                                 ("chamber_defaults", "h_f", 1e-300)])
def test_parameters_outside_double_precision_are_refused(tmp_path, capsys, section, key, value):
    check_fails(tmp_path, capsys, edited(section, key, value), f"{section}.{key}", "supported magnitude")


def test_thickness_whose_inertia_leaves_the_range(tmp_path, capsys):
    check_fails(tmp_path, capsys, edited("beam", "thickness", 1e-40), "beam.thickness", "inertia")


@pytest.mark.parametrize("L_ind", [1e-100, 1e100])
def test_parameters_at_the_bound_run_and_keep_the_energy_balance(L_ind):
    data = paper()
    data["chamber_defaults"]["L_ind"] = L_ind
    data["simulation"]["t_end"] = 1.0
    result = pb.Scenario.from_dict(data).simulate()
    supplied = result["E_supplied"][-1]
    assert supplied > 0 and np.max(np.abs(result.energy_residual)) < 1e-8 * supplied


def test_a_plain_mapping_with_a_source_names_the_file_but_no_line():
    data = paper()
    data["simulation"]["t_end"] = -1.0
    with pytest.raises(pb.ScenarioError) as err:
        pb.Scenario.from_dict(json.loads(json.dumps(data)), source="my.yaml")  # no line numbers
    assert err.value.location == "my.yaml" and str(err.value).startswith("my.yaml: simulation.t_end:")


def test_errors_from_a_file_carry_the_right_line(tmp_path):
    lines = PAPER_SCENARIO.read_text().splitlines()
    number = next(i for i, line in enumerate(lines) if "t_end:" in line)
    lines[number] = "  t_end: -1"
    path = tmp_path / "s.yaml"
    path.write_text("\n".join(lines))
    with pytest.raises(pb.ScenarioError) as err:
        pb.load_scenario(path)
    assert err.value.location == f"{path}:{number + 1}"


def test_numpy_numbers_and_arrays_are_numbers():
    data = paper()
    plain = pb.Scenario.from_dict(copy.deepcopy(data))
    data["beam"]["nodes"] = np.array(data["beam"]["nodes"])
    data["beam"]["density"] = np.int64(2000)
    data["chamber_defaults"]["K_f"] = np.float32(3.0)
    data["simulation"]["t_end"] = np.int64(10)
    data["inputs"]["u_H"]["amplitude"] = np.float64(1000.0)
    assert pb.Scenario.from_dict(data) == plain
    data["beam"]["density"] = np.bool_(True)
    with pytest.raises(pb.ScenarioError, match="beam.density: expected a number, got a boolean"):
        pb.Scenario.from_dict(data)


@pytest.mark.parametrize("rename, where, hint", [
    (("", "chambers", "chamberz"), "chamberz", "did you mean 'chambers'? (missing required key 'chambers')"),
    (("beam", "youngs_modulus", "youngs_modulsu"), "beam.youngs_modulsu", "did you mean 'youngs_modulus'?"),
    (("beam", "density", "Density"), "beam.Density", "did you mean 'density'?"),
    (("", "beam", "beem"), "beem", "did you mean 'beam'?"),
    (("", "inputs", "input"), "input", "did you mean 'inputs'? (missing required section 'inputs')"),
    (("beam", "nodes", "node"), "beam.node", "did you mean 'nodes'?"),
])
def test_a_typo_in_a_required_key_names_the_typo_and_the_key(tmp_path, capsys, rename, where, hint):
    section, old, new = rename
    data = paper()
    target = data[section] if section else data
    target[new] = target.pop(old)
    check_fails(tmp_path, capsys, dump_yaml(data), where, "unknown key", hint)


def test_a_missing_key_without_a_lookalike_stays_missing(tmp_path, capsys):
    data = paper()
    del data["inputs"]["u_H"]["t_on"]  # t_off is present and allowed: not a typo of t_on
    check_fails(tmp_path, capsys, dump_yaml(data), "inputs.u_H.t_on", "missing required key")


def test_case_insensitive_match_comes_first(tmp_path, capsys):
    data = paper()
    data["beam"]["rayleigh"] = {"a_k": 1.0}  # as close to a_M as to a_K by spelling
    check_fails(tmp_path, capsys, dump_yaml(data), "beam.rayleigh.a_k", "did you mean 'a_K'?")


MERGED = """
name: merged
beam:
  length: 0.12
  width: 0.075
  thickness: 0.2e-3
  density: 2000
  youngs_modulus: 2.66e7
  rayleigh: {a_M: 5.0e-6, a_K: 2.28e-2}
  nodes: [0, 0.015, 0.021, 0.035, 0.041, 0.055, 0.061, 0.075, 0.081, 0.095, 0.101, 0.115, 0.12]
chamber_defaults: &table1
  {L_p: 0.015, L_v: 0.01, L_e: 0.01, X_h: 0.002, w: 0.075, h_f: 18.0e-6, eps_r: 2.2, eps0: 8.854e-12,
   R: 10.0, r: 20.0, L_ind: 140.0, K_l: 400.0, K_f: 3.0, alpha: 30.5, beta: 2.4}
chambers:
  - &first {start: 0.00, eta: 0.10, input: u_H}
  - {<<: *first, start: 0.02, eta: 0.28}
  - {<<: *first, start: 0.04, eta: 0.46}
  - {<<: *first, start: 0.06, eta: 0.64}
  - {<<: *first, start: 0.08, eta: 0.82}
  - <<: [*first, *table1]
    start: 0.10
    eta: 1.00
inputs:
  u_H: &pulse {kind: pulse, amplitude: 1000.0, t_on: 0.5, t_off: 6.0}
  tip_force: {kind: constant, value: 0.0}
simulation: {t_end: 10.0, output_interval: 0.01}
"""


def test_yaml_merge_keys(tmp_path):
    path = tmp_path / "merged.yaml"
    path.write_text(MERGED)
    merged = pb.load_scenario(path)
    assert merged.chambers == pb.load_scenario(PAPER_SCENARIO).chambers
    assert [c.start for c in merged.chambers] == [0.0, 0.02, 0.04, 0.06, 0.08, 0.1]
    assert merged.signals["u_H"] == pb.load_scenario(PAPER_SCENARIO).signals["u_H"]
    path.write_text(MERGED.replace("start: 0.02, eta: 0.28}", "start: 0.02, eta: 0.28, eta: 0.3}"))
    with pytest.raises(pb.PhsBlocksError, match="duplicate key 'eta'"):
        pb.load_scenario(path)


# -- the other commands ---------------------------------------------------------------------
def test_identify_refuses_an_infinite_max_uncertainty_before_fitting(tmp_path, capsys, monkeypatch):
    import phs_blocks.identify.fit as fit

    def never(*args, **kwargs):
        raise AssertionError("fitted before the options were checked")

    monkeypatch.setattr(fit, "identify", never)
    data = tmp_path / "d.csv"
    data.write_text("time,u_H,tip_deflection\n0,0,0\n1,1000,0.001\n")
    out = tmp_path / "id"
    assert main(["identify", "paper-6-chambers-pulse", "--data", str(data), "--params", "L_ind",
                 "--max-uncertainty", "inf", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--max-uncertainty: must be a positive finite" in err and not out.exists()


@pytest.mark.parametrize("args, where, reason", [
    (["--interval", "1e-9", "--t-end", "1000"], "--interval", f"at most {MAX_OUTPUTS}"),
    (["--noise", "nan"], "--noise", "finite fraction"),
    (["--set", "K_F=2"], "--set", "did you mean 'K_f'"),
])
def test_synthesize_checks_its_options_before_simulating(tmp_path, capsys, args, where, reason):
    out = tmp_path / "d.csv"
    assert main(["synthesize", "paper-6-chambers-pulse", "-o", str(out), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{where}: " in err and reason in err and not out.exists()


def test_synthesize_refuses_a_folder_or_a_path_below_a_file(tmp_path, capsys):
    (tmp_path / "file").write_text("")
    for out, reason in ((tmp_path, "is a folder"), (tmp_path / "file" / "d.csv", "file: exists and is not a folder")):
        assert main(["synthesize", "paper-6-chambers-pulse", "-o", str(out)]) == 2
        assert reason in capsys.readouterr().err


def test_synthesize_writes_what_identify_reads_and_says_when_it_replaces(tmp_path, capsys):
    from phs_blocks.identify import read_data

    out = tmp_path / "new" / "d.csv"
    argv = ["synthesize", "paper-6-chambers-pulse", "-o", str(out), "--t-end", "2", "--interval", "0.05"]
    assert main(argv) == 0 and capsys.readouterr().out.startswith(f"wrote {out}: 41 samples")
    sc = pb.load_scenario(PAPER_SCENARIO)
    data = read_data(out, sc)
    u = dict(data.inputs)["u_H"]
    assert u[0] == 0.0 and u[np.searchsorted(data.time, 1.0)] == 1000.0  # the scenario's pulse, sampled
    # noise-free data are what the model gives when driven by the file's own (interpolated) input
    driven = sc.replace(inputs=(("u_H", pb.Table(tuple(zip(data.time, u)))), sc.inputs[1]),
                        simulation=SimulationSpec(t_end=2.0, output_interval=0.05))
    tip = driven.simulate()["tip_deflection"]  # the same to the integration tolerance (rtol 1e-6)
    assert np.max(np.abs(data.tip - tip)) <= 2e-6 * np.max(np.abs(tip))
    assert main(argv) == 0 and capsys.readouterr().out.startswith(f"replaced {out}")
    assert out.stat().st_mode & 0o066 == 0o666 & ~_umask() & 0o066


def _umask() -> int:
    import os

    mask = os.umask(0)
    os.umask(mask)
    return mask


def test_a_run_whose_energy_balance_is_off_is_flagged(capsys):
    from phs_blocks.cli import ENERGY_WARNING, _warn_energy_balance

    t = np.linspace(0.0, 1.0, 11)
    supplied = 10.0 * t
    for error, flagged in ((0.5 * ENERGY_WARNING, False), (2 * ENERGY_WARNING, True)):
        H = supplied - 2.0 * t + error * 10.0 * t  # residual = error * max(E_supplied) at t = 1
        result = pb.Result(t, {"H": H, "E_supplied": supplied, "E_dissipated": 2.0 * t})
        _warn_energy_balance(result)
        err = capsys.readouterr().err
        assert ("warning: the energy balance is off by" in err) == flagged
