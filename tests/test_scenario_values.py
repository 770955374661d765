"""Scenario.replace and with_values validate; one naming rule for chambers everywhere."""

import dataclasses
import math

import numpy as np
import pytest

import phs_blocks as pb
from conftest import PAPER_SCENARIO
from phs_blocks.identify import parse_parameters
from phs_blocks.scenario import SimulationSpec
from phs_blocks.scenario.columns import probes


@pytest.fixture(scope="module")
def sc():
    return pb.load_scenario(PAPER_SCENARIO)


@pytest.mark.parametrize("change, path, message", [
    (lambda s: dict(beam=dataclasses.replace(s.beam, E=-1.0)), "beam.youngs_modulus", "must be positive"),
    (lambda s: dict(beam=dataclasses.replace(s.beam, rho=math.nan)), "beam.density", "finite"),
    (lambda s: dict(simulation=SimulationSpec(math.nan, 0.01)), "simulation.t_end", "finite"),  # looped forever
    (lambda s: dict(simulation=SimulationSpec(1.0, 2.0)), "simulation.output_interval", "exceeds t_end"),
    (lambda s: dict(inputs=(("u_H", pb.Pulse(1000.0, 0.5, 0.2)),)), "inputs.u_H.t_off", "must come after"),
    (lambda s: dict(inputs=(*s.inputs, ("u_X", pb.Constant(1.0)))), "inputs.u_X", "not used by any chamber"),
    (lambda s: dict(chambers=s.chambers[:1] + s.chambers[:1]), "chambers[1].start", r"overlaps chambers\[0\]"),
])
def test_replace_validates_like_a_file(sc, change, path, message):
    with pytest.raises(pb.ScenarioError, match=message) as err:
        sc.replace(**change(sc))
    assert err.value.path == path


def test_a_chamber_refuses_bad_values_itself(sc):
    with pytest.raises(pb.ParameterError, match="Chamber.K_f: must be positive, got -1"):
        sc.replace(chambers=tuple(dataclasses.replace(c, K_f=-1.0) for c in sc.chambers))
    with pytest.raises(pb.ParameterError, match="Chamber.K_f: must be finite, got nan"):
        dataclasses.replace(sc.chambers[0], K_f=math.nan)


def test_a_valid_replace_is_the_plain_copy(sc):
    new = sc.replace(simulation=SimulationSpec(2.0, 0.01))
    assert new.simulation.t_end == 2.0 and new.chambers == sc.chambers and new.source == sc.source


def test_with_values_names_and_precedence(sc):
    new = sc.with_values({"K_f": 2.0, "K_f_3": 1.5, "E": 3e7, "eta_2": 0.5})
    assert [c.K_f for c in new.chambers] == [2.0, 2.0, 1.5, 2.0, 2.0, 2.0]  # per chamber beats shared
    assert new.chambers[1].eta == 0.5 and new.beam.E == 3e7 and sc.beam.E == 2.66e7
    assert sc.with_values({"K_f_3": 1.5}) == sc.with_values({"chambers[2].K_f": 1.5})
    assert sc.with_values(L_ind=100.0).chambers[5].L_ind == 100.0
    for bad, path, message in (({"K_f": math.nan}, "chambers[0].K_f", "finite"),
                               ({"K_f_2": -1.0}, "chambers[1].K_f", "must be positive"),
                               ({"L_p_1": 0.005}, "chambers[0].L_p", "must exceed L_v"),
                               ({"a_K": -1.0}, "beam.rayleigh.a_K", "must not be negative")):
        with pytest.raises(pb.PhsBlocksError, match=message) as err:
            sc.with_values(bad)
        assert err.value.path == path
    for bad, message in (({"K_f_7": 1.0}, r"has 6 chambers \(chambers\[0\] .. chambers\[5\]\), 1-based K_f_1 .. K_f_6"),
                         ({"K_F": 1.0}, "did you mean 'K_f'"),
                         ({"K_f_3": 1.0, "chambers[2].K_f": 2.0}, "sets the same parameter as 'K_f_3'")):
        with pytest.raises(pb.PhsBlocksError, match=message):
            sc.with_values(bad)


def test_one_chamber_numbering_everywhere(sc):
    """K_f_3 (FMU, with_values, identify) and chambers[2].K_f (key paths, identify) are chamber 3,
    whose angle is the result column theta_3."""
    from phs_blocks.fmu.interface import fmu_interface

    by_name = {p.name: p for p in fmu_interface(sc, sc.build()).parameters}
    assert by_name["K_f_3"].chamber == 2
    suffix, path = parse_parameters("K_f_3", sc)[0], parse_parameters("chambers[2].K_f", sc)[0]
    assert suffix.chambers == path.chambers == (2,)
    system = sc.build()
    column = probes(sc, system)["theta_3"]
    node = sc.beam.block(sc.chambers).node_at(sc.chambers[2].coupling_point)
    assert column[1] == system.index(f"beam.psi[{node}]")
    soft = sc.with_values(K_f_3=1.0)
    assert [c.K_f for c in soft.chambers] == [3.0, 3.0, 1.0, 3.0, 3.0, 3.0]
    run = pb.simulate(soft, t_end=1.0)
    stiff = pb.simulate(sc, t_end=1.0)
    # the softer chamber bends more than its neighbours relative to the stiff run
    gain = run["theta_3"].max() / stiff["theta_3"].max()
    assert gain > run["theta_2"].max() / stiff["theta_2"].max() and gain > 1.0
    assert np.all(np.isfinite(run["tip_deflection"]))
