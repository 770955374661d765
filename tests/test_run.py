"""pb.simulate: any interconnection, system or scenario, with signals given as the YAML kinds."""

import math

import numpy as np
import pytest

import phs_blocks as pb
from conftest import PAPER_SCENARIO
from oscillator import oscillator_model, step_response


def test_a_user_oscillator_follows_the_analytic_step_response():
    m, k, c, F = 2.0, 50.0, 0.4, 3.0
    result = pb.simulate(oscillator_model(m, k, c), {"F": {"kind": "step", "amplitude": F}}, 4.0, rtol=1e-10,
                         output_interval=0.01)
    q, v = step_response(result.time, m, k, c, F)
    assert result.names == ["osc.p", "osc.q", "y_F", "H", "E_supplied", "E_dissipated", "F"]
    assert result.units["osc.p"] == "kg m/s" and result.units["y_F"] == "m/s" and result.units["F"] == "N"
    scale = F / k
    assert np.max(np.abs(result["osc.q"] - q)) < 1e-7 * scale
    assert np.max(np.abs(result["osc.p"] - m * v)) < 1e-7 * m * np.max(np.abs(v))
    assert np.max(np.abs(result["y_F"] - v)) < 1e-7 * np.max(np.abs(v))  # y is the velocity
    assert np.allclose(result["H"], 0.5 * m * v**2 + 0.5 * k * q**2, rtol=0, atol=1e-7 * F * scale)
    assert np.allclose(result["E_supplied"], F * q, rtol=0, atol=1e-7 * F * scale)  # int F v dt = F q
    assert np.max(np.abs(result.energy_residual)) < 1e-8 * F * scale
    assert result.time[-1] == 4.0 and result.info["states"] == 2


def test_signals_as_mappings_objects_and_numbers_are_the_same():
    model = oscillator_model()
    a = pb.simulate(model, {"F": {"kind": "constant", "value": 2.0}}, 1.0)
    b = pb.simulate(model, {"F": pb.Constant(2.0)}, 1.0)
    c = pb.simulate(model.assemble(), {"F": 2.0}, 1.0)
    assert a.time.size == 1001  # default: t_end / 1000
    assert np.array_equal(a["osc.q"], b["osc.q"]) and np.array_equal(a["osc.q"], c["osc.q"])
    rest = pb.simulate(model, {}, 1.0, output_interval=0.5)  # inputs left out are zero
    assert np.all(rest["osc.q"] == 0.0) and rest.time.tolist() == [0.0, 0.5, 1.0]


def test_an_initial_state():
    model = oscillator_model(c=0.0)
    free = pb.simulate(model, {}, 1.0, x0=[0.0, 0.01], rtol=1e-10)
    assert free.info["engine"] == "compiled"
    w = math.sqrt(50.0 / 2.0)
    assert np.max(np.abs(free["osc.q"] - 0.01 * np.cos(w * free.time))) < 1e-8


@pytest.mark.parametrize("call, path, message", [
    (lambda m: pb.simulate(m, {"G": 1.0}, 1.0), "inputs.G", "the model has no input 'G'"),
    (lambda m: pb.simulate(m, {"f": 1.0}, 1.0), "inputs.f", "did you mean 'F'"),
    (lambda m: pb.simulate(m, {"F": {"kind": "puls"}}, 1.0), "inputs.F.kind", "did you mean 'pulse'"),
    (lambda m: pb.simulate(m, {"F": "1 N"}, 1.0), "inputs.F", "expected a signal mapping"),
    (lambda m: pb.simulate(m, {"F": float("nan")}, 1.0), "inputs.F", "finite"),
    (lambda m: pb.simulate(m, {}, 1.0, rtl=1e-3), "rtl", "did you mean 'rtol'"),
    (lambda m: pb.simulate(m, {}, 1.0, output_interval=2.0), "output_interval", "exceeds t_end"),
    (lambda m: pb.simulate(m, {}, -1.0), "t_end", "must be positive"),
    (lambda m: pb.simulate(m, {}), "t_end", "give the end time"),
    (lambda m: pb.simulate(m, {}, 1.0, x0=[0.0]), "x0", "got 1 entries; the system has 2 states"),
    (lambda m: pb.simulate("model.yaml", {}, 1.0), "model", "expected an Interconnection"),
])
def test_bad_calls_name_what_is_wrong(call, path, message):
    with pytest.raises(pb.PhsBlocksError, match=message) as err:
        call(oscillator_model())
    assert err.value.path == path


def test_a_scenario_runs_with_its_inputs_replaced():
    sc = pb.load_scenario(PAPER_SCENARIO)
    result = pb.simulate(sc, {"u_H": {"kind": "pulse", "amplitude": 800.0, "t_on": 0.1, "t_off": 0.4}}, 0.6)
    expected = sc.replace(inputs=(("u_H", pb.Pulse(800.0, 0.1, 0.4)),),
                          simulation=pb.scenario.SimulationSpec(0.6, sc.simulation.output_interval,
                                                                sc.simulation.rtol)).simulate()
    assert result.names == expected.names
    assert np.array_equal(result["tip_deflection"], expected["tip_deflection"])
    assert result["u_H"].max() == 800.0
