"""Loading scenarios: the example keys, numbers YAML 1.1 reads as strings, round trips."""

import pytest

import phs_blocks as pb
from conftest import PAPER_SCENARIO, ROOT
from phs_blocks.scenario import dump_yaml
from phs_blocks.scenario.yaml_io import load_yaml_text


def test_example_scenario_loads_and_builds_the_paper_actuator():
    sc = pb.load_scenario(PAPER_SCENARIO)
    assert sc.name == "paper-6-chambers-pulse"
    assert sc.beam.E == 2.66e7 and isinstance(sc.beam.E, float)
    assert sc.beam.A == pytest.approx(1.5e-5, rel=1e-15) and sc.beam.I == pytest.approx(5e-14, rel=1e-12)
    assert [c.eta for c in sc.chambers] == [0.1, 0.28, 0.46, 0.64, 0.82, 1.0]
    assert sc.chambers[3].h_f == 18e-6 and sc.chambers[0].eps0 == 8.854e-12
    system = sc.build()
    assert system.n_states == 66 and system.input_names == ["u_H", "tip_force"]


def test_the_shipped_example_equals_the_spec_example():
    shipped = (ROOT / "scenarios" / "paper-6-chambers-pulse.yaml").read_text()
    spec = (ROOT.parent / "shared" / "spec" / "scenario-example.yaml")
    if spec.exists():
        assert pb.Scenario.from_dict(load_yaml_text(shipped)) == pb.Scenario.from_dict(load_yaml_text(spec.read_text()))


@pytest.mark.parametrize("text, value", [("x: 2.66e7", 2.66e7), ("x: 5e-6", 5e-6), ("x: 1.0e-6", 1e-6),
                                         ("x: -3E+2", -300.0), ("x: 12", 12), ("x: .5", 0.5), ("x: 1_000.5", 1000.5)])
def test_numbers_load_as_numbers(text, value):
    loaded = load_yaml_text(text)["x"]
    assert loaded == value and not isinstance(loaded, str)


def test_from_dict_and_to_dict_round_trip():
    sc = pb.load_scenario(PAPER_SCENARIO)
    again = pb.Scenario.from_dict(load_yaml_text(dump_yaml(sc.to_dict())))
    assert again == sc.replace(source=None)
    assert again.digest() == sc.digest()


def test_generated_mesh_scenario_builds():
    data = load_yaml_text(PAPER_SCENARIO.read_text())
    del data["beam"]["nodes"]
    data["beam"]["max_element_length"] = 0.005
    sc = pb.Scenario.from_dict(data)
    nodes = sc.beam.mesh(sc.chambers)
    assert max(b - a for a, b in zip(nodes, nodes[1:])) <= 0.005 + 1e-15
    assert sc.build().n_states > 66
