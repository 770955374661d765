"""User blocks in YAML (blocks:, connections:, expose:): the same model as from Python and as
the hand-derived equations; clean errors with key path and line; identification of their
parameters; one naming rule for chambers."""

import textwrap

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import phs_blocks as pb
from phs_blocks.cli import main
from phs_blocks.identify import identify, parse_parameters
from phs_blocks.identify.synthetic import synthetic_data, write_csv
from reference_hasel import PAPER_BEAM, TABLE1, MonolithicDefinition1

MODULE = "issue12_user_springs"  # a name no other test imports (modules are per process)

BLOCKS = '''
from dataclasses import dataclass
import numpy as np
import phs_blocks as pb


@dataclass(frozen=True)
class TorsionalSpringDamper(pb.Block):
    """docs/python.md's spring-damper: energy k psi^2 / 2, damping through a resistive port."""
    k: float
    c: float

    def states(self):
        return ()

    def references(self):
        return (pb.Reference("psi", "rad"),)

    def ports(self):
        return (pb.Port("node", ("torque", "N m"), ("angular velocity", "rad/s"), "flow",
                        required=True, resistance=self.c),)

    def stiffness(self):
        return [[self.k]]


@dataclass(frozen=True)
class BaseSpring(pb.Block):
    """A spring k from a node to a base whose velocity is an input: delta' = v_node - v_base."""
    k: float

    def __post_init__(self):
        if not self.k > 0:
            raise ValueError("k must be positive")

    def states(self):
        return (pb.State("delta", "m", description="elongation"),)

    def ports(self):
        return (pb.Port("node", ("force", "N"), ("velocity", "m/s"), "flow", required=True),
                pb.Port("base", ("force", "N"), ("velocity", "m/s"), "flow"))

    def stiffness(self):
        return [[self.k]]

    def port_vector(self, port):
        return np.array([1.0 if port == "node" else -1.0])


@dataclass(frozen=True)
class NoFlag(pb.Block):
    """energy_terms without nonlinear_energy = True (a protocol mistake)."""
    k: float = 1.0

    def states(self):
        return ()

    def references(self):
        return (pb.Reference("x", "m"),)

    @classmethod
    def energy_terms(cls, p, w, hessian):
        return p.k * w[..., 0] ** 4, None, None
'''

NODES = [0.0, 0.01, 0.015, 0.02, 0.03, 0.04]
K, C, M_TIP = 2e-4, 1e-6, 2e-4

SCENARIO = f'''
name: spring-on-a-short-strip
beam:
  length: 0.04
  area: {PAPER_BEAM["A"]}
  inertia: {PAPER_BEAM["I"]}
  density: {PAPER_BEAM["rho"]}
  youngs_modulus: {PAPER_BEAM["E"]}
  rayleigh: {{a_M: {PAPER_BEAM["a_M"]}, a_K: {PAPER_BEAM["a_K"]}}}
  nodes: {NODES}
chambers:
  - {{start: 0.0, eta: 0.8}}
blocks:
  spring: {{class: "{MODULE}:TorsionalSpringDamper", k: {K}, c: {C}}}
  tip: {{class: PointMass, m: {M_TIP}}}
connections:
  - ["spring.node", "beam.torque[4]"]     # quoted: [ ] inside a flow list is YAML syntax
  - ["spring.psi", "beam.psi[4]"]
  - [tip.p, "beam.p_v[tip]"]
inputs:
  u_H: {{kind: pulse, amplitude: 1000.0, t_on: 0.05, t_off: 0.3}}
simulation: {{t_end: 0.5, output_interval: 0.005, rtol: 1.0e-10}}
'''


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    path = tmp_path_factory.mktemp("user_blocks")
    (path / f"{MODULE}.py").write_text(BLOCKS)
    (path / "spring.yaml").write_text(SCENARIO)
    return path


@pytest.fixture(scope="module")
def scenario(folder):
    return pb.load_scenario(folder / "spring.yaml")


@pytest.fixture(scope="module")
def yaml_run(scenario):
    return scenario.simulate()


def reference_tip(times):
    """The hand-derived model: Definition 1 (tests/reference_hasel.py, written from model.md) with
    the spring added to K and its damper to D at the rotation of node 4, and the point mass to
    M at the tip's deflection, integrated by scipy's Radau."""
    ref = MonolithicDefinition1(NODES, PAPER_BEAM, [dict(TABLE1, start=0.0, eta=0.8, input="u_H")])
    psi4, tip = 2 * (4 - 1) + 1, ref.nb - 2
    ref.K[psi4, psi4] += K  # the D of the beam was formed from K and M before
    ref.D[psi4, psi4] += C
    ref.M[tip, tip] += M_TIP
    ref.Minv = np.linalg.inv(ref.M)
    x = np.zeros(ref.n)
    x[2 * ref.nb] = TABLE1["L_p"]
    out = []
    scale = np.concatenate([np.full(ref.nb, 1e-9), np.full(ref.nb, 1e-6), [1e-7, 1e-12, 1e-12]])
    for a, b, u in ((0.0, 0.05, 0.0), (0.05, 0.3, 1000.0), (0.3, 0.5, 0.0)):
        inside = times[(times >= a) & (times <= b)]
        sol = solve_ivp(lambda t, y: ref.rhs(t, y, np.array([u, 0.0])), (a, b), x, method="Radau",
                        t_eval=inside, rtol=1e-10, atol=1e-3 * scale)
        out.append((inside, sol.y[ref.nb + tip]))
        x = sol.y[:, -1] if sol.t[-1] == b else solve_ivp(
            lambda t, y: ref.rhs(t, y, np.array([u, 0.0])), (a, b), x, method="Radau", rtol=1e-10,
            atol=1e-3 * scale).y[:, -1]
    t = np.concatenate([o[0] for o in out])
    v = np.concatenate([o[1] for o in out])
    _, first = np.unique(t, return_index=True)
    return np.interp(times, t[first], v[first])


@pytest.mark.long
def test_the_yaml_block_equals_the_python_block_and_the_hand_derived_model(scenario, yaml_run):
    assert [b.name for b in scenario.blocks] == ["spring", "tip"]
    spring_cls = scenario.blocks[0].block_class()
    assert spring_cls.__module__ == MODULE
    # the same blocks from Python
    beam = pb.EulerBernoulliBeam(nodes=tuple(NODES), **PAPER_BEAM)
    model = pb.curling_actuator(beam, [pb.Chamber(start=0.0, eta=0.8)])
    model.add("spring", spring_cls(k=K, c=C))
    model.add("tip", pb.PointMass(m=M_TIP))
    model.connect("spring.node", "beam.torque[4]")
    model.connect("spring.psi", "beam.psi[4]")
    model.connect("tip.p", "beam.p_v[5]")
    python = pb.simulate(model, {"u_H": pb.Pulse(1000.0, 0.05, 0.3)}, 0.5, output_interval=0.005, rtol=1e-10)
    tip = yaml_run["tip_deflection"]
    peak = np.max(np.abs(tip))
    assert peak > 1e-4  # the pulse bends the strip
    assert np.max(np.abs(python["beam.v[5]"] - tip)) <= 1e-12 * peak
    # the hand-derived model
    assert np.max(np.abs(reference_tip(yaml_run.time) - tip)) <= 1e-6 * peak
    # the spring matters: without it the tip moves differently
    bare = pb.Scenario.from_dict({**scenario.to_dict(), "blocks": {"tip": {"class": "PointMass", "m": M_TIP}},
                                  "connections": [["tip.p", "beam.p_v[tip]"]]})
    assert np.max(np.abs(bare.simulate()["tip_deflection"] - tip)) > 1e-3 * peak
    assert np.max(np.abs(yaml_run.energy_residual)) < 1e-8 * yaml_run.energy_scale


def test_the_scenario_knows_its_user_modules_and_round_trips(scenario, folder):
    assert scenario.user_modules() == {MODULE: folder / f"{MODULE}.py"}
    data = scenario.to_dict()
    assert data["blocks"]["spring"] == {"class": f"{MODULE}:TorsionalSpringDamper", "k": K, "c": C}
    assert data["connections"][2] == ["tip.p", "beam.p_v[tip]"]
    again = pb.Scenario.from_dict(data, source=str(folder / "spring.yaml"))
    assert again.blocks == scenario.blocks and again.connections == scenario.connections
    assert again.digest() == scenario.digest()
    import pickle

    assert pickle.loads(pickle.dumps(scenario)) == scenario


def test_an_exposed_port_and_a_port_shared_with_the_tip_force(folder):
    """A block on the tip's force port keeps the tip force an input (the two add), and its open
    port becomes an input with a conjugate output; the energy balance closes over all inputs."""
    text = SCENARIO.replace(f'''  tip: {{class: PointMass, m: {M_TIP}}}''', '''  base: {class: "%s:BaseSpring", k: 0.05}''' % MODULE)
    text = text.replace('''  - [tip.p, "beam.p_v[tip]"]''', '''  - ["base.node", "beam.force[tip]"]
expose: {base.base: base_velocity}''')
    text = text.replace("inputs:", '''inputs:
  base_velocity: {kind: pulse, amplitude: 1.0e-3, t_on: 0.1, t_off: 0.2}
  tip_force: {kind: step, amplitude: 1.0e-5, t_on: 0.25}''')
    (folder / "base.yaml").write_text(text)
    sc = pb.load_scenario(folder / "base.yaml")
    system = sc.build()
    assert system.input_names == ["u_H", "tip_force", "base_velocity"]
    result = sc.simulate()
    assert result.units["y_base_velocity"] == "N" and result.units["base.delta"] == "m"
    # the base moved 1e-4 m: the spring's elongation is the tip's deflection minus that
    done = result.time >= 0.2
    base = 1e-3 * 0.1
    assert np.allclose(result["base.delta"][done], result["tip_deflection"][done] - base, rtol=0, atol=1e-9 * base)
    # y of the base port is minus the spring force k delta
    assert np.allclose(result["y_base_velocity"], -0.05 * result["base.delta"], rtol=1e-12, atol=0)
    assert np.max(np.abs(result.energy_residual)) < 1e-8 * result.energy_scale
    G = system.G(system.x0)
    tip_row = system.index("beam.p_v[5]")
    assert G[tip_row, 1] == 1.0  # the tip force still acts on the tip


def write(folder, name, text):
    path = folder / name
    path.write_text(textwrap.dedent(text))
    return path


def scenario_with(folder, name, blocks, connections="", expose=""):
    text = SCENARIO.split("blocks:")[0] + "blocks:\n" + blocks + "connections:\n" + (connections or "  []\n")
    text += expose + "inputs:" + SCENARIO.split("inputs:")[1]
    return write(folder, name, text)


@pytest.mark.parametrize("blocks, connections, where, message", [
    ('  spring: {class: "no_such_module:Spring", k: 1.0}\n', "", "blocks.spring.class",
     "cannot find module 'no_such_module'"),
    (f'  spring: {{class: "{MODULE}:TorsionalSpring", k: 1.0, c: 0.0}}\n', "", "blocks.spring.class",
     "has no 'TorsionalSpring'; did you mean 'TorsionalSpringDamper'?"),
    ('  spring: {class: PointMas, m: 1.0}\n', "", "blocks.spring.class", "did you mean 'PointMass'?"),
    ('  tip: {class: PointMass, m: -1.0}\n', "", "blocks.tip.m", "PointMass: must not be negative, got -1.0"),
    ('  tip: {class: PointMass, M: 1.0}\n', "", "blocks.tip.M", "did you mean 'm'?"),
    ('  tip: {class: PointMass}\n', "", "blocks.tip", "missing parameter 'm' of PointMass"),
    (f'  s: {{class: "{MODULE}:BaseSpring", k: -1.0}}\n', "", "blocks.s", "ValueError: k must be positive"),
    (f'  s: {{class: "{MODULE}:NoFlag"}}\n', '  - [s.x, "beam.v[tip]"]\n', "blocks.s",
     "implements energy_terms but nonlinear_energy is False"),
    ('  tip: {class: PointMass, m: 1.0}\n', '  - [tip.p, "beam.v[tip]"]\n', "connections[0]",
     "a kinetic reference binds a momentum state"),
    ('  tip: {class: PointMass, m: 1.0}\n', '  - [tip.q, "beam.p_v[tip]"]\n', "connections[0]",
     "tip.q: no such port, state or reference; tip has: p"),
    ('  tip: {class: PointMass, m: 1.0}\n', '  - tip.p\n', "connections[0]", "expected a pair of endpoints"),
    ('  tip: {class: PointMass, m: 1.0}\n', "", "blocks.tip", "p: reference is not bound to a state"),
    ('  beam: {class: PointMass, m: 1.0}\n', "", "blocks.beam", "a block of the actuator itself"),
    (f'  s: {{class: "{MODULE}:TorsionalSpringDamper", k: 1.0, c: 0.0}}\n', '  - [s.psi, "beam.psi[2]"]\n',
     "blocks.s", "node: required port is not connected"),
])
def test_bad_blocks_are_one_line_with_key_path_and_line(folder, capsys, blocks, connections, where, message):
    path = scenario_with(folder, "bad.yaml", blocks, connections)
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and "Traceback" not in err
    assert f"{where}: " in err and message in err
    assert f"{path}:" in err  # file:line of the entry


def test_a_module_that_fails_to_import(folder, capsys):
    write(folder, "issue12_broken_blocks.py", "import phs_blocks\nx = 1 / 0\n")
    path = scenario_with(folder, "broken.yaml", '  s: {class: "issue12_broken_blocks:Spring"}\n')
    assert main(["check", str(path)]) == 2
    err = capsys.readouterr().err
    assert "blocks.s.class: importing 'issue12_broken_blocks'" in err and "ZeroDivisionError" in err
    assert "issue12_broken_blocks.py:2" in err


def test_an_exposed_input_must_be_an_identifier_and_unused_inputs_are_refused(folder, capsys):
    path = scenario_with(folder, "e.yaml", f'  b: {{class: "{MODULE}:BaseSpring", k: 1.0}}\n',
                         '  - ["b.node", "beam.force[3]"]\n', "expose: {b.base: 2fast}\n")
    assert main(["check", str(path)]) == 2
    assert "expose.b.base: input names must be identifiers" in capsys.readouterr().err


# -- parameters by name: with_values and identification --------------------------------------
def test_with_values_sets_blocks_and_chambers_by_one_naming_rule(scenario):
    changed = scenario.with_values({"spring.k": 3e-4, "K_f_1": 2.0})
    assert changed.blocks[0].values["k"] == 3e-4 and changed.chambers[0].K_f == 2.0
    assert scenario.with_values({"chambers[0].K_f": 2.0}) == scenario.with_values(K_f_1=2.0)
    with pytest.raises(pb.ScenarioError, match="blocks.tip.m: PointMass: must not be negative"):
        scenario.with_values({"tip.m": -1.0})
    with pytest.raises(pb.PhsBlocksError, match="block 'spring' has no parameter 'kk'; did you mean 'spring.k'"):
        scenario.with_values({"spring.kk": 1.0})


@pytest.mark.long
def test_identification_recovers_a_user_springs_stiffness(scenario, tmp_path):
    truth = 1.3 * K
    short = scenario.replace(simulation=pb.scenario.SimulationSpec(0.5, 0.005, 1e-8))
    data = synthetic_data(short, {"spring.k": truth}, noise=0.005, seed=3)
    write_csv(tmp_path / "measured.csv", data)
    result = identify(short, tmp_path / "measured.csv", "spring.k", jobs=1)
    assert result.params["spring.k"] == pytest.approx(truth, rel=0.01)
    assert parse_parameters("spring.k", short)[0].start == K


@pytest.mark.long
def test_identify_from_the_command_line_with_a_block_and_a_chamber_parameter(scenario, folder, tmp_path, capsys):
    short = scenario.replace(simulation=pb.scenario.SimulationSpec(0.5, 0.005, 1e-8))
    path = folder / "short.yaml"
    path.write_text(pb.scenario.dump_yaml(short.to_dict()))
    data = synthetic_data(short, {"spring.k": 1.3 * K, "K_f": 2.5})
    write_csv(tmp_path / "measured.csv", data)
    out = tmp_path / "out"
    code = main(["identify", str(path), "--data", str(tmp_path / "measured.csv"), "--params", "spring.k,K_f",
                 "--out", str(out), "--no-plots", "--quiet", "--jobs", "2"])
    assert code == 0, capsys.readouterr().err
    import json

    report = json.loads((out / "report.json").read_text())
    assert report["params"]["spring.k"] == pytest.approx(1.3 * K, rel=0.01)
    assert report["params"]["K_f"] == pytest.approx(2.5, rel=0.01)
    # identified.yaml runs as it is from its own folder: the module is named relative to it
    identified = pb.load_scenario(out / "identified.yaml")
    written = identified.blocks[0].cls
    assert written.startswith("..") and written.endswith(f"/{MODULE}.py:TorsionalSpringDamper")
    assert identified.blocks[0].block_class() is scenario.blocks[0].block_class()
    assert identified.blocks[0].values["k"] == pytest.approx(1.3 * K, rel=0.01)
