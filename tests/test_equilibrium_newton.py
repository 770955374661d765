"""Equilibria's Newton on the dense system gathered from the engine's Jacobian values: the same
equilibria as the sparse Newton, and the known answers of a cantilever."""

import numpy as np
import pytest

import phs_blocks as pb
from conftest import PAPER_SCENARIO
from phs_blocks.simulate import equilibrium as eq_module
from phs_blocks.simulate.equilibrium import solve_equilibrium

PAPER = dict(E=2.66e7, I=5e-14, rho=2000.0, A=1.5e-5, a_M=5e-6, a_K=2.28e-2)


@pytest.fixture(scope="module")
def strip():
    beam = pb.GeometricallyExactBeam(nodes=tuple(np.linspace(0.0, 0.12, 13)), **PAPER)
    model = pb.Interconnection("strip")
    model.add("beam", beam)
    model.expose(f"beam.{beam.tip_port}", "tip_force")
    return model.assemble()


def sparse(system, u, monkeypatch):
    with monkeypatch.context() as m:
        m.setattr(eq_module, "DENSE_UNKNOWNS", -1)
        system.plan.cache.pop("equilibrium", None)
        try:
            return solve_equilibrium(system, u)
        finally:
            system.plan.cache.pop("equilibrium", None)


def test_a_small_tip_load_bends_the_strip_as_a_cantilever(strip):
    force = -1e-6  # N: the linear regime
    eq = solve_equilibrium(strip, np.array([force]))
    v = eq.xt[strip.index("beam.v[12]")]
    psi = eq.xt[strip.index("beam.psi[12]")]
    EI, L = PAPER["E"] * PAPER["I"], 0.12
    assert v == pytest.approx(force * L**3 / (3 * EI), rel=1e-4)
    assert psi == pytest.approx(force * L**2 / (2 * EI), rel=1e-4)


@pytest.mark.parametrize("case", ["large rotation of the strip", "paper actuator with its top films"])
def test_dense_and_sparse_newton_reach_the_same_equilibrium(strip, case, monkeypatch):
    if case.startswith("large"):
        system, u = strip, np.array([-1e-3])
    else:
        system = pb.load_scenario(PAPER_SCENARIO).build()
        u = np.array([1000.0, 0.0])
    dense, reference = solve_equilibrium(system, u), sparse(system, u, monkeypatch)
    assert np.max(np.abs(dense.xt - reference.xt)) <= 1e-11 * np.max(np.abs(reference.xt))
    assert dense.stats["newton_iterations"] == reference.stats["newton_iterations"]
    if case.startswith("large"):
        assert abs(dense.xt[system.index("beam.psi[12]")]) > 0.3  # rad: far from the linear regime
