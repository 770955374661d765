"""Inverse design (pb.design, phs-blocks design): adjoint sensitivities of an equilibrium against
finite differences of the full solve, the shape, mesh and limits against known answers, round
trips from known layouts, and bad input as one-line errors."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import scipy.sparse as sp
import scipy.sparse.linalg as spla

import phs_blocks as pb
from phs_blocks.cli import main
from phs_blocks.core.errors import DesignError
from phs_blocks.inverse_design.layout import Topology, chamber_spans, layout_limits
from phs_blocks.inverse_design.problem import Counter, DesignProblem, Objective
from phs_blocks.inverse_design.search import clusters, group_names
from phs_blocks.inverse_design.shape import StripShape
from phs_blocks.inverse_design.target import Target
from phs_blocks.inverse_design.variables import parse_vary
from phs_blocks.scenario import dump_yaml
from phs_blocks.simulate.equilibrium import EquilibriumEquations, solve_equilibrium

TABLE1 = dict(L_p=0.015, L_v=0.01, L_e=0.01, X_h=0.002, w=0.075, h_f=18e-6, eps_r=2.2, eps0=8.854e-12, R=10.0,
              r=20.0, L_ind=140.0, K_l=400.0, K_f=3.0, alpha=30.5, beta=2.4)


def strip(chambers, volts, *, theory="geometrically_exact", length=0.12, h=0.01, **chamber):
    """A scenario: chambers ``(start, input, eta)`` on a strip, constant voltages ``volts``."""
    coupling = "relative" if theory == "geometrically_exact" else "absolute"
    data = {
        "name": "design-test",
        "beam": {"length": length, "width": 0.075, "thickness": 0.2e-3, "density": 2000.0,
                 "youngs_modulus": 2.66e7, "rayleigh": {"a_M": 5e-6, "a_K": 2.28e-2}, "theory": theory,
                 "max_element_length": h},
        "chambers": [dict(TABLE1, start=s, input=i, eta=e, coupling=coupling, **chamber) for s, i, e in chambers],
        "inputs": {name: {"kind": "constant", "value": float(v)} for name, v in volts.items()},
        "simulation": {"t_end": 1.0, "output_interval": 0.1},
    }
    return pb.Scenario.from_dict(data)


def equilibrium_of(sc):
    system = sc.build()
    u = DesignProblem.held_inputs(sc, system)
    return system, solve_equilibrium(system, u)


def target_of(sc, s):
    """The shape of ``sc``'s equilibrium at the material points ``s``: a target with a known answer."""
    system, eq = equilibrium_of(sc)
    P, psi = StripShape.of(sc, system).at(eq.xt, s)
    return Target.points(s, P[:, 0], P[:, 1]), psi


# -- the shape, the mesh and the limits -------------------------------------------------------------
def test_the_shape_is_exact_at_nodes_and_fourth_order_between_them_on_a_circular_arc():
    sc = strip([(0.01, "u_A", 1.0)], {"u_A": 1000.0}, h=0.01)
    system = sc.build()
    shape = StripShape.of(sc, system)
    kappa = 30.0  # 1/m: 0.12 m of it turns 3.6 rad
    xt = np.zeros(system.n_states)
    z = shape.nodes[1:]
    xt[shape.dofs["u"]] = np.sin(kappa * z) / kappa - z
    xt[shape.dofs["v"]] = (1 - np.cos(kappa * z)) / kappa
    xt[shape.dofs["psi"]] = kappa * z
    s = np.linspace(0.0, 0.12, 97)
    P, psi = shape.at(xt, s)
    exact = np.column_stack([np.sin(kappa * s), 1 - np.cos(kappa * s)]) / kappa
    h = np.max(np.diff(shape.nodes))
    assert np.max(np.linalg.norm(P - exact, axis=1)) <= h**4 * kappa**3 / 384 * 1.01  # cubic Hermite's bound
    nodes = shape.nodes
    on_nodes = np.column_stack([np.sin(kappa * nodes), 1 - np.cos(kappa * nodes)]) / kappa
    assert np.max(np.abs(shape.at(xt, nodes)[0] - on_nodes)) < 1e-15
    assert np.max(np.abs(psi - kappa * s)) < 1e-12  # a linear rotation is interpolated exactly


def test_the_linear_strip_is_its_hermite_deflection_and_the_derivative_is_exact():
    from phs_blocks.blocks.beam import hermite_deflection

    sc = strip([(0.01, "u_A", 1.0), (0.06, "u_B", 0.5)], {"u_A": 800.0, "u_B": 600.0}, theory="linear", h=0.02)
    system = sc.build()
    shape = StripShape.of(sc, system)
    rng = np.random.default_rng(1)
    xt = rng.normal(scale=1e-3, size=system.n_states)
    s = rng.uniform(0, 0.12, 20)
    P, _ = shape.at(xt, s)
    q = np.column_stack([xt[shape.dofs["v"]], xt[shape.dofs["psi"]]]).ravel()
    assert np.allclose(P[:, 0], s, atol=1e-15)
    assert np.allclose(P[:, 1], hermite_deflection(shape.nodes, q, s), atol=1e-15)
    dP, dpsi = shape.derivative(xt, s)  # linear in the state: the derivative is the map itself
    assert np.allclose(dP[:, 1] @ xt, P[:, 1], atol=1e-15)


def test_the_shape_derivative_on_the_curled_strip_equals_central_differences():
    sc = strip([(0.01, "u_A", 1.0)], {"u_A": 1000.0}, h=0.02)
    system = sc.build()
    shape = StripShape.of(sc, system)
    rng = np.random.default_rng(2)
    xt = rng.normal(scale=0.3, size=system.n_states)
    s = rng.uniform(0, 0.12, 15)
    dP, dpsi = shape.derivative(xt, s)
    dx = rng.normal(size=system.n_states) * 1e-6
    plus, minus = shape.at(xt + dx, s), shape.at(xt - dx, s)
    assert np.allclose((plus[0] - minus[0]) / 2, dP @ dx, rtol=0, atol=1e-14)
    assert np.allclose((plus[1] - minus[1]) / 2, dpsi @ dx, rtol=0, atol=1e-14)


def test_a_topology_gives_the_scenario_mesh_rule_and_moves_its_nodes_affinely():
    sc = strip([(0.013, "u_A", 1.0), (0.061, "u_B", 0.5)], {"u_A": 1.0, "u_B": 1.0}, h=0.007)
    data = sc.to_dict()
    topology = Topology.of(data, 0.007)
    assert topology.nodes(data) == pytest.approx(pb.mesh_nodes(0.12, sc.chambers, 0.007), abs=1e-15)
    moved = copy.deepcopy(data)
    moved["chambers"][1]["start"] += 1e-3
    nodes = np.array(topology.nodes(moved))
    assert nodes.size == len(topology.nodes(data))
    # nodes between the first chamber's end (0.033) and the second's start move by the fraction of the gap
    before = np.array(topology.nodes(data))
    gap = (before > 0.033) & (before < 0.061)
    assert np.allclose((nodes - before)[gap], 1e-3 * (before[gap] - 0.033) / (0.061 - 0.033), atol=1e-15)


def test_limits_keep_gaps_and_the_order():
    sc = strip([(0.01, "u_A", 1.0), (0.05, "u_B", 0.5)], {"u_A": 1.0, "u_B": 1.0})
    data = sc.to_dict()

    def spans(p):
        d = copy.deepcopy(data)
        d["chambers"][0]["start"], d["chambers"][1]["start"] = p
        return chamber_spans(d)

    limits = layout_limits(spans, np.array([0.01, 0.05]), np.array([True, True]), 0.12, 0.002, np.array([0, 1]))
    # start_0 >= 0.002; end_1 = start_1 + 0.02 <= 0.118; start_1 - (start_0 + 0.02) >= 0.002
    assert limits.A.shape == (3, 2)
    for p, ok in (([0.002, 0.098], True), ([0.0015, 0.05], False), ([0.01, 0.0985], False), ([0.01, 0.0315], False),
                  ([0.01, 0.032], True)):
        assert bool(np.all(limits.violation(np.array(p)) <= 1e-15)) is ok, p


def test_one_dimensional_clusters_and_input_names():
    assert clusters(np.array([9.0, 1.0, 5.2, 1.1, 5.0]), 3).tolist() == [0, 1, 2, 1, 2]
    assert clusters(np.array([3.0, 3.0, 3.0]), 1).tolist() == [0, 0, 0]
    assert group_names(3, ["u_B"]) == ["u_A", "u_C", "u_D"]


# -- sensitivities --------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def two_chambers():
    """Two chambers, two voltages, on a geometrically exact 0.1 m strip curled to about 30 degrees."""
    return strip([(0.01, "u_A", 1.0), (0.055, "u_B", 0.6)], {"u_A": 3000.0, "u_B": 2000.0}, length=0.1, h=0.015)


def test_continuing_from_another_equilibrium_reaches_the_one_from_rest(two_chambers):
    """A chamber's top film is a function of its own angle along any path (dl_p = eta d(theta, l_p)
    dtheta is a scalar equation in theta), so the equilibrium does not depend on the path."""
    system = two_chambers.build()
    rest = solve_equilibrium(system, [3000.0, 2000.0, 0.0])
    other = solve_equilibrium(system, [1500.0, 3500.0, 0.0])
    continued = solve_equilibrium(system, [3000.0, 2000.0, 0.0], start=other)
    shape = StripShape.of(two_chambers, system)
    s = np.linspace(0, 0.1, 11)
    # the two differ by the midpoint rule's error on the two paths only
    assert np.max(np.abs(shape.at(continued.xt, s)[0] - shape.at(rest.xt, s)[0])) < 1e-7 * 0.1
    assert continued.stats["load_steps"] < rest.stats["load_steps"]


def test_adjoint_gradient_equals_central_differences_of_the_full_solve(two_chambers):
    """dJ/dp = dJ/dp|_z - lambda^T dF/dp, T^T lambda = dJ/dz, against (J(p+h) - J(p-h)) / 2h, each J
    an equilibrium solved from rest; voltages and a fluid stiffness, shape error plus both
    penalties. The solves take path steps of 0.025 rad (max_path_step=2.5): at the default 0.05
    rad the midpoint rule along the top films' path moves the differences by about 1e-6."""
    target = Target.points([0.03, 0.06, 0.1], [0.03, 0.055, 0.08], [0.002, 0.012, 0.04], [np.nan, np.nan, 1.2])
    variables = parse_vary({"inputs.u_A.value": (0, 1e4), "inputs.u_B.value": (0, 1e4), "K_f_2": (1, 5)},
                           two_chambers).items
    problem = DesignProblem(two_chambers.to_dict(), None, variables, None, target,
                            Objective(voltage=0.05, energy=0.1), ("u_A", "u_B"), Counter())
    problem.path_step = 2.5
    p = np.array([3000.0, 2000.0, 3.0])
    gradient = problem.gradient(problem.evaluate(p))
    for j, h in enumerate((0.5, 0.4, 1e-3)):
        step = np.eye(3)[j] * h
        fd = (problem.evaluate(p + step).objective - problem.evaluate(p - step).objective) / (2 * h)
        assert gradient[j] == pytest.approx(fd, rel=1e-6), variables[j].key


def test_the_top_films_must_follow_the_angles_in_the_sensitivity(two_chambers):
    """The same derivative with the films held (dl_p = 0, as if l_p were a parameter) is wrong:
    the path rows of the tangent matter."""
    system = two_chambers.build()
    equations = EquilibriumEquations(system)
    eq = solve_equilibrium(system, [3000.0, 2000.0, 0.0])
    f, T = equations.tangent(eq.xt, eq.u)
    G = system.G(system.from_descriptor(eq.xt))[:, 0]
    dF = np.concatenate([G[equations.balance], np.zeros(equations.path.size)])
    tip = system.index(f"beam.psi[{StripShape.of(two_chambers, system).nodes.size - 1}]")
    where = int(np.flatnonzero(equations.unknown == tip)[0])
    held = T.tolil()
    for k, state in enumerate(equations.path):
        held[equations.balance.size + k, :] = 0
        held[equations.balance.size + k, int(np.flatnonzero(equations.unknown == state)[0])] = 1.0
    right = -spla.spsolve(T, dF)[where]
    wrong = -spla.spsolve(sp.csc_matrix(held), dF)[where]
    h = 0.5
    fd = (solve_equilibrium(system, [3000.0 + h, 2000.0, 0.0], max_path_step=2.5).xt[tip]
          - solve_equilibrium(system, [3000.0 - h, 2000.0, 0.0], max_path_step=2.5).xt[tip]) / (2 * h)
    assert right == pytest.approx(fd, rel=1e-6)
    assert abs(wrong - fd) > 1e-3 * abs(fd)


@pytest.mark.slow
def test_placement_and_electrode_gradients_equal_central_differences(two_chambers):
    """Placements and sizes move nodes of a fixed mesh topology: the residual is differenced on
    the shape carried onto the moved mesh (Richardson's extrapolation), good to about 1e-6."""
    s = np.array([0.0213, 0.0471, 0.0789, 0.1])  # between nodes (a node on a target point is a kink)
    target = Target.points(s, s * 0.8, s * 0.3)
    variables = parse_vary({"chambers[1].start": (0.04, 0.07), "chambers[0].L_e": (0.005, 0.012)}, two_chambers).items
    data = two_chambers.to_dict()
    problem = DesignProblem(data, None, variables, Topology.of(data, 0.015), target, Objective(), ("u_A", "u_B"),
                            Counter())
    problem.precise = True
    p = np.array([0.055, 0.01])
    gradient = problem.gradient(problem.evaluate(p))
    for j in range(2):
        step = np.eye(2)[j] * 3e-6
        fd = (problem.evaluate(p + step).objective - problem.evaluate(p - step).objective) / 6e-6
        assert gradient[j] == pytest.approx(fd, rel=1e-5), variables[j].key


def test_the_supplied_energy_is_the_drift_branches_power_times_the_hold_time(two_chambers):
    """At rest V = gamma u r / (R + r) and y u = gamma V u / R per chamber: E = T gamma^2 u^2 r / (R (R + r))."""
    problem = DesignProblem(two_chambers.to_dict(), None, (), None, Target.tip_pose(0.05, 0.05),
                            Objective(hold_time=2.0), ("u_A", "u_B"), Counter())
    point = problem.evaluate(np.zeros(0))
    shape = point.shape
    ends = [np.interp([c.start, c.end], shape.nodes, np.concatenate([[0.0], point.eq.xt[shape.dofs["psi"]]]))
            for c in two_chambers.chambers]
    theta = np.array([b - a for a, b in ends])
    gamma = 30.5 * np.cos(2.4 * theta)
    u = np.array([3000.0, 2000.0])
    assert point.energy == pytest.approx(2.0 * np.sum(gamma**2 * u**2 * 20.0 / (10.0 * 30.0)), rel=1e-9)


# -- designs ----------------------------------------------------------------------------------------
def test_voltages_of_a_linear_strip_are_found_from_a_start_that_is_not_the_answer():
    truth = strip([(0.01, "u_A", 1.0), (0.05, "u_B", 0.6), (0.09, "u_A", 0.9)], {"u_A": 1400.0, "u_B": 900.0},
                  theory="linear")
    target, _ = target_of(truth, np.linspace(0.01, 0.12, 12))
    start = strip([(0.01, "u_A", 1.0), (0.05, "u_B", 0.6), (0.09, "u_A", 0.9)], {"u_A": 600.0, "u_B": 1500.0},
                  theory="linear")
    design = pb.design(start, target, {"inputs.u_A.value": (0, 3000), "inputs.u_B.value": (0, 3000)})
    assert design.rms < 1e-6
    assert design.values["inputs.u_A.value"] == pytest.approx(1400.0, rel=1e-3)
    assert design.values["inputs.u_B.value"] == pytest.approx(900.0, rel=1e-3)
    assert design.history[0].rms > 5e-3  # the start was far from it


@pytest.mark.slow
@pytest.mark.parametrize("case", ["3 chambers, 2 voltages", "4 chambers, 2 voltages, past 180 degrees",
                                  "5 chambers, 3 voltages"])
def test_round_trip_from_a_known_layout_with_placements_free(case):
    if case.startswith("3"):
        layout, volts, beta = [(0.012, "u_A", 1.0), (0.05, "u_B", 0.6), (0.087, "u_A", 1.0)], {"u_A": 12000, "u_B": 9000}, 2.4
        guess = [0.02, 0.06, 0.095]
    elif case.startswith("4"):
        layout = [(0.004, "u_A", 1.0), (0.032, "u_B", 1.0), (0.062, "u_A", 1.0), (0.094, "u_B", 1.0)]
        volts, beta, guess = {"u_A": 10000, "u_B": 8000}, 1.0, [0.0015, 0.03, 0.065, 0.098]
    else:
        layout = [(0.002, "u_A", 0.4), (0.026, "u_B", 0.6), (0.05, "u_C", 0.8), (0.074, "u_B", 1.0), (0.098, "u_A", 1.0)]
        volts, beta, guess = {"u_A": 12000, "u_B": 9000, "u_C": 11000}, 2.4, [0.0015, 0.024, 0.052, 0.077, 0.099]
    truth = strip(layout, volts, beta=beta)
    target, psi = target_of(truth, np.linspace(0.005, 0.12, 24))
    if "180" in case:
        assert psi[-1] > np.pi  # the known layout curls past half a turn
    start = strip([(g, i, e) for g, (_, i, e) in zip(guess, layout)], {k: 7000.0 for k in volts}, beta=beta)
    vary = {f"inputs.{k}.value": (0, 20000) for k in volts}
    vary["chambers[*].start"] = (0.0, 0.12)
    design = pb.design(start, target, vary)
    assert design.rms < 1e-3
    assert max(abs(design.values[f"chambers[{i}].start"] - g) for i, g in enumerate(guess)) > 1e-3  # it moved
    chambers = design.scenario.chambers
    assert all(b.start - a.end >= 1e-3 - 1e-12 for a, b in zip(chambers, chambers[1:]))


@pytest.mark.slow
def test_the_number_of_inputs_is_the_fewest_that_reach_the_shape():
    truth = strip([(0.002, "u_A", 0.5), (0.026, "u_A", 0.7), (0.05, "u_B", 0.9), (0.074, "u_B", 1.0),
                   (0.098, "u_C", 1.0)], {"u_A": 13000, "u_B": 8000, "u_C": 11000})
    target, _ = target_of(truth, np.linspace(0.01, 0.12, 12))
    start = strip([(c.start, "u_H", c.eta) for c in truth.chambers], {"u_H": 9000.0})
    design = pb.design(start, target, {"inputs.u_H.value": (0, 20000), "n_inputs": (1, 5)}, tolerance=1e-5)
    assert design.values["n_inputs"] == 3 and design.rms < 1e-5
    assert min(r.rms for r in design.history if r.stage == "2 inputs") > 1e-5  # two were not enough
    groups = [c.input for c in design.scenario.chambers]
    assert groups[0] == groups[1] and groups[2] == groups[3] and len(set(groups)) == 3


@pytest.mark.slow
def test_command_line_design_writes_a_scenario_that_runs_and_holds_the_shape(tmp_path, capsys):
    truth = strip([(0.01, "u_A", 1.0), (0.05, "u_B", 0.6), (0.09, "u_A", 0.9)], {"u_A": 9000.0, "u_B": 6000.0})
    target, _ = target_of(truth, np.linspace(0.01, 0.12, 12))
    csv = tmp_path / "target.csv"
    csv.write_text("s,x,y\n" + "".join(f"{float(s)!r},{float(x)!r},{float(y)!r}\n"
                                       for s, x, y in zip(target.s, target.x, target.y)))
    start = copy.deepcopy(truth.to_dict())
    start["inputs"] = {"u_A": {"kind": "constant", "value": 5000.0}, "u_B": {"kind": "constant", "value": 5000.0}}
    scenario = tmp_path / "start.yaml"
    scenario.write_text(dump_yaml(start))
    out = tmp_path / "out"
    assert main(["design", str(scenario), "--target", str(csv), "--vary", "inputs.u_A.value=0:20000",
                 "--vary", "inputs.u_B.value=0:20000", "--pareto", "3", "--out", str(out), "--quiet"]) == 0
    assert {p.name for p in out.iterdir()} == {"design.yaml", "design.csv", "design.json", "design.png",
                                               "pareto.csv", "pareto.png"}
    report = json.loads((out / "design.json").read_text())
    assert report["rms"] < 1e-6 and len(report["history"]) >= 3
    designed = pb.load_scenario(out / "design.yaml")
    system, eq = equilibrium_of(designed)
    achieved = np.genfromtxt(out / "design.csv", delimiter=",", names=True)
    P, _ = StripShape.of(designed, system).at(eq.xt, achieved["s"])
    assert np.allclose(P, np.column_stack([achieved["x"], achieved["y"]]), atol=1e-12)
    front = np.genfromtxt(out / "pareto.csv", delimiter=",", names=True)
    assert np.all(np.diff(front["peak_voltage"]) > 0) and np.all(np.diff(front["rms"]) < 0)
    assert main(["simulate", str(out / "design.yaml"), "--out", str(tmp_path / "run"), "--quiet", "--no-plots"]) == 0


# -- bad input ---------------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def small():
    return strip([(0.01, "u_A", 1.0)], {"u_A": 1000.0}, theory="linear")


@pytest.mark.parametrize("text, where, reason", [
    (None, "missing.csv", "file not found"),
    ("s,x,z\n0.1,0.1,0.0\n", "target.csv:1", "unknown column 'z'"),
    ("s,x\n0.1,0.1\n", "target.csv:1", "missing column y"),
    ("s,x,y\n0.1,0.1,abc\n", "target.csv:2", "column y: 'abc' is not a number"),
    ("s,x,y\n0.1,0.1\n", "target.csv:2", "2 values for the 3 columns"),
    ("s,x,y\n", "target.csv", "no rows"),
    ("x,y,angle\n0.1,0.0,1\n0.1,0.0,1\n", "target.csv", "a tip pose (columns x, y, angle) is one row"),
    ("s,x,y\n0.2,0.1,0.0\n", "target.csv", "off the strip"),
])
def test_bad_target_files_raise_one_line_naming_the_file(tmp_path, small, text, where, reason):
    path = tmp_path / ("missing.csv" if text is None else "target.csv")
    if text is not None:
        path.write_text(text)
    with pytest.raises(DesignError) as err:
        pb.design(small, path, {"inputs.u_A.value": (0, 2000)})
    assert str(err.value).startswith(str(tmp_path / where)) and reason in str(err.value)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("vary, key, reason", [
    ({"inputs.u_A.value": (2000, 0)}, "inputs.u_A.value", "LO > HI"),
    ({"Kf": (1, 2)}, "Kf", "did you mean 'K_f'"),
    ({"inputs.u_B.value": (0, 1)}, "inputs.u_B.value", "the scenario has no inputs.u_B"),
    ({"chambers[0].input": (0, 1)}, "chambers[0].input", "n_inputs"),
    ({"simulation.t_end": (0, 1)}, "simulation.t_end", "does not change the equilibrium"),
    ({"beam.length": (0.1, 0.2)}, "beam.length", "not a design variable"),
    ({"inputs.u_A.value": ("a", 1)}, "inputs.u_A.value", "two numbers"),
    ({"n_inputs": (0, 1)}, "n_inputs", "whole numbers >= 1"),
    ({}, "vary", "at least one variable"),
])
def test_bad_variables_raise_naming_the_key(small, vary, key, reason):
    with pytest.raises(DesignError) as err:
        pb.design(small, Target.tip_pose(0.1, 0.01), vary)
    assert err.value.path == key and reason in err.value.message


@pytest.mark.parametrize("option, value", [("u_max", -5.0), ("min_gap", 0.0), ("tolerance", float("nan")),
                                           ("starts", 0), ("pareto", 1), ("max_iterations", 2.5)])
def test_bad_options_raise_naming_the_option(small, option, value):
    with pytest.raises(DesignError) as err:
        pb.design(small, Target.tip_pose(0.1, 0.01), {"inputs.u_A.value": (0, 2000)}, **{option: value})
    assert err.value.path == option


def test_a_fixed_mesh_cannot_follow_moved_chambers():
    sc = pb.load_scenario("scenarios/paper-6-chambers-pulse.yaml")
    with pytest.raises(DesignError) as err:
        pb.design(sc, Target.tip_pose(0.12, 0.01), {"chambers[0].start": (0, 0.05)})
    assert err.value.path == "beam.nodes"


def test_the_command_line_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys, small):
    scenario = tmp_path / "s.yaml"
    scenario.write_text(dump_yaml(small.to_dict()))
    target = tmp_path / "t.csv"
    target.write_text("s,x,y\n0.12,0.12,0.01\n")
    out = tmp_path / "out"
    for args, expected in (
        (["--target", str(tmp_path / "none.csv"), "--vary", "inputs.u_A.value=0:2000"], "none.csv: file not found"),
        (["--target", str(target), "--vary", "inputs.u_A.value=2000:0"], "inputs.u_A.value: bounds 2000:0 have LO > HI"),
        (["--target", str(target), "--vary", "K_ff=1:2"], "K_ff: unknown parameter"),
        (["--tip", "0.1,x", "--vary", "inputs.u_A.value=0:2000"], "--tip: expected X,Y"),
        (["--target", str(target), "--vary", "inputs.u_A.value"], "--vary: expected KEY=LO:HI"),
    ):
        assert main(["design", str(scenario), *args, "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "Traceback" not in err and expected in err, err
        assert not out.exists()
