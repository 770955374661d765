"""The FEM Euler-Bernoulli block against beam theory."""

import numpy as np
import pytest
import scipy.linalg as sla

import phs_blocks as pb
from reference_hasel import PAPER_BEAM, PAPER_NODES

BETA_L = np.array([1.8751040687, 4.6940911330, 7.8547574382, 10.9955407349])


def frequencies(nodes, n=4):
    beam = pb.EulerBernoulliBeam(nodes=tuple(nodes), **PAPER_BEAM)
    K, M = beam.matrices()
    return np.sqrt(sla.eigh(K.toarray(), M.toarray(), eigvals_only=True)[:n])


def exact_frequencies(L):
    EI, rhoA = PAPER_BEAM["E"] * PAPER_BEAM["I"], PAPER_BEAM["rho"] * PAPER_BEAM["A"]
    return BETA_L**2 * np.sqrt(EI / (rhoA * L**4))


def test_paper_mesh_frequencies_close_to_beam_theory_and_above():
    w, exact = frequencies(PAPER_NODES), exact_frequencies(0.12)
    assert np.all(w >= exact * (1 - 1e-12))  # consistent mass converges from above
    assert np.allclose(w, exact, rtol=2e-3)


@pytest.mark.parametrize("n_el", [8, 16, 32])
def test_uniform_mesh_frequencies(n_el):
    w, exact = frequencies(np.linspace(0, 0.12, n_el + 1)), exact_frequencies(0.12)
    assert np.all(w >= exact * (1 - 1e-12))
    assert np.allclose(w, exact, rtol=5e-3 * (8 / n_el) ** 4)


def test_convergence_is_fourth_order():
    errors = [frequencies(np.linspace(0, 0.12, n + 1))[3] / exact_frequencies(0.12)[3] - 1 for n in (8, 16, 32)]
    rates = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(errors) and np.all(np.array(errors) > 0)
    assert np.allclose(rates, 4.0, atol=0.15)


def static_tip(nodes, node_load):
    beam = pb.EulerBernoulliBeam(nodes=tuple(nodes), **PAPER_BEAM)
    K, _ = beam.matrices()
    f = np.zeros(beam.n_dofs)
    for dof, value in node_load:
        f[dof] = value
    return np.linalg.solve(K.toarray(), f)[-2]


def test_static_tip_force_is_exact():
    EI = PAPER_BEAM["E"] * PAPER_BEAM["I"]
    P, L = 1e-4, 0.12
    for nodes in (PAPER_NODES, [0, 0.05, 0.12], np.linspace(0, 0.12, 7)):
        n = len(nodes) - 1
        assert static_tip(nodes, [(2 * (n - 1), P)]) == pytest.approx(P * L**3 / (3 * EI), rel=1e-10)


def test_static_moment_at_interior_node_is_exact():
    EI = PAPER_BEAM["E"] * PAPER_BEAM["I"]
    Mo, L = 2e-5, 0.12
    k = PAPER_NODES.index(0.055)
    a = PAPER_NODES[k]
    tip = static_tip(PAPER_NODES, [(2 * (k - 1) + 1, Mo)])
    assert tip == pytest.approx(Mo * a * (L - a / 2) / EI, rel=1e-10)


def test_hermite_reconstruction_interpolates_nodes_and_a_cubic():
    nodes = np.array([0, 0.03, 0.07, 0.12])
    beam = pb.EulerBernoulliBeam(nodes=tuple(nodes), **PAPER_BEAM)
    v = lambda z: 2 * z**3 - z**2  # noqa: E731  (a cubic with v(0) = v'(0) = 0 is reproduced)
    dv = lambda z: 6 * z**2 - 2 * z  # noqa: E731
    q = np.ravel([[v(z), dv(z)] for z in nodes[1:]])
    zeta = np.linspace(0, 0.12, 37)
    from phs_blocks.blocks.beam import hermite_deflection

    assert np.allclose(hermite_deflection(nodes, q, zeta), v(zeta), atol=1e-15)
    assert beam.node_at(0.07) == 2 and beam.node_at(0.05) is None


@pytest.mark.parametrize("nodes", [[0.01, 0.12], [0, 0.05, 0.05, 0.12], [0]])
def test_invalid_meshes_are_refused(nodes):
    with pytest.raises(ValueError, match="nodes"):
        pb.EulerBernoulliBeam(nodes=tuple(nodes), **PAPER_BEAM)
