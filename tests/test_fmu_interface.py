"""FMU variables, parameter application, model-description completion and build naming: the pure
parts of phs_blocks.fmu, in this process (no FMU is loaded here; tests/test_fmu.py loads them)."""

from __future__ import annotations

import re
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from conftest import PAPER_SCENARIO, irregular_chamber_dicts

import phs_blocks as pb
from phs_blocks.fmu.build import code_digest, fmu_names, package_files, requirements
from phs_blocks.fmu.description import finish_model_description
from phs_blocks.fmu.interface import apply_parameters, fmu_interface
from phs_blocks.fmu.variables import check_value, input_magnitudes


@pytest.fixture(scope="module")
def paper():
    sc = pb.load_scenario(PAPER_SCENARIO)
    return sc, fmu_interface(sc, sc.build())


def irregular_scenario() -> pb.Scenario:
    data = pb.load_scenario(PAPER_SCENARIO).to_dict()
    data["name"] = "irregular-three-chambers"
    data["beam"] = dict(data["beam"], length=0.2, nodes=[0.0, 0.01, 0.028, 0.04, 0.055, 0.086, 0.1, 0.13,
                                                          0.167, 0.18, 0.2])
    data["chambers"] = irregular_chamber_dicts()
    data["inputs"] = {"u_A": {"kind": "step", "amplitude": 800.0, "t_on": 0.2},
                      "u_B": {"kind": "pulse", "amplitude": 600.0, "t_on": 0.1, "t_off": 0.6}}
    return pb.Scenario.from_dict(data)


def test_paper_variables_are_the_documented_ones(paper):
    _, interface = paper
    assert [v.name for v in interface.inputs] == ["u_H", "tip_force"]
    assert [v.unit for v in interface.inputs] == ["V", "N"]
    outputs = {o.name: o for o in interface.outputs}
    expected = ["tip_deflection", "tip_rotation", "tip_velocity", "y_u_H", "H", "E_supplied", "E_dissipated"]
    expected += [f"{k}_{i}" for k in ("theta", "Q", "V") for i in range(1, 7)]
    assert set(expected) <= set(outputs)
    units = {"tip_deflection": "m", "tip_rotation": "rad", "tip_velocity": "m/s", "y_u_H": "A", "Q_3": "C",
             "V_3": "V", "theta_2": "rad", "H": "J", "E_supplied": "J", "i_L_1": "A"}
    assert {name: outputs[name].unit for name in units} == units
    params = {p.name: p for p in interface.parameters}
    for name in ("E", "rho", "a_M", "a_K", "K_f", "alpha", "beta", "L_ind", "K_f_3", "eta_6", "u_H_nominal"):
        assert name in params, name
    assert params["E"].start == 2.66e7 and params["a_K"].start == 2.28e-2
    assert params["K_f"].start == 3.0 and params["L_ind_2"].start == 140.0
    assert [params[f"eta_{i}"].start for i in range(1, 7)] == [0.1, 0.28, 0.46, 0.64, 0.82, 1.0]
    assert params["u_H_nominal"].start == 1000.0
    assert len({v.name for v in interface.variables}) == len(interface.variables)


def test_outputs_point_at_the_right_states(paper):
    sc, interface = paper
    system = sc.build()
    outputs = {o.name: o for o in interface.outputs}
    assert system.state_names[outputs["tip_deflection"].index] == "beam.v[12]"
    assert system.state_names[outputs["Q_2"].index] == "chamber2.electrics.Q"
    assert (outputs["V_2"].source, outputs["V_2"].index) == ("e", system.index("chamber2.electrics.Q"))
    assert (outputs["y_u_H"].source, outputs["y_u_H"].index) == ("y", 0)


def test_shared_and_per_chamber_parameters(paper):
    sc, interface = paper
    starts = {p.name: p.start for p in interface.parameters}
    assert apply_parameters(sc, interface, starts) is sc  # writing every start back changes nothing
    values = dict(starts, K_f=2.0, K_f_3=1.5, E=3.0e7, eta_2=0.5, a_M=0.0)
    new = apply_parameters(sc, interface, values)
    assert [c.K_f for c in new.chambers] == [2.0, 2.0, 1.5, 2.0, 2.0, 2.0]
    assert [c.eta for c in new.chambers] == [0.1, 0.5, 0.46, 0.64, 0.82, 1.0]
    assert (new.beam.E, new.beam.a_M, new.beam.rho) == (3.0e7, 0.0, sc.beam.rho)
    assert [c.alpha for c in new.chambers] == [30.5] * 6
    # the order of the writes does not matter: a per-chamber value beats the shared one
    swapped = apply_parameters(sc, interface, dict(starts, K_f_3=1.5, K_f=2.0))
    assert [c.K_f for c in swapped.chambers] == [c.K_f for c in new.chambers]


def test_parameters_are_validated(paper):
    sc, interface = paper
    starts = {p.name: p.start for p in interface.parameters}
    with pytest.raises(pb.ScenarioError, match="L_p"):
        apply_parameters(sc, interface, dict(starts, L_p_2=0.009))  # L_p must exceed L_v = 0.01
    by_name = {p.name: p for p in interface.parameters}
    assert "must be positive" in check_value(by_name["K_f"], -1.0)
    assert "must be positive" in check_value(by_name["E"], 0.0)
    assert "not finite" in check_value(by_name["rho"], float("nan"))
    assert check_value(by_name["beta"], 0.0) is None and check_value(by_name["a_K"], 0.0) is None
    assert "must not be negative" in check_value(by_name["a_K"], -1e-3)
    assert input_magnitudes(interface, dict(starts, u_H_nominal=1500.0)) == {"u_H": 1500.0}


def test_irregular_scenario_has_its_own_inputs_and_starts():
    sc = irregular_scenario()
    interface = fmu_interface(sc, sc.build())
    assert [v.name for v in interface.inputs] == ["u_A", "u_B", "tip_force"]
    names = [o.name for o in interface.outputs]
    assert "y_u_A" in names and "y_u_B" in names and "theta_3" in names and "theta_4" not in names
    params = {p.name: p for p in interface.parameters}
    assert [params[f"K_f_{i}"].start for i in (1, 2, 3)] == [2.0, 3.0, 3.0]
    assert "differ" in params["K_f"].description and params["K_f"].start == 2.0
    assert params["u_A_nominal"].start == 800.0 and params["u_B_nominal"].start == 600.0


PYTHONFMU_LIKE = b"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="m" guid="x" generationTool="PythonFMU 0.7.0">
  <CoSimulation modelIdentifier="m" canGetAndSetFMUstate="true"/>
  <LogCategories><Category name="logAll"/></LogCategories>
  <ModelVariables>
    <ScalarVariable name="u" valueReference="0" causality="input" variability="continuous"><Real start="0"/></ScalarVariable>
    <ScalarVariable name="y" valueReference="1" causality="output" variability="continuous" initial="calculated"><Real/></ScalarVariable>
    <ScalarVariable name="k" valueReference="2" causality="parameter" variability="fixed"><Real start="3"/></ScalarVariable>
    <ScalarVariable name="z" valueReference="3" causality="output"><Real/></ScalarVariable>
  </ModelVariables>
  <ModelStructure><Outputs><Unknown index="2"/><Unknown index="4"/></Outputs></ModelStructure>
</fmiModelDescription>"""


def test_finish_model_description_adds_what_validators_want():
    out = finish_model_description(PYTHONFMU_LIKE, {"u": "V", "y": "m", "k": "N m/rad"},
                                   annotations={"scenario": "s", "scenario_sha256": "abc"})
    root = ET.fromstring(out)
    assert [c.tag for c in root] == ["CoSimulation", "UnitDefinitions", "LogCategories", "VendorAnnotations",
                                     "ModelVariables", "ModelStructure"]
    units = {u.get("name"): u.find("BaseUnit").attrib for u in root.find("UnitDefinitions")}
    assert units == {"V": {"kg": "1", "m": "2", "s": "-3", "A": "-1"}, "m": {"m": "1"},
                     "N.m/rad": {"kg": "1", "m": "2", "s": "-2", "rad": "-1"}}
    reals = {sv.get("name"): sv for sv in root.find("ModelVariables")}
    assert reals["u"][0].get("unit") == "V" and reals["z"][0].get("unit") is None
    assert reals["z"].get("initial") == "calculated"
    outputs = root.find("ModelStructure/Outputs")
    assert [(u.get("index"), u.get("dependencies")) for u in outputs] == [("2", ""), ("4", "")]
    assert [u.get("index") for u in root.find("ModelStructure/InitialUnknowns")] == ["2", "4"]
    provenance = root.find("VendorAnnotations/Tool/Provenance")
    assert root.find("VendorAnnotations/Tool").get("name") == "phs_blocks"
    assert provenance.attrib == {"scenario": "s", "scenario_sha256": "abc"}
    again = ET.fromstring(finish_model_description(PYTHONFMU_LIKE, {"u": "V", "y": "m", "k": "N m/rad"},
                                                   annotations={"scenario": "s", "scenario_sha256": "abc"}))
    other = ET.fromstring(finish_model_description(PYTHONFMU_LIKE, {"u": "V", "y": "m"},
                                                   annotations={"scenario": "s", "scenario_sha256": "abc"}))
    assert again.get("guid") == root.get("guid") != other.get("guid")
    with pytest.raises(ValueError, match="furlong"):
        finish_model_description(PYTHONFMU_LIKE, {"u": "furlong"})


@pytest.mark.long
def test_requirements_are_what_the_package_imports():
    root = Path(pb.__file__).parent
    files = package_files(root)
    assert Path("fmu/slave.py") in files and not any("__pycache__" in f.parts for f in files)
    reqs = [re.match(r"[A-Za-z0-9_.\-]+", r).group(0).lower() for r in requirements(root, files)]
    assert {"numpy", "scipy", "networkx", "pyyaml"} <= set(reqs)
    assert not {"pythonfmu", "fmpy", "os", "json", "phs_blocks"} & set(reqs)


@pytest.mark.long
def test_names_are_unique_per_scenario_and_code():
    paper_sc = pb.load_scenario(PAPER_SCENARIO)
    other = irregular_scenario()
    root = Path(pb.__file__).parent
    code = code_digest(root, package_files(root))
    a, b = fmu_names(paper_sc, code), fmu_names(other, code)
    assert a.identifier != b.identifier and a.package == b.package == f"phs_blocks_{code[:10]}"
    assert fmu_names(paper_sc, code) == a
    assert fmu_names(paper_sc, "0" * 64).identifier != a.identifier
    assert re.fullmatch(r"[a-z_][a-z0-9_]*", a.identifier) and a.identifier.startswith("phs_paper_6_chambers_pulse_")


def test_slave_holds_inputs_through_rounding_noise(tmp_path):
    """In this process (not an FMU): the slave class itself, as pythonfmu drives it."""
    pytest.importorskip("pythonfmu")
    from phs_blocks.fmu.slave import ScenarioSlave
    from phs_blocks.scenario import dump_yaml

    sc = pb.load_scenario(PAPER_SCENARIO)
    (tmp_path / "scenario.yaml").write_text(dump_yaml(sc.to_dict()))
    slave = ScenarioSlave(instance_name="test", resources=str(tmp_path))
    vr = {v.name: i for i, v in enumerate(slave.interface.variables)}
    slave.setup_experiment(0.0, None, None)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    slave.set_real([vr["u_H"]], [1000.0])
    assert slave.do_step(0.0, 0.01)
    slave.set_real([vr["u_H"]], [999.9999999999999])  # rounding noise of a master's interpolation
    assert slave.do_step(0.01, 0.01)
    assert slave._stepper.inputs[0] == 1000.0  # held: the integrator was not restarted
    slave.set_real([vr["u_H"]], [999.0])
    assert slave.do_step(0.02, 0.01)
    assert slave._stepper.inputs[0] == 999.0
    # lazily evaluated outputs equal an evaluation of the system at the state
    names = ["V_1", "i_L_6", "H", "y_u_H", "tip_deflection", "E_supplied"]
    values = dict(zip(names, slave.get_real([vr[n] for n in names])))
    ev = slave._stepper.evaluation()
    system = slave._stepper.system
    assert values["V_1"] == ev.e[system.index("chamber1.electrics.Q")] and values["H"] == ev.H
    assert values["y_u_H"] == ev.y[0] and values["E_supplied"] == slave._stepper.E_supplied > 0
    assert values["tip_deflection"] == slave._stepper.xt[system.index("beam.v[12]")] > 0
    assert slave.do_step(0.05, 0.01) is False  # the master's time is not the FMU's
    assert np.isfinite(slave.get_real([vr["tip_deflection"]])[0])


def test_fmpy_input_table_is_flat_between_jumps():
    from fmu_harness.hosts import fmpy_input, input_events

    sc = pb.load_scenario(PAPER_SCENARIO)  # u_H: 1 kV from 0.5 s to 6 s
    table = fmpy_input(sc, ["u_H", "tip_force"], 6.0, 0.01)
    assert table.tolist() == [(0.0, 0.0, 0.0), (0.5, 0.0, 0.0), (0.5, 1000.0, 0.0), (6.0, 1000.0, 0.0)]
    table = fmpy_input(sc, ["u_H", "tip_force"], 10.0, 0.01)
    assert table.tolist()[-3:] == [(6.0, 1000.0, 0.0), (6.0, 0.0, 0.0), (10.0, 0.0, 0.0)]
    assert input_events(sc, ["u_H", "tip_force"], 10.0) == [(0.0, [0.0, 0.0]), (0.5, [1000.0, 0.0]),
                                                            (6.0, [0.0, 0.0])]


def test_package_files_follow_the_imports_and_take_compiled_modules(tmp_path):
    """A toy package: the slave imports a compiled module (relative) and a sibling (absolute);
    an unused module and an unused subpackage stay out, the compiled modules of used packages
    ship (so a compiled engine needs no entry here)."""
    root = tmp_path / "phs_blocks"
    files = {
        "__init__.py": "from .core import x\n",
        "core/__init__.py": "x = 1\n",
        "core/unused.py": "import numpy\n",
        "fmu/__init__.py": "",
        "fmu/slave.py": "from ..engine import _fast\nimport phs_blocks.helpers\n"
                        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from ..plots import figure\n"
                        "def later():\n    from ..scenario import load\n",
        "engine/__init__.py": "",
        "engine/_fast.cpython-311-x86_64-linux-gnu.so": "",
        "engine/_other.cpython-311-x86_64-linux-gnu.so": "",
        "helpers.py": "",
        "plots.py": "import matplotlib\n",
        "scenario.py": "",
        "identify/__init__.py": "import scipy\n",
    }
    for name, text in files.items():
        (root / name).parent.mkdir(parents=True, exist_ok=True)
        (root / name).write_text(text)
    shipped = {f.as_posix() for f in package_files(root)}
    assert shipped == {"__init__.py", "core/__init__.py", "fmu/__init__.py", "fmu/slave.py", "engine/__init__.py",
                       "engine/_fast.cpython-311-x86_64-linux-gnu.so",
                       "engine/_other.cpython-311-x86_64-linux-gnu.so", "helpers.py", "scenario.py"}
