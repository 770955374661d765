"""The simulation engine: energy audit, symmetry, steady state, steps, accuracy and convergence."""

import numpy as np
import pytest

import phs_blocks as pb
from conftest import PAPER_SCENARIO
from phs_blocks.scenario.yaml_io import load_yaml_text
from phs_blocks.simulate import Constant, Pulse, SolverSettings, Step, simulate_system


def paper(**simulation) -> pb.Scenario:
    data = load_yaml_text(PAPER_SCENARIO.read_text())
    data["simulation"].update(simulation)
    return pb.Scenario.from_dict(data)


@pytest.fixture(scope="module")
def paper_runs():
    return {rtol: paper(rtol=rtol).simulate() for rtol in (1e-6, 1e-8, 1e-9)}


def relative_residual(result):
    return np.max(np.abs(result.energy_residual)) / result["E_supplied"][-1]


def test_energy_balance_closes(paper_runs):
    assert relative_residual(paper_runs[1e-8]) <= 1e-8
    assert relative_residual(paper_runs[1e-6]) <= 1e-6
    r = paper_runs[1e-6]
    assert r["E_supplied"][-1] > 1e8  # the paper's equivalent circuit: kiloampere drift currents
    assert np.all(np.diff(r["E_dissipated"]) >= -1e-9 * r["E_dissipated"][-1])  # dissipation only grows


def test_tip_is_self_consistent_across_tolerances(paper_runs):
    tip6, tip9 = paper_runs[1e-6]["tip_deflection"], paper_runs[1e-9]["tip_deflection"]
    peak = np.max(np.abs(tip9))
    assert 1e-3 < peak < 0.05  # millimetres
    assert np.max(np.abs(tip6 - tip9)) <= 1e-4 * peak


def test_response_to_minus_u_equals_response_to_plus_u():
    plus = paper(t_end=3.0).simulate()
    data = load_yaml_text(PAPER_SCENARIO.read_text())
    data["inputs"]["u_H"]["amplitude"] = -1000.0
    data["simulation"]["t_end"] = 3.0
    minus = pb.Scenario.from_dict(data).simulate()
    for name in ("tip_deflection", "theta_3", "l_p_5", "H"):
        scale = np.max(np.abs(plus[name]))
        assert np.max(np.abs(plus[name] - minus[name])) <= 1e-9 * scale, name
    for name in ("Q_2", "V_6", "i_L_4"):
        assert np.max(np.abs(plus[name] + minus[name])) <= 1e-9 * np.max(np.abs(plus[name])), name


def test_dc_steady_state_of_the_drift_circuit(paper_system):
    u = 800.0
    traj = simulate_system(paper_system, [Step(u, 0.0), Constant(0.0)], t_end=150.0, output_interval=50.0,
                           settings=SolverSettings(rtol=1e-9, stages=7))
    xt, e = traj.x[-1], traj.e[-1]
    c = pb.Chamber()
    for i, k in enumerate([1, 3, 5, 7, 9, 11], start=1):
        theta = xt[paper_system.index(f"beam.psi[{k}]")]
        gamma = c.alpha * np.cos(c.beta * theta)
        V = e[paper_system.index(f"chamber{i}.electrics.Q")]
        i_L = e[paper_system.index(f"chamber{i}.electrics.phi")]
        assert V == pytest.approx(gamma * u * c.r / (c.R + c.r), rel=1e-8)
        assert i_L == pytest.approx(gamma * u / (c.R + c.r), rel=1e-8)
        assert abs(theta) > 1e-3  # the chamber is bent, so gamma(theta) differs from alpha
    assert np.max(np.abs(traj.x[-1, :24])) < 1e-10  # at rest: no velocity


def test_step_at_a_time_that_is_no_output_instant_completes_at_rtol_1e_10(paper_system):
    traj = simulate_system(paper_system, [Step(1000.0, 0.123456789), Constant(0.0)], t_end=0.5,
                           output_interval=0.1, settings=SolverSettings(rtol=1e-10))
    assert traj.time[-1] == 0.5 and traj.stats["segments"] == 2
    tip = traj.x[:, paper_system.index("beam.v[12]")]
    assert tip[1] == 0.0 and tip[2] > 1e-4  # nothing before the step, a deflection after it
    assert np.max(np.abs(traj.energy_residual)) <= 1e-9 * traj.E_supplied[-1]


def test_paper_mesh_agrees_with_a_four_times_refined_mesh(paper_runs):
    data = load_yaml_text(PAPER_SCENARIO.read_text())
    nodes = np.array(data["beam"]["nodes"], float)
    fine = np.concatenate([np.linspace(a, b, 5)[:-1] for a, b in zip(nodes, nodes[1:])] + [[nodes[-1]]])
    data["beam"]["nodes"] = fine.tolist()
    data["simulation"]["rtol"] = 1e-8
    refined = pb.Scenario.from_dict(data).simulate()
    coarse = paper_runs[1e-8]
    assert refined.info["states"] == 4 * 48 + 18
    peak = np.max(np.abs(refined["tip_deflection"]))
    assert np.max(np.abs(refined["tip_deflection"] - coarse["tip_deflection"])) <= 1e-3 * peak


def test_low_scale_model_runs_and_keeps_the_energy_balance():
    chambers = [pb.Chamber(start=0.02 * i) for i in range(3)]
    system = pb.low_scale_actuator(chambers, M_H=2e-7, b=1e-4).assemble()
    traj = simulate_system(system, [Pulse(1000.0, 0.1, 1.0)], t_end=2.0, output_interval=0.01)
    theta = traj.x[:, system.index("sheet.theta[2]")]
    assert np.max(theta) > 1e-3
    assert np.max(np.abs(traj.energy_residual)) <= 1e-6 * traj.E_supplied[-1]


def test_three_irregular_chambers_with_two_voltages_run(irregular_system):
    s = irregular_system
    traj = simulate_system(s, [Pulse(1000.0, 0.1, 1.5), Step(-600.0, 0.4), Constant(0.0)], t_end=2.0,
                           output_interval=0.01)
    assert traj.stats["segments"] == 4
    assert np.max(np.abs(traj.energy_residual)) <= 1e-6 * traj.E_supplied[-1]
    Q_b = traj.x[:, s.index("chamber2.electrics.Q")]  # chamber 2 is driven by u_B, from 0.4 s on
    assert np.all(Q_b[traj.time < 0.4] == 0.0) and np.all(Q_b[traj.time > 0.41] < -1e-6)
    theta_b = traj.x[:, s.index("beam.psi[5]")]  # its coupling node (0.086 m) moves with the beam
    assert np.max(np.abs(theta_b)) > 1e-3


def test_picklable_inputs_and_results(paper_system):
    import pickle

    sc = paper(t_end=0.6)
    again = pickle.loads(pickle.dumps(sc))
    assert again == sc
    result = sc.simulate()
    r2 = pickle.loads(pickle.dumps(result))
    assert np.array_equal(r2["tip_deflection"], result["tip_deflection"])
    s2 = pickle.loads(pickle.dumps(paper_system))
    x = paper_system.x0 + 1e-3
    assert np.array_equal(s2.rhs(0, x, np.array([1.0, 0.0])), paper_system.rhs(0, x, np.array([1.0, 0.0])))
