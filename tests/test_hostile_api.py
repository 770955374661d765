"""Hostile input to the Python API (issue 24): every bad argument is a phs_blocks exception
whose message names the argument, never a bare Python error from deep inside, and the class each
example stands for is handled where it arises (numbers checked as numbers at construction, one
validation of ``Scenario.replace``'s arguments, bounds on every count)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import phs_blocks as pb
from phs_blocks.control.spec import MAX_FAMILY_POINTS
from phs_blocks.core.errors import EquilibriumError, PhsBlocksError, ScenarioError, SweepError
from phs_blocks.scenario import shipped_scenario
from phs_blocks.simulate.equilibrium import MAX_CONTINUATION_STEPS, solve_equilibrium
from phs_blocks.sweeps.values import MAX_VARIANTS

BEAM = dict(nodes=(0.0, 0.05, 0.1), E=2.66e7, I=5e-14, rho=2000.0, A=1.5e-5, a_M=5e-6, a_K=2.28e-2)


@pytest.fixture(scope="module")
def sc() -> pb.Scenario:
    return pb.load_scenario("paper-6-chambers-pulse")


def refused(call, exception=PhsBlocksError, *words: str) -> str:
    """The message of the phs_blocks exception ``call()`` raises; it holds every word."""
    with pytest.raises(exception) as err:
        call()
    text = str(err.value)
    assert isinstance(err.value, PhsBlocksError)
    for word in words:
        assert word in text, (word, text)
    return text


# -- load_scenario ------------------------------------------------------------------------------
@pytest.mark.parametrize("argument, words", [(3, ("scenario", "int")), (None, ("None",)), ("", ("empty",))])
def test_load_scenario_refuses_what_is_no_path(argument, words):
    refused(lambda: pb.load_scenario(argument), PhsBlocksError, *words)


def test_load_scenario_takes_a_shipped_name_as_the_cli_does():
    by_name = pb.load_scenario("paper-6-chambers-pulse")
    by_file = pb.load_scenario(shipped_scenario("paper-6-chambers-pulse"))
    assert by_name.digest() == by_file.digest()


def test_load_scenario_refuses_a_fifo_at_once(tmp_path):
    fifo = tmp_path / "f.yaml"
    import os

    os.mkfifo(fifo)
    refused(lambda: pb.load_scenario(fifo), PhsBlocksError, str(fifo), "FIFO")


# -- numbers checked as numbers, at construction -------------------------------------------------
@pytest.mark.parametrize("value, words", [
    ("3", ("Chamber.K_f", "string")),
    (True, ("Chamber.K_f", "boolean")),
    (10**400, ("Chamber.K_f", "401-digit")),
    (float("nan"), ("Chamber.K_f", "finite")),
])
def test_a_chamber_refuses_what_is_no_number(value, words):
    refused(lambda: pb.Chamber(K_f=value), pb.ParameterError, *words)


def test_a_beam_refuses_a_string_for_a_number():
    refused(lambda: pb.EulerBernoulliBeam(**dict(BEAM, I="x")), pb.ParameterError, "EulerBernoulliBeam.I", "string")
    beam = pb.EulerBernoulliBeam(**BEAM)  # the same with numbers is a beam
    assert beam.I == 5e-14 and beam.n_dofs == 4


def test_an_integer_is_a_number_and_stays_one():
    assert pb.Chamber(K_f=3).K_f == 3 and pb.Chamber(K_f=np.float64(2.5)).K_f == 2.5


@pytest.mark.parametrize("value, words", [
    (10**400, ("K_f", "401-digit")), (True, ("K_f", "boolean")), ("3", ("K_f", "str")),
])
def test_with_values_refuses_what_is_no_number(sc, value, words):
    refused(lambda: sc.with_values(K_f=value), PhsBlocksError, *words)


def test_with_values_takes_key_paths_as_a_sweep_does(sc):
    changed = sc.with_values(**{"simulation.rtol": 1e-8, "inputs.u_H.amplitude": 800.0, "K_f": 2.5})
    assert changed.simulation.rtol == 1e-8 and changed.signals["u_H"].amplitude == 800.0
    assert all(c.K_f == 2.5 for c in changed.chambers) and changed.source == sc.source
    refused(lambda: sc.with_values(**{"simulation.bogus": 1.0}), PhsBlocksError, "simulation.bogus")
    refused(lambda: sc.with_values(**{"simulation.rtol": -1.0}), ScenarioError, "simulation.rtol")


# -- one validation of replace ------------------------------------------------------------------
@pytest.mark.parametrize("changes, words", [
    ({"simulation": 5}, ("simulation", "SimulationSpec")),
    ({"chambers": "x"}, ("chambers", "list")),
    ({"chambers": [3]}, ("chambers[0]", "Chamber")),
    ({"bogus": 1}, ("bogus", "no field")),
    ({"simulaton": {"t_end": 1.0}}, ("simulaton", "did you mean 'simulation'")),
    ({"name": 5}, ("name", "string")),
    ({"inputs": 5}, ("inputs", "mapping")),
    ({"simulation": {"t_end": -1.0}}, ("simulation.t_end", "positive")),
])
def test_replace_refuses_naming_the_field(sc, changes, words):
    refused(lambda: sc.replace(**changes), ScenarioError, *words)


def test_replace_takes_a_section_as_a_user_writes_it(sc):
    shorter = sc.replace(simulation={"t_end": 0.5})
    assert shorter.simulation.t_end == 0.5 and shorter.simulation.rtol == sc.simulation.rtol
    assert shorter.chambers == sc.chambers and shorter.source == sc.source
    as_object = sc.replace(simulation=dataclasses.replace(sc.simulation, t_end=0.5))
    assert as_object == shorter
    two = sc.replace(chambers=[{"start": 0.0, "K_f": 2.0}, sc.chambers[1]],
                     inputs={"u_H": {"kind": "constant", "value": 300.0}})
    assert len(two.chambers) == 2 and two.chambers[0].K_f == 2.0 and two.signals["u_H"].at(1.0) == 300.0


# -- the other entry points ---------------------------------------------------------------------
def test_simulate_refuses_inputs_that_are_no_mapping(sc):
    refused(lambda: pb.simulate(sc.interconnection(), inputs=5, t_end=0.01), PhsBlocksError, "inputs", "int")
    refused(lambda: pb.simulate(sc.interconnection(), {"u_H": 10**400}, t_end=0.01), PhsBlocksError,
            "inputs.u_H", "digit")


def test_curling_actuator_refuses_what_is_no_chamber_list():
    beam = pb.EulerBernoulliBeam(**BEAM)
    refused(lambda: pb.curling_actuator(beam, 3), pb.ParameterError, "curling_actuator.chambers")
    refused(lambda: pb.curling_actuator(beam, [pb.Chamber(), "x"]), pb.ParameterError, "curling_actuator.chambers[1]")
    refused(lambda: pb.curling_actuator("beam", [pb.Chamber()]), pb.ParameterError, "curling_actuator.beam")


def test_equilibrium_refuses_inputs_that_are_no_mapping_of_numbers(sc):
    refused(lambda: sc.equilibrium("x"), ScenarioError, "inputs", "mapping")
    refused(lambda: sc.equilibrium({"u_H": True}), ScenarioError, "u_H", "number")
    refused(lambda: sc.equilibrium({"u_H": "5"}), ScenarioError, "u_H", "number")


# -- bounds on every count -------------------------------------------------------------------------
def test_a_sweep_refuses_more_variants_than_its_bound_before_running(sc):
    refused(lambda: pb.sweep(sc, vary={"K_f": "1:2:100000000"}), SweepError, "K_f", str(MAX_VARIANTS))
    refused(lambda: pb.sweep(sc, vary={"K_f": "1:2:400", "eta": "0.1:1:400"}), SweepError, "160000 variants")
    refused(lambda: pb.sweep(sc, vary={"K_f": "normal(3,0.1)"}, samples=MAX_VARIANTS + 1), SweepError, "samples")


def test_family_points_are_bounded(sc):
    data = pb.load_scenario("paper-6-chambers-tip-control").to_dict()
    for points, words in [(10_000_000, (str(MAX_FAMILY_POINTS),)), (10**400, ("401-digit",)), (True, ("True",)),
                          (2, ("3",))]:
        data["controller"]["family_points"] = points
        text = refused(lambda: pb.Scenario.from_dict(data), ScenarioError, "controller.family_points", *words)
        assert len(text) < 300
    data["controller"]["family_points"] = MAX_FAMILY_POINTS
    assert pb.Scenario.from_dict(data).controller.family_points == MAX_FAMILY_POINTS


def test_the_continuation_stops_at_its_step_bound_with_a_message():
    """A cantilever of EI = 1.3e-6 N m^2 under a tip moment of 1e3 N m would wind 1.4e7 times
    round (curvature M/EI): no continuation follows it; the bound answers instead of a hang."""
    data = pb.load_scenario("paper-6-chambers-curl").to_dict()
    data["beam"]["max_element_length"] = 0.04
    data["chambers"] = []
    data["inputs"] = {"tip_moment": {"kind": "constant", "value": -1e3}}
    system = pb.Scenario.from_dict(data).build()
    u = np.array([-1e3 if n == "tip_moment" else 0.0 for n in system.input_names])
    with pytest.raises(EquilibriumError, match="within 40 continuation steps"):
        solve_equilibrium(system, u, max_steps=40)
    assert MAX_CONTINUATION_STEPS >= 500  # the shipped half-turn curl takes 139


def test_the_fmu_interface_of_a_strip_without_chambers_has_no_chamber_parameters():
    """The IndexError of a scenario without chambers: its FMU's parameters are the beam's and
    its blocks' (the FMU itself is built and run in test_hostile_fmu.py)."""
    from phs_blocks.fmu import fmu_interface

    data = {"name": "bare", "beam": {"length": 0.1, "width": 0.075, "thickness": 0.2e-3, "density": 2000,
                                      "youngs_modulus": 2.66e7, "max_element_length": 0.05},
            "chambers": [], "blocks": {"mass": {"class": "PointMass", "m": 1e-4}},
            "connections": [["mass.p", "beam.p_v[tip]"]],
            "inputs": {"tip_force": {"kind": "step", "amplitude": 1e-4, "t_on": 0.0}},
            "simulation": {"t_end": 0.01, "output_interval": 0.005}}
    sc = pb.Scenario.from_dict(data)
    interface = fmu_interface(sc, sc.build())
    assert [p.name for p in interface.parameters] == ["E", "rho", "A", "I", "a_M", "a_K", "mass.m"]
    assert [v.name for v in interface.inputs] == ["tip_force"]
