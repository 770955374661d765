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

from libc.math cimport atan2, cos, sin, sqrt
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


# -- the same chambers coupled across their footprint: theta = theta_end - theta_start
# ChamberElectrics, relative: local (phi, Q, theta_start, theta_end, l_p)
cdef int chamber_energy_relative(int nb, int n_par, const double* par, int nl, const double* w,
                                 double* h, double* grad, double* hess) noexcept nogil:
    cdef int i, a, b
    cdef double wa[4]
    cdef double ga[4]
    cdef double ha[16]
    cdef int map_[5]  # relative variable -> absolute one (theta_start, theta_end -> theta)
    cdef double sign[5]
    map_[0], map_[1], map_[2], map_[3], map_[4] = 0, 1, 2, 2, 3
    sign[0], sign[1], sign[2], sign[3], sign[4] = 1.0, 1.0, -1.0, 1.0, 1.0
    for i in range(nb):
        wa[0], wa[1] = w[i * 5 + 0], w[i * 5 + 1]
        wa[2], wa[3] = w[i * 5 + 3] - w[i * 5 + 2], w[i * 5 + 4]
        if chamber_energy(1, n_par, par + i * n_par, 4, wa, h + i, ga, ha if hess != NULL else NULL):
            return 1
        for a in range(5):
            grad[i * 5 + a] = sign[a] * ga[map_[a]]
            if hess != NULL:
                for b in range(5):
                    hess[(i * 5 + a) * 5 + b] = sign[a] * sign[b] * ha[map_[a] * 4 + map_[b]]
    return 0


cdef int chamber_ports_relative(int nb, int n_par, const double* par, int nl, int n_own, const double* w,
                                double* g, double* dg) noexcept nogil:
    cdef int i, o
    cdef double wa[4]
    cdef double da[8]
    for i in range(nb):
        wa[0], wa[1] = w[i * 5 + 0], w[i * 5 + 1]
        wa[2], wa[3] = w[i * 5 + 3] - w[i * 5 + 2], w[i * 5 + 4]
        chamber_ports(1, n_par, par + i * n_par, 4, n_own, wa, g + i * 2, da if dg != NULL else NULL)
        if dg != NULL:
            for o in range(2):  # (..., own, [phi, Q, theta_start, theta_end, l_p])
                dg[(i * 2 + o) * 5 + 0] = da[o * 4 + 0]
                dg[(i * 2 + o) * 5 + 1] = da[o * 4 + 1]
                dg[(i * 2 + o) * 5 + 2] = -da[o * 4 + 2]
                dg[(i * 2 + o) * 5 + 3] = da[o * 4 + 2]
                dg[(i * 2 + o) * 5 + 4] = da[o * 4 + 3]
    return 0


# HydraulicCoupling, relative: local (l_p, theta_start, theta_end); ports rotation_start (-eta d)
# and rotation_end (+eta d)
cdef int hydraulic_ports_relative(int nb, int n_par, const double* par, int nl, int n_own, const double* w,
                                  double* g, double* dg) noexcept nogil:
    cdef int i
    cdef const double* p
    cdef Geometry geo
    cdef double value, d_l, d_t
    for i in range(nb):
        p = par + i * n_par
        if geometry(w[i * 3 + 2] - w[i * 3 + 1], w[i * 3 + 0], p[0], 1 if dg != NULL else 0, &geo):
            return 1
        value = p[1] * geo.d
        g[i * 2 + 0] = -value
        g[i * 2 + 1] = value
        if dg != NULL:
            d_l, d_t = p[1] * geo.d_l, p[1] * geo.d_t
            dg[(i * 2 + 0) * 3 + 0], dg[(i * 2 + 0) * 3 + 1], dg[(i * 2 + 0) * 3 + 2] = -d_l, d_t, -d_t
            dg[(i * 2 + 1) * 3 + 0], dg[(i * 2 + 1) * 3 + 1], dg[(i * 2 + 1) * 3 + 2] = d_l, -d_t, d_t
    return 0


# -- co-rotational beam elements: local (u_a, v_a, psi_a, u_b, v_b, psi_b), or (u_b, v_b, psi_b)
# at the clamp; see geometric_beam.py. Parameters h, EA, EI (energy) and h, EA, EI, a_K, c_axial
# (damping).
cdef struct ChordJet:
    double d[3]          # l - h, theta_a, theta_b
    double g[3][6]       # gradients over the local variables
    double H[3][36]      # Hessians (n_local x n_local, row-major)


cdef void chord_jet(double h, int nl, const double* w, bint second, ChordJet* out) noexcept nogil:
    cdef double ua = 0.0, va = 0.0, pa = 0.0, ub, vb, pb
    cdef int off = 0, i, j, k, a, b
    if nl == 6:
        ua, va, pa = w[0], w[1], w[2]
        off = 3
    ub, vb, pb = w[off], w[off + 1], w[off + 2]
    cdef double dx = h + ub - ua, dy = vb - va
    cdef double l2 = dx * dx + dy * dy
    cdef double l = sqrt(l2)
    out.d[0] = l - h
    cdef double pm = 0.5 * (pa + pb)
    cdef double phi = atan2(-sin(pm) * dx + cos(pm) * dy, cos(pm) * dx + sin(pm) * dy)
    out.d[1] = 0.5 * (pa - pb) - phi
    out.d[2] = 0.5 * (pb - pa) - phi
    cdef double bx = -dy / l2, by = dx / l2
    cdef double gz[3][4]
    gz[0][0], gz[0][1], gz[0][2], gz[0][3] = dx / l, dy / l, 0.0, 0.0
    gz[1][0], gz[1][1], gz[1][2], gz[1][3] = -bx, -by, 1.0, 0.0
    gz[2][0], gz[2][1], gz[2][2], gz[2][3] = -bx, -by, 0.0, 1.0
    cdef double T[4][6]
    memset(T, 0, sizeof(T))
    if nl == 6:
        T[0][0], T[1][1], T[2][2] = -1.0, -1.0, 1.0
    T[0][off], T[1][off + 1], T[3][off + 2] = 1.0, 1.0, 1.0
    for i in range(3):
        for j in range(nl):
            out.g[i][j] = gz[i][0] * T[0][j] + gz[i][1] * T[1][j] + gz[i][2] * T[2][j] + gz[i][3] * T[3][j]
    if not second:
        return
    cdef double l3 = l2 * l, l4 = l2 * l2
    cdef double Hz[3][2][2]
    Hz[0][0][0], Hz[0][0][1], Hz[0][1][0], Hz[0][1][1] = dy * dy / l3, -dx * dy / l3, -dx * dy / l3, dx * dx / l3
    Hz[1][0][0], Hz[1][0][1] = -2 * dx * dy / l4, -(dy * dy - dx * dx) / l4
    Hz[1][1][0], Hz[1][1][1] = -(dy * dy - dx * dx) / l4, 2 * dx * dy / l4
    Hz[2][0][0], Hz[2][0][1], Hz[2][1][0], Hz[2][1][1] = Hz[1][0][0], Hz[1][0][1], Hz[1][1][0], Hz[1][1][1]
    cdef double acc
    for i in range(3):
        for j in range(nl):
            for k in range(nl):
                acc = 0.0
                for a in range(2):
                    for b in range(2):
                        acc += T[a][j] * Hz[i][a][b] * T[b][k]
                out.H[i][j * nl + k] = acc


cdef void local_stiffness(double h, double EA, double EI, double K[3][3]) noexcept nogil:
    cdef double kb = 2.0 * EI / h
    K[0][0], K[0][1], K[0][2] = EA / h, 0.0, 0.0
    K[1][0], K[1][1], K[1][2] = 0.0, 2.0 * kb, kb
    K[2][0], K[2][1], K[2][2] = 0.0, kb, 2.0 * kb


cdef int corotational_energy(int nb, int n_par, const double* par, int nl, const double* w,
                             double* h, double* grad, double* hess) noexcept nogil:
    cdef int e, i, j, k, l
    cdef const double* p
    cdef ChordJet J
    cdef double K[3][3]
    cdef double Kd[3]
    cdef double acc
    for e in range(nb):
        p = par + e * n_par
        chord_jet(p[0], nl, w + e * nl, hess != NULL, &J)
        local_stiffness(p[0], p[1], p[2], K)
        acc = 0.0
        for i in range(3):
            Kd[i] = K[i][0] * J.d[0] + K[i][1] * J.d[1] + K[i][2] * J.d[2]
            acc += J.d[i] * Kd[i]
        h[e] = 0.5 * acc
        for l in range(nl):
            grad[e * nl + l] = Kd[0] * J.g[0][l] + Kd[1] * J.g[1][l] + Kd[2] * J.g[2][l]
        if hess != NULL:
            for k in range(nl):
                for l in range(nl):
                    acc = 0.0
                    for i in range(3):
                        acc += Kd[i] * J.H[i][k * nl + l]
                        for j in range(3):
                            acc += J.g[i][k] * K[i][j] * J.g[j][l]
                    hess[(e * nl + k) * nl + l] = acc
    return 0


cdef int corotational_damping(int nb, int n_par, const double* par, int na, int nl, const double* w,
                              double* R, double* dR) noexcept nogil:
    # the acted velocities are the element's own (na == nl): R = a_K B^T K B
    cdef int e, i, j, k, l, m
    cdef const double* p
    cdef ChordJet J
    cdef double K[3][3]
    cdef double KB[3][6]
    cdef double acc
    for e in range(nb):
        p = par + e * n_par
        chord_jet(p[0], nl, w + e * nl, dR != NULL, &J)
        local_stiffness(p[0], p[1], p[2], K)
        for i in range(3):
            for j in range(3):
                K[i][j] *= p[3]
        K[0][0] = p[4]  # the axial penalty bar: critically damped
        for i in range(3):
            for l in range(nl):
                KB[i][l] = K[i][0] * J.g[0][l] + K[i][1] * J.g[1][l] + K[i][2] * J.g[2][l]
        for k in range(na):
            for l in range(na):
                R[(e * na + k) * na + l] = J.g[0][k] * KB[0][l] + J.g[1][k] * KB[1][l] + J.g[2][k] * KB[2][l]
        if dR != NULL:
            for k in range(na):
                for l in range(na):
                    for m in range(nl):
                        acc = 0.0
                        for i in range(3):
                            acc += J.H[i][k * nl + m] * KB[i][l] + KB[i][k] * J.H[i][l * nl + m]
                        dR[((e * na + k) * na + l) * nl + m] = acc
    return 0


def capsules() -> dict:
    """``{kernel name: PyCapsule}`` of every kernel in this module."""
    return {
        "chamber_energy": PyCapsule_New(<void*>chamber_energy, "phs_energy_fn", NULL),
        "chamber_ports": PyCapsule_New(<void*>chamber_ports, "phs_ports_fn", NULL),
        "hydraulic_ports": PyCapsule_New(<void*>hydraulic_ports, "phs_ports_fn", NULL),
        "chamber_energy_relative": PyCapsule_New(<void*>chamber_energy_relative, "phs_energy_fn", NULL),
        "chamber_ports_relative": PyCapsule_New(<void*>chamber_ports_relative, "phs_ports_fn", NULL),
        "hydraulic_ports_relative": PyCapsule_New(<void*>hydraulic_ports_relative, "phs_ports_fn", NULL),
        "corotational_energy": PyCapsule_New(<void*>corotational_energy, "phs_energy_fn", NULL),
        "corotational_damping": PyCapsule_New(<void*>corotational_damping, "phs_dissipation_fn", NULL),
    }
