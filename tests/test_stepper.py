"""Communication-step integration (the FMU's engine): agreement with a run, rollback, pickling."""

import pickle

import numpy as np

import phs_blocks as pb
from conftest import PAPER_SCENARIO
from phs_blocks.scenario.yaml_io import load_yaml_text
from phs_blocks.simulate import Stepper


def short_paper(t_end=1.5):
    data = load_yaml_text(PAPER_SCENARIO.read_text())
    data["simulation"]["t_end"] = t_end
    return pb.Scenario.from_dict(data)


def test_stepping_at_1ms_matches_the_run_and_keeps_the_integrator():
    sc = short_paper()
    system = sc.build()
    reference = sc.simulate(system=system)
    stepper = Stepper(system, sc.simulation.solver(), {"u_H": 1000.0})
    u_H, tip = sc.signals["u_H"], system.index(f"beam.v[{len(sc.beam.nodes) - 1}]")
    tips = []
    for i in range(1500):
        stepper.set_inputs([u_H(i * 1e-3), 0.0])
        stepper.advance((i + 1) * 1e-3)
        if (i + 1) % 10 == 0:
            tips.append(stepper.xt[tip])
    peak = np.max(np.abs(reference["tip_deflection"]))
    assert np.max(np.abs(np.array(tips) - reference["tip_deflection"][1:])) <= 1e-5 * peak
    assert stepper.steps < 300  # not one restart per communication step: the inputs were held
    assert abs(stepper.E_supplied - reference["E_supplied"][-1]) <= 1e-6 * reference["E_supplied"][-1]


def test_rollback_and_serialised_state_reproduce_the_continuation_exactly():
    sc = short_paper()
    system = sc.build()
    stepper = Stepper(system, sc.simulation.solver(), {"u_H": 1000.0})
    stepper.set_inputs([1000.0, 0.0])
    for k in range(1, 101):
        stepper.advance(k * 1e-2)
    saved = pickle.dumps(stepper.get_state())
    for k in range(101, 106):  # input changes excite the fast modes: a few suffice
        stepper.set_inputs([1000.0 - 20 * (k - 100), 0.0])
        stepper.advance(k * 1e-2)
    first = (stepper.xt.copy(), stepper.E_supplied, stepper.evaluation().y.copy())
    other = Stepper(system, sc.simulation.solver(), {"u_H": 1000.0})
    for target in (stepper, other):  # the same instance rolled back, and a fresh one
        target.set_state(pickle.loads(saved))
        assert target.t == 1.0
        for k in range(101, 106):
            target.set_inputs([1000.0 - 20 * (k - 100), 0.0])
            target.advance(k * 1e-2)
        assert np.array_equal(target.xt, first[0]) and target.E_supplied == first[1]
        assert np.array_equal(target.evaluation().y, first[2])
