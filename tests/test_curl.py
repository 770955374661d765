"""Scenarios with the geometrically exact beam: theory and coupling keys, tip loads, bare strips,
tip positions, equilibria and the shipped curl scenario."""

import subprocess
import sys

import numpy as np
import pytest

import phs_blocks as pb
from phs_blocks.scenario import shipped_scenario
from phs_blocks.scenario.yaml_io import load_yaml

L, E, I = 0.12, 2.66e7, 5e-14
EI = E * I


def bare_strip(inputs: dict, elements: float = 0.0025, **beam) -> pb.Scenario:
    """A bare strip (no chambers) of the paper's dimensions under tip loads."""
    return pb.Scenario.from_dict({
        "name": "bare-strip",
        "beam": dict(length=L, area=1.5e-5, inertia=I, density=2000, youngs_modulus=E,
                     rayleigh={"a_M": 5.0, "a_K": 2.28e-2}, max_element_length=elements,
                     theory="geometrically_exact", **beam),
        "chambers": [],
        "inputs": inputs,
        "simulation": {"t_end": 20.0, "output_interval": 1.0},
    })


def curl(**changes) -> pb.Scenario:
    data = load_yaml(shipped_scenario("paper-6-chambers-curl"))
    for key, value in changes.items():
        data[key] = dict(data[key], **value)
    return pb.Scenario.from_dict(data)


def test_a_bare_strip_under_a_tip_moment_is_a_circular_arc():
    """chambers: [] and a tip_moment input; M L/EI = pi puts the tip at (0, 2L/pi)."""
    sc = bare_strip({"tip_moment": {"kind": "constant", "value": np.pi * EI / L}})
    system = sc.build()
    assert system.input_names == ["tip_force", "tip_moment"]
    eq = sc.equilibrium()
    assert eq["tip_x"][0] == pytest.approx(0.0, abs=1e-3 * L)
    assert eq["tip_y"][0] == pytest.approx(2 * L / np.pi, abs=1e-3 * L)
    assert eq["tip_rotation"][0] == pytest.approx(np.pi, rel=1e-9)
    assert np.isnan(eq["E_supplied"][0]) and eq.time[0] == sc.simulation.t_end


@pytest.mark.long
def test_dead_tip_load_of_a_bare_strip_by_equilibrium_and_by_a_damped_run():
    """P L^2/EI = 2: the classical elastica tip (0.83936, 0.49346) L, both ways."""
    sc = bare_strip({"tip_force": {"kind": "constant", "value": 2 * EI / L ** 2}}, elements=0.005)
    eq = sc.equilibrium()
    run = sc.simulate()
    for x, y in ((eq["tip_x"][0], eq["tip_y"][0]), (run["tip_x"][-1], run["tip_y"][-1])):
        assert x / L == pytest.approx(0.83936, abs=1e-3) and y / L == pytest.approx(0.49346, abs=1e-3)


@pytest.mark.long
def test_tip_x_and_tip_y_of_both_theories():
    linear = pb.load_scenario(shipped_scenario()).replace(
        simulation=pb.scenario.SimulationSpec(1.0, 0.1, 1e-6))
    r = linear.simulate()
    assert np.all(r["tip_x"] == L) and np.array_equal(r["tip_y"], r["tip_deflection"])
    exact = curl(simulation={"t_end": 0.7, "output_interval": 0.05}).simulate()
    assert exact["tip_x"].min() < 0.5 * L  # the strip curled: its end moved towards the clamp
    assert np.array_equal(exact["tip_y"], exact["tip_deflection"])
    assert exact.units["tip_x"] == "m"


@pytest.mark.long
def test_relative_coupling_shares_the_turn_between_the_chambers():
    """Six contiguous chambers coupled across their footprints from the clamp to the tip: their
    angles add up to the tip's rotation (each sees its part of the turn)."""
    r = curl(simulation={"t_end": 0.7, "output_interval": 0.05}).simulate()
    total = sum(r[f"theta_{i}"] for i in range(1, 7))
    assert np.allclose(total, r["tip_rotation"], rtol=1e-12, atol=1e-15)
    assert r["tip_rotation"].max() > 2.0  # a real curl, not a small deflection
    assert np.max(np.abs(r.energy_residual)) <= 1e-6 * np.max(np.abs(r["E_supplied"]))


@pytest.mark.long
def test_the_curl_scenario_curls_past_half_a_turn_and_its_equilibrium_converges_with_the_mesh():
    sc = curl()
    assert sc.beam.theory == "geometrically_exact" and all(c.coupling == "relative" for c in sc.chambers)
    u = sc.signals["u_H"].amplitude
    tips = []
    for h in (0.005, 0.0025, 0.00125):
        eq = curl(beam={"max_element_length": h}).equilibrium({"u_H": u})
        assert eq["tip_rotation"][0] > np.pi  # past 180 degrees
        tips.append(np.array([eq["tip_x"][0], eq["tip_y"][0]]))
    first, second = np.linalg.norm(tips[1] - tips[0]), np.linalg.norm(tips[2] - tips[1])
    assert second < first / 3  # second order in the element length
    assert second < 1e-4 * L


def test_keys_and_errors(tmp_path):
    with pytest.raises(pb.ScenarioError, match="theory: must be one of linear, geometrically_exact"):
        pb.Scenario.from_dict({
            "beam": dict(length=L, area=1.5e-5, inertia=I, density=2000, youngs_modulus=E, max_element_length=0.01,
                         theory="nonlinear"),
            "chambers": [], "inputs": {}, "simulation": {"t_end": 1.0, "output_interval": 0.1}})
    data = load_yaml(shipped_scenario("low-scale-4-chambers"))
    data["chamber_defaults"] = dict(data.get("chamber_defaults", {}), coupling="relative")
    with pytest.raises(pb.ScenarioError, match="coupling must be absolute"):
        pb.Scenario.from_dict(data)
    data = load_yaml(shipped_scenario())
    data["chambers"][2]["coupling"] = "across"
    with pytest.raises(pb.ScenarioError, match=r"chambers\[2\]\.coupling: must be one of absolute, relative"):
        pb.Scenario.from_dict(data)
    data = load_yaml(shipped_scenario())
    data["chambers"][2]["coupling"] = "relative"  # the paper mesh has no nodes at the chamber's ends
    with pytest.raises(pb.ScenarioError, match=r"chambers\[2\].*no mesh node at the chamber's start"):
        pb.Scenario.from_dict(data)
    # a round trip keeps the new keys
    sc = curl()
    assert pb.Scenario.from_dict(sc.to_dict()) == sc


def run_cli(*args, cwd):
    return subprocess.run([sys.executable, "-m", "phs_blocks.cli", *args], capture_output=True, text=True, cwd=cwd)


@pytest.mark.long
def test_equilibrium_command(tmp_path):
    done = run_cli("equilibrium", "paper-6-chambers-pulse", "--set", "u_H=1000,tip_force=0", "--out", "eq",
                   cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert "tip_x = 0.12 m" in done.stdout and "tip_rotation" in done.stdout
    assert {p.name for p in (tmp_path / "eq").iterdir()} == {"equilibrium.csv", "equilibrium.units.json",
                                                             "shape.png"}
    rows = (tmp_path / "eq" / "equilibrium.csv").read_text().splitlines()
    assert len(rows) == 2 and rows[0].startswith("time,tip_deflection")
    bad = run_cli("equilibrium", "--set", "u_H=1e3,nope=1", cwd=tmp_path)
    assert bad.returncode == 2 and "nope: no such input" in bad.stderr and "Traceback" not in bad.stderr


@pytest.mark.long
def test_simulate_animate_writes_the_shape(tmp_path):
    sc = curl(simulation={"t_end": 0.2, "output_interval": 0.02})
    path = tmp_path / "short.yaml"
    from phs_blocks.scenario import dump_yaml

    path.write_text(dump_yaml(sc.to_dict()))
    done = run_cli("simulate", str(path), "--out", "run", "--animate", cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    gif = (tmp_path / "run" / "shape.gif").read_bytes()
    assert gif[:6] in (b"GIF87a", b"GIF89a") and (tmp_path / "run" / "profile.png").exists()
