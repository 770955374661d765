/* The shipped blocks' values from their numeric parameters: what each Python block class of
 * phs_blocks/blocks computes for the assembly (its local stiffness, mass and dissipation entries,
 * the rest values of its states, its kernel parameter rows) and its natural scales, written
 * operation for operation as the Python does them, so that the results are the same numbers.
 *
 * A block instance is (class, parameters, geometry). The geometry is what cannot change without
 * changing the model's structure (a beam's element lengths and where each element's entries land
 * in the beam's own matrices, a sheet's number of angles); Python writes it at build
 * (phs_blocks/core/values.py). The outputs of an instance are one vector in a fixed order per
 * class (documented at each class below and mirrored by values.py): the assembly program of the
 * model (values.c) scatters and sums them into the plan's arrays. */
#include <stdio.h>

#include "internal.h"

#define ANGLE_SCALE 1e-2 /* phs_blocks.blocks.beam.ANGLE_SCALE */
#define MAX_GEOM (INT32_MAX / 64)

enum {
    CLS_EULER_BERNOULLI = 1,
    CLS_GEOMETRIC = 2,
    CLS_ELECTRICS = 3,
    CLS_ELECTRICS_RELATIVE = 4,
    CLS_HYDRAULICS = 5,
    CLS_HYDRAULICS_RELATIVE = 6,
    CLS_SHEET = 7,
    CLS_POINT_MASS = 8,
    CLS_ROTARY_INERTIA = 9,
    CLS_SPRING = 10,
    CLS_TORSIONAL_SPRING = 11,
    CLS_IDA_PBC = 12,
    N_CLASSES = 13
};

static const char* const CLASS_NAMES[N_CLASSES] = {
    "", "EulerBernoulliBeam", "GeometricallyExactBeam", "ChamberElectrics", "RelativeChamberElectrics",
    "HydraulicCoupling", "RelativeHydraulicCoupling", "LumpedSheet", "PointMass", "RotaryInertia", "SpringDamper",
    "TorsionalSpringDamper", "IdaPbcController"};

/* parameter names of the classes with a fixed list (the sheet's are generated) */
static const char* const BEAM_PAR[] = {"E", "I", "rho", "A", "a_M", "a_K", "axial_penalty"};
static const char* const ELECTRICS_PAR[] = {"L_p", "L_v", "L_e", "X_h", "w", "h_f", "eps_r",
                                            "eps0", "R", "r", "L_ind", "alpha", "beta"};
static const char* const HYDRAULICS_PAR[] = {"L_p", "L_v", "K_l", "K_f", "eta"};
static const char* const POINT_MASS_PAR[] = {"m"};
static const char* const ROTARY_PAR[] = {"J"};
static const char* const SPRING_PAR[] = {"k", "c"};
static const char* const IDA_PBC_PAR[] = {"k_P", "k_D", "k_I", "velocity_filter", "k_v", "tip_filter",
                                          "tip_stiffness", "xi_stiffness"};

/* An integer stored as a double in [lo, hi], or lo - 1. */
static int as_int(double v, int lo, int hi) {
    if (!(v >= lo && v <= hi) || v != floor(v)) {
        return lo - 1;
    }
    return (int)v;
}

int phs_block_class(const char* name) {
    for (int c = 1; name != NULL && c < N_CLASSES; c++) {
        if (strcmp(CLASS_NAMES[c], name) == 0) {
            return c;
        }
    }
    return 0;
}

const char* phs_block_class_name(int cls) {
    return cls > 0 && cls < N_CLASSES ? CLASS_NAMES[cls] : "";
}

/* -- geometry layouts ------------------------------------------------------------------------
 * Euler-Bernoulli: [n_el, nloc, per element (h, h^3, cK[16], cM[16], pos[16]), diag[2N], q[2N]]
 *   (N = n_el free nodes; pos: the entry's place among the nloc stored entries of the beam's
 *   own K (and M, the same pattern), -1 at the clamp; diag: the places of the diagonal; q: the
 *   natural scales of the displacements)
 * geometrically exact: [n_el, nmass, per element (h, h^2), ncontrib, per contribution (pos,
 *   density (0: rho A, 1: rho I), element, link (0: 2/6, 1: 1/6)), diag[3N], q[3N]]
 * sheet, IDA-PBC controller: [n] (angles); the others: none. */
#define EB_ELEMENT 50
#define GEB_CONTRIB 4

static int geometric_layout(const double* g, int ngeom, int* n_el, int* nmass, int* ncontrib) {
    if (ngeom < 3) {
        return 0;
    }
    *n_el = as_int(g[0], 1, MAX_GEOM);
    *nmass = as_int(g[1], 1, MAX_GEOM);
    if (*n_el < 1 || *nmass < 1 || 2 + 2 * (int64_t)*n_el + 1 > ngeom) {
        return 0;
    }
    *ncontrib = as_int(g[2 + 2 * *n_el], 0, MAX_GEOM);
    return *ncontrib >= 0 && (int64_t)3 + 2 * *n_el + GEB_CONTRIB * (int64_t)*ncontrib + 6 * (int64_t)*n_el == ngeom;
}

static int bad_geometry(int cls, char* err, size_t err_size) {
    phs_message(err, err_size, "model file: the geometry of a %s block is malformed", phs_block_class_name(cls));
    return PHS_BADDATA;
}

int phs_block_sizes(int cls, const double* g, int ngeom, phs_block_sizes_t* s, char* err, size_t err_size) {
    memset(s, 0, sizeof *s);
    switch (cls) {
    case CLS_EULER_BERNOULLI: {
        if (ngeom < 2) {
            return bad_geometry(cls, err, err_size);
        }
        int n_el = as_int(g[0], 1, MAX_GEOM / EB_ELEMENT), nloc = as_int(g[1], 1, MAX_GEOM);
        if (n_el < 1 || nloc < 1 || ngeom != 2 + EB_ELEMENT * n_el + 4 * n_el) {
            return bad_geometry(cls, err, err_size);
        }
        for (int e = 0; e < n_el; e++) {
            const double* el = g + 2 + EB_ELEMENT * e;
            if (!(el[0] > 0) || !(el[1] > 0)) {
                return bad_geometry(cls, err, err_size);
            }
            for (int k = 0; k < 16; k++) {
                if (as_int(el[34 + k], -1, nloc - 1) < -1) {
                    return bad_geometry(cls, err, err_size);
                }
            }
        }
        for (int d = 0; d < 2 * n_el; d++) {
            if (as_int(g[2 + EB_ELEMENT * n_el + d], 0, nloc - 1) < 0) {
                return bad_geometry(cls, err, err_size);
            }
        }
        s->npar = 6;
        s->nout = 3 * nloc;
        s->nstates = 4 * n_el;
        return PHS_OK;
    }
    case CLS_GEOMETRIC: {
        int n_el, nmass, nc;
        if (!geometric_layout(g, ngeom, &n_el, &nmass, &nc)) {
            return bad_geometry(cls, err, err_size);
        }
        for (int e = 0; e < n_el; e++) {
            if (!(g[2 + 2 * e] > 0) || !(g[3 + 2 * e] > 0)) {
                return bad_geometry(cls, err, err_size);
            }
        }
        const double* c = g + 3 + 2 * n_el;
        for (int k = 0; k < nc; k++, c += GEB_CONTRIB) {
            if (as_int(c[0], 0, nmass - 1) < 0 || as_int(c[1], 0, 1) < 0 || as_int(c[2], 0, n_el - 1) < 0 ||
                as_int(c[3], 0, 1) < 0) {
                return bad_geometry(cls, err, err_size);
            }
        }
        for (int d = 0; d < 3 * n_el; d++) {
            if (as_int(c[d], 0, nmass - 1) < 0) {
                return bad_geometry(cls, err, err_size);
            }
        }
        if ((int64_t)2 * nmass + 8 * (int64_t)n_el > MAX_GEOM) {
            return bad_geometry(cls, err, err_size);
        }
        s->npar = 7;
        s->nout = 2 * nmass + 8 * n_el;
        s->nstates = 6 * n_el;
        return PHS_OK;
    }
    case CLS_ELECTRICS:
    case CLS_ELECTRICS_RELATIVE:
        if (ngeom != 0) {
            return bad_geometry(cls, err, err_size);
        }
        s->npar = 13;
        s->nout = 17;
        s->nstates = 2;
        s->nmag = 1;
        return PHS_OK;
    case CLS_HYDRAULICS:
    case CLS_HYDRAULICS_RELATIVE:
        if (ngeom != 0) {
            return bad_geometry(cls, err, err_size);
        }
        s->npar = 5;
        s->nout = cls == CLS_HYDRAULICS ? 5 : 8;
        s->nstates = 1;
        return PHS_OK;
    case CLS_SHEET: {
        int n = ngeom == 1 ? as_int(g[0], 1, 2000) : 0;
        if (n < 1) {
            return bad_geometry(cls, err, err_size);
        }
        s->npar = n + 2 * n * n;
        s->nout = n + 2 * n * n;
        s->nstates = 2 * n;
        return PHS_OK;
    }
    case CLS_POINT_MASS:
    case CLS_ROTARY_INERTIA:
        if (ngeom != 0) {
            return bad_geometry(cls, err, err_size);
        }
        s->npar = 1;
        s->nout = 1;
        return PHS_OK;
    case CLS_SPRING:
    case CLS_TORSIONAL_SPRING:
        if (ngeom != 0) {
            return bad_geometry(cls, err, err_size);
        }
        s->npar = 2;
        s->nout = 2;
        return PHS_OK;
    case CLS_IDA_PBC: {
        int n = ngeom == 1 ? as_int(g[0], 1, MAX_GEOM / 4) : 0;
        if (n < 1) {
            return bad_geometry(cls, err, err_size);
        }
        s->npar = 8;
        s->nout = 2 * n + 3;
        s->nstates = n + 2;
        return PHS_OK;
    }
    default:
        phs_message(err, err_size, "model file: block class %d is not one the engine knows", cls);
        return PHS_BADDATA;
    }
}

int phs_block_parameter_name(int cls, const double* g, int k, char* buf, size_t size) {
    const char* const* names = NULL;
    int count = 0;
    switch (cls) {
    case CLS_EULER_BERNOULLI:
        names = BEAM_PAR, count = 6;
        break;
    case CLS_GEOMETRIC:
        names = BEAM_PAR, count = 7;
        break;
    case CLS_ELECTRICS:
    case CLS_ELECTRICS_RELATIVE:
        names = ELECTRICS_PAR, count = 13;
        break;
    case CLS_HYDRAULICS:
    case CLS_HYDRAULICS_RELATIVE:
        names = HYDRAULICS_PAR, count = 5;
        break;
    case CLS_POINT_MASS:
        names = POINT_MASS_PAR, count = 1;
        break;
    case CLS_ROTARY_INERTIA:
        names = ROTARY_PAR, count = 1;
        break;
    case CLS_SPRING:
    case CLS_TORSIONAL_SPRING:
        names = SPRING_PAR, count = 2;
        break;
    case CLS_IDA_PBC:
        names = IDA_PBC_PAR, count = 8;
        break;
    case CLS_SHEET: {
        int n = (int)g[0];
        if (k < n) {
            phs_message(buf, size, "K_f[%d]", k + 1);
        } else if (k < n + n * n) {
            phs_message(buf, size, "M_H[%d,%d]", (k - n) / n + 1, (k - n) % n + 1);
        } else {
            phs_message(buf, size, "b[%d,%d]", (k - n - n * n) / n + 1, (k - n - n * n) % n + 1);
        }
        return PHS_OK;
    }
    default:
        break;
    }
    phs_message(buf, size, "%s", k >= 0 && k < count ? names[k] : "?");
    return PHS_OK;
}

/* -- parameter checks (the blocks' __post_init__ and check_parameters) ------------------------ */
enum { ANY = 0, POSITIVE = 1, NONNEGATIVE = 2 };

static int refuse(const char* block, int cls, const double* g, int k, double v, const char* why, char* err,
                  size_t err_size) {
    char field[48];
    phs_block_parameter_name(cls, g, k, field, sizeof field);
    phs_message(err, err_size, "%s.%s = %.10g: %s", block, field, v, why);
    return PHS_BADARG;
}

static int check_rules(const char* block, int cls, const double* g, const double* par, int npar, const int* rule,
                       char* err, size_t err_size) {
    for (int k = 0; k < npar; k++) {
        double v = par[k];
        if (!isfinite(v)) {
            return refuse(block, cls, g, k, v, "must be finite", err, err_size);
        }
        if (rule[k] == POSITIVE && !(v > 0)) {
            return refuse(block, cls, g, k, v, "must be positive", err, err_size);
        }
        if (rule[k] == NONNEGATIVE && !(v >= 0)) {
            return refuse(block, cls, g, k, v, "must not be negative", err, err_size);
        }
    }
    return PHS_OK;
}

/* The smallest eigenvalue of a symmetric n x n matrix (cyclic Jacobi rotations; a copy in w). */
static double min_eigenvalue(const double* a, int n, double* w) {
    memcpy(w, a, (size_t)n * n * sizeof(double));
    for (int sweep = 0; sweep < 100; sweep++) {
        double off = 0.0, diag = 0.0;
        for (int i = 0; i < n; i++) {
            diag += w[i * n + i] * w[i * n + i];
            for (int j = i + 1; j < n; j++) {
                off += w[i * n + j] * w[i * n + j];
            }
        }
        if (off <= 1e-32 * diag || off == 0.0) {
            break;
        }
        for (int p = 0; p < n; p++) {
            for (int q = p + 1; q < n; q++) {
                double apq = w[p * n + q];
                if (apq == 0.0) {
                    continue;
                }
                double theta = (w[q * n + q] - w[p * n + p]) / (2.0 * apq);
                double t = (theta >= 0 ? 1.0 : -1.0) / (fabs(theta) + sqrt(theta * theta + 1.0));
                double c = 1.0 / sqrt(t * t + 1.0), s = t * c;
                for (int k = 0; k < n; k++) {
                    double akp = w[k * n + p], akq = w[k * n + q];
                    w[k * n + p] = c * akp - s * akq;
                    w[k * n + q] = s * akp + c * akq;
                }
                for (int k = 0; k < n; k++) {
                    double apk = w[p * n + k], aqk = w[q * n + k];
                    w[p * n + k] = c * apk - s * aqk;
                    w[q * n + k] = s * apk + c * aqk;
                }
            }
        }
    }
    double low = w[0];
    for (int i = 1; i < n; i++) {
        low = w[i * n + i] < low ? w[i * n + i] : low;
    }
    return low;
}

/* The sheet's M_H and b: symmetric (numpy's allclose), M_H positive definite, b semidefinite. */
static int check_sheet(const char* block, const double* g, const double* par, char* err, size_t err_size) {
    int n = (int)g[0];
    for (int k = 0; k < n + 2 * n * n; k++) {
        if (!isfinite(par[k])) {
            return refuse(block, CLS_SHEET, g, k, par[k], "must be finite", err, err_size);
        }
        if (k < n && !(par[k] >= 0)) {
            return refuse(block, CLS_SHEET, g, k, par[k], "must not be negative", err, err_size);
        }
    }
    double* w = NULL;
    if (!PHS_ALLOC(w, n * n)) {
        return PHS_NOMEM;
    }
    int status = PHS_OK;
    for (int m = 0; m < 2 && status == PHS_OK; m++) {
        const double* a = par + n + m * n * n;
        const char* what = m == 0 ? "M_H" : "b";
        for (int i = 0; i < n && status == PHS_OK; i++) {
            for (int j = 0; j < n; j++) {
                if (!(fabs(a[i * n + j] - a[j * n + i]) <= 1e-8 + 1e-5 * fabs(a[j * n + i]))) {
                    phs_message(err, err_size, "%s.%s: must be symmetric", block, what);
                    status = PHS_BADARG;
                    break;
                }
            }
        }
        if (status != PHS_OK) {
            break;
        }
        double low = min_eigenvalue(a, n, w), top = 0.0;
        for (int k = 0; k < n * n; k++) {
            top = fabs(a[k]) > top ? fabs(a[k]) : top;
        }
        if (m == 0 ? !(low > 0) : low < -1e-12 * top) {
            phs_message(err, err_size, "%s.%s: must be positive %s", block, what, m == 0 ? "definite" : "semidefinite");
            status = PHS_BADARG;
        }
    }
    free(w);
    return status;
}

int phs_block_check(int cls, const double* par, const double* g, const char* block, char* err, size_t err_size) {
    static const int beam[] = {POSITIVE, POSITIVE, POSITIVE, POSITIVE, NONNEGATIVE, NONNEGATIVE, POSITIVE};
    static const int electrics[] = {POSITIVE, POSITIVE, POSITIVE, POSITIVE, POSITIVE, POSITIVE, POSITIVE,
                                    POSITIVE, POSITIVE, NONNEGATIVE, POSITIVE, ANY, ANY};
    static const int hydraulics[] = {POSITIVE, POSITIVE, POSITIVE, NONNEGATIVE, POSITIVE};
    static const int nonnegative[] = {NONNEGATIVE, NONNEGATIVE};
    static const int ida_pbc[] = {NONNEGATIVE, POSITIVE, NONNEGATIVE, POSITIVE, NONNEGATIVE, POSITIVE, POSITIVE,
                                  POSITIVE};
    switch (cls) {
    case CLS_EULER_BERNOULLI:
        return check_rules(block, cls, g, par, 6, beam, err, err_size);
    case CLS_GEOMETRIC:
        return check_rules(block, cls, g, par, 7, beam, err, err_size);
    case CLS_ELECTRICS:
    case CLS_ELECTRICS_RELATIVE:
    case CLS_HYDRAULICS:
    case CLS_HYDRAULICS_RELATIVE: {
        int electric = cls == CLS_ELECTRICS || cls == CLS_ELECTRICS_RELATIVE;
        PHS_CHECK(check_rules(block, cls, g, par, electric ? 13 : 5, electric ? electrics : hydraulics, err,
                              err_size));
        if (!(par[0] > par[1])) {
            phs_message(err, err_size, "%s.L_p = %.10g: must exceed L_v (%.10g m): the passive compartment is a "
                        "triangle on the bottom film", block, par[0], par[1]);
            return PHS_BADARG;
        }
        return PHS_OK;
    }
    case CLS_SHEET:
        return check_sheet(block, g, par, err, err_size);
    case CLS_POINT_MASS:
    case CLS_ROTARY_INERTIA:
        return check_rules(block, cls, g, par, 1, nonnegative, err, err_size);
    case CLS_SPRING:
    case CLS_TORSIONAL_SPRING:
        return check_rules(block, cls, g, par, 2, nonnegative, err, err_size);
    case CLS_IDA_PBC:
        return check_rules(block, cls, g, par, 8, ida_pbc, err, err_size);
    default:
        return PHS_BADARG;
    }
}

/* -- the values ----------------------------------------------------------------------------- */

/* EulerBernoulliBeam (beam.py): out = [K (nloc), M (nloc), R (nloc)], the beam's own matrices
 * K and M of the free DOFs summed from the Hermite elements (K = EI / h^3 cK, M = rhoA h / 420 cM)
 * and R = a_M M + a_K K; in the block's local variables K sits at the displacements and M, R at
 * the momenta. */
static void euler_bernoulli(const double* par, const double* g, double* out) {
    int n_el = (int)g[0], nloc = (int)g[1];
    double EI = par[0] * par[1], rhoA = par[2] * par[3], a_M = par[4], a_K = par[5];
    double *K = out, *M = out + nloc, *R = out + 2 * nloc;
    memset(out, 0, (size_t)2 * nloc * sizeof(double));
    for (int e = 0; e < n_el; e++) {
        const double* el = g + 2 + EB_ELEMENT * e;
        double h = el[0], h3 = el[1];
        double sK = EI / h3, sM = rhoA * h / 420.0;
        for (int k = 0; k < 16; k++) {
            int pos = (int)el[34 + k];
            if (pos >= 0) {
                K[pos] += sK * el[2 + k];
                M[pos] += sM * el[18 + k];
            }
        }
    }
    for (int p = 0; p < nloc; p++) {
        R[p] = a_M * M[p] + a_K * K[p];
    }
}

/* GeometricallyExactBeam (geometric_beam.py): out = [M (nmass), R = a_M M (nmass), per element
 * the co-rotational element's (h, EA, EI), per element the damper's (h, EA, EI, a_K, c_axial)],
 * EA = min(E A, axial_penalty E I / h^2), c_axial = 2 sqrt(EA rho A). */
static void geometric(const double* par, const double* g, double* out) {
    int n_el = (int)g[0], nmass = (int)g[1]; /* the layout was checked by phs_block_sizes */
    int nc = (int)g[2 + 2 * n_el];
    double E = par[0], I = par[1], rho = par[2], A = par[3], a_M = par[4], a_K = par[5], penalty = par[6];
    double rhoA = rho * A, rhoI = rho * I, EI = E * I, link[2] = {2.0 / 6, 1.0 / 6};
    double *M = out, *R = out + nmass, *element = out + 2 * nmass, *damper = element + 3 * n_el;
    memset(M, 0, (size_t)nmass * sizeof(double));
    const double* c = g + 3 + 2 * n_el;
    for (int k = 0; k < nc; k++, c += GEB_CONTRIB) {
        double density = c[1] == 0 ? rhoA : rhoI;
        M[(int)c[0]] += density * g[2 + 2 * (int)c[2]] * link[(int)c[3]];
    }
    for (int p = 0; p < nmass; p++) {
        R[p] = a_M * M[p];
    }
    for (int e = 0; e < n_el; e++) {
        double h = g[2 + 2 * e], h2 = g[3 + 2 * e];
        double EA = E * A, bound = penalty * E * I / h2;
        EA = bound < EA ? bound : EA; /* Python's min(E A, bound) */
        element[3 * e] = h;
        element[3 * e + 1] = EA;
        element[3 * e + 2] = EI;
        damper[5 * e] = h;
        damper[5 * e + 1] = EA;
        damper[5 * e + 2] = EI;
        damper[5 * e + 3] = a_K;
        damper[5 * e + 4] = 2 * sqrt(EA * rho * A);
    }
}

/* ChamberElectrics (chamber_electrics.py), absolute or relative: out = [K: 1/L_ind, R: r, 1/R,
 * the energy kernel's row (L_v, C_rest, slope, A_T, alpha, beta, R), the ports kernel's row (the
 * same)], C_rest, slope and A_T as ChamberElectrics.stack computes them. */
static void electrics(const double* par, double* out) {
    double L_p = par[0], L_v = par[1], L_e = par[2], X_h = par[3], w = par[4], h_f = par[5], eps_r = par[6];
    double eps0 = par[7], R = par[8], r = par[9], L_ind = par[10], alpha = par[11], beta = par[12];
    double eps = eps0 * eps_r * w;
    double thin = 2 * h_f, thick = 2 * h_f + X_h;
    /* total_area(L_p, L_v) = passive_area(0, L_p, L_v): cos(0) = 1, sin(0) = 0 */
    double s = L_v * 1.0 / L_p;
    double gg = sqrt(1 - s * s);
    double sin_delta = 1.0 * gg + 0.0 * s;
    double A_T = 0.5 * L_p * (0.5 * L_v * sin_delta);
    double row[7] = {L_v, eps * L_e / thin, eps * (1 / thin - 1 / thick) / X_h, A_T, alpha, beta, R};
    out[0] = 1.0 / L_ind;
    out[1] = r;
    out[2] = 1.0 / R;
    memcpy(out + 3, row, sizeof row);
    memcpy(out + 10, row, sizeof row);
}

/* HydraulicCoupling (hydraulic_coupling.py): out = [K: K_l/2, K_f (relative: the couple K_f,
 * -K_f, -K_f, K_f on (theta_start, theta_end)), x_rest: L_p, the ports kernel's row (L_v, eta)]. */
static void hydraulics(int relative, const double* par, double* out) {
    double L_p = par[0], L_v = par[1], K_l = par[2], K_f = par[3], eta = par[4];
    int k = 0;
    out[k++] = K_l / 2;
    out[k++] = K_f;
    if (relative) {
        out[k++] = -K_f;
        out[k++] = -K_f;
        out[k++] = K_f;
    }
    out[k++] = L_p;
    out[k++] = L_v;
    out[k++] = eta;
}

/* LumpedSheet (lumped_sheet.py): par = [K_f (n), M_H (n, n), b (n, n)]; out = [K: K_f, M: M_H,
 * R: b]. */
static void sheet(const double* par, const double* g, double* out) {
    int n = (int)g[0];
    memcpy(out, par, (size_t)(n + 2 * n * n) * sizeof(double));
}

/* IdaPbcController (controller.py): out = [K: k_D a (n), k_t, k_xi; R: 1/k_D (n), a_t/k_t]. */
static void ida_pbc(const double* par, const double* g, double* out) {
    int n = (int)g[0];
    double k_D = par[1], a = par[3], a_t = par[5], k_t = par[6], k_xi = par[7];
    for (int i = 0; i < n; i++) {
        out[i] = k_D * a;
        out[n + 2 + i] = 1.0 / k_D;
    }
    out[n] = k_t;
    out[n + 1] = k_xi;
    out[2 * n + 2] = a_t / k_t;
}

int phs_block_compute(int cls, const double* par, const double* g, double* out) {
    switch (cls) {
    case CLS_EULER_BERNOULLI:
        euler_bernoulli(par, g, out);
        break;
    case CLS_GEOMETRIC:
        geometric(par, g, out);
        break;
    case CLS_ELECTRICS:
    case CLS_ELECTRICS_RELATIVE:
        electrics(par, out);
        break;
    case CLS_HYDRAULICS:
    case CLS_HYDRAULICS_RELATIVE:
        hydraulics(cls == CLS_HYDRAULICS_RELATIVE, par, out);
        break;
    case CLS_SHEET:
        sheet(par, g, out);
        break;
    case CLS_POINT_MASS:
    case CLS_ROTARY_INERTIA:
        out[0] = par[0];
        break;
    case CLS_SPRING:
    case CLS_TORSIONAL_SPRING:
        out[0] = par[0];
        out[1] = par[1];
        break;
    case CLS_IDA_PBC:
        ida_pbc(par, g, out);
        break;
    default:
        return PHS_BADARG;
    }
    return PHS_OK;
}

/* -- natural scales (Block.natural_scales) ----------------------------------------------------
 * out: the instance's computed outputs; magnitudes: of the inputs driving the ports the class
 * reads (the chamber's voltage), 0 for a port no input drives. */

/* The diagonal of a co-rotational element's Hessian at rest (the linear Hermite element and the
 * axial bar): g^T K g with g the gradients of (l, theta_a, theta_b) at the straight state. */
static void element_diagonal(double h, double EA, double EI, double* du, double* dv, double* dpsi) {
    double ka = EA / h, kb = 2 * EI / h;
    double K11 = 2 * kb, K12 = kb;
    double by = h / (h * h);
    double t1 = by * K11 * by, t2 = by * K12 * by;
    *du = ka;
    *dv = t1 + t2 + t2 + t1;
    *dpsi = K11;
}

int phs_block_natural_scales(int cls, const double* par, const double* g, const double* out, const double* mag,
                             double* scales) {
    switch (cls) {
    case CLS_EULER_BERNOULLI: {
        int n_el = (int)g[0], nloc = (int)g[1], N = 2 * n_el;
        const double* diag = g + 2 + EB_ELEMENT * n_el;
        const double* q = diag + N;
        for (int d = 0; d < N; d++) {
            int p = (int)diag[d];
            double omega = sqrt(out[p] / out[nloc + p]);
            scales[d] = q[d] * omega;
            scales[N + d] = q[d];
        }
        return PHS_OK;
    }
    case CLS_GEOMETRIC: {
        int n_el = (int)g[0], N = 3 * n_el, nmass = (int)g[1];
        int nc = (int)g[2 + 2 * n_el];
        const double* diag = g + 3 + 2 * n_el + GEB_CONTRIB * nc;
        const double* q = diag + N;
        double* lin = scales + N; /* scratch: the displacements' scales are written last */
        memset(lin, 0, (size_t)N * sizeof(double));
        const double* element = out + 2 * nmass;
        for (int e = 0; e < n_el; e++) {
            double du, dv, dpsi;
            element_diagonal(element[3 * e], element[3 * e + 1], element[3 * e + 2], &du, &dv, &dpsi);
            for (int node = e - 1; node <= e; node++) {
                if (node >= 0) {
                    lin[3 * node] += du;
                    lin[3 * node + 1] += dv;
                    lin[3 * node + 2] += dpsi;
                }
            }
        }
        for (int d = 0; d < N; d++) {
            double omega = sqrt(lin[d] / out[(int)diag[d]]);
            scales[d] = q[d] * omega;
        }
        for (int d = 0; d < N; d++) {
            scales[N + d] = q[d];
        }
        return PHS_OK;
    }
    case CLS_ELECTRICS:
    case CLS_ELECTRICS_RELATIVE: {
        double U = mag[0] >= 1.0 ? mag[0] : 1.0; /* max(magnitude, 1.0) */
        double C0 = out[4] + out[5] * 0.0;       /* C(0, L_p) = C_rest + slope (A_s - A_T) at rest */
        double source = fabs(par[11]) * U;
        scales[0] = par[10] * source / (par[8] + par[9]);
        scales[1] = C0 * source;
        return PHS_OK;
    }
    case CLS_HYDRAULICS:
    case CLS_HYDRAULICS_RELATIVE:
        scales[0] = ANGLE_SCALE * par[1] / 2;
        return PHS_OK;
    case CLS_SHEET: {
        /* sqrt(max(min eig(M^-1 K), 1e-12)): for a diagonal M the smallest K_i (1 / M_ii), else
         * the generalised symmetric problem by Cholesky and Jacobi (numpy's eigvals of
         * solve(M, K) agree to rounding); the velocities' scales are replaced by the rate rule
         * of the assembled model whenever K_f > 0 */
        int n = (int)g[0];
        const double* K = par;
        const double* M = par + n;
        double* L = NULL;
        double* C = NULL;
        if (!PHS_ALLOC(L, n * n) || !PHS_ALLOC(C, 2 * n * n)) {
            free(L);
            return PHS_NOMEM;
        }
        int diagonal = 1;
        for (int i = 0; i < n; i++) {
            for (int j = 0; j < n; j++) {
                diagonal &= i == j || M[i * n + j] == 0.0;
            }
        }
        double low;
        if (diagonal) { /* numpy's solve through OpenBLAS multiplies by the pivots' reciprocals */
            low = K[0] * (1.0 / M[0]);
            for (int i = 1; i < n; i++) {
                double v = K[i] * (1.0 / M[i * n + i]);
                low = v < low ? v : low;
            }
        } else {
            for (int j = 0; j < n; j++) { /* M = L L^T */
                double d = M[j * n + j];
                for (int k = 0; k < j; k++) {
                    d -= L[j * n + k] * L[j * n + k];
                }
                L[j * n + j] = sqrt(d > 0 ? d : 0);
                for (int i = j + 1; i < n; i++) {
                    double v = M[i * n + j];
                    for (int k = 0; k < j; k++) {
                        v -= L[i * n + k] * L[j * n + k];
                    }
                    L[i * n + j] = v / L[j * n + j];
                }
            }
            /* C = L^-1 diag(K) L^-T: columns of X = L^-1 diag(K), then C = X L^-T */
            double* X = C + n * n;
            for (int c = 0; c < n; c++) {
                for (int i = 0; i < n; i++) {
                    double v = i == c ? K[c] : 0.0;
                    for (int k = 0; k < i; k++) {
                        v -= L[i * n + k] * X[k * n + c];
                    }
                    X[i * n + c] = v / L[i * n + i];
                }
            }
            for (int r = 0; r < n; r++) { /* row r of C solves L C[r]^T = X[r]^T */
                for (int i = 0; i < n; i++) {
                    double v = X[r * n + i];
                    for (int k = 0; k < i; k++) {
                        v -= L[i * n + k] * C[r * n + k];
                    }
                    C[r * n + i] = v / L[i * n + i];
                }
            }
            for (int i = 0; i < n; i++) { /* symmetric up to rounding */
                for (int j = i + 1; j < n; j++) {
                    double v = 0.5 * (C[i * n + j] + C[j * n + i]);
                    C[i * n + j] = C[j * n + i] = v;
                }
            }
            low = min_eigenvalue(C, n, X);
        }
        free(L);
        free(C);
        double omega = sqrt(low > 1e-12 ? low : 1e-12);
        for (int i = 0; i < n; i++) {
            scales[i] = ANGLE_SCALE * omega;
            scales[n + i] = ANGLE_SCALE;
        }
        return PHS_OK;
    }
    case CLS_IDA_PBC: {
        int n = (int)g[0];
        for (int i = 0; i < n + 2; i++) {
            scales[i] = 1e-3;
        }
        return PHS_OK;
    }
    case CLS_POINT_MASS:
    case CLS_ROTARY_INERTIA:
    case CLS_SPRING:
    case CLS_TORSIONAL_SPRING:
        return PHS_OK;
    default:
        return PHS_BADARG;
    }
}

/* -- the public face (tests compare each class with its Python block) ------------------------ */
int phs_block_values(int cls, int npar, const double* par, int ngeom, const double* geom, int nout, double* out,
                     char* err, size_t err_size) {
    phs_block_sizes_t s;
    if (par == NULL || out == NULL || (ngeom && geom == NULL)) {
        return PHS_BADARG;
    }
    PHS_CHECK(phs_block_sizes(cls, geom, ngeom, &s, err, err_size));
    if (npar != s.npar || nout != s.nout) {
        phs_message(err, err_size, "%s: %d parameters and %d outputs, not %d and %d", phs_block_class_name(cls),
                    s.npar, s.nout, npar, nout);
        return PHS_BADARG;
    }
    PHS_CHECK(phs_block_check(cls, par, geom, phs_block_class_name(cls), err, err_size));
    return phs_block_compute(cls, par, geom, out);
}

int phs_block_scales(int cls, int npar, const double* par, int ngeom, const double* geom, int nmag,
                     const double* magnitudes, int nstates, double* scales, char* err, size_t err_size) {
    phs_block_sizes_t s;
    if (par == NULL || scales == NULL || (ngeom && geom == NULL) || (nmag && magnitudes == NULL)) {
        return PHS_BADARG;
    }
    PHS_CHECK(phs_block_sizes(cls, geom, ngeom, &s, err, err_size));
    if (npar != s.npar || nmag != s.nmag || nstates != s.nstates) {
        phs_message(err, err_size, "%s: %d parameters, %d magnitudes and %d states", phs_block_class_name(cls),
                    s.npar, s.nmag, s.nstates);
        return PHS_BADARG;
    }
    PHS_CHECK(phs_block_check(cls, par, geom, phs_block_class_name(cls), err, err_size));
    double* out = NULL;
    if (!PHS_ALLOC(out, s.nout)) {
        return PHS_NOMEM;
    }
    int status = phs_block_compute(cls, par, geom, out);
    if (status == PHS_OK) {
        status = phs_block_natural_scales(cls, par, geom, out, magnitudes, scales);
    }
    free(out);
    return status;
}
