"""Shape control (issue 25 item 3): the IDA-PBC shape mode holds a rest shape of the strip with
one integrator per driven input, against a tip-load step; a reference that morphs from one
profile to another; profiles the chambers cannot reach are reported, naming the inputs and the
chambers. The references are equilibria solved here at chosen voltages (the solver, not the
controller), and the shape error is measured here from the run's centreline."""

import copy
from pathlib import Path

import numpy as np
import pytest

import phs_blocks as pb
from phs_blocks.control import ControllerSpec, ShapeIntegrator
from phs_blocks.core.errors import ControlWarning
from phs_blocks.scenario import simulate_closed_loop
from phs_blocks.scenario.yaml_io import load_yaml

SCENARIOS = Path(pb.__file__).parent / "scenarios"
U_A = np.array([900.0, 800.0, 700.0, 600.0, 500.0, 400.0])
U_B = np.array([400.0, 500.0, 600.0, 700.0, 800.0, 900.0])
L = 0.12


def per_chamber(tip_force=None) -> pb.Scenario:
    data = copy.deepcopy(dict(load_yaml(SCENARIOS / "paper-6-chambers-tip-load.yaml")))
    data["chambers"] = [dict(c, input=f"u_{i + 1}") for i, c in enumerate(data["chambers"])]
    data["inputs"] = {f"u_{i + 1}": {"kind": "constant", "value": 0.0} for i in range(6)}
    data["inputs"]["tip_force"] = tip_force or {"kind": "constant", "value": 0.0}
    return pb.Scenario.from_dict(data)


def held(sc, system, u):
    """The equilibrium under the voltages ``u``, no load: its angles and its centreline."""
    eq = sc.equilibrium({**{f"u_{i + 1}": float(v) for i, v in enumerate(u)}, "tip_force": 0.0}, system=system)
    return tuple(float(eq[f"theta_{i}"][0]) for i in range(1, 7)), eq.centreline[0]


def rms(res, centreline) -> np.ndarray:
    """Shape error at every sample: RMS over the nodes of the distance to ``centreline``, / L."""
    return np.sqrt(np.mean(np.sum((res.centreline - centreline) ** 2, axis=-1), axis=-1)) / L


@pytest.fixture(scope="module")
def loaded():
    """The per-chamber actuator holding the shape of U_A, a -0.5 mN tip load from 0.4 s."""
    sc = per_chamber({"kind": "step", "amplitude": -5e-4, "t_on": 0.4})
    system = sc.build()
    return sc, system, held(sc, system, U_A)


def test_the_shape_integrator_is_a_lossless_storage_with_an_exact_balance():
    block = ShapeIntegrator(n_inputs=3, k_I=2.0, k_z=4.0)
    from phs_blocks.core.block_checks import check_block

    check_block(block, "integrator")
    assert np.allclose(block.stiffness(), 4.0 * np.eye(3))
    z = np.array([1e-3, -2e-3, 0.5e-3])
    step = block.step(z, np.array([0.1, 0.2, -0.3]), 0.01)
    assert np.allclose(step.x, z + 0.01 * np.array([0.1, 0.2, -0.3]))
    assert block.energy(step.x) - block.energy(z) == pytest.approx(step.supplied, rel=1e-12)
    assert step.dissipated == 0.0


@pytest.mark.long
def test_a_held_profile_recovers_from_a_tip_load_step_with_integral_action(loaded):
    """Under a -0.5 mN tip-load step the shape is back under 1e-3 L within 2 s with the
    integrators and stays over 5e-3 L without them; voltages within 0-1000 V; the closed
    loop's energy audit closes."""
    sc, system, (angles, centreline) = loaded
    runs = {k_S: simulate_closed_loop(sc, ControllerSpec(shape=angles, gains=(("k_S", k_S),)), t_end=t_end,
                                      system=system) for k_S, t_end in ((2.0, 2.0), (0.0, 1.2))}
    for k_S, res in runs.items():
        error = rms(res, centreline)
        after = res.time > 0.4
        assert np.allclose(res["shape_error"], error, rtol=1e-9, atol=1e-12)  # the column says the same
        if k_S:
            over = np.nonzero(after & (error > 1e-3))[0]
            assert res.time[over[-1]] < 0.4 + 2.0 and np.all(error[over[-1] + 1:] < 1e-3)
            assert error[after].max() > 5e-3  # the load did push it out
            assert max(abs(res[f"z_{j}"][-1]) for j in range(1, 7)) > 1e-4  # the integrators carry the load
        else:
            assert np.all(error[res.time > 1.0] > 5e-3)
            assert all(np.all(res[f"z_{j}"] == 0) for j in range(1, 7))
        for j in range(1, 7):
            assert res[f"u_{j}"].min() >= 0.0 and res[f"u_{j}"].max() <= 1000.0
        flow = np.max(np.abs(res["E_supplied"]))
        assert np.max(np.abs(res["closed_loop_residual"])) < 1e-7 * flow
        assert res.info["shape_profiles"][0]["reachable"] and res.info["unreachable"] == []
    # the voltages held first are those the profile was made with
    assert np.allclose(runs[2.0].info["shape_voltages"], U_A, rtol=1e-6)


@pytest.mark.long
def test_a_morph_reaches_the_second_profile():
    """Hold U_A's shape, morph to U_B's between 0.4 and 0.7 s: at 1.5 s the strip has U_B's
    shape within 1e-3 L, and its tip too."""
    sc = per_chamber()
    system = sc.build()
    (a, _), (b, shape_b) = held(sc, system, U_A), held(sc, system, U_B)
    spec = ControllerSpec(shape_profiles=((0.0, a), (0.4, a), (0.7, b)))
    res = simulate_closed_loop(sc, spec, t_end=1.5, system=system)
    assert np.allclose(res.info["shape_profiles"][2]["voltages"], U_B, rtol=1e-6)
    assert rms(res, shape_b)[-1] < 1e-3
    assert res["tip_deflection"][-1] == pytest.approx(shape_b[-1, 1], abs=1e-3 * L)
    mid = np.argmin(np.abs(res.time - 0.55))  # half way, the reference is between the two
    assert res["reference"][mid] == pytest.approx(0.5 * (res["reference"][0] + res["reference"][-1]), rel=1e-9)


@pytest.mark.long
def test_a_profile_beyond_the_limits_names_the_inputs_and_holds_the_nearest():
    """Twice the angles of a 900..400 V profile need more than 1 kV on some inputs: the warning
    names them, the info says what is held instead, and the voltages stay within the limits."""
    sc = per_chamber()
    system = sc.build()
    angles, _ = held(sc, system, U_A)
    far = tuple(2 * a for a in angles)
    message = r"not reachable \(inputs u_1, u_2 need [0-9.]+, [0-9.]+ V, outside the limits"
    with pytest.warns(ControlWarning, match=message) as caught:
        res = simulate_closed_loop(sc, ControllerSpec(shape=far), t_end=0.05, system=system)
    report = res.info["shape_profiles"][0]
    assert not report["reachable"] and "u_1" in report["saturated"]
    assert all(report["needed"][int(name[2:]) - 1] > 1000.0 for name in report["saturated"])
    assert max(report["voltages"]) == pytest.approx(1000.0) and min(report["voltages"]) >= 0.0
    assert "holds the nearest" in str(caught[0].message)
    assert res.info["unreachable"] and all(res[f"u_{j}"].max() <= 1000.0 for j in range(1, 7))


@pytest.mark.long
def test_chambers_sharing_a_voltage_report_the_angles_they_cannot_hold():
    """The paper's actuator (one u_H for six chambers) asked for a profile made with six
    different voltages: the shape is accepted, solved in the least-squares sense, and the
    chambers that miss their angle are named."""
    data = copy.deepcopy(dict(load_yaml(SCENARIOS / "paper-6-chambers-tip-load.yaml")))
    data["inputs"] = {"u_H": {"kind": "constant", "value": 0.0}, "tip_force": {"kind": "constant", "value": 0.0}}
    sc = pb.Scenario.from_dict(data)
    system = sc.build()
    angles, _ = held(per_chamber(), per_chamber().build(), U_A)
    with pytest.warns(ControlWarning, match=r"chambers [0-9, ]+ cannot reach their angle"):
        res = simulate_closed_loop(sc, ControllerSpec(shape=angles), t_end=0.05, system=system)
    report = res.info["shape_profiles"][0]
    assert not report["reachable"] and report["saturated"] == [] and len(report["unheld_chambers"]) >= 2
    assert len(report["voltages"]) == 1 and 400.0 < report["voltages"][0] < 900.0
    # and one it can hold: the angles of the actuator's own 600 V equilibrium
    eq = sc.equilibrium({"u_H": 600.0, "tip_force": 0.0}, system=system)
    own = tuple(float(eq[f"theta_{i}"][0]) for i in range(1, 7))
    ok = simulate_closed_loop(sc, ControllerSpec(shape=own), t_end=0.05, system=system)
    assert ok.info["shape_profiles"][0]["reachable"]
    assert ok.info["shape_voltages"][0] == pytest.approx(600.0, rel=1e-6)


def test_a_morph_section_parses_and_round_trips():
    data = per_chamber().to_dict()
    data["controller"] = {"shape": [{"t": 0.0, "angles": [0.01] * 6}, {"t": 1.0, "angles": [0.02] * 6}],
                          "gains": {"k_S": 1.5}}
    sc = pb.Scenario.from_dict(data)
    assert sc.controller.profiles == ((0.0, (0.01,) * 6), (1.0, (0.02,) * 6))
    assert pb.Scenario.from_dict(sc.to_dict()) == sc
    for bad, message in (([{"t": 1.0, "angles": [0.01] * 6}, {"t": 0.5, "angles": [0.01] * 6}], "must not decrease"),
                         ([{"t": 0.0, "angles": [0.01] * 5}], "5 angles for 6 controlled chambers"),
                         ([{"t": 0.0, "angle": [0.01] * 6}], "unknown key")):
        data["controller"] = {"shape": bad}
        with pytest.raises(pb.ScenarioError, match=message) as err:
            pb.Scenario.from_dict(data)
        assert str(err.value).startswith("controller.shape")


def shape_scenario(tmp_path, sc, angles, t_end=1.0) -> Path:
    """``sc`` with a shape controller holding ``angles``, as a scenario file."""
    from phs_blocks.scenario.yaml_io import dump_yaml

    data = sc.to_dict()
    data["controller"] = {"kind": "ida_pbc", "shape": list(angles)}
    data["simulation"] = dict(data["simulation"], t_end=t_end)
    path = tmp_path / "shape.yaml"
    path.write_text(dump_yaml(data))
    return path


@pytest.mark.long
def test_the_shape_law_travels_as_data_and_commands_what_the_in_process_law_does(loaded, tmp_path):
    """law.json of a shape controller rebuilds a law that commands, on the same measurements,
    exactly the voltages of the law the in-process loop runs (and the actuator FMU's interface
    has the measured nodes' positions)."""
    import json

    from phs_blocks.control import IdaPbcLaw, law_data, shape_reference
    from phs_blocks.fmu.controller_law import ida_pbc_law, measured
    from phs_blocks.scenario.yaml_io import controller_to_dict
    from phs_blocks.fmu.interface import fmu_interface
    from phs_blocks.scenario import controller_plant

    sc, system, (angles, _) = loaded
    sc = pb.load_scenario(shape_scenario(tmp_path, sc, angles))
    plant = controller_plant(sc, system)
    reference = shape_reference(plant, sc.controller.profiles, 0.0, 1000.0)
    here = IdaPbcLaw(sc.controller, plant.model, None, plant, shape=reference)
    data = json.loads(json.dumps(law_data(sc.controller, controller_to_dict(sc.controller), plant, None, reference)))
    assert measured(data)[-2:] == (("x", "m"), ("y", "m")) and "family" not in data
    names = {v.name for v in fmu_interface(sc, system).outputs}
    assert {f"{k}_{i}" for k in "xy" for i in range(1, 7)} <= names
    there = ida_pbc_law(data)
    rng = np.random.default_rng(3)
    x = np.zeros(system.n_states)
    for k in range(8):  # a plant on its way up: states near the held shape's, a drift current
        x = 0.1 * k * here.shape.targets[0].state + 1e-5 * rng.standard_normal(system.n_states)
        x[plant.l_p] = here.shape.targets[0].state[plant.l_p]  # (a top film as long as it is there)
        u_here, rec_here = here.update(0.005 * k, x)
        theta, l_p, i_L, V, y = plant.measure(x)
        d = plant.displacements(x)
        u_there, rec_there = there.command(0.005 * k, theta, l_p, i_L, V, y, displacement=d)
        assert np.allclose(u_there, u_here, rtol=1e-12, atol=1e-9)
        assert rec_there["H_c"] == pytest.approx(rec_here["H_c"], rel=1e-12, abs=1e-300)
    assert max(u_here) > 0


@pytest.mark.fmu
def test_the_shape_controller_fmu_pair_in_libcosim_matches_the_in_process_loop(loaded, tmp_path):
    """actuator.fmu + ida_pbc_controller.fmu of a shape-control scenario (``phs-blocks fmu build``
    and ``--controller``, as for the tip controller), run by libcosim: the tip equals the
    in-process loop with the co-simulation's one-period hold to 1e-4 of the reference (the tip
    pair's tolerance), and every voltage to 0.1 V."""
    pytest.importorskip("libcosimpy")
    pytest.importorskip("pythonfmu")
    import json
    import os
    import subprocess
    import sys

    sc, _, (angles, _) = loaded
    path = shape_scenario(tmp_path, sc, angles)
    root = Path(__file__).resolve().parents[1]
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(root), os.environ.get("PYTHONPATH")])))
    done = subprocess.run([sys.executable, str(root / "tests" / "fmu_harness" / "ida_pbc_loop.py"), "--scenario",
                           str(path), "--out", str(tmp_path), "--t-end", "1.0", "--json", str(tmp_path / "m.json")],
                          capture_output=True, text=True, env=env, timeout=900)
    assert done.returncode == 0, done.stderr
    m = json.loads((tmp_path / "m.json").read_text())
    assert m["samples"] == 200
    assert m["relative_tip_difference"] < 1e-4
    assert m["max_voltage_difference_all"] < 1e-4 * 1000.0
    law = json.loads(__import__("zipfile").ZipFile(tmp_path / "ida_pbc_controller.fmu").read("resources/law.json"))
    assert law["inputs"] == [f"u_{i}" for i in range(1, 7)] and "shape" in law
    from fmpy.ssp.ssd import read_ssd

    ssd = read_ssd(str(tmp_path / "closed_loop_ida_pbc.ssp"), validate=True)
    assert len(ssd.system.connections) == 1 + 6 * 6 + 6  # tip, 6 measurements x 6 chambers, 6 voltages


@pytest.mark.long
def test_from_a_target_picture_to_a_running_closed_loop(tmp_path):
    """A target file (the centreline of the 900..400 V equilibrium, solved here), designed by
    ``pb.design`` on the per-chamber actuator (voltages free), held by ``Design.hold()``: the
    designed voltages are the known ones, and the closed loop reaches the target within 1e-3 L."""
    sc = per_chamber()
    system = sc.build()
    _, centreline = held(sc, system, U_A)
    rows = centreline[1::2]  # every other node, the clamp left out: s = x on the linear strip
    (tmp_path / "target.csv").write_text("s,x,y\n" + "".join(f"{x:.6f},{x:.6f},{y:.9f}\n" for x, y in rows))
    vary = {f"inputs.u_{i}.value": (0.0, 1000.0) for i in range(1, 7)}
    design = pb.design(sc, tmp_path / "target.csv", vary=vary)
    assert design.rms < 1e-5
    assert np.allclose([design.inputs[f"u_{i}"] for i in range(1, 7)], U_A, rtol=1e-3)
    closed = design.hold(gains={"k_S": 2.0})
    assert closed.controller.shape == tuple(float(a) for a in design.chamber_angles)
    assert closed.controller.u_max == pytest.approx(1.25 * design.peak_voltage) and closed.controller.u_max > 1000
    assert closed.controller.gain_values["k_S"] == 2.0
    res = simulate_closed_loop(closed, t_end=1.0)
    assert res.info["shape_profiles"][0]["reachable"]
    error = rms(res, centreline)
    assert error[-1] < 1e-3 and np.max(np.abs(res["shape_error"] - error)) < 1e-6  # (the design is within 1e-5)
    morph = design.hold(then=[(0.5, design)])
    assert morph.controller.profiles == ((0.0, closed.controller.shape), (0.5, closed.controller.shape))
