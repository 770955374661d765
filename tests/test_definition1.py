"""The assembled systems equal the paper's equations written out directly (reference_hasel.py)."""

import numpy as np
import pytest
import scipy.sparse as sp

import phs_blocks as pb
from conftest import IRREGULAR_NODES, chambers_from, irregular_chamber_dicts, paper_chamber_dicts, random_state
from reference_hasel import PAPER_BEAM, PAPER_NODES, MonolithicDefinition1, MonolithicLowScale


def dense(a):
    return a.toarray() if sp.issparse(a) else np.asarray(a)


def compare(system, reference, seeds=(0, 1, 2)):
    perm = [system.index(name) for name in reference.names()]
    inputs = [system.input_names.index(name) for name in reference.inputs]
    assert system.n_states == len(perm) == len(set(perm))
    for seed in seeds:
        x = random_state(system, seed)
        xr = x[perm]
        J, R = dense(system.J(x))[np.ix_(perm, perm)], dense(system.R(x))[np.ix_(perm, perm)]
        Jr, Rr = reference.JR(xr) if hasattr(reference, "JR") else (None, None)
        JRr = reference.J_minus_R(xr) if Jr is None else Jr - Rr
        assert np.allclose(J - R, JRr, rtol=1e-12, atol=1e-12 * np.abs(JRr).max())
        G = system.G(x)[np.ix_(perm, inputs)]
        assert np.allclose(G, reference.G(xr), rtol=1e-13, atol=0)
        assert system.H(x) == pytest.approx(reference.H(xr), rel=1e-12)
        g, gr = system.grad_H(x)[perm], reference.grad_H(xr)
        assert np.allclose(g, gr, rtol=1e-9, atol=1e-12 * np.abs(gr).max())


def test_paper_actuator_has_66_states_and_equals_definition_1(paper_system):
    assert paper_system.n_states == 66
    assert paper_system.input_names == ["u_H", "tip_force"]
    reference = MonolithicDefinition1(PAPER_NODES, PAPER_BEAM, paper_chamber_dicts())
    compare(paper_system, reference)


def test_irregular_three_chambers_two_voltages_equal_definition_1(irregular_system):
    assert irregular_system.input_names == ["u_A", "u_B", "tip_force"]
    reference = MonolithicDefinition1(IRREGULAR_NODES, PAPER_BEAM, irregular_chamber_dicts())
    compare(irregular_system, reference)


def test_rhs_equals_reference_rhs(irregular_system):
    reference = MonolithicDefinition1(IRREGULAR_NODES, PAPER_BEAM, irregular_chamber_dicts())
    perm = [irregular_system.index(name) for name in reference.names()]
    x = random_state(irregular_system, 5)
    u = np.array([800.0, -1200.0, 2e-3])
    f = irregular_system.rhs(0.0, x, u)[perm]
    fr = reference.rhs(0.0, x[perm], u)
    assert np.allclose(f, fr, rtol=1e-9, atol=1e-12 * np.abs(fr).max())


def test_low_scale_model_equals_equation_6():
    # (6) has no correction factor: eta = 1
    dicts = [dict(c, eta=1.0, input="u_H" if i % 2 == 0 else "u_2") for i, c in enumerate(paper_chamber_dicts()[:3])]
    inertia, damping = [2e-7, 3e-7, 1e-7], [1e-4, 3e-4, 2e-4]
    system = pb.low_scale_actuator(chambers_from(dicts), M_H=inertia, b=damping).assemble()
    reference = MonolithicLowScale(dicts, inertia, damping)
    compare(system, reference)


def test_mesh_with_nodes_at_chamber_interfaces_works():
    """The paper shifted interface nodes by 1 mm to dodge a 'singularity'; there is none."""
    nodes = sorted({0.0, 0.12} | {0.02 * k for k in range(7)} | {0.015 + 0.02 * k for k in range(6)})
    assert 0.02 in nodes and 0.1 in nodes
    beam = pb.EulerBernoulliBeam(nodes=tuple(nodes), **PAPER_BEAM)
    system = pb.curling_actuator(beam, chambers_from(paper_chamber_dicts())).assemble()
    reference = MonolithicDefinition1(nodes, PAPER_BEAM, paper_chamber_dicts())
    compare(system, reference, seeds=(0,))
    x = random_state(system, 0)
    A = dense(system.jacobian(x, np.array([1000.0, 0.0])))
    assert np.all(np.isfinite(A))
    assert np.linalg.cond(system.E.toarray()) < 1e12


def test_block_helpers_equal_the_formulas():
    from reference_hasel import TABLE1, capacitance, coupling_d

    c = pb.Chamber(eta=0.46)
    for theta, l_p in ((0.0, 0.015), (0.07, 0.0152), (-0.05, 0.0149)):
        assert c.electrics().capacitance(theta, l_p) == pytest.approx(capacitance(TABLE1, theta, l_p), rel=1e-13)
        assert c.hydraulics().eta_d(theta, l_p) == pytest.approx(0.46 * coupling_d(TABLE1, theta, l_p), rel=1e-13)
    assert c.electrics().capacitance(0.0, 0.015) == pytest.approx(4.05808e-10, rel=1e-5)  # model.md check value
