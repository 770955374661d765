/* Evaluation of a model at a state: efforts, energy, rates, powers, the Jacobian program (see
 * phs_blocks/core/plan.py for its derivation) and the midpoint discrete gradient. */
#include "internal.h"

int phs_eval_new(const phs_model* M, phs_eval** out) {
    if (M == NULL || out == NULL) {
        return PHS_BADARG;
    }
    *out = NULL;
    phs_eval* ev = phs_calloc(1, sizeof *ev);
    if (ev == NULL) {
        return PHS_NOMEM;
    }
    ev->model = M;
    int n = M->n, ok = 1;
    ok &= PHS_ALLOC(ev->e, n) && PHS_ALLOC(ev->D, n) && PHS_ALLOC(ev->Re, n) && PHS_ALLOC(ev->yp, M->n_ports);
    ok &= PHS_ALLOC(ev->s, M->n_ports) && PHS_ALLOC(ev->bu, M->n_ports) && PHS_ALLOC(ev->u, M->m) != NULL;
    ok &= PHS_ALLOC(ev->hessv, M->n_de) && PHS_ALLOC(ev->dev, M->n_de) && PHS_ALLOC(ev->dyv, M->n_dy) != NULL;
    ok &= PHS_ALLOC(ev->cdyv, M->n_cdy) && PHS_ALLOC(ev->vk, M->n_kin) && PHS_ALLOC(ev->mv, M->n_kin) != NULL;
    ok &= PHS_ALLOC(ev->p_val, M->np) && PHS_ALLOC(ev->jval, M->n_df) && PHS_ALLOC(ev->jq, 2 * n) != NULL;
    ok &= PHS_ALLOC(ev->e_dg, n) && PHS_ALLOC(ev->xm, n) && PHS_ALLOC(ev->dg_weight, n) != NULL;
    ok &= PHS_ALLOC(ev->dg_f, n) != NULL;
    ok &= PHS_ALLOC(ev->ew, M->n_energy) && PHS_ALLOC(ev->pw, M->n_portg) && PHS_ALLOC(ev->dw, M->n_diss) != NULL;
    for (int g = 0; ok && g < M->n_energy; g++) {
        const phs_energy_group* G = &M->energy[g];
        phs_energy_work* W = &ev->ew[g];
        ok &= PHS_ALLOC(W->w, G->nb * G->nl) && PHS_ALLOC(W->h, G->nb) && PHS_ALLOC(W->grad, G->nb * G->nl) != NULL;
        ok &= PHS_ALLOC(W->hess, G->nb * G->nl * G->nl) && PHS_ALLOC(W->h0, G->nb) && PHS_ALLOC(W->h1, G->nb) != NULL;
    }
    for (int g = 0; ok && g < M->n_portg; g++) {
        const phs_port_group* G = &M->portg[g];
        phs_port_work* W = &ev->pw[g];
        ok &= PHS_ALLOC(W->w, G->nb * G->nl) && PHS_ALLOC(W->g, G->nb * G->nslots * G->n_own) != NULL;
        ok &= PHS_ALLOC(W->dg, G->nb * G->nslots * G->n_own * G->nl) != NULL;
    }
    for (int g = 0; ok && g < M->n_diss; g++) {
        const phs_dissipation_group* G = &M->diss[g];
        phs_dissipation_work* W = &ev->dw[g];
        ok &= PHS_ALLOC(W->w, G->nb * G->nl) && PHS_ALLOC(W->R, G->nb * G->na * G->na) != NULL;
        ok &= PHS_ALLOC(W->dR, G->nb * G->na * G->na * G->nl) != NULL;
    }
    if (!ok) {
        phs_eval_free(ev);
        return PHS_NOMEM;
    }
    for (int i = 0; i < n; i++) {
        ev->dg_weight[i] = 1.0;
    }
    *out = ev;
    return PHS_OK;
}

void phs_eval_free(phs_eval* ev) {
    if (ev == NULL) {
        return;
    }
    const phs_model* M = ev->model;
    free(ev->e);
    free(ev->D);
    free(ev->Re);
    free(ev->yp);
    free(ev->s);
    free(ev->bu);
    free(ev->u);
    free(ev->hessv);
    free(ev->dev);
    free(ev->dyv);
    free(ev->cdyv);
    free(ev->vk);
    free(ev->mv);
    free(ev->p_val);
    free(ev->jval);
    free(ev->jq);
    free(ev->e_dg);
    free(ev->xm);
    free(ev->dg_weight);
    free(ev->dg_f);
    for (int g = 0; ev->ew && g < M->n_energy; g++) {
        free(ev->ew[g].w);
        free(ev->ew[g].h);
        free(ev->ew[g].grad);
        free(ev->ew[g].hess);
        free(ev->ew[g].h0);
        free(ev->ew[g].h1);
    }
    for (int g = 0; ev->pw && g < M->n_portg; g++) {
        free(ev->pw[g].w);
        free(ev->pw[g].g);
        free(ev->pw[g].dg);
    }
    for (int g = 0; ev->dw && g < M->n_diss; g++) {
        free(ev->dw[g].w);
        free(ev->dw[g].R);
        free(ev->dw[g].dR);
    }
    free(ev->ew);
    free(ev->pw);
    free(ev->dw);
    free(ev);
}

static void gather(const int* idx, int count, const double* x, double* w) {
    for (int i = 0; i < count; i++) {
        w[i] = x[idx[i]];
    }
}

int phs_point(phs_eval* ev, const double* x, const double* u, double* f, double* H, double* p_sup, double* p_diss,
              int jac) {
    const phs_model* M = ev->model;
    int n = M->n;
    double energy = 0.0, acc;
    for (int i = 0; i < M->m; i++) {
        ev->u[i] = u[i];
    }
    /* efforts and energy */
    for (int i = 0; i < n; i++) {
        ev->D[i] = x[i] - M->x_rest[i];
    }
    phs_csr_matvec(&M->K, ev->D, ev->e);
    for (int i = 0; i < n; i++) {
        energy += ev->D[i] * ev->e[i];
    }
    energy *= 0.5;
    if (M->n_kin) {
        for (int a = 0; a < M->n_kin; a++) {
            ev->vk[a] = x[M->kin[a]];
            ev->e[M->kin[a]] = ev->vk[a];
        }
        phs_csr_matvec(&M->mass, ev->vk, ev->mv);
        acc = 0.0;
        for (int a = 0; a < M->n_kin; a++) {
            acc += ev->vk[a] * ev->mv[a];
        }
        energy += 0.5 * acc;
    }
    if (jac) {
        memset(ev->hessv, 0, (size_t)M->n_de * sizeof(double));
    }
    for (int g = 0; g < M->n_energy; g++) {
        const phs_energy_group* G = &M->energy[g];
        phs_energy_work* W = &ev->ew[g];
        gather(G->idx, G->nb * G->nl, x, W->w);
        int rc = G->fn(G->ctx, G->nb, G->npar, G->par, G->nl, W->w, W->h, W->grad, jac ? W->hess : NULL);
        if (rc) {
            return phs_kernel_status(ev, rc);
        }
        for (int b = 0; b < G->nb; b++) {
            energy += W->h[b];
            for (int l = 0; l < G->nl; l++) {
                ev->e[G->idx[b * G->nl + l]] += W->grad[b * G->nl + l];
            }
        }
        if (jac) {
            int count = G->nb * G->nl * G->nl;
            for (int p = 0; p < count; p++) {
                ev->hessv[G->hess_at[p]] += W->hess[p];
            }
        }
    }
    *H = energy;
    if (ev->override) {
        memcpy(ev->e, ev->e_dg, (size_t)n * sizeof(double));
    }
    /* port matrix, port outputs, sources */
    memcpy(ev->p_val, M->p_const, (size_t)M->np * sizeof(double));
    for (int g = 0; g < M->n_portg; g++) {
        const phs_port_group* G = &M->portg[g];
        phs_port_work* W = &ev->pw[g];
        gather(G->idx, G->nb * G->nl, x, W->w);
        int rc = G->fn(G->ctx, G->nb, G->npar, G->par, G->nl, G->n_own, W->w, W->g, jac ? W->dg : NULL);
        if (rc) {
            return phs_kernel_status(ev, rc);
        }
        for (int d = 0; d < G->ndyn; d++) {
            const phs_dynamic_port* P = &G->ports[d];
            for (int a = 0; a < P->nu; a++) {
                const double* gp = W->g + (P->used[a] * G->nslots + P->slot) * G->n_own;
                for (int o = 0; o < G->n_own; o++) {
                    ev->p_val[P->g_at[a * G->n_own + o]] += gp[o];
                }
            }
        }
    }
    memset(ev->yp, 0, (size_t)M->n_ports * sizeof(double));
    for (int p = 0; p < M->np; p++) {
        ev->yp[M->p_cols[p]] += ev->p_val[p] * ev->e[M->p_rows[p]];
    }
    phs_csr_matvec(&M->C, ev->yp, ev->s);
    phs_csr_matvec(&M->B, ev->u, ev->bu);
    acc = 0.0;
    for (int i = 0; i < M->n_ports; i++) {
        ev->s[i] += ev->bu[i];
        acc += ev->yp[i] * ev->bu[i];
    }
    *p_sup = acc; /* y . u = (B^T y_p) . u */
    phs_csr_matvec(&M->JR, ev->e, f);
    for (int p = 0; p < M->np; p++) {
        f[M->p_rows[p]] += ev->p_val[p] * ev->s[M->p_cols[p]];
    }
    phs_csr_matvec(&M->R, ev->e, ev->Re);
    for (int g = 0; g < M->n_diss; g++) {
        const phs_dissipation_group* G = &M->diss[g];
        phs_dissipation_work* W = &ev->dw[g];
        gather(G->idx, G->nb * G->nl, x, W->w);
        int rc = G->fn(G->ctx, G->nb, G->npar, G->par, G->na, G->nl, W->w, W->R, jac ? W->dR : NULL);
        if (rc) {
            return phs_kernel_status(ev, rc);
        }
        for (int b = 0; b < G->nb; b++) {
            const double* Rb = W->R + b * G->na * G->na;
            const int* acted = G->acted + b * G->na;
            for (int i = 0; i < G->na; i++) {
                acc = 0.0;
                for (int o = 0; o < G->na; o++) {
                    acc += Rb[i * G->na + o] * ev->e[acted[o]];
                }
                f[acted[i]] -= acc;
                ev->Re[acted[i]] += acc;
            }
        }
    }
    acc = 0.0;
    for (int i = 0; i < n; i++) {
        acc += ev->e[i] * ev->Re[i];
    }
    *p_diss = acc;
    if (!jac) {
        return PHS_OK;
    }
    /* -- the Jacobian program -- */
    for (int p = 0; p < M->n_de; p++) {
        ev->dev[p] = M->de_const[p] + ev->hessv[p];
    }
    memset(ev->dyv, 0, (size_t)M->n_dy * sizeof(double));
    for (int p = 0; p < M->n_pde; p++) {
        ev->dyv[M->pde_c[p]] += ev->p_val[M->pde_a[p]] * ev->dev[M->pde_b[p]];
    }
    for (int g = 0; g < M->n_portg; g++) {
        const phs_port_group* G = &M->portg[g];
        const phs_port_work* W = &ev->pw[g];
        for (int d = 0; d < G->ndyn; d++) {
            const phs_dynamic_port* P = &G->ports[d];
            for (int a = 0; a < P->nu; a++) {
                const double* dgp = W->dg + (P->used[a] * G->nslots + P->slot) * G->n_own * G->nl;
                for (int l = 0; l < G->nl; l++) {
                    acc = 0.0;
                    for (int o = 0; o < G->n_own; o++) {
                        acc += ev->e[P->own[a * G->n_own + o]] * dgp[o * G->nl + l];
                    }
                    ev->dyv[P->dy_at[a * G->nl + l]] += acc;
                }
            }
        }
    }
    memset(ev->cdyv, 0, (size_t)M->n_cdy * sizeof(double));
    for (int p = 0; p < M->n_cdyt; p++) {
        ev->cdyv[M->cdy_c[p]] += M->cdy_coef[p] * ev->dyv[M->cdy_b[p]];
    }
    memcpy(ev->jval, M->df_const, (size_t)M->n_df * sizeof(double));
    for (int p = 0; p < M->n_jrh; p++) {
        ev->jval[M->jrh_c[p]] += M->jrh_coef[p] * ev->hessv[M->jrh_b[p]];
    }
    for (int p = 0; p < M->n_pcdy; p++) {
        ev->jval[M->pcdy_c[p]] += ev->p_val[M->pcdy_a[p]] * ev->cdyv[M->pcdy_b[p]];
    }
    for (int g = 0; g < M->n_portg; g++) {
        const phs_port_group* G = &M->portg[g];
        const phs_port_work* W = &ev->pw[g];
        for (int d = 0; d < G->ndyn; d++) {
            const phs_dynamic_port* P = &G->ports[d];
            for (int a = 0; a < P->nu; a++) {
                const double* dgp = W->dg + (P->used[a] * G->nslots + P->slot) * G->n_own * G->nl;
                double sc = ev->s[P->column[a]];
                for (int o = 0; o < G->n_own; o++) {
                    for (int l = 0; l < G->nl; l++) {
                        ev->jval[P->ds_at[(a * G->n_own + o) * G->nl + l]] += dgp[o * G->nl + l] * sc;
                    }
                }
            }
        }
    }
    double* jq0 = ev->jq;
    double* jq1 = ev->jq + n;
    memset(ev->jq, 0, (size_t)(2 * n) * sizeof(double));
    for (int p = 0; p < M->n_dy; p++) {
        jq0[M->dy_cols[p]] += ev->dyv[p] * ev->bu[M->dy_rows[p]];
    }
    for (int p = 0; p < M->n_de; p++) {
        jq1[M->de_cols[p]] += 2.0 * ev->dev[p] * ev->Re[M->de_rows[p]];
    }
    for (int g = 0; g < M->n_diss; g++) { /* the acted states are velocities: d e[acted] = I */
        const phs_dissipation_group* G = &M->diss[g];
        const phs_dissipation_work* W = &ev->dw[g];
        int na = G->na, nl = G->nl;
        for (int b = 0; b < G->nb; b++) {
            const double* Rb = W->R + b * na * na;
            const double* dRb = W->dR + b * na * na * nl;
            const int* acted = G->acted + b * na;
            for (int i = 0; i < na; i++) {
                for (int o = 0; o < na; o++) {
                    ev->jval[G->R_at[(b * na + i) * na + o]] -= Rb[i * na + o];
                }
            }
            for (int i = 0; i < na; i++) {
                for (int l = 0; l < nl; l++) {
                    acc = 0.0;
                    for (int o = 0; o < na; o++) {
                        acc += dRb[(i * na + o) * nl + l] * ev->e[acted[o]];
                    }
                    ev->jval[G->dR_at[(b * na + i) * nl + l]] -= acc;
                    jq1[G->idx[b * nl + l]] += ev->e[acted[i]] * acc;
                }
            }
        }
    }
    return PHS_OK;
}

static int external_kernels_set(const phs_model* M) {
    for (int g = 0; g < M->n_energy; g++) {
        if (M->energy[g].fn == NULL) {
            return 0;
        }
    }
    for (int g = 0; g < M->n_portg; g++) {
        if (M->portg[g].fn == NULL) {
            return 0;
        }
    }
    for (int g = 0; g < M->n_diss; g++) {
        if (M->diss[g].fn == NULL) {
            return 0;
        }
    }
    return 1;
}

static int all_finite(const double* x, int n) {
    for (int i = 0; i < n; i++) {
        if (!isfinite(x[i])) {
            return 0;
        }
    }
    return 1;
}

int phs_eval_point(phs_eval* ev, const double* x, const double* u, double* f, double* H, double* p_supplied,
                   double* p_dissipated, int jac) {
    if (ev == NULL || x == NULL || (u == NULL && ev->model->m) || f == NULL || H == NULL || p_supplied == NULL ||
        p_dissipated == NULL) {
        return PHS_BADARG;
    }
    if (!external_kernels_set(ev->model)) {
        return PHS_BADARG;
    }
    static const double none[1] = {0.0};
    ev->njev += jac != 0;
    ev->nfev += 1;
    return phs_point(ev, x, u ? u : none, f, H, p_supplied, p_dissipated, jac);
}

int phs_eval_results(const phs_eval* ev, double* e, double* y_ports, double* Re, double* p_values) {
    if (ev == NULL) {
        return PHS_BADARG;
    }
    const phs_model* M = ev->model;
    if (e) {
        memcpy(e, ev->e, (size_t)M->n * sizeof(double));
    }
    if (y_ports) {
        memcpy(y_ports, ev->yp, (size_t)M->n_ports * sizeof(double));
    }
    if (Re) {
        memcpy(Re, ev->Re, (size_t)M->n * sizeof(double));
    }
    if (p_values) {
        memcpy(p_values, ev->p_val, (size_t)M->np * sizeof(double));
    }
    return PHS_OK;
}

int phs_eval_jacobian(const phs_eval* ev, double* df, double* dp_supplied, double* dp_dissipated) {
    if (ev == NULL) {
        return PHS_BADARG;
    }
    const phs_model* M = ev->model;
    if (df) {
        memcpy(df, ev->jval, (size_t)M->n_df * sizeof(double));
    }
    if (dp_supplied) {
        memcpy(dp_supplied, ev->jq, (size_t)M->n * sizeof(double));
    }
    if (dp_dissipated) {
        memcpy(dp_dissipated, ev->jq + M->n, (size_t)M->n * sizeof(double));
    }
    return PHS_OK;
}

int phs_observe(phs_eval* ev, int k, const double* X, double* e, double* H, double* y_ports) {
    if (ev == NULL || k < 0 || (k && X == NULL)) {
        return PHS_BADARG;
    }
    if (!external_kernels_set(ev->model)) {
        return PHS_BADARG;
    }
    const phs_model* M = ev->model;
    double* f = ev->dg_f;
    double* u = NULL;
    if (!PHS_ALLOC(u, M->m)) {
        return PHS_NOMEM;
    }
    int status = PHS_OK;
    for (int j = 0; j < k && status == PHS_OK; j++) {
        double h, ps, pd;
        status = phs_point(ev, X + (size_t)j * M->n, u, f, &h, &ps, &pd, 0);
        if (status == PHS_OK) {
            if (e) {
                memcpy(e + (size_t)j * M->n, ev->e, (size_t)M->n * sizeof(double));
            }
            if (H) {
                H[j] = h;
            }
            if (y_ports) {
                memcpy(y_ports + (size_t)j * M->n_ports, ev->yp, (size_t)M->n_ports * sizeof(double));
            }
        }
    }
    free(u);
    return status;
}

int phs_eval_dissipation_size(const phs_eval* ev) {
    int size = 0;
    for (int g = 0; g < ev->model->n_diss; g++) {
        const phs_dissipation_group* G = &ev->model->diss[g];
        size += G->nb * G->na * G->na;
    }
    return size;
}

int phs_eval_dissipation(phs_eval* ev, const double* x, double* R_values) {
    if (ev == NULL || x == NULL || !external_kernels_set(ev->model)) {
        return PHS_BADARG;
    }
    const phs_model* M = ev->model;
    int at = 0;
    for (int g = 0; g < M->n_diss; g++) {
        const phs_dissipation_group* G = &M->diss[g];
        phs_dissipation_work* W = &ev->dw[g];
        gather(G->idx, G->nb * G->nl, x, W->w);
        int rc = G->fn(G->ctx, G->nb, G->npar, G->par, G->na, G->nl, W->w, W->R, NULL);
        if (rc) {
            return phs_kernel_status(ev, rc);
        }
        int count = G->nb * G->na * G->na;
        memcpy(R_values + at, W->R, (size_t)count * sizeof(double));
        at += count;
    }
    return PHS_OK;
}

/* -- the discrete gradient ------------------------------------------------------------------ */
#define EPS 2.220446049250313e-16

int phs_dg_effort(phs_eval* ev, const double* x0, const double* x1) {
    const phs_model* M = ev->model;
    int n = M->n;
    for (int i = 0; i < n; i++) {
        ev->xm[i] = 0.5 * (x0[i] + x1[i]);
        ev->D[i] = ev->xm[i] - M->x_rest[i];
    }
    phs_csr_matvec(&M->K, ev->D, ev->e_dg);
    for (int i = 0; i < M->n_kin; i++) {
        ev->e_dg[M->kin[i]] = ev->xm[M->kin[i]];
    }
    for (int g = 0; g < M->n_energy; g++) {
        const phs_energy_group* G = &M->energy[g];
        phs_energy_work* W = &ev->ew[g];
        int nl = G->nl;
        gather(G->idx, G->nb * nl, x0, W->w);
        int rc0 = G->fn(G->ctx, G->nb, G->npar, G->par, nl, W->w, W->h0, W->grad, NULL);
        if (rc0) {
            return phs_kernel_status(ev, rc0);
        }
        gather(G->idx, G->nb * nl, x1, W->w);
        int rc1 = G->fn(G->ctx, G->nb, G->npar, G->par, nl, W->w, W->h1, W->grad, NULL);
        if (rc1) {
            return phs_kernel_status(ev, rc1);
        }
        gather(G->idx, G->nb * nl, ev->xm, W->w);
        int rc = G->fn(G->ctx, G->nb, G->npar, G->par, nl, W->w, W->h, W->grad, NULL);
        if (rc) {
            return phs_kernel_status(ev, rc);
        }
        for (int b = 0; b < G->nb; b++) {
            const int* idx = G->idx + b * nl;
            double num = W->h1[b] - W->h0[b]; /* H_b(x1) - H_b(x0) - grad(xm) . dx */
            double den = 0.0, c;
            for (int l = 0; l < nl; l++) {
                double dw = x1[idx[l]] - x0[idx[l]];
                num -= W->grad[b * nl + l] * dw;
                den += ev->dg_weight[idx[l]] * dw * dw;
            }
            /* a mismatch at the rounding level of the energies themselves is no signal */
            if (den > 0 && fabs(num) > 8 * EPS * (fabs(W->h0[b]) + fabs(W->h1[b]))) {
                c = num / den;
            } else {
                c = 0.0;
            }
            for (int l = 0; l < nl; l++) {
                int i = idx[l];
                ev->e_dg[i] += W->grad[b * nl + l] + c * ev->dg_weight[i] * (x1[i] - x0[i]);
            }
        }
    }
    return PHS_OK;
}

static void set_weight(phs_eval* ev, const double* weight) {
    for (int i = 0; i < ev->model->n; i++) {
        ev->dg_weight[i] = weight ? weight[i] : 1.0;
    }
}

int phs_eval_discrete_gradient(phs_eval* ev, const double* x0, const double* x1, const double* weight,
                               double* e_dg) {
    if (ev == NULL || x0 == NULL || x1 == NULL || e_dg == NULL || !external_kernels_set(ev->model)) {
        return PHS_BADARG;
    }
    set_weight(ev, weight);
    PHS_CHECK(phs_dg_effort(ev, x0, x1));
    memcpy(e_dg, ev->e_dg, (size_t)ev->model->n * sizeof(double));
    return PHS_OK;
}

int phs_eval_dg_rhs(phs_eval* ev, const double* x0, const double* x1, const double* weight, const double* u,
                    double* f, double* p_supplied, double* p_dissipated) {
    if (ev == NULL || x0 == NULL || x1 == NULL || f == NULL || !external_kernels_set(ev->model)) {
        return PHS_BADARG;
    }
    static const double none[1] = {0.0};
    double H;
    set_weight(ev, weight);
    PHS_CHECK(phs_dg_effort(ev, x0, x1));
    ev->override = 1;
    int status = phs_point(ev, ev->xm, u ? u : none, f, &H, p_supplied, p_dissipated, 0);
    ev->override = 0;
    return status == PHS_OK && !all_finite(f, ev->model->n) ? PHS_FAILED : status;
}
