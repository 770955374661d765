# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""Compiled kernels of the shipped nonlinear blocks (built at install, no run-time JIT).

The same formulas as the blocks' Python hooks (``energy_terms``, ``port_terms``), one block at a
time in C, exported as PyCapsules for the compiled engine (``phs_blocks/simulate/_radau.pyx``).
Two signatures, for ``nb`` blocks of one class with ``n_par`` parameter columns ``par (nb, n_par)``
and local variables ``w (nb, n_local)`` (row-major):

    int energy(int nb, int n_par, const double* par, int n_local, const double* w,
               double* h, double* grad, double* hess)
        h (nb), grad (nb, n_local), hess (nb, n_local, n_local) or NULL (not wanted)
    int ports(int nb, int n_par, const double* par, int n_local, int n_own, const double* w,
              double* g, double* dg)
        g (nb, n_ports, n_own), dg (nb, n_ports, n_own, n_local) or NULL; ports in the order of
        the block's ``dynamic_ports``
    int dissipation(int nb, int n_par, const double* par, int n_acted, int n_local, const double* w,
                    double* R, double* dR)
        R (nb, n_acted, n_acted), dR (nb, n_acted, n_acted, n_local) or NULL

Outputs are fully written (zeros included). A non-zero return means the state is outside the
model's domain (the integrator then rejects the trial state, as for a FloatingPointError).
"""

from libc.math cimport cos, sin, sqrt
from libc.string cimport memset
from cpython.pycapsule cimport PyCapsule_New

#: Capsule names, checked by the engine when it unpacks a kernel.
ENERGY_SIGNATURE = "phs_energy_fn"
PORTS_SIGNATURE = "phs_ports_fn"


cdef struct Geometry:
    # coupling d = 2 A_s / l_p and passive area A_s (3)-(4) with derivatives in (theta, l_p)
    double d, d_t, d_l
    double A, A_t, A_l, A_tt, A_tl, A_ll


cdef int geometry(double theta, double l_p, double L_v, int order, Geometry* out) noexcept nogil:
    """(4), (3): see chamber_geometry.py, whose formulas this follows line by line."""
    cdef double half = 0.5 * theta
    cdef double c = cos(half), sn = sin(half)
    cdef double s = L_v * c / l_p
    if not (s < 1.0):
        return 1  # l_p <= L_v cos(theta/2): the top film is shorter than the base
    cdef double g = sqrt(1.0 - s * s)
    cdef double b = 0.5 * L_v
    cdef double sin_d = c * g + sn * s
    cdef double cos_d = c * s - sn * g
    cdef double hl = 0.5 * l_p
    out.d = b * sin_d
    out.A = hl * out.d
    if order == 0:
        return 0
    cdef double s_t = -0.5 * L_v * sn / l_p
    cdef double t = 0.5 - s_t / g
    cdef double l = s / (l_p * g)
    cdef double bc = b * cos_d
    out.d_t = bc * t
    out.d_l = bc * l
    out.A_t = hl * out.d_t
    out.A_l = hl * out.d_l + 0.5 * out.d
    if order == 1:
        return 0
    cdef double s_l = -s / l_p
    cdef double g3 = g * g * g
    cdef double tt = -(-0.25 * s / g + s * s_t * s_t / g3)
    cdef double tl = -(-s_t / (l_p * g) + s * s_t * s_l / g3)
    cdef double ll = -(2.0 * s / (l_p * l_p * g) + s * s_l * s_l / g3)
    cdef double bs = b * sin_d
    cdef double d_tt = bc * tt - bs * t * t
    cdef double d_tl = bc * tl - bs * t * l
    cdef double d_ll = bc * ll - bs * l * l
    out.A_tt = hl * d_tt
    out.A_tl = hl * d_tl + 0.5 * out.d_t
    out.A_ll = hl * d_ll + out.d_l
    return 0


# -- ChamberElectrics: local (phi, Q, theta, l_p); parameters L_v, C_rest, slope, A_T, alpha, beta, R
cdef int chamber_energy(int nb, int n_par, const double* par, int nl, const double* w,
                        double* h, double* grad, double* hess) noexcept nogil:
    cdef int i
    cdef const double* p
    cdef const double* x
    cdef double* gr
    cdef double* H
    cdef Geometry geo
    cdef double q, C, slope, C_t, C_l, k
    for i in range(nb):
        p = par + i * n_par
        x = w + i * nl
        if geometry(x[2], x[3], p[0], 2 if hess != NULL else 1, &geo):
            return 1
        q = x[1]
        slope = p[2]
        C = p[1] + slope * (geo.A - p[3])
        C_t = slope * geo.A_t
        C_l = slope * geo.A_l
        h[i] = q * q / (2.0 * C)
        gr = grad + i * nl
        gr[0] = 0.0
        gr[1] = q / C
        gr[2] = -q * q * C_t / (2.0 * C * C)
        gr[3] = -q * q * C_l / (2.0 * C * C)
        if hess != NULL:
            H = hess + i * nl * nl
            memset(H, 0, nl * nl * sizeof(double))
            H[1 * 4 + 1] = 1.0 / C
            H[1 * 4 + 2] = H[2 * 4 + 1] = -q * C_t / (C * C)
            H[1 * 4 + 3] = H[3 * 4 + 1] = -q * C_l / (C * C)
            k = q * q / (2.0 * C * C * C)
            H[2 * 4 + 2] = k * (2.0 * C_t * C_t - C * slope * geo.A_tt)
            H[2 * 4 + 3] = H[3 * 4 + 2] = k * (2.0 * C_t * C_l - C * slope * geo.A_tl)
            H[3 * 4 + 3] = k * (2.0 * C_l * C_l - C * slope * geo.A_ll)
    return 0


cdef int chamber_ports(int nb, int n_par, const double* par, int nl, int n_own, const double* w,
                       double* g, double* dg) noexcept nogil:
    # one port, "voltage": g over (phi, Q) = (0, alpha cos(beta theta) / R)
    cdef int i
    cdef const double* p
    cdef double theta
    for i in range(nb):
        p = par + i * n_par
        theta = w[i * nl + 2]
        g[i * 2 + 0] = 0.0
        g[i * 2 + 1] = p[4] * cos(p[5] * theta) / p[6]
        if dg != NULL:
            memset(dg + i * 2 * nl, 0, 2 * nl * sizeof(double))
            dg[i * 2 * nl + 1 * nl + 2] = -p[4] * p[5] * sin(p[5] * theta) / p[6]
    return 0


# -- HydraulicCoupling: local (l_p, theta); parameters L_v, eta; one port "rotation", g = eta d
cdef int hydraulic_ports(int nb, int n_par, const double* par, int nl, int n_own, const double* w,
                         double* g, double* dg) noexcept nogil:
    cdef int i
    cdef const double* p
    cdef Geometry geo
    for i in range(nb):
        p = par + i * n_par
        if geometry(w[i * nl + 1], w[i * nl + 0], p[0], 1 if dg != NULL else 0, &geo):
            return 1
        g[i] = p[1] * geo.d
        if dg != NULL:
            dg[i * nl + 0] = p[1] * geo.d_l
            dg[i * nl + 1] = p[1] * geo.d_t
    return 0


# -- Reissner beam elements: local (u_a, v_a, psi_a, u_b, v_b, psi_b), or (u_b, v_b, psi_b) at the
# clamp; see geometric_beam.py. Parameters h, EA, GA (energy) and h, EA, GA, a_K (damping).
cdef struct StrainJet:
    double eps, gam
    double g_eps[6]
    double g_gam[6]
    double H_eps[36]
    double H_gam[36]


cdef void strain_jet(double h, int nl, const double* w, bint second, StrainJet* out) noexcept nogil:
    cdef double ua = 0.0, va = 0.0, pa = 0.0, ub, vb, pb
    cdef int off = 0, i, j
    if nl == 6:
        ua, va, pa = w[0], w[1], w[2]
        off = 3
    ub, vb, pb = w[off], w[off + 1], w[off + 2]
    cdef double dx = h + ub - ua, dy = vb - va, pm = 0.5 * (pa + pb)
    cdef double c = cos(pm), s = sin(pm)
    out.eps = (c * dx + s * dy) / h - 1.0
    out.gam = (-s * dx + c * dy) / h
    # gradients over z = (dx, dy, psi_m), then over the local variables (T: dz/dw)
    cdef double ge[3]
    cdef double gg[3]
    ge[0], ge[1], ge[2] = c / h, s / h, out.gam
    gg[0], gg[1], gg[2] = -s / h, c / h, -(1.0 + out.eps)
    cdef double T[3][6]
    memset(T, 0, sizeof(T))
    if nl == 6:
        T[0][0], T[1][1], T[2][2] = -1.0, -1.0, 0.5
    T[0][off], T[1][off + 1], T[2][off + 2] = 1.0, 1.0, 0.5
    for j in range(nl):
        out.g_eps[j] = ge[0] * T[0][j] + ge[1] * T[1][j] + ge[2] * T[2][j]
        out.g_gam[j] = gg[0] * T[0][j] + gg[1] * T[1][j] + gg[2] * T[2][j]
    if not second:
        return
    cdef double He[3][3]
    cdef double Hg[3][3]
    He[0][0], He[0][1], He[0][2] = 0.0, 0.0, -s / h
    He[1][0], He[1][1], He[1][2] = 0.0, 0.0, c / h
    He[2][0], He[2][1], He[2][2] = -s / h, c / h, -(1.0 + out.eps)
    Hg[0][0], Hg[0][1], Hg[0][2] = 0.0, 0.0, -c / h
    Hg[1][0], Hg[1][1], Hg[1][2] = 0.0, 0.0, -s / h
    Hg[2][0], Hg[2][1], Hg[2][2] = -c / h, -s / h, -out.gam
    cdef int a, b
    cdef double ae, ag
    for i in range(nl):
        for j in range(nl):
            ae = 0.0
            ag = 0.0
            for a in range(3):
                for b in range(3):
                    ae += T[a][i] * He[a][b] * T[b][j]
                    ag += T[a][i] * Hg[a][b] * T[b][j]
            out.H_eps[i * nl + j] = ae
            out.H_gam[i * nl + j] = ag


cdef int reissner_energy(int nb, int n_par, const double* par, int nl, const double* w,
                         double* h, double* grad, double* hess) noexcept nogil:
    cdef int k, i, j
    cdef const double* p
    cdef StrainJet J
    cdef double he, EA, GA
    for k in range(nb):
        p = par + k * n_par
        he, EA, GA = p[0], p[1], p[2]
        strain_jet(he, nl, w + k * nl, hess != NULL, &J)
        h[k] = 0.5 * he * (EA * J.eps * J.eps + GA * J.gam * J.gam)
        for i in range(nl):
            grad[k * nl + i] = he * (EA * J.eps * J.g_eps[i] + GA * J.gam * J.g_gam[i])
        if hess != NULL:
            for i in range(nl):
                for j in range(nl):
                    hess[(k * nl + i) * nl + j] = he * (
                        EA * (J.g_eps[i] * J.g_eps[j] + J.eps * J.H_eps[i * nl + j])
                        + GA * (J.g_gam[i] * J.g_gam[j] + J.gam * J.H_gam[i * nl + j]))
    return 0


cdef int reissner_damping(int nb, int n_par, const double* par, int na, int nl, const double* w,
                          double* R, double* dR) noexcept nogil:
    # the acted velocities are the element's (na == nl), R = a_K h (EA b b^T + GA c c^T)
    cdef int k, i, j, l
    cdef const double* p
    cdef StrainJet J
    cdef double ce, cg
    for k in range(nb):
        p = par + k * n_par
        ce, cg = p[3] * p[0] * p[1], p[3] * p[0] * p[2]
        strain_jet(p[0], nl, w + k * nl, dR != NULL, &J)
        for i in range(na):
            for j in range(na):
                R[(k * na + i) * na + j] = ce * J.g_eps[i] * J.g_eps[j] + cg * J.g_gam[i] * J.g_gam[j]
        if dR != NULL:
            for i in range(na):
                for j in range(na):
                    for l in range(nl):
                        dR[((k * na + i) * na + j) * nl + l] = (
                            ce * (J.H_eps[i * nl + l] * J.g_eps[j] + J.g_eps[i] * J.H_eps[j * nl + l])
                            + cg * (J.H_gam[i * nl + l] * J.g_gam[j] + J.g_gam[i] * J.H_gam[j * nl + l]))
    return 0


def capsules() -> dict:
    """``{kernel name: PyCapsule}`` of every kernel in this module."""
    return {
        "chamber_energy": PyCapsule_New(<void*>chamber_energy, "phs_energy_fn", NULL),
        "chamber_ports": PyCapsule_New(<void*>chamber_ports, "phs_ports_fn", NULL),
        "hydraulic_ports": PyCapsule_New(<void*>hydraulic_ports, "phs_ports_fn", NULL),
        "reissner_energy": PyCapsule_New(<void*>reissner_energy, "phs_energy_fn", NULL),
        "reissner_damping": PyCapsule_New(<void*>reissner_damping, "phs_dissipation_fn", NULL),
    }
