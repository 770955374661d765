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
    if not spec.exists():
        pytest.skip(f"the project's shared spec is not next to this checkout ({spec})")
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


def test_every_input_kind_parses_and_a_table_reads_its_csv(tmp_path):
    (tmp_path / "u.csv").write_text("# measured amplifier voltage\ntime,value\n0,0\n0.5,0\n0.6,900\n2,900\n")
    data = load_yaml_text(PAPER_SCENARIO.read_text())
    kinds = {
        "u_1": {"kind": "table", "file": "u.csv"},
        "u_2": {"kind": "table", "points": [[0, 0], [1, 500.0]]},
        "u_3": {"kind": "sine", "amplitude": 300.0, "frequency": 2.0, "offset": 400.0},
        "u_4": {"kind": "square", "amplitude": 1000.0, "period": 1.0, "duty": 0.3},
        "u_5": {"kind": "ramp", "slope": 2000.0, "t_on": 0.2, "t_off": 0.7},
        "u_6": {"kind": "step", "amplitude": 700.0, "t_on": 0.25},
    }
    data["inputs"] = dict(kinds, tip_force={"kind": "constant", "value": 0.0})
    for i, chamber in enumerate(data["chambers"]):
        chamber["input"] = f"u_{i + 1}"
    path = tmp_path / "kinds.yaml"
    path.write_text(dump_yaml(data))
    sc = pb.load_scenario(path)
    s = sc.signals
    assert s["u_1"](0.55) == pytest.approx(450.0) and s["u_1"](5.0) == 900.0
    assert s["u_2"](0.5) == 250.0 and s["u_3"](0.125) == pytest.approx(700.0)
    assert s["u_4"](0.2) == 1000.0 and s["u_4"](0.5) == 0.0 and s["u_5"](1.0) == pytest.approx(1000.0)
    assert s["u_6"](0.3) == 700.0
    assert sc.build().input_names == ["u_1", "u_2", "u_3", "u_4", "u_5", "u_6", "tip_force"]
    again = pb.Scenario.from_dict(load_yaml_text(dump_yaml(sc.to_dict())))  # the table goes inline
    assert again.signals["u_1"] == s["u_1"] and again.signals["u_5"] == s["u_5"]


@pytest.mark.parametrize("table, reason", [
    ({"kind": "table", "file": "missing.csv"}, "cannot read table file"),
    ({"kind": "table", "points": [[0, 1], [0, 2]]}, "strictly increasing"),
    ({"kind": "table", "points": [[0, 1], [1]]}, "expected a pair"),
    ({"kind": "pulse", "amplitude": 1.0, "t_on": 2.0, "t_off": 1.0}, "must come after t_on"),
    ({"kind": "square", "amplitude": 1.0, "period": 1.0, "duty": 1.5}, "must be below 1"),
])
def test_bad_signals_name_their_key(tmp_path, table, reason):
    data = load_yaml_text(PAPER_SCENARIO.read_text())
    data["inputs"]["u_H"] = table
    path = tmp_path / "s.yaml"
    path.write_text(dump_yaml(data))
    with pytest.raises(pb.ScenarioError, match=reason) as err:
        pb.load_scenario(path)
    assert err.value.path.startswith("inputs.u_H")
