"""IDA-PBC tip control (issue 16): the controller block is port-Hamiltonian, its discrete energy
balance is exact, the closed loop reaches reachable references, reports unreachable ones, and
its integral action removes a tip load's offset; on the linear and the geometrically exact beam;
the closed loop's energy audit (plant + controller) closes."""

import copy
from pathlib import Path

import numpy as np
import pytest

import phs_blocks as pb
from phs_blocks.control import ControllerSpec, IdaPbcController, equilibrium_family
from phs_blocks.core.block_checks import check_block
from phs_blocks.core.errors import ControlError, ControlWarning
from phs_blocks.scenario import controller_plant, simulate_closed_loop
from phs_blocks.scenario.yaml_io import load_yaml
from phs_blocks.simulate.signals import Constant, Step

SCENARIOS = Path(pb.__file__).parent / "scenarios"


def paper(theory="linear", tip_force=None) -> pb.Scenario:
    data = copy.deepcopy(dict(load_yaml(SCENARIOS / "paper-6-chambers-tip-load.yaml")))
    data["beam"] = dict(data["beam"], theory=theory)
    data["inputs"] = {"u_H": {"kind": "constant", "value": 0.0},
                      "tip_force": tip_force or {"kind": "constant", "value": 0.0}}
    return pb.Scenario.from_dict(data)


@pytest.fixture(scope="module")
def linear():
    sc = paper()
    system = sc.build()
    family = equilibrium_family(controller_plant(sc, system), 1000.0, 17)
    return sc, system, family


def run(setup, reference, t_end, **gains):
    sc, system, family = setup
    spec = ControllerSpec(reference=reference, gains=tuple(gains.items()))
    return simulate_closed_loop(sc, spec, t_end=t_end, system=system, family=family)


# -- the block ---------------------------------------------------------------------------------
def test_controller_block_is_port_hamiltonian():
    block = pb.IdaPbcController(n_angles=6, k_P=0.5, k_D=0.3, k_I=2.0, velocity_filter=5.0)
    check_block(block, "controller")  # J skew, R symmetric PSD, shapes, units, power ports
    J, R = block.structure()
    assert np.allclose(J, -J.T)
    assert np.linalg.eigvalsh(R).min() >= 0
    assert np.allclose(np.diag(R)[:6], 1 / 0.3) and R[6, 6] == pytest.approx(30.0) and R[7, 7] == 0
    assert np.allclose(np.diag(block.stiffness()), [0.3 * 5.0] * 6 + [1.0, 1.0])
    assert [s.name for s in block.states()][-2:] == ["delta_tip", "xi"]
    with pytest.raises(pb.ParameterError, match="k_D"):
        IdaPbcController(n_angles=2, k_P=0.5, k_D=0.0, k_I=1.0)


def test_controller_step_keeps_its_energy_balance_and_filters_the_measurements():
    block = IdaPbcController(n_angles=2, k_P=0.5, k_D=0.3, k_I=2.0, velocity_filter=5.0, tip_filter=30.0,
                             tip_stiffness=2.0)
    rng = np.random.default_rng(1)
    x = np.zeros(4)
    h = 0.005
    theta = np.cumsum(rng.normal(0, 1e-3, (400, 2)), axis=0)
    tip = np.cumsum(rng.normal(0, 1e-4, 400))
    supplied = dissipated = 0.0

    def trapezoid(f, new, old, a):  # independent: x_f' = a (x - x_f), trapezoidal rule
        return ((1 - h * a / 2) * f + h * a / 2 * (new + old)) / (1 + h * a / 2)

    filt, tip_f = theta[0].copy(), tip[0]   # delta = 0: the filters start at the measurement
    for k in range(1, 400):
        step = block.step(x, theta[k] - theta[k - 1], tip[k] - tip[k - 1], 1e-3, h)
        supplied += step.supplied
        dissipated += step.dissipated
        x = step.x
        filt = trapezoid(filt, theta[k], theta[k - 1], 5.0)
        tip_f = trapezoid(tip_f, tip[k], tip[k - 1], 30.0)
    assert np.allclose(x[:2], theta[-1] - filt, rtol=1e-10, atol=1e-15)
    assert x[2] == pytest.approx(tip[-1] - tip_f, rel=1e-10, abs=1e-16)
    assert block.tip_velocity(x) == pytest.approx(30.0 * (tip[-1] - tip_f), rel=1e-10, abs=1e-14)
    assert x[3] == pytest.approx(399 * h * 1e-3, rel=1e-12)
    assert block.energy(x) == pytest.approx(supplied - dissipated, rel=1e-10, abs=1e-18)
    assert dissipated > 0


@pytest.mark.long
# -- the closed loop ------------------------------------------------------------------------------
def test_reachable_step_is_reached_within_one_percent_and_the_audit_closes(linear):
    r = 2e-3
    res = run(linear, Step(r, 0.1), 3.0)
    y = res["tip_deflection"]
    assert abs(y[-1] - r) < 0.01 * r
    assert y.max() < 1.1 * r                       # no large overshoot
    assert np.all(res["u_H"] >= 0) and np.all(res["u_H"] <= 1000)
    assert res.info["unreachable"] == []
    flow = max(np.max(np.abs(res["E_supplied"])), np.max(np.abs(res["E_dissipated"])))
    assert np.max(np.abs(res["closed_loop_residual"])) < 1e-7 * flow
    # the controller's own balance holds to rounding
    c = res["H_c"] - res["H_c"][0] - (res["E_c_supplied"] - res["E_c_dissipated"])
    assert np.max(np.abs(c)) < 1e-12 + 1e-9 * np.max(res["E_c_supplied"])


@pytest.mark.long
def test_unreachable_reference_is_reported_and_does_not_wind_up(linear):
    sc, system, family = linear
    r = 1.5 * family.y_max
    with pytest.warns(ControlWarning, match="outside what the actuator holds"):
        res = run(linear, Step(r, 0.1), 2.0)
    assert res.info["unreachable"] and res.info["unreachable"][0][1] == pytest.approx(r)
    after = res.time > 0.1
    assert np.all(res["reachable"][after] == 0)
    assert np.all(res["reference_filtered"] <= family.y_max * (1 + 1e-12))   # the target: its reachable part
    # it holds the reachable end of the family instead, the integrator idle, the voltage in range
    assert res["tip_deflection"][-1] == pytest.approx(family.y_max, rel=0.02)
    assert abs(res["xi"][-1]) < 1e-3 * family.y_max
    assert res["u_H"].max() <= 1000.0


@pytest.mark.long
def test_saturated_voltage_holds_the_integrator(linear):
    """A 3 mN load pushes the tip down further than 1 kV can hold against: the voltage saturates,
    the integrator stops (conditional integration) instead of winding up, and once the load is
    gone the tip comes back onto the reference."""
    sc, system, family = linear
    loaded = sc.replace(inputs=(("u_H", Constant(0.0)), ("tip_force", pb.Pulse(-3e-3, 0.5, 1.5))))
    r = 2.5e-3
    res = simulate_closed_loop(loaded, ControllerSpec(reference=Constant(r)), t_end=3.0, system=system,
                               family=family)
    t, u, xi = res.time, res["u_H"], res["xi"]
    saturated = (t > 0.85) & (t < 1.5)
    assert np.all(u[saturated] == 1000.0)
    assert np.all(res["integrator_held"][saturated] == 1)
    assert np.ptp(xi[saturated]) == 0                      # frozen while saturated
    assert np.all(res["tip_deflection"][saturated] < 0)    # the load wins meanwhile
    assert abs(res["tip_deflection"][-1] - r) < 0.01 * r   # back on the reference 1.5 s after


@pytest.mark.long
def test_integral_action_removes_a_tip_load_offset(linear):
    sc, system, family = linear
    loaded = sc.replace(inputs=(("u_H", Constant(0.0)), ("tip_force", Step(-2e-4, 0.3))))
    r = 1.5e-3
    out = {}
    for k_I in (2.0, 0.0):
        spec = ControllerSpec(reference=Constant(r), gains=(("k_I", k_I),))
        out[k_I] = simulate_closed_loop(loaded, spec, t_end=3.0, system=system, family=family)
    offset = out[0.0]["tip_deflection"][-1] - r
    assert offset < -0.05 * r                                       # the load pushes the tip down
    assert abs(out[2.0]["tip_deflection"][-1] - r) < 0.01 * r
    assert out[2.0]["xi"][-1] > 0.05 * r                            # the integrator shifted the target up


@pytest.mark.long
def test_geometrically_exact_beam_is_controlled_too():
    sc = paper("geometrically_exact")
    r = 2e-3
    res = simulate_closed_loop(sc, ControllerSpec(reference=Step(r, 0.1)), t_end=3.0)
    assert abs(res["tip_deflection"][-1] - r) < 0.01 * r
    flow = np.max(np.abs(res["E_supplied"]))
    assert np.max(np.abs(res["closed_loop_residual"])) < 1e-7 * flow


@pytest.mark.long
# -- the scenario file ------------------------------------------------------------------------------
def test_controller_section_in_yaml_round_trips_and_runs(tmp_path):
    data = copy.deepcopy(dict(load_yaml(SCENARIOS / "paper-6-chambers-tip-load.yaml")))
    data["inputs"] = {"u_H": {"kind": "constant", "value": 0.0}}
    data["simulation"] = {"t_end": 0.3, "output_interval": 0.01}
    data["controller"] = {"kind": "ida_pbc", "reference": {"kind": "step", "amplitude": 1e-3, "t_on": 0.05},
                          "gains": {"k_P": 0.5, "k_I": 1.0}, "limits": {"u_max": 800}, "period": 0.01}
    sc = pb.Scenario.from_dict(data)
    assert sc.controller.u_max == 800 and sc.controller.gain_values["k_I"] == 1.0
    assert pb.Scenario.from_dict(sc.to_dict()) == sc
    res = sc.simulate()
    assert res.time[1] == pytest.approx(0.01)
    assert res["u_H"].max() <= 800 and res["tip_deflection"][-1] > 0.3e-3


@pytest.mark.long
def test_settings_and_initial_state_keep_the_controller():
    """Solver settings or an initial state given to a controlled scenario's run change that closed
    loop's run; they do not drop the controller (as Scenario.simulate once did)."""
    from phs_blocks.simulate import SolverSettings

    data = copy.deepcopy(dict(load_yaml(SCENARIOS / "paper-6-chambers-tip-control.yaml")))
    data["simulation"] = dict(data["simulation"], t_end=0.05)
    sc = pb.Scenario.from_dict(data)
    system = sc.build()
    x0 = system.x0.copy()
    tip = system.index(f"beam.v[{sc.beam.block(sc.chambers).n_free_nodes}]")
    x0[tip] = 1e-4
    loose = sc.simulate(settings=SolverSettings(rtol=1e-4, stages=5), x0=x0)
    assert "closed_loop_residual" in loose.names and loose["tip_deflection"][0] == pytest.approx(1e-4)
    assert loose.info["controller"] == "ida_pbc"
    again = pb.simulate(sc, rtol=1e-4, stages=5, x0=x0)
    assert np.array_equal(again["u_H"], loose["u_H"]) and "reference" in again.names
    assert not np.array_equal(sc.simulate()["u_H"], loose["u_H"])   # the settings were used


@pytest.mark.parametrize("controller, path, message", [
    ({"reference": {"kind": "constant", "value": 1e-3}, "gains": {"k_Q": 1}}, "controller.gains.k_Q",
     "no gain 'k_Q'"),
    ({"reference": {"kind": "constant", "value": 1e-3}, "kind": "lqr"}, "controller.kind", "unknown controller"),
    ({"gains": {}}, "controller.reference", "missing"),
    ({"reference": {"kind": "constant", "value": 1e-3}, "limits": {"u_min": 500, "u_max": 100}},
     "controller.limits.u_max", "must exceed"),
    ({"reference": {"kind": "constant", "value": 1e-3}, "inputs": ["u_X"]}, "controller.inputs", "drives no chamber"),
    ({"reference": {"kind": "constant", "value": 1e-3}, "gains": {"k_D": 0}}, "controller.gains", "gain k_D"),
])
def test_bad_controller_sections_name_the_key(controller, path, message):
    data = copy.deepcopy(dict(load_yaml(SCENARIOS / "paper-6-chambers-tip-load.yaml")))
    data["controller"] = controller
    with pytest.raises(pb.ScenarioError, match=message) as err:
        pb.Scenario.from_dict(data)
    assert str(err.value).startswith(path)


def test_low_scale_model_cannot_be_tip_controlled():
    data = dict(load_yaml(SCENARIOS / "low-scale-4-chambers.yaml"))
    data["controller"] = {"reference": {"kind": "constant", "value": 1e-3}}
    with pytest.raises(pb.ScenarioError, match="needs a beam"):
        pb.Scenario.from_dict(data)
    with pytest.raises(ControlError):
        ControllerSpec(kind="pi", gains=(("k_P", 1.0),))


@pytest.mark.long
def test_pi_law_is_the_controller_fmus(linear):
    """The in-process PI law gives, sample by sample, the voltage of the PI law's docstring
    (phs_blocks.control.pi, which the PI controller FMU runs), re-implemented here, on the tips
    the run measured."""
    res = simulate_closed_loop(linear[0], ControllerSpec(kind="pi", reference=Step(2e-3, 0.05)), t_end=0.6,
                               system=linear[1], family=linear[2])
    Kp, Ki, Kt, h, integral = 1.0e5, 6.0e5, 6.0, 0.005, 0.0
    expected = []
    for r, y in zip(res["reference"], res["tip_deflection"]):
        error = r - y
        command = Kp * error + integral
        u = min(max(command, 0.0), 1000.0)
        integral += h * (Ki * error + Kt * (u - command))
        expected.append(u)
    assert np.allclose(res["u_H"], expected, rtol=1e-12, atol=1e-9)
    assert res["u_H"].max() > 400.0                        # the integral builds up the voltage


def test_shipped_control_scenarios_use_the_documented_defaults():
    from phs_blocks.control import DEFAULT_GAINS

    for name, theory in (("paper-6-chambers-tip-control", "linear"),
                         ("paper-6-chambers-tip-control-exact", "geometrically_exact")):
        sc = pb.load_scenario(SCENARIOS / f"{name}.yaml")
        assert sc.beam.theory == theory
        assert sc.controller.kind == "ida_pbc" and sc.controller.gain_values == DEFAULT_GAINS["ida_pbc"]
        assert sc.controller.reference.at(1.0) == pytest.approx(1e-3)
        assert dict(sc.inputs)["tip_force"].at(10.0) == pytest.approx(-2e-4)


@pytest.mark.long
def test_cli_runs_a_closed_loop_and_draws_it(tmp_path):
    from phs_blocks.cli import main

    data = copy.deepcopy(dict(load_yaml(SCENARIOS / "paper-6-chambers-tip-control.yaml")))
    data["simulation"] = {"t_end": 0.3, "output_interval": 0.005}
    path = tmp_path / "loop.yaml"
    import yaml

    path.write_text(yaml.safe_dump(data))
    assert main(["simulate", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 0
    names = {p.name for p in (tmp_path / "out").iterdir()}
    assert {"results.csv", "control.png"} <= names
    header = (tmp_path / "out" / "results.csv").read_text().splitlines()[0].split(",")
    assert {"reference", "xi", "H_c", "closed_loop_residual", "E_electric"} <= set(header)


@pytest.mark.fmu
def test_ida_pbc_fmu_pair_in_libcosim_matches_the_in_process_loop(tmp_path):
    """actuator.fmu + ida_pbc_controller.fmu from the shipped tip-control scenario, run by
    libcosim from an OspSystemStructure.xml: the tip equals the in-process closed loop (with the
    co-simulation's one-period hold) to 1e-4 of the reference, and so do the voltages."""
    pytest.importorskip("libcosimpy")
    pytest.importorskip("pythonfmu")
    import json
    import os
    import subprocess
    import sys

    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(root), os.environ.get("PYTHONPATH")])))
    done = subprocess.run([sys.executable, str(root / "tests" / "fmu_harness" / "ida_pbc_loop.py"), "--out", str(tmp_path),
                           "--t-end", "1.0", "--json", str(tmp_path / "m.json")], capture_output=True, text=True,
                          env=env, timeout=600)
    assert done.returncode == 0, done.stderr
    m = json.loads((tmp_path / "m.json").read_text())
    assert m["samples"] == 200
    assert m["relative_tip_difference"] < 1e-4
    assert m["max_voltage_difference"] < 1e-4 * 1000.0
    assert m["tip_at_end"] == pytest.approx(1e-3, rel=0.03)      # it is tracking the 1 mm step
    law = json.loads(__import__("zipfile").ZipFile(tmp_path / "ida_pbc_controller.fmu").read("resources/law.json"))
    assert law["inputs"] == ["u_H"] and law["numbers"] == [1, 2, 3, 4, 5, 6]
    # the same system from its SSP 1.0 package: schema-valid, 25 measurements and the voltage
    # connected, the same run
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(tmp_path / "closed_loop_ida_pbc.ssp"), validate=True)
    assert len(ssd.system.connections) == 1 + 4 * 6 + 1
    done = subprocess.run([sys.executable, str(root / "tests" / "fmu_harness" / "ida_pbc_loop.py"), "--out", str(tmp_path / "s"),
                           "--fmus", str(tmp_path), "--t-end", "1.0", "--system", "ssp", "--json",
                           str(tmp_path / "s.json")], capture_output=True, text=True, env=env, timeout=600)
    assert done.returncode == 0, done.stderr
    s = json.loads((tmp_path / "s.json").read_text())
    assert s["samples"] == 200 and s["relative_tip_difference"] < 1e-4
    assert s["tip_at_end"] == pytest.approx(m["tip_at_end"], rel=1e-9)


def test_the_docs_quick_start_section_is_valid():
    """The YAML of docs/control.md's quick start, on the paper's actuator, parses as documented."""
    import re

    import yaml

    text = (Path(__file__).resolve().parents[1] / "docs" / "control.md").read_text()
    block = re.search(r"```yaml\n(.*?)```", text, re.S).group(1)
    data = copy.deepcopy(dict(load_yaml(SCENARIOS / "paper-6-chambers-tip-load.yaml")))
    data.update(yaml.safe_load(block))
    sc = pb.Scenario.from_dict(data)
    assert sc.controller.gain_values["k_I"] == 5.0 and sc.controller.inputs == ("u_H",)
    assert sc.controller.reference.at(1.0) == pytest.approx(1.5e-3)


# -- a rest shape as the reference ------------------------------------------------------------------
def per_chamber_inputs() -> pb.Scenario:
    data = copy.deepcopy(dict(load_yaml(SCENARIOS / "paper-6-chambers-tip-load.yaml")))
    data["chambers"] = [dict(c, input=f"u_{i + 1}") for i, c in enumerate(data["chambers"])]
    data["inputs"] = {f"u_{i + 1}": {"kind": "constant", "value": 0.0} for i in range(6)}
    return pb.Scenario.from_dict(data)


@pytest.mark.long
def test_a_rest_shape_is_held(tmp_path):
    """Angles of an equilibrium under six different voltages (solved here, independently of the
    controller) are the reference: the feedforward recovers those voltages, and the closed loop
    holds every chamber angle within 1 %; a shape beyond 1 kV is reported."""

    sc = per_chamber_inputs()
    system = sc.build()
    u_true = np.array([900.0, 800.0, 700.0, 600.0, 500.0, 400.0])
    u = np.zeros(len(system.input_names))
    u[[system.input_names.index(f"u_{i}") for i in range(1, 7)]] = u_true
    eq = sc.equilibrium(dict(zip(system.input_names, u)), system=system)
    target = np.array([eq[f"theta_{i}"][0] for i in range(1, 7)])
    # the proportional shape mode (the integrators off: tests/test_shape_control.py has them)
    res = simulate_closed_loop(sc, ControllerSpec(shape=tuple(target), gains=(("k_S", 0.0),)), t_end=1.5,
                               system=system)
    assert np.allclose(res.info["shape_voltages"], u_true, rtol=1e-6)
    theta = np.array([res[f"theta_{i}"][-1] for i in range(1, 7)])
    assert np.all(np.abs(theta - target) < 0.01 * np.abs(target))
    assert res["tip_deflection"][-1] == pytest.approx(eq["tip_deflection"][0], rel=0.01)
    assert res.info["unreachable"] == []
    flow = np.max(np.abs(res["E_supplied"]))
    assert np.max(np.abs(res["closed_loop_residual"])) < 1e-7 * flow
    with pytest.warns(ControlWarning, match="not reachable"):
        far = simulate_closed_loop(sc, ControllerSpec(shape=tuple(2 * target)), t_end=0.05, system=system)
    assert far.info["unreachable"] and max(far.info["shape_voltages"]) == 1000.0
    assert all(far[f"u_{i}"].max() <= 1000.0 for i in range(1, 7))


@pytest.mark.parametrize("shape, extra, message", [
    ([0.01] * 6, {"reference": {"kind": "constant", "value": 1e-3}}, "not both"),
    ([0.01] * 5, "per_chamber", "5 angles for 6 controlled chambers"),
])
def test_bad_shapes_are_refused(shape, extra, message):
    if extra == "per_chamber":
        data = per_chamber_inputs().to_dict()
        extra = {}
    else:
        data = copy.deepcopy(dict(load_yaml(SCENARIOS / "paper-6-chambers-tip-load.yaml")))
    data["controller"] = {"shape": shape, **extra}
    with pytest.raises(pb.ScenarioError, match=message) as err:
        pb.Scenario.from_dict(data)
    assert str(err.value).startswith("controller")


def test_a_shape_section_round_trips():
    data = per_chamber_inputs().to_dict()
    data["controller"] = {"shape": [0.01, 0.012, 0.014, 0.016, 0.018, 0.02], "gains": {"k_P": 0.4}}
    sc = pb.Scenario.from_dict(data)
    assert sc.controller.shape == (0.01, 0.012, 0.014, 0.016, 0.018, 0.02)
    assert pb.Scenario.from_dict(sc.to_dict()) == sc


CONTROLLER_IN_A_BARE_HOST = """
import json, sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
try:
    import phs_blocks  # noqa: F401
    sys.exit("phs_blocks is importable in the bare host")
except ImportError:
    pass
fmu, steps = sys.argv[1], json.loads(sys.argv[2])
md = read_model_description(fmu)
vr = {v.name: v.valueReference for v in md.modelVariables}
s = FMU2Slave(guid=md.guid, unzipDirectory=extract(fmu), modelIdentifier=md.coSimulation.modelIdentifier,
              instanceName="c")
s.instantiate(); s.setupExperiment(startTime=0.0); s.enterInitializationMode(); s.exitInitializationMode()
out = []
for t, values in steps:
    s.setReal([vr[n] for n in values], list(values.values()))
    s.doStep(t, 0.005)  # raises unless OK
    out.append(s.getReal([vr["u_H"], vr["xi"], vr["reference"]]))
s.terminate(); s.freeInstance()
json.dump(out, open(sys.argv[3], "w"))
"""


@pytest.mark.fmu
def test_ida_pbc_fmu_carries_its_law_and_runs_where_phs_blocks_is_not_installed(bare_python, tmp_path):
    """The controller FMU, run in a venv without phs_blocks, commands exactly the voltages of the
    in-process law fed with the same measurements (the law's code travels inside the FMU)."""
    pytest.importorskip("pythonfmu")
    import json
    import subprocess
    import sys
    import zipfile

    from conftest import bare_environment
    from phs_blocks.fmu.controller_law import controller_data, ida_pbc_law

    scenario = SCENARIOS / "paper-6-chambers-tip-control.yaml"
    done = subprocess.run([sys.executable, "-m", "phs_blocks.cli", "fmu", "build", str(scenario), "--controller", "-o",
                           str(tmp_path / "ida_pbc_controller.fmu")], capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    fmu = tmp_path / "ida_pbc_controller.fmu"
    with zipfile.ZipFile(fmu) as z:
        (tmp_path / "requirements.txt").write_bytes(z.read("resources/requirements.txt"))
    done = subprocess.run([str(bare_python), "-m", "pip", "install", "-q", "--disable-pip-version-check", "-r",
                           str(tmp_path / "requirements.txt")], capture_output=True, text=True,
                          env=bare_environment(), timeout=600)
    assert done.returncode == 0, done.stderr
    data = controller_data(pb.load_scenario(scenario))
    n = len(data["numbers"])
    chambers = [pb.Chamber(**c) for c in data["chambers"]]
    steps = []
    for k in range(6):  # measurements of a plant on its way up, with a drift current
        values = {"tip_deflection": 2e-4 * k}
        for i, c in zip(data["numbers"], chambers):
            values.update({f"theta_{i}": 0.002 * k * i, f"l_p_{i}": c.L_p * (1 - 0.001 * k), f"i_L_{i}": 1e-3 * k,
                           f"V_{i}": 150.0 * k})
        steps.append((0.005 * k, values))
    done = subprocess.run([str(bare_python), "-c", CONTROLLER_IN_A_BARE_HOST, str(fmu), json.dumps(steps),
                           str(tmp_path / "out.json")], capture_output=True, text=True, env=bare_environment(),
                          cwd=tmp_path, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    fmu_out = json.loads((tmp_path / "out.json").read_text())
    law = ida_pbc_law(data)
    for (t, values), (u_fmu, xi_fmu, r_fmu) in zip(steps, fmu_out):
        measured = [[values[f"{kind}_{i}"] for i in data["numbers"]] for kind in ("theta", "l_p", "i_L", "V")]
        u, rec = law.command(t, *measured, values["tip_deflection"])
        assert u_fmu == pytest.approx(float(u[0]), rel=1e-12, abs=1e-9)
        assert xi_fmu == pytest.approx(rec["xi"], rel=1e-12, abs=1e-15)
        assert r_fmu == pytest.approx(rec["reference"], rel=1e-12, abs=1e-15)
    assert len(fmu_out) == 6 and n == 6 and max(u for u, _, _ in fmu_out) > 0
