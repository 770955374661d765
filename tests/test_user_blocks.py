"""User-defined blocks (as in docs/python.md) connected through the interconnector."""

from dataclasses import dataclass

import numpy as np
import pytest
import scipy.linalg as sla

import phs_blocks as pb
from reference_hasel import PAPER_BEAM, PAPER_NODES, cantilever


@dataclass(frozen=True)
class TorsionalSpringDamper(pb.Block):
    """A torsional spring (k, N m/rad) and damper (c, N m s/rad) from a beam node to the frame."""

    k: float
    c: float

    def states(self):
        return ()

    def references(self):
        return (pb.Reference("psi", "rad", "rotation of the node"),)

    def ports(self):
        return (pb.Port("node", ("torque", "N m"), ("angular velocity", "rad/s"), "flow",
                        required=True, resistance=self.c),)

    def stiffness(self):
        return [[self.k]]


@dataclass(frozen=True)
class TipAbsorber(pb.Block):
    """A mass m (kg) hung from the tip on a spring k (N/m), the mass damped by c (N s/m)."""

    m: float
    k: float
    c: float

    def states(self):
        return (pb.State("p", "kg m/s", kinetic=True, description="momentum of the mass"),
                pb.State("delta", "m", description="spring elongation (tip minus mass)"))

    def ports(self):
        return (pb.Port("attach", ("force", "N"), ("velocity", "m/s"), "flow", required=True),)

    def mass_matrix(self):
        return [[self.m]]

    def stiffness(self):
        return np.diag([0.0, self.k])

    def structure(self):
        return np.array([[0.0, 1.0], [-1.0, 0.0]]), np.diag([self.c, 0.0])

    def port_vector(self, port):
        return np.array([0.0, 1.0])  # the tip velocity stretches the spring


def beam():
    return pb.EulerBernoulliBeam(nodes=tuple(PAPER_NODES), **PAPER_BEAM)


def test_torsional_spring_damper_adds_stiffness_and_damping_at_its_node():
    model = pb.Interconnection()
    model.add("beam", beam())
    model.add("spring", TorsionalSpringDamper(k=0.5, c=1e-4))
    model.connect("spring.node", "beam.torque[5]")
    model.connect("spring.psi", "beam.psi[5]")
    model.expose("beam.force[12]", "tip_force")
    s = model.assemble()
    bare = pb.Interconnection()
    bare.add("beam", beam())
    bare.expose("beam.force[12]", "tip_force")
    s0 = bare.assemble()
    x = np.random.default_rng(0).normal(size=s.n_states) * 1e-3
    psi, p_psi = s.index("beam.psi[5]"), s.index("beam.p_psi[5]")
    assert s.H(x) == pytest.approx(s0.H(x) + 0.5 * 0.5 * x[psi] ** 2, rel=1e-12)
    dR = (s.R(x) - s0.R(x)).toarray()
    expected = np.zeros_like(dR)
    expected[p_psi, p_psi] = 1e-4
    assert np.allclose(dR, expected, rtol=1e-12, atol=1e-18)
    # static tip deflection under a tip force, against the stiffened FEM solved directly
    K, _ = cantilever(PAPER_NODES, PAPER_BEAM["E"], PAPER_BEAM["I"], PAPER_BEAM["rho"], PAPER_BEAM["A"])
    K[2 * 4 + 1, 2 * 4 + 1] += 0.5
    f = np.zeros(24)
    f[-2] = 1e-4
    q = np.linalg.solve(K, f)
    xs = np.concatenate([np.zeros(24), q])
    assert np.allclose(s.rhs(0.0, xs, np.array([1e-4]))[:24], 0.0, atol=1e-15)


def test_tip_absorber_frequencies_equal_beam_plus_spring_mass():
    model = pb.Interconnection()
    model.add("beam", pb.EulerBernoulliBeam(nodes=tuple(PAPER_NODES), E=PAPER_BEAM["E"], I=PAPER_BEAM["I"],
                                            rho=PAPER_BEAM["rho"], A=PAPER_BEAM["A"]))
    model.add("absorber", TipAbsorber(m=2e-4, k=0.3, c=0.0))
    model.connect("absorber.attach", "beam.force[12]")
    s = model.assemble()
    ev = s.evaluate(s.x0, np.zeros(0), jacobian=True)
    A = ev.df if isinstance(ev.df, np.ndarray) else ev.df.toarray()
    w = sla.eigvals(A, s.E.toarray())
    omega = np.sort(np.abs(w.imag[w.imag > 0]))[:4]
    K, M = cantilever(PAPER_NODES, PAPER_BEAM["E"], PAPER_BEAM["I"], PAPER_BEAM["rho"], PAPER_BEAM["A"])
    n = K.shape[0]
    e = np.zeros(n)
    e[-2] = 1.0
    Ka = np.block([[K + 0.3 * np.outer(e, e), -0.3 * e[:, None]], [-0.3 * e[None, :], np.array([[0.3]])]])
    Ma = np.block([[M, np.zeros((n, 1))], [np.zeros((1, n)), np.array([[2e-4]])]])
    exact = np.sqrt(sla.eigh(Ka, Ma, eigvals_only=True)[:4])
    assert np.allclose(omega, exact, rtol=1e-8)
    J = s.J(s.x0).toarray()
    assert np.abs(J + J.T).max() == 0


def test_tip_mass_and_spring_damper_keep_the_tip_force_and_match_the_fem():
    """Built-in attachments share the tip's states: the tip force port stays an input, and the
    assembled system is the hand-derived cantilever with M + m e e^T, K + k e e^T, D + c e e^T."""
    m, J_tip, k, c, kt, ct = 3e-4, 2e-9, 0.4, 2e-3, 5e-3, 1e-6
    model = pb.Interconnection()
    model.add("beam", beam())
    model.add("tip", pb.PointMass(m=m))
    model.add("tip_inertia", pb.RotaryInertia(J=J_tip))
    model.add("spring", pb.SpringDamper(k=k, c=c))
    model.add("hinge", pb.TorsionalSpringDamper(k=kt, c=ct))
    model.connect("tip.p", "beam.p_v[12]")
    model.connect("tip_inertia.p", "beam.p_psi[12]")
    model.connect("spring.q", "beam.v[12]")
    model.connect("spring.p", "beam.p_v[12]")
    model.connect("hinge.q", "beam.psi[5]")
    model.connect("hinge.p", "beam.p_psi[5]")
    model.expose("beam.force[12]", "tip_force")
    s = model.assemble()
    assert s.input_names == ["tip_force"] and s.n_states == 48

    K, M = cantilever(PAPER_NODES, PAPER_BEAM["E"], PAPER_BEAM["I"], PAPER_BEAM["rho"], PAPER_BEAM["A"])
    n = K.shape[0]
    tip, tip_psi, node5 = n - 2, n - 1, 2 * 4 + 1
    D = PAPER_BEAM["a_M"] * M + PAPER_BEAM["a_K"] * K
    M[tip, tip] += m
    M[tip_psi, tip_psi] += J_tip
    K[tip, tip] += k
    K[node5, node5] += kt
    D[tip, tip] += c
    D[node5, node5] += ct
    E = np.block([[M, np.zeros((n, n))], [np.zeros((n, n)), np.eye(n)]])
    A = np.block([[-D, -K], [np.eye(n), np.zeros((n, n))]])  # E [v; q]' = A [v; q] + [e_tip; 0] F
    assert np.allclose(s.E.toarray(), E, rtol=1e-14, atol=0)
    ev = s.evaluate(s.x0, np.zeros(1), jacobian=True)
    df = ev.df if isinstance(ev.df, np.ndarray) else ev.df.toarray()
    assert np.allclose(df, A, rtol=1e-12, atol=1e-12 * np.abs(A).max())
    G = s.G(s.x0)[:, 0]
    assert G[tip] == 1.0 and np.count_nonzero(G) == 1
    x = np.random.default_rng(1).normal(size=2 * n) * 1e-3
    p, q = x[:n], x[n:]
    assert s.H(x) == pytest.approx(0.5 * p @ np.linalg.solve(M, p) + 0.5 * q @ K @ q, rel=1e-12)
