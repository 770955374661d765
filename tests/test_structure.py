"""Port-Hamiltonian structure of assembled systems at random states, and analytic derivatives."""

import numpy as np
import pytest
import scipy.sparse as sp

import phs_blocks as pb
from conftest import random_state
from phs_blocks.simulate import state_scales


def dense(a):
    return a.toarray() if sp.issparse(a) else np.asarray(a)


def systems(paper_system, irregular_system, low_scale_system):
    return {"paper": paper_system, "irregular": irregular_system, "low-scale": low_scale_system}


@pytest.fixture(scope="module")
def low_scale_system():
    chambers = [pb.Chamber(start=0.02 * i, eta=1.0, input="u_H") for i in range(4)]
    return pb.low_scale_actuator(chambers, M_H=[2e-7, 3e-7, 2.5e-7, 1e-7], b=[1e-4, 2e-4, 1e-4, 3e-4]).assemble()


@pytest.fixture(params=["paper", "irregular", "low-scale"])
def system(request, paper_system, irregular_system, low_scale_system):
    return systems(paper_system, irregular_system, low_scale_system)[request.param]


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_J_skew_R_symmetric_psd(system, seed):
    x = random_state(system, seed)
    J, R = dense(system.J(x)), dense(system.R(x))
    assert np.abs(J).max() > 0
    assert np.abs(J + J.T).max() == 0.0
    assert np.abs(R - R.T).max() <= 1e-15 * np.abs(R).max()
    assert np.linalg.eigvalsh(R).min() >= -1e-12 * np.abs(R).max()


@pytest.mark.parametrize("seed", [0, 1])
def test_grad_H_matches_finite_differences(system, seed):
    x = random_state(system, seed)
    g = system.grad_H(x)
    H0 = system.H(x)
    scales = np.abs(system.from_descriptor(state_scales(system, {n: 1000.0 for n in system.input_names})))
    for i in range(system.n_states):
        h = 1e-5 * scales[i]
        e = np.zeros(system.n_states)
        e[i] = h
        fd = (system.H(x + e) - system.H(x - e)) / (2 * h)
        # central differences: truncation ~h^2, cancellation ~eps |H| / h
        bound = 1e-6 * abs(g[i]) + 50 * np.finfo(float).eps * abs(H0) / h
        assert abs(fd - g[i]) <= bound, (system.state_names[i], g[i], fd)


@pytest.mark.parametrize("seed", [0, 1])
def test_jacobian_matches_finite_differences(system, seed):
    x = random_state(system, seed)
    u = np.linspace(700.0, 1300.0, len(system.input_names))
    A = dense(system.jacobian(x, u))
    scales = np.abs(system.from_descriptor(state_scales(system, {n: 1000.0 for n in system.input_names})))
    f0 = system.rhs(0.0, x, u)
    for i in range(system.n_states):
        h = 1e-6 * scales[i]
        e = np.zeros(system.n_states)
        e[i] = h
        fd = (system.rhs(0.0, x + e, u) - system.rhs(0.0, x - e, u)) / (2 * h)
        bound = 1e-5 * np.abs(A[:, i]) + 1e-6 * np.abs(A[:, i]).max() + 1e3 * np.finfo(float).eps * np.abs(f0) / h
        assert np.all(np.abs(fd - A[:, i]) <= bound), system.state_names[i]


def test_descriptor_and_momentum_forms_agree(paper_system):
    s = paper_system
    x = random_state(s, 3)
    u = np.array([900.0, 1e-3])
    xt = s.to_descriptor(x)
    assert np.allclose(s.from_descriptor(xt), x, rtol=1e-10, atol=1e-10 * np.abs(x[:24]).max())
    ev = s.evaluate(xt, u)
    assert np.array_equal(ev.f, s.rhs(0, x, u))
    assert ev.H == pytest.approx(s.H(x), rel=1e-14)
    # batched evaluation equals one-by-one evaluation
    X = np.vstack([xt, s.to_descriptor(random_state(s, 4))])
    batch = s.evaluate(X, u)
    assert np.allclose(batch.f[1], s.evaluate(X[1], u).f, rtol=1e-14, atol=0)
    # power balance at a state: dH/dt = -e^T R e + y^T u
    dH = ev.e @ ev.f
    assert dH == pytest.approx(-ev.p_dissipated + ev.p_supplied, rel=1e-9)


def test_jacobian_is_sparse_for_large_layouts():
    chambers = [pb.Chamber(start=0.02 * i, eta=1.0) for i in range(30)]
    nodes = pb.mesh_nodes(0.6, chambers, 0.01)
    beam = pb.EulerBernoulliBeam(nodes=nodes, E=2.66e7, I=5e-14, rho=2000, A=1.5e-5, a_M=5e-6, a_K=2.28e-2)
    s = pb.curling_actuator(beam, chambers).assemble()
    assert not s.dense
    ev = s.evaluate(s.to_descriptor(random_state(s, 0)), np.array([1000.0, 0.0]), jacobian=True)
    assert sp.issparse(ev.df)
    assert ev.df.nnz < 20 * s.n_states  # banded: a few dozen entries per row, not n


def test_observe_equals_evaluate(paper_system, irregular_system):
    for s in (paper_system, irregular_system):
        xt = s.to_descriptor(random_state(s, 7))
        ev = s.evaluate(xt, np.linspace(100.0, 900.0, len(s.input_names)))
        e, H, y = s.observe(xt)
        assert np.array_equal(e, ev.e) and H == ev.H and np.allclose(y, ev.y, rtol=1e-15, atol=0)
