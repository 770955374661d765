"""The discrete-gradient method: the discrete gradient itself, the per-step energy balance, order 2
on a closed-form solution, agreement with Radau, and the method through YAML, Python, CLI and the
FMU's stepper (issue 11)."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from conftest import PAPER_SCENARIO
from oscillator import oscillator_model, step_response

import phs_blocks as pb
from phs_blocks.cli import main
from phs_blocks.core.evaluate import discrete_gradient
from phs_blocks.scenario import dump_yaml
from phs_blocks.simulate import SolverSettings, Stepper
from phs_blocks.simulate.methods import resolve
from phs_blocks.simulate.run import segments
import plan_reference
from phs_blocks.simulate.signals import Constant
from phs_blocks.simulate.tolerances import state_scales, tolerances


@pytest.fixture(scope="module")
def paper():
    sc = pb.load_scenario(PAPER_SCENARIO)
    return sc, sc.build()


# -- the discrete gradient ---------------------------------------------------------------------
@pytest.mark.parametrize("size", [1e-6, 1e-2, 0.3])
def test_the_discrete_gradient_carries_the_energy_difference_exactly(paper, size):
    """e_dg . E (x1 - x0) = H(x1) - H(x0) for steps of any size (H from the numpy reference of
    the tests), the engine's e_dg equal to the reference's; e_dg tends to the gradient at the
    midpoint."""
    _, system = paper
    rng = np.random.default_rng(7)
    scales = state_scales(system, {"u_H": 1000.0, "tip_force": 0.01})
    E = system.E.toarray()
    for _ in range(5):
        x0 = system.plan.x_rest + scales * rng.uniform(-1, 1, system.n_states)
        x1 = x0 + size * scales * rng.uniform(-1, 1, system.n_states)
        H0, H1 = (plan_reference.evaluate(system.plan, x, np.zeros(2)).H for x in (x0, x1))
        e_c = discrete_gradient(system.plan, x0, x1, 1 / scales**2)
        e_np = plan_reference.discrete_gradient(system.plan, x0, x1, 1 / scales**2)
        assert np.max(np.abs(e_c - e_np)) <= 1e-12 * np.max(np.abs(e_c))
        work = e_c * (E @ (x1 - x0))
        assert abs(work.sum() - (H1 - H0)) <= 1e-12 * np.abs(work).sum() + 1e-15 * (abs(H0) + abs(H1))
        grad = system.evaluate(0.5 * (x0 + x1), np.zeros(2)).e
        assert np.max(np.abs(e_c - grad) / (np.abs(grad).max())) <= max(10 * size**2, 1e-9)


# -- the per-step energy balance ---------------------------------------------------------------
def steps(sc: pb.Scenario, system, t_end: float, **settings):
    """Every accepted discrete-gradient step of ``sc`` over ``[0, t_end]``: times and states."""
    signals = sc.input_signals(system)
    solver_settings = replace(sc.simulation.solver(), method="discrete_gradient", **settings)
    atol = tolerances(system, signals, t_end, solver_settings)
    y = np.concatenate([system.to_descriptor(system.x0), [0.0, 0.0]])
    rows = [(0.0, y)]
    for a, b in segments(signals, t_end):
        solver = resolve("discrete_gradient").start(system, signals, a, b, y, solver_settings, atol)
        while solver.t < b:
            solver.step(b)
            rows.append((solver.t, solver.y))
        y = solver.y
    return np.array([t for t, _ in rows]), np.array([y for _, y in rows])


@pytest.mark.parametrize("settings", [dict(rtol=1e-6), dict(rtol=1e-2, max_step=0.05)])
def test_every_step_balances_its_energy_on_the_paper_pulse(paper, settings):
    sc, system = paper
    t, Y = steps(sc, system, 2.0, **settings)
    n = system.n_states
    H = system.evaluate(Y[:, :n], np.zeros((t.size, 2))).H  # independent of the integrator
    dH, dS, dD = np.diff(H), np.diff(Y[:, n]), np.diff(Y[:, n + 1])
    flow = np.abs(dS) + np.abs(dD)
    assert np.all(np.abs(dH - (dS - dD)) <= 1e-12 * flow)
    assert flow[t[1:] > 0.5].min() > 0  # the check is not empty: energy moves in every step after the jump
    if "max_step" in settings:
        assert np.diff(t).max() == pytest.approx(0.05)  # large steps were taken
    assert Y[-1, n] > 0 and Y[-1, n + 1] > 0


@pytest.mark.long
# -- order 2 on a closed-form solution -----------------------------------------------------------
def test_second_order_convergence_to_the_closed_form_step_response():
    m, k, c, F, T = 2.0, 50.0, 0.4, 3.0, 1.0
    system = oscillator_model(m, k, c).assemble()
    q_ref, v_ref = step_response(T, m, k, c, F)
    iq, ip = system.index("osc.q"), system.index("osc.p")
    errors = []
    for h in (0.02, 0.01, 0.005, 0.0025):
        # fixed steps: a tolerance no step fails, every step as long as max_step
        settings = SolverSettings(rtol=0.5, max_step=h, method="discrete_gradient")
        solver = resolve("discrete_gradient").start(system, [Constant(F)], 0.0, T, np.zeros(4), settings,
                                                    np.full(4, 1e6), first_step=h)
        while solver.t < T:
            solver.step(T)
        assert solver.stats()["rejected"] == 0
        y = solver.y
        errors.append(math.hypot((y[iq] - q_ref) / (F / k), (y[ip] - v_ref) / np.max(np.abs(v_ref))))
        # the balance at every step size: E_supplied - E_dissipated is the energy held
        H = 0.5 * k * y[iq] ** 2 + 0.5 * m * y[ip] ** 2  # the descriptor holds the velocity
        assert abs(H - (y[4 - 2] - y[4 - 1])) <= 1e-13 * y[2]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - 2.0) < 0.05), orders


@pytest.mark.long
# -- against Radau, and through every front end ----------------------------------------------------
def test_the_paper_pulse_agrees_with_radau(paper):
    sc, system = paper
    radau = sc.simulate(system=system)
    dg = pb.simulate(sc, method="discrete_gradient")
    assert dg.info["method"] == "discrete_gradient" and radau.info["method"] == "radau"
    tip, ref = dg["tip_deflection"], radau["tip_deflection"]
    assert np.max(np.abs(tip - ref)) <= 1e-3 * np.max(np.abs(ref))
    assert dg.relative_energy_residual <= 1e-10 and dg.energy_audit_ok


def test_the_method_through_yaml_and_the_cli(tmp_path, capsys):
    data = pb.load_scenario(PAPER_SCENARIO).to_dict()
    data["simulation"] = dict(data["simulation"], t_end=1.0, method="discrete_gradient")
    path = tmp_path / "dg.yaml"
    path.write_text(dump_yaml(data))
    sc = pb.load_scenario(path)
    assert sc.simulation.method == "discrete_gradient" and sc.simulation.solver().method == "discrete_gradient"
    assert pb.Scenario.from_dict(sc.to_dict()).simulation == sc.simulation  # round trip
    assert main(["simulate", str(path), "--out", str(tmp_path / "out"), "--no-plots", "--quiet"]) == 0
    assert "energy-balance residual" in capsys.readouterr().out
    dg = np.loadtxt(tmp_path / "out" / "results.csv", delimiter=",", skiprows=1)
    # the flag replaces the file's method
    assert main(["simulate", str(path), "--out", str(tmp_path / "radau"), "--no-plots", "--quiet",
                 "--method", "radau"]) == 0
    capsys.readouterr()
    radau = np.loadtxt(tmp_path / "radau" / "results.csv", delimiter=",", skiprows=1)
    header = (tmp_path / "out" / "results.csv").read_text().splitlines()[0].split(",")
    tip = header.index("tip_deflection")
    assert 0 < np.max(np.abs(dg[:, tip] - radau[:, tip])) <= 1e-3 * np.max(np.abs(radau[:, tip]))
    data["simulation"]["method"] = "discrete_gradiant"
    path.write_text(dump_yaml(data))
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert "simulation.method" in err and "did you mean 'discrete_gradient'" in err


def test_the_stepper_runs_the_method_across_communication_steps_and_rolls_back(paper):
    """What the FMU does: steps landing on the communication points, inputs held, state rollback."""
    sc, system = paper
    settings = replace(sc.simulation.solver(), method="discrete_gradient")
    stepper = Stepper(system, settings, {"u_H": 1000.0, "tip_force": 0.0})
    stepper.set_inputs([1000.0, 0.0])
    for k in range(1, 21):
        stepper.advance(0.01 * k)
    saved = stepper.get_state()
    H = stepper.observe()[1]
    assert abs(H - (stepper.E_supplied - stepper.E_dissipated)) <= 1e-10 * stepper.E_supplied
    stepper.advance(0.3)
    first = stepper.xt
    stepper.set_state(saved)
    stepper.advance(0.3)
    assert np.array_equal(stepper.xt, first)
    # the same run in one piece
    ref = pb.simulate(system, {"u_H": 1000.0}, 0.3, method="discrete_gradient", output_interval=0.01)
    tip = system.index("beam.v[12]")
    assert abs(first[tip] - ref["beam.v[12]"][-1]) <= 1e-4 * abs(ref["beam.v[12]"][-1])


@pytest.mark.long
def test_the_fmu_slave_runs_the_scenarios_method_and_warns_once_about_a_broken_audit(tmp_path):
    """In this process (not an FMU): the slave of a discrete-gradient scenario."""
    pytest.importorskip("pythonfmu")
    from phs_blocks.fmu.model import AUDIT_EVERY
    from phs_blocks.fmu.slave import ScenarioSlave

    data = pb.load_scenario(PAPER_SCENARIO).to_dict()
    data["simulation"] = dict(data["simulation"], method="discrete_gradient")
    (tmp_path / "scenario.yaml").write_text(dump_yaml(data))
    slave = ScenarioSlave(instance_name="dg", resources=str(tmp_path))
    vr = {v.name: i for i, v in enumerate(slave.interface.variables)}
    slave.setup_experiment(0.0, None, None)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    assert slave._stepper.steps == 0  # the integrator starts with the first step
    slave.set_real([vr["u_H"]], [1000.0])
    dt = 0.2 / AUDIT_EVERY
    for k in range(AUDIT_EVERY):
        assert slave.do_step(k * dt, dt)
    assert slave._stepper.settings.method == "discrete_gradient" and slave._stepper.steps > 0
    H, S, D = slave.get_real([vr["H"], vr["E_supplied"], vr["E_dissipated"]])
    assert S > 0 and abs(H - (S - D)) <= 1e-10 * S  # exact at every communication point
    assert not [m for m in slave.log_queue if "energy balance" in m.msg]
    slave._audit[1] -= 1e-3 * S  # a wrong H(0): the audit must notice, and say it once
    for k in range(AUDIT_EVERY, 3 * AUDIT_EVERY):
        assert slave.do_step(k * dt, dt)
    said = [m.msg for m in slave.log_queue if "energy balance" in m.msg]
    assert len(said) == 1
    off = float(said[0].split("off by ")[1].split()[0])
    assert 1e-4 < off <= 1e-3  # the 1e-3 of E_supplied(0.2 s) over the larger scale at the check
