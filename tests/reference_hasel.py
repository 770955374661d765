"""Independent, monolithic implementations written directly from ../shared/spec/model.md.

Nothing here uses phs_blocks: the large-scale model of Definition 1 (13)-(18) with the FEM beam
(19)-(22) in the momentum form ``x = [p; q; l_p; phi; Q]`` with dense matrices, and the
low-scale model (6)-(9) with ``x_H = [p_theta; theta; l_p; phi; Q]``. Derivatives of the
capacitance are taken by complex-step differentiation of formula (10) itself, so the hand-written
derivatives of the package are checked against the formula, not against themselves.

This is also the "straightforward dense baseline" of the simulation benchmark.
"""

from __future__ import annotations

import numpy as np

PAPER_NODES = [0, 0.015, 0.021, 0.035, 0.041, 0.055, 0.061, 0.075, 0.081, 0.095, 0.101, 0.115, 0.12]
PAPER_ETA = [0.1, 0.28, 0.46, 0.64, 0.82, 1.0]
TABLE1 = dict(L_p=0.015, L_v=0.01, L_e=0.01, X_h=0.002, w=0.075, h_f=18e-6, eps_r=2.2, eps0=8.854e-12,
              R=10.0, r=20.0, L_ind=140.0, K_l=400.0, K_f=3.0, alpha=30.5, beta=2.4)
PAPER_BEAM = dict(E=2.66e7, I=5e-14, rho=2000.0, A=1.5e-5, a_M=5e-6, a_K=2.28e-2)


def capacitance(c: dict, theta, l_p):
    """(3), (4), (5), (10) for one chamber (works on complex arguments)."""
    L_v, L_p, L_e, X_h = c["L_v"], c["L_p"], c["L_e"], c["X_h"]

    def area(th, lp):
        delta = (np.pi + th) / 2 - np.arcsin((L_v / lp) * np.sin((np.pi - th) / 2))
        return 0.25 * L_v * lp * np.sin(delta)

    A_T = area(0.0, L_p)
    l_e = (L_e - A_T / X_h) + area(theta, l_p) / X_h
    eps = c["eps0"] * c["eps_r"] * c["w"]
    return eps * l_e / (2 * c["h_f"]) + eps * (L_e - l_e) / (2 * c["h_f"] + X_h)


def coupling_d(c: dict, theta, l_p):
    """d = 2 A_s / l_p."""
    L_v = c["L_v"]
    delta = (np.pi + theta) / 2 - np.arcsin((L_v / l_p) * np.sin((np.pi - theta) / 2))
    return 2 * (0.25 * L_v * l_p * np.sin(delta)) / l_p


def complex_step(f, x, h=1e-30):
    return np.imag(f(x + 1j * h)) / h


def cantilever(nodes, E, I, rho, A):
    """Dense FEM K, M of the free DOFs (v, psi) node by node, node 0 clamped."""
    nodes = np.asarray(nodes, float)
    N = len(nodes)
    K = np.zeros((2 * N, 2 * N))
    M = np.zeros((2 * N, 2 * N))
    EI, rhoA = E * I, rho * A
    for e in range(N - 1):
        h = nodes[e + 1] - nodes[e]
        Ke = EI / h**3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h**2, -6 * h, 2 * h**2],
                                   [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h**2, -6 * h, 4 * h**2]])
        Me = rhoA * h / 420 * np.array([[156, 22 * h, 54, -13 * h], [22 * h, 4 * h**2, 13 * h, -3 * h**2],
                                        [54, 13 * h, 156, -22 * h], [-13 * h, -3 * h**2, -22 * h, 4 * h**2]])
        dofs = np.arange(2 * e, 2 * e + 4)
        K[np.ix_(dofs, dofs)] += Ke
        M[np.ix_(dofs, dofs)] += Me
    return K[2:, 2:], M[2:, 2:]


class MonolithicDefinition1:
    """Definition 1, dense. ``chambers``: dicts with ``start``, ``eta``, ``input`` and Table 1 keys.

    Inputs are ``[*voltage inputs (first-appearance order), "tip_force"]``.
    """

    def __init__(self, nodes, beam: dict, chambers: list[dict]):
        self.nodes = np.asarray(nodes, float)
        self.ch = chambers
        self.K, self.M = cantilever(nodes, beam["E"], beam["I"], beam["rho"], beam["A"])
        self.Minv = np.linalg.inv(self.M)
        self.D = beam["a_M"] * self.M + beam["a_K"] * self.K
        self.nb = self.K.shape[0]
        self.l = len(chambers)
        self.n = 2 * self.nb + 3 * self.l
        self.psi_c = []
        for c in chambers:
            zc = c["start"] + c["L_e"] + c["L_v"] / 2
            k = int(np.argmin(abs(self.nodes - zc)))
            assert abs(self.nodes[k] - zc) < 1e-12
            self.psi_c.append(2 * (k - 1) + 1)  # index in q of the rotation DOF of node k
        self.inputs = []
        for c in chambers:
            if c["input"] not in self.inputs:
                self.inputs.append(c["input"])
        self.inputs.append("tip_force")

    def split(self, x):
        nb, l = self.nb, self.l
        p, q = x[:nb], x[nb:2 * nb]
        z = x[2 * nb:]
        return p, q, z[:l], z[l:2 * l], z[2 * l:]

    def names(self) -> list[str]:
        N = len(self.nodes) - 1
        p = [f"beam.p_{k}[{i}]" for i in range(1, N + 1) for k in ("v", "psi")]
        q = [f"beam.{k}[{i}]" for i in range(1, N + 1) for k in ("v", "psi")]
        lp = [f"chamber{i}.hydraulics.l_p" for i in range(1, self.l + 1)]
        phi = [f"chamber{i}.electrics.phi" for i in range(1, self.l + 1)]
        Q = [f"chamber{i}.electrics.Q" for i in range(1, self.l + 1)]
        return p + q + lp + phi + Q

    def H(self, x):
        p, q, lp, phi, Q = self.split(x)
        H = 0.5 * p @ self.Minv @ p + 0.5 * q @ self.K @ q
        for i, c in enumerate(self.ch):
            th = q[self.psi_c[i]]
            H += 0.5 * c["K_f"] * th**2 + 0.25 * c["K_l"] * (lp[i] - c["L_p"]) ** 2
            H += 0.5 * phi[i] ** 2 / c["L_ind"] + 0.5 * Q[i] ** 2 / capacitance(c, th, lp[i])
        return float(H)

    def grad_H(self, x):
        p, q, lp, phi, Q = self.split(x)
        gp = self.Minv @ p
        gq = self.K @ q
        glp, gphi, gQ = np.zeros(self.l), np.zeros(self.l), np.zeros(self.l)
        for i, c in enumerate(self.ch):
            j = self.psi_c[i]
            th = q[j]
            C = capacitance(c, th, lp[i])
            C_t = complex_step(lambda t: capacitance(c, t, lp[i]), th)
            C_l = complex_step(lambda s: capacitance(c, th, s), lp[i])
            gq[j] += c["K_f"] * th - Q[i] ** 2 / (2 * C**2) * C_t
            glp[i] = 0.5 * c["K_l"] * (lp[i] - c["L_p"]) - Q[i] ** 2 / (2 * C**2) * C_l
            gphi[i] = phi[i] / c["L_ind"]
            gQ[i] = Q[i] / C
        return np.concatenate([gp, gq, glp, gphi, gQ])

    def JR(self, x):
        """Returns (J, R) dense."""
        nb, l = self.nb, self.l
        p, q, lp, phi, Q = self.split(x)
        Sigma = np.zeros((2 * nb, 3 * l))
        for i, c in enumerate(self.ch):
            Sigma[self.psi_c[i], i] = c["eta"] * coupling_d(c, q[self.psi_c[i]], lp[i])
        Jb = np.block([[np.zeros((nb, nb)), -np.eye(nb)], [np.eye(nb), np.zeros((nb, nb))]])
        Rb = np.block([[self.D, np.zeros((nb, nb))], [np.zeros((nb, 2 * nb))]])
        r = np.diag([c["r"] for c in self.ch])
        Rinv = np.diag([1 / c["R"] for c in self.ch])
        Z, I = np.zeros((l, l)), np.eye(l)
        Lam_J = np.block([[Z, Z, Z], [Z, Z, I], [Z, -I, Z]])
        Lam_R = np.block([[Z, Z, Z], [Z, r, Z], [Z, Z, Rinv]])
        J = np.block([[Jb, -Sigma], [Sigma.T, Lam_J]])
        R = np.block([[Rb, np.zeros((2 * nb, 3 * l))], [np.zeros((3 * l, 2 * nb)), Lam_R]])
        return J, R

    def G(self, x):
        nb, l = self.nb, self.l
        p, q, lp, phi, Q = self.split(x)
        G = np.zeros((self.n, len(self.inputs)))
        for i, c in enumerate(self.ch):
            gamma = c["alpha"] * np.cos(c["beta"] * q[self.psi_c[i]])
            G[2 * nb + 2 * l + i, self.inputs.index(c["input"])] = gamma / c["R"]
        G[nb - 2, -1] = 1.0  # force on the tip deflection DOF (the last node's v)
        return G

    def rhs(self, t, x, u):
        J, R = self.JR(x)
        return (J - R) @ self.grad_H(x) + self.G(x) @ u


class MonolithicLowScale:
    """The low-scale model (6)-(9), dense: ``x_H = [p_theta; theta; l_p; phi; Q]``, one input per chamber
    group, ``M_H = diag(inertia)``, ``b = diag(damping)``."""

    def __init__(self, chambers: list[dict], inertia, damping):
        self.ch = chambers
        self.l = len(chambers)
        self.M = np.diag(inertia)
        self.b = np.diag(damping)
        self.inputs = []
        for c in chambers:
            if c["input"] not in self.inputs:
                self.inputs.append(c["input"])

    def names(self) -> list[str]:
        r = range(1, self.l + 1)
        return ([f"sheet.p_theta[{i}]" for i in r] + [f"sheet.theta[{i}]" for i in r]
                + [f"chamber{i}.hydraulics.l_p" for i in r] + [f"chamber{i}.electrics.phi" for i in r]
                + [f"chamber{i}.electrics.Q" for i in r])

    def split(self, x):
        l = self.l
        return x[:l], x[l:2 * l], x[2 * l:3 * l], x[3 * l:4 * l], x[4 * l:]

    def H(self, x):
        pt, th, lp, phi, Q = self.split(x)
        H = 0.5 * pt @ np.linalg.solve(self.M, pt)
        for i, c in enumerate(self.ch):
            H += 0.5 * c["K_f"] * th[i] ** 2 + 0.25 * c["K_l"] * (lp[i] - c["L_p"]) ** 2
            H += 0.5 * phi[i] ** 2 / c["L_ind"] + 0.5 * Q[i] ** 2 / capacitance(c, th[i], lp[i])
        return float(H)

    def grad_H(self, x):
        pt, th, lp, phi, Q = self.split(x)
        out = [np.linalg.solve(self.M, pt), np.zeros(self.l), np.zeros(self.l), np.zeros(self.l), np.zeros(self.l)]
        for i, c in enumerate(self.ch):
            C = capacitance(c, th[i], lp[i])
            C_t = complex_step(lambda t: capacitance(c, t, lp[i]), th[i])
            C_l = complex_step(lambda s: capacitance(c, th[i], s), lp[i])
            out[1][i] = c["K_f"] * th[i] - Q[i] ** 2 / (2 * C**2) * C_t
            out[2][i] = 0.5 * c["K_l"] * (lp[i] - c["L_p"]) - Q[i] ** 2 / (2 * C**2) * C_l
            out[3][i] = phi[i] / c["L_ind"]
            out[4][i] = Q[i] / C
        return np.concatenate(out)

    def J_minus_R(self, x):
        l = self.l
        pt, th, lp, phi, Q = self.split(x)
        d = np.diag([coupling_d(c, th[i], lp[i]) for i, c in enumerate(self.ch)])
        r = np.diag([c["r"] for c in self.ch])
        Rinv = np.diag([1 / c["R"] for c in self.ch])
        Z, I = np.zeros((l, l)), np.eye(l)
        return np.block([[-self.b, -I, -d, Z, Z], [I, Z, Z, Z, Z], [d, Z, Z, Z, Z],
                         [Z, Z, Z, -r, I], [Z, Z, Z, -I, -Rinv]])

    def G(self, x):
        pt, th, lp, phi, Q = self.split(x)
        G = np.zeros((5 * self.l, len(self.inputs)))
        for i, c in enumerate(self.ch):
            G[4 * self.l + i, self.inputs.index(c["input"])] = c["alpha"] * np.cos(c["beta"] * th[i]) / c["R"]
        return G
