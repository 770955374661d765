/* The kernels of the shipped nonlinear blocks: the same formulas as the blocks' Python hooks
 * (energy_terms, port_terms, dissipation_terms of blocks/chamber_electrics.py,
 * hydraulic_coupling.py, relative.py and geometric_beam.py), one block at a time in C.
 * Signatures: phs_engine.h. Parameter columns, in order:
 *   chamber: L_v, C_rest, slope, A_T, alpha, beta, R
 *   hydraulic coupling: L_v, eta
 *   co-rotational element: h, EA, EI (energy); h, EA, EI, a_K, c_axial (damping)
 */
#include "internal.h"
#include "detmath.h"

/* -- chamber geometry (4), (3): blocks/chamber_geometry.py, line by line ---------------------- */
typedef struct {
    /* coupling d = 2 A_s / l_p and passive area A_s with derivatives in (theta, l_p) */
    double d, d_t, d_l;
    double A, A_t, A_l, A_tt, A_tl, A_ll;
} geometry;

static int chamber_geometry(double theta, double l_p, double L_v, int order, geometry* out) {
    double half = 0.5 * theta;
    double c = phs_cos(half), sn = phs_sin(half);
    double s = L_v * c / l_p;
    if (!(s < 1.0)) {
        return 1; /* l_p <= L_v cos(theta/2): the top film is shorter than the base */
    }
    double g = sqrt(1.0 - s * s);
    double b = 0.5 * L_v;
    double sin_d = c * g + sn * s;
    double cos_d = c * s - sn * g;
    double hl = 0.5 * l_p;
    out->d = b * sin_d;
    out->A = hl * out->d;
    if (order == 0) {
        return 0;
    }
    double s_t = -0.5 * L_v * sn / l_p;
    double t = 0.5 - s_t / g;
    double l = s / (l_p * g);
    double bc = b * cos_d;
    out->d_t = bc * t;
    out->d_l = bc * l;
    out->A_t = hl * out->d_t;
    out->A_l = hl * out->d_l + 0.5 * out->d;
    if (order == 1) {
        return 0;
    }
    double s_l = -s / l_p;
    double g3 = g * g * g;
    double tt = -(-0.25 * s / g + s * s_t * s_t / g3);
    double tl = -(-s_t / (l_p * g) + s * s_t * s_l / g3);
    double ll = -(2.0 * s / (l_p * l_p * g) + s * s_l * s_l / g3);
    double bs = b * sin_d;
    double d_tt = bc * tt - bs * t * t;
    double d_tl = bc * tl - bs * t * l;
    double d_ll = bc * ll - bs * l * l;
    out->A_tt = hl * d_tt;
    out->A_tl = hl * d_tl + 0.5 * out->d_t;
    out->A_ll = hl * d_ll + out->d_l;
    return 0;
}

/* -- ChamberElectrics: local (phi, Q, theta, l_p) ------------------------------------------- */
static int chamber_energy(void* ctx, int nb, int npar, const double* par, int nl, const double* w, double* h,
                          double* grad, double* hess) {
    (void)ctx;
    for (int i = 0; i < nb; i++) {
        const double* p = par + i * npar;
        const double* x = w + i * nl;
        geometry geo;
        if (chamber_geometry(x[2], x[3], p[0], hess != NULL ? 2 : 1, &geo)) {
            return 1;
        }
        double q = x[1];
        double slope = p[2];
        double C = p[1] + slope * (geo.A - p[3]);
        double C_t = slope * geo.A_t;
        double C_l = slope * geo.A_l;
        h[i] = q * q / (2.0 * C);
        double* gr = grad + i * nl;
        gr[0] = 0.0;
        gr[1] = q / C;
        gr[2] = -q * q * C_t / (2.0 * C * C);
        gr[3] = -q * q * C_l / (2.0 * C * C);
        if (hess != NULL) {
            double* H = hess + i * nl * nl;
            memset(H, 0, (size_t)(nl * nl) * sizeof(double));
            H[1 * 4 + 1] = 1.0 / C;
            H[1 * 4 + 2] = H[2 * 4 + 1] = -q * C_t / (C * C);
            H[1 * 4 + 3] = H[3 * 4 + 1] = -q * C_l / (C * C);
            double k = q * q / (2.0 * C * C * C);
            H[2 * 4 + 2] = k * (2.0 * C_t * C_t - C * slope * geo.A_tt);
            H[2 * 4 + 3] = H[3 * 4 + 2] = k * (2.0 * C_t * C_l - C * slope * geo.A_tl);
            H[3 * 4 + 3] = k * (2.0 * C_l * C_l - C * slope * geo.A_ll);
        }
    }
    return 0;
}

/* one port, "voltage": g over (phi, Q) = (0, alpha cos(beta theta) / R) */
static int chamber_ports(void* ctx, int nb, int npar, const double* par, int nl, int n_own, const double* w,
                         double* g, double* dg) {
    (void)ctx;
    (void)n_own;
    for (int i = 0; i < nb; i++) {
        const double* p = par + i * npar;
        double theta = w[i * nl + 2];
        g[i * 2 + 0] = 0.0;
        g[i * 2 + 1] = p[4] * phs_cos(p[5] * theta) / p[6];
        if (dg != NULL) {
            memset(dg + i * 2 * nl, 0, (size_t)(2 * nl) * sizeof(double));
            dg[i * 2 * nl + 1 * nl + 2] = -p[4] * p[5] * phs_sin(p[5] * theta) / p[6];
        }
    }
    return 0;
}

/* -- HydraulicCoupling: local (l_p, theta); one port "rotation", g = eta d ------------------- */
static int hydraulic_ports(void* ctx, int nb, int npar, const double* par, int nl, int n_own, const double* w,
                           double* g, double* dg) {
    (void)ctx;
    (void)n_own;
    for (int i = 0; i < nb; i++) {
        const double* p = par + i * npar;
        geometry geo;
        if (chamber_geometry(w[i * nl + 1], w[i * nl + 0], p[0], dg != NULL ? 1 : 0, &geo)) {
            return 1;
        }
        g[i] = p[1] * geo.d;
        if (dg != NULL) {
            dg[i * nl + 0] = p[1] * geo.d_l;
            dg[i * nl + 1] = p[1] * geo.d_t;
        }
    }
    return 0;
}

/* -- the same chambers coupled across their footprint: theta = theta_end - theta_start ------
 * ChamberElectrics, relative: local (phi, Q, theta_start, theta_end, l_p) */
static int chamber_energy_relative(void* ctx, int nb, int npar, const double* par, int nl, const double* w,
                                   double* h, double* grad, double* hess) {
    (void)nl;
    static const int map[5] = {0, 1, 2, 2, 3}; /* relative variable -> absolute one */
    static const double sign[5] = {1.0, 1.0, -1.0, 1.0, 1.0};
    for (int i = 0; i < nb; i++) {
        double wa[4], ga[4], ha[16];
        wa[0] = w[i * 5 + 0];
        wa[1] = w[i * 5 + 1];
        wa[2] = w[i * 5 + 3] - w[i * 5 + 2];
        wa[3] = w[i * 5 + 4];
        if (chamber_energy(ctx, 1, npar, par + i * npar, 4, wa, h + i, ga, hess != NULL ? ha : NULL)) {
            return 1;
        }
        for (int a = 0; a < 5; a++) {
            grad[i * 5 + a] = sign[a] * ga[map[a]];
            if (hess != NULL) {
                for (int b = 0; b < 5; b++) {
                    hess[(i * 5 + a) * 5 + b] = sign[a] * sign[b] * ha[map[a] * 4 + map[b]];
                }
            }
        }
    }
    return 0;
}

static int chamber_ports_relative(void* ctx, int nb, int npar, const double* par, int nl, int n_own,
                                  const double* w, double* g, double* dg) {
    (void)nl;
    for (int i = 0; i < nb; i++) {
        double wa[4], da[8];
        wa[0] = w[i * 5 + 0];
        wa[1] = w[i * 5 + 1];
        wa[2] = w[i * 5 + 3] - w[i * 5 + 2];
        wa[3] = w[i * 5 + 4];
        chamber_ports(ctx, 1, npar, par + i * npar, 4, n_own, wa, g + i * 2, dg != NULL ? da : NULL);
        if (dg != NULL) {
            for (int o = 0; o < 2; o++) { /* (..., own, [phi, Q, theta_start, theta_end, l_p]) */
                dg[(i * 2 + o) * 5 + 0] = da[o * 4 + 0];
                dg[(i * 2 + o) * 5 + 1] = da[o * 4 + 1];
                dg[(i * 2 + o) * 5 + 2] = -da[o * 4 + 2];
                dg[(i * 2 + o) * 5 + 3] = da[o * 4 + 2];
                dg[(i * 2 + o) * 5 + 4] = da[o * 4 + 3];
            }
        }
    }
    return 0;
}

/* HydraulicCoupling, relative: local (l_p, theta_start, theta_end); ports rotation_start
 * (-eta d) and rotation_end (+eta d) */
static int hydraulic_ports_relative(void* ctx, int nb, int npar, const double* par, int nl, int n_own,
                                    const double* w, double* g, double* dg) {
    (void)ctx;
    (void)nl;
    (void)n_own;
    for (int i = 0; i < nb; i++) {
        const double* p = par + i * npar;
        geometry geo;
        if (chamber_geometry(w[i * 3 + 2] - w[i * 3 + 1], w[i * 3 + 0], p[0], dg != NULL ? 1 : 0, &geo)) {
            return 1;
        }
        double value = p[1] * geo.d;
        g[i * 2 + 0] = -value;
        g[i * 2 + 1] = value;
        if (dg != NULL) {
            double d_l = p[1] * geo.d_l, d_t = p[1] * geo.d_t;
            dg[(i * 2 + 0) * 3 + 0] = -d_l;
            dg[(i * 2 + 0) * 3 + 1] = d_t;
            dg[(i * 2 + 0) * 3 + 2] = -d_t;
            dg[(i * 2 + 1) * 3 + 0] = d_l;
            dg[(i * 2 + 1) * 3 + 1] = -d_t;
            dg[(i * 2 + 1) * 3 + 2] = d_t;
        }
    }
    return 0;
}

/* -- co-rotational beam elements: local (u_a, v_a, psi_a, u_b, v_b, psi_b), or (u_b, v_b, psi_b)
 * at the clamp; see geometric_beam.py. -------------------------------------------------------- */
typedef struct {
    double d[3];     /* l - h, theta_a, theta_b */
    double g[3][6];  /* gradients over the local variables */
    double H[3][36]; /* Hessians (nl x nl, row-major) */
} chord_jet;

static void chord(double h, int nl, const double* w, int second, chord_jet* out) {
    double ua = 0.0, va = 0.0, pa = 0.0;
    int off = 0;
    if (nl == 6) {
        ua = w[0];
        va = w[1];
        pa = w[2];
        off = 3;
    }
    double ub = w[off], vb = w[off + 1], pb = w[off + 2];
    double dx = h + ub - ua, dy = vb - va;
    double l2 = dx * dx + dy * dy;
    double l = sqrt(l2);
    out->d[0] = l - h;
    double pm = 0.5 * (pa + pb);
    double phi = phs_atan2(-phs_sin(pm) * dx + phs_cos(pm) * dy, phs_cos(pm) * dx + phs_sin(pm) * dy);
    out->d[1] = 0.5 * (pa - pb) - phi;
    out->d[2] = 0.5 * (pb - pa) - phi;
    double bx = -dy / l2, by = dx / l2;
    double gz[3][4] = {{dx / l, dy / l, 0.0, 0.0}, {-bx, -by, 1.0, 0.0}, {-bx, -by, 0.0, 1.0}};
    double T[4][6];
    memset(T, 0, sizeof T);
    if (nl == 6) {
        T[0][0] = -1.0;
        T[1][1] = -1.0;
        T[2][2] = 1.0;
    }
    T[0][off] = 1.0;
    T[1][off + 1] = 1.0;
    T[3][off + 2] = 1.0;
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < nl; j++) {
            out->g[i][j] = gz[i][0] * T[0][j] + gz[i][1] * T[1][j] + gz[i][2] * T[2][j] + gz[i][3] * T[3][j];
        }
    }
    if (!second) {
        return;
    }
    double l3 = l2 * l, l4 = l2 * l2;
    double Hz[3][2][2];
    Hz[0][0][0] = dy * dy / l3;
    Hz[0][0][1] = -dx * dy / l3;
    Hz[0][1][0] = -dx * dy / l3;
    Hz[0][1][1] = dx * dx / l3;
    Hz[1][0][0] = -2 * dx * dy / l4;
    Hz[1][0][1] = -(dy * dy - dx * dx) / l4;
    Hz[1][1][0] = -(dy * dy - dx * dx) / l4;
    Hz[1][1][1] = 2 * dx * dy / l4;
    memcpy(Hz[2], Hz[1], sizeof Hz[1]);
    for (int i = 0; i < 3; i++) {
        for (int j = 0; j < nl; j++) {
            for (int k = 0; k < nl; k++) {
                double acc = 0.0;
                for (int a = 0; a < 2; a++) {
                    for (int b = 0; b < 2; b++) {
                        acc += T[a][j] * Hz[i][a][b] * T[b][k];
                    }
                }
                out->H[i][j * nl + k] = acc;
            }
        }
    }
}

static void local_stiffness(double h, double EA, double EI, double K[3][3]) {
    double kb = 2.0 * EI / h;
    K[0][0] = EA / h;
    K[0][1] = 0.0;
    K[0][2] = 0.0;
    K[1][0] = 0.0;
    K[1][1] = 2.0 * kb;
    K[1][2] = kb;
    K[2][0] = 0.0;
    K[2][1] = kb;
    K[2][2] = 2.0 * kb;
}

static int corotational_energy(void* ctx, int nb, int npar, const double* par, int nl, const double* w, double* h,
                               double* grad, double* hess) {
    (void)ctx;
    for (int e = 0; e < nb; e++) {
        const double* p = par + e * npar;
        chord_jet J;
        double K[3][3], Kd[3];
        chord(p[0], nl, w + e * nl, hess != NULL, &J);
        local_stiffness(p[0], p[1], p[2], K);
        double acc = 0.0;
        for (int i = 0; i < 3; i++) {
            Kd[i] = K[i][0] * J.d[0] + K[i][1] * J.d[1] + K[i][2] * J.d[2];
            acc += J.d[i] * Kd[i];
        }
        h[e] = 0.5 * acc;
        for (int l = 0; l < nl; l++) {
            grad[e * nl + l] = Kd[0] * J.g[0][l] + Kd[1] * J.g[1][l] + Kd[2] * J.g[2][l];
        }
        if (hess != NULL) {
            for (int k = 0; k < nl; k++) {
                for (int l = 0; l < nl; l++) {
                    acc = 0.0;
                    for (int i = 0; i < 3; i++) {
                        acc += Kd[i] * J.H[i][k * nl + l];
                        for (int j = 0; j < 3; j++) {
                            acc += J.g[i][k] * K[i][j] * J.g[j][l];
                        }
                    }
                    hess[(e * nl + k) * nl + l] = acc;
                }
            }
        }
    }
    return 0;
}

/* the acted velocities are the element's own (na == nl): R = a_K B^T K B, the axial row with
 * the critically damped penalty bar's c_axial */
static int corotational_damping(void* ctx, int nb, int npar, const double* par, int na, int nl, const double* w,
                                double* R, double* dR) {
    (void)ctx;
    for (int e = 0; e < nb; e++) {
        const double* p = par + e * npar;
        chord_jet J;
        double K[3][3], KB[3][6];
        chord(p[0], nl, w + e * nl, dR != NULL, &J);
        local_stiffness(p[0], p[1], p[2], K);
        for (int i = 0; i < 3; i++) {
            for (int j = 0; j < 3; j++) {
                K[i][j] *= p[3];
            }
        }
        K[0][0] = p[4];
        for (int i = 0; i < 3; i++) {
            for (int l = 0; l < nl; l++) {
                KB[i][l] = K[i][0] * J.g[0][l] + K[i][1] * J.g[1][l] + K[i][2] * J.g[2][l];
            }
        }
        for (int k = 0; k < na; k++) {
            for (int l = 0; l < na; l++) {
                R[(e * na + k) * na + l] = J.g[0][k] * KB[0][l] + J.g[1][k] * KB[1][l] + J.g[2][k] * KB[2][l];
            }
        }
        if (dR != NULL) {
            for (int k = 0; k < na; k++) {
                for (int l = 0; l < na; l++) {
                    for (int m = 0; m < nl; m++) {
                        double acc = 0.0;
                        for (int i = 0; i < 3; i++) {
                            acc += J.H[i][k * nl + m] * KB[i][l] + KB[i][k] * J.H[i][l * nl + m];
                        }
                        dR[((e * na + k) * na + l) * nl + m] = acc;
                    }
                }
            }
        }
    }
    return 0;
}

/* ids as in model.c's table */
phs_energy_fn phs_builtin_energy(int id) {
    switch (id) {
    case 1:
        return chamber_energy;
    case 4:
        return chamber_energy_relative;
    case 7:
        return corotational_energy;
    default:
        return NULL;
    }
}

phs_ports_fn phs_builtin_ports(int id) {
    switch (id) {
    case 2:
        return chamber_ports;
    case 3:
        return hydraulic_ports;
    case 5:
        return chamber_ports_relative;
    case 6:
        return hydraulic_ports_relative;
    default:
        return NULL;
    }
}

phs_dissipation_fn phs_builtin_dissipation(int id) {
    return id == 8 ? corotational_damping : NULL;
}

int phs_kernel_energy(int id, int nb, int npar, const double* par, int nl, const double* w, double* h,
                      double* grad, double* hess) {
    phs_energy_fn fn = phs_builtin_energy(id);
    if (fn == NULL || nb < 0 || (id == 7 && nl != 3 && nl != 6) || (id != 7 && nl != (id == 1 ? 4 : 5))) {
        return PHS_BADARG;
    }
    return fn(NULL, nb, npar, par, nl, w, h, grad, hess) ? PHS_FAILED : PHS_OK;
}

int phs_kernel_ports(int id, int nb, int npar, const double* par, int nl, int n_own, const double* w, double* g,
                     double* dg) {
    phs_ports_fn fn = phs_builtin_ports(id);
    if (fn == NULL || nb < 0) {
        return PHS_BADARG;
    }
    return fn(NULL, nb, npar, par, nl, n_own, w, g, dg) ? PHS_FAILED : PHS_OK;
}

int phs_kernel_dissipation(int id, int nb, int npar, const double* par, int na, int nl, const double* w, double* R,
                           double* dR) {
    phs_dissipation_fn fn = phs_builtin_dissipation(id);
    if (fn == NULL || nb < 0 || na != nl || (nl != 3 && nl != 6)) {
        return PHS_BADARG;
    }
    return fn(NULL, nb, npar, par, na, nl, w, R, dR) ? PHS_FAILED : PHS_OK;
}
