# cython: language_level=3, boundscheck=False, wraparound=False, cdivision=True, initializedcheck=False
"""Compiled Radau IIA and the compiled evaluation of a plan (built at install, no run-time JIT).

The algorithm is :mod:`phs_blocks.simulate.radau`'s, line by line (simplified Newton on the
eigen-decomposed collocation system, RADAU5's Newton acceptance and refined error estimate,
scipy's step-size controller), with the linear algebra in banded LAPACK: the Newton matrices
``(mu/h) E - J`` are stored in band form after a bandwidth-reducing ordering chosen by the
caller, and the quadrature components (the energy audit: rows ``q' = p(x)``, which nothing
reads back) are kept out of the LU and solved by substitution.

Two problems can be integrated: :class:`PlanProblem`, the descriptor form of an
:class:`~phs_blocks.core.plan.EvaluationPlan` with compiled block kernels and piecewise
inputs (the product's path, no Python in the loop), and :class:`PyProblem`, any ``E y' = f(t, y)``
given by Python callables (for testing the integrator on problems with known solutions).

This module imports nothing from the package (so a renamed copy inside an FMU loads it).
"""

import numpy as np

from libc.math cimport fabs, isfinite, nextafter, pow, sin, sqrt, INFINITY, NAN, isnan
from libc.string cimport memcpy, memset
from cpython.pycapsule cimport PyCapsule_GetPointer

ctypedef int (*energy_fn)(int, int, const double*, int, const double*, double*, double*, double*) noexcept nogil
ctypedef int (*ports_fn)(int, int, const double*, int, int, const double*, double*, double*) noexcept nogil
ctypedef int (*dissipation_fn)(int, int, const double*, int, int, const double*, double*, double*) noexcept nogil

cdef enum:
    OK = 0
    FAILED = 1      # evaluation outside the model's domain or not finite
    UNDERFLOW = 2   # step size underflow
    NONFINITE = 3   # a non-finite step size or bound

cdef int NEWTON_MAXITER = 7
cdef double MIN_FACTOR = 0.2
cdef double MAX_FACTOR = 10.0
cdef double EPS = np.finfo(float).eps

STATUS = {OK: "ok", FAILED: "evaluation failed", UNDERFLOW: "step size underflow", NONFINITE: "non-finite step"}


def _intp(a):
    return np.array(a, dtype=np.intp, order="C")  # a writable copy: memoryviews need one


def _band_layout(problem, perm):
    """The band LU's layout of ``problem`` under the ordering ``perm``: ``(perm, iperm, kl, ku,
    ldab, jpos, epos)``; entry (i, j) of the reordered matrix sits at
    ``ab[kl + ku + i - j + j * ldab]`` of the column-major (ldab, n) band array, and ``jpos`` /
    ``epos`` are those positions of the Jacobian's and the mass matrix's entries."""
    perm = _intp(perm)
    ip = np.empty(perm.size, dtype=np.intp)
    ip[perm] = np.arange(perm.size)
    jr, jc, mr, mc = problem.pattern()
    rows = np.concatenate([ip[jr], ip[mr]])
    cols = np.concatenate([ip[jc], ip[mc]])
    kl = int(max(0, (rows - cols).max(initial=0)))
    ku = int(max(0, (cols - rows).max(initial=0)))
    ldab = 2 * kl + ku + 1
    return (perm, ip, kl, ku, ldab, _intp(kl + ku + ip[jr] - ip[jc] + ip[jc] * ldab),
            _intp(kl + ku + ip[mr] - ip[mc] + ip[mc] * ldab))


def _f64(a):
    return np.array(a, dtype=np.float64, order="C")


cdef void _copy1(double[::1] dst, double[::1] src):
    dst[:] = src


cdef void _copy2(double[:, ::1] dst, double[:, ::1] src):
    dst[:, :] = src


# ---------------------------------------------------------------------------------------------
# Problems
# ---------------------------------------------------------------------------------------------
cdef class Problem:
    """``E y' = f(t, y)`` with ``y = [x (n); q (nq)]``: the LU part ``x`` and quadratures ``q``
    (``q' = p(x)``, identity mass, nothing depends on ``q``). The Jacobian of the ``x`` rows is
    stored on a fixed pattern (``jac_rows``, ``jac_cols``); ``jq`` holds ``dp/dx``."""

    cdef readonly int n, nq, N
    cdef readonly Py_ssize_t[::1] jac_rows, jac_cols, mass_rows, mass_cols
    cdef double[::1] jval
    cdef double[::1] mass_vals
    cdef double[:, ::1] jq
    cdef public long nfev, njev

    cdef int fun(self, int k, const double* t, const double* Y, double* F) except -1:
        return FAILED

    cdef int jac(self, double t, const double* y) except -1:
        return FAILED

    def pattern(self):
        """``(jac_rows, jac_cols, mass_rows, mass_cols)`` as numpy arrays."""
        return (np.asarray(self.jac_rows), np.asarray(self.jac_cols),
                np.asarray(self.mass_rows), np.asarray(self.mass_cols))


cdef class PyProblem(Problem):
    """``E y' = fun(t, Y)`` from Python: ``fun(t (k,), Y (k, n)) -> F (k, n)``,
    ``jac(t, y) -> (n, n)`` dense, ``mass`` dense ``(n, n)`` (no quadratures)."""

    cdef object _fun, _jac

    def __init__(self, fun, jac, mass):
        mass = np.asarray(mass, float)
        n = mass.shape[0]
        self.n, self.nq, self.N = n, 0, n
        rows, cols = np.divmod(np.arange(n * n), n)
        self.jac_rows, self.jac_cols = _intp(rows), _intp(cols)
        mr, mc = np.nonzero(mass)
        self.mass_rows, self.mass_cols, self.mass_vals = _intp(mr), _intp(mc), _f64(mass[mr, mc])
        self.jval = np.zeros(n * n)
        self.jq = np.zeros((0, n))
        self._fun, self._jac = fun, jac

    cdef int fun(self, int k, const double* t, const double* Y, double* F) except -1:
        cdef Py_ssize_t i
        T = np.array(<double[:k]> t)
        Yv = np.array(<double[:k, :self.N]> Y)
        self.nfev += k
        try:
            out = np.asarray(self._fun(T, Yv), float).reshape(k, self.N)
        except FloatingPointError:
            return FAILED
        cdef double[:, ::1] o = np.ascontiguousarray(out)
        memcpy(F, &o[0, 0], k * self.N * sizeof(double))
        for i in range(k * self.N):
            if not isfinite(F[i]):
                return FAILED
        return OK

    cdef int jac(self, double t, const double* y) except -1:
        self.njev += 1
        J = np.ascontiguousarray(self._jac(t, np.array(<double[:self.N]> y)), dtype=float).ravel()
        cdef double[::1] v = J
        memcpy(&self.jval[0], &v[0], self.N * self.N * sizeof(double))
        return OK


cdef class EnergyKernel:
    cdef energy_fn fn
    cdef int nb, nl, npar
    cdef double[:, ::1] par, w, grad
    cdef double[::1] h, hess
    cdef Py_ssize_t[:, ::1] idx
    cdef Py_ssize_t[::1] hess_at


cdef class DynPort:
    cdef int slot, nu
    cdef Py_ssize_t[::1] used, column
    cdef Py_ssize_t[:, ::1] own, g_at, dy_at, ds_at


cdef class PortKernel:
    cdef ports_fn fn
    cdef int nb, nl, npar, n_own, nslots
    cdef double[:, ::1] par, w
    cdef double[::1] g, dg
    cdef Py_ssize_t[:, ::1] idx
    cdef list ports


cdef class DissKernel:
    cdef dissipation_fn fn
    cdef int nb, na, nl, npar
    cdef double[:, ::1] par, w
    cdef double[::1] R, dR
    cdef Py_ssize_t[:, ::1] acted, idx, R_at, dR_at


cdef class CSR:
    cdef Py_ssize_t[::1] indptr, indices
    cdef double[::1] data
    cdef int rows

    def __init__(self, matrix):
        self.indptr, self.indices, self.data = _intp(matrix.indptr), _intp(matrix.indices), _f64(matrix.data)
        self.rows = matrix.shape[0]

    cdef inline void matvec(self, const double* x, double* out) noexcept nogil:
        """``out = A x``."""
        cdef Py_ssize_t i, p
        cdef double acc
        for i in range(self.rows):
            acc = 0.0
            for p in range(self.indptr[i], self.indptr[i + 1]):
                acc = acc + self.data[p] * x[self.indices[p]]
            out[i] = acc


cdef class PlanProblem(Problem):
    """The descriptor form of an evaluation plan plus the two energy quadratures
    (``E_supplied' = y . u``, ``E_dissipated' = e . R e``), all in compiled code.

    Built from the numpy arrays of a plan by ``phs_blocks.simulate.compiled``; inputs are set per
    segment as pieces ``u_i(t) = c0 + c1 (t - t0) + amp sin(omega t + phase)``.
    """

    cdef int m, n_ports, n_kin
    cdef double[::1] x_rest, p_const, p_val
    cdef Py_ssize_t[::1] kin, p_rows, p_cols
    cdef CSR K, JR, R, C, B, mass
    cdef list energy, ports, damping
    # Jacobian program
    cdef double[::1] de_const, df_const, cdy_coef, jrh_coef
    cdef Py_ssize_t[::1] de_rows, de_cols, dy_rows, dy_cols
    cdef Py_ssize_t[::1] pde_a, pde_b, pde_c, cdy_b, cdy_c, jrh_b, jrh_c, pcdy_a, pcdy_b, pcdy_c
    cdef int n_cdy
    # inputs
    cdef double[:, ::1] pieces
    # work
    cdef double[::1] e, D, yp, s, u, bu, Re, hessv, dev, dyv, cdyv, vk, mv
    # the discrete gradient (efforts replacing e in point() while override is set)
    cdef bint override
    cdef double[::1] e_dg, xm, dg_weight, dg_f
    cdef list dg_h0, dg_h1

    def __init__(self, d):
        """``d``: the plan as a mapping of arrays (see ``phs_blocks.simulate.compiled.plan_arrays``)."""
        cdef EnergyKernel ek
        cdef PortKernel pk
        cdef DynPort dp
        n = d["n"]
        self.n, self.nq, self.N = n, 2, n + 2
        self.m, self.n_ports = d["m"], d["n_ports"]
        self.x_rest = _f64(d["x_rest"])
        self.kin = _intp(d["kinetic"])
        self.n_kin = self.kin.shape[0]
        self.K, self.JR, self.R, self.C, self.B, self.mass = (
            CSR(d["K"]), CSR(d["JR"]), CSR(d["R"]), CSR(d["C"]), CSR(d["B"]), CSR(d["mass"]))
        self.p_rows, self.p_cols, self.p_const = _intp(d["p_rows"]), _intp(d["p_cols"]), _f64(d["p_const"])
        self.p_val = np.zeros(self.p_const.shape[0])
        self.energy = []
        for g in d["energy"]:
            ek = EnergyKernel()
            ek.fn = <energy_fn>PyCapsule_GetPointer(g["capsule"], "phs_energy_fn")
            ek.par = _f64(g["par"])
            ek.idx = _intp(g["idx"])
            ek.nb, ek.nl, ek.npar = ek.idx.shape[0], ek.idx.shape[1], ek.par.shape[1]
            ek.hess_at = _intp(np.ravel(g["hess_at"]))
            ek.w, ek.grad = np.zeros((ek.nb, ek.nl)), np.zeros((ek.nb, ek.nl))
            ek.h, ek.hess = np.zeros(ek.nb), np.zeros(ek.nb * ek.nl * ek.nl)
            self.energy.append(ek)
        self.ports = []
        for g in d["ports"]:
            pk = PortKernel()
            pk.fn = <ports_fn>PyCapsule_GetPointer(g["capsule"], "phs_ports_fn")
            pk.par = _f64(g["par"])
            pk.idx = _intp(g["idx"])
            pk.nb, pk.nl, pk.npar = pk.idx.shape[0], pk.idx.shape[1], pk.par.shape[1]
            pk.n_own, pk.nslots = g["n_own"], g["n_slots"]
            pk.w = np.zeros((pk.nb, pk.nl))
            pk.g = np.zeros(pk.nb * pk.nslots * pk.n_own)
            pk.dg = np.zeros(pk.nb * pk.nslots * pk.n_own * pk.nl)
            pk.ports = []
            for q in g["dynamic"]:
                dp = DynPort()
                dp.slot = q["slot"]
                dp.used, dp.column = _intp(q["used"]), _intp(q["column"])
                dp.nu = dp.used.shape[0]
                dp.own, dp.g_at, dp.dy_at = _intp(q["own"]), _intp(q["g_at"]), _intp(q["dy_at"])
                dp.ds_at = _intp(np.reshape(q["ds_at"], (dp.nu, -1)))
                pk.ports.append(dp)
            self.ports.append(pk)
        cdef DissKernel dk
        self.damping = []
        for g in d["dissipation"]:
            dk = DissKernel()
            dk.fn = <dissipation_fn>PyCapsule_GetPointer(g["capsule"], "phs_dissipation_fn")
            dk.par = _f64(g["par"])
            dk.acted, dk.idx = _intp(g["acted"]), _intp(g["idx"])
            dk.nb, dk.na, dk.nl, dk.npar = dk.idx.shape[0], dk.acted.shape[1], dk.idx.shape[1], dk.par.shape[1]
            dk.R_at = _intp(np.reshape(g["R_at"], (dk.nb, -1)))
            dk.dR_at = _intp(np.reshape(g["dR_at"], (dk.nb, -1)))
            dk.w = np.zeros((dk.nb, dk.nl))
            dk.R = np.zeros(dk.nb * dk.na * dk.na)
            dk.dR = np.zeros(dk.nb * dk.na * dk.na * dk.nl)
            self.damping.append(dk)
        self.de_rows, self.de_cols, self.de_const = _intp(d["de_rows"]), _intp(d["de_cols"]), _f64(d["de_const"])
        self.dy_rows, self.dy_cols = _intp(d["dy_rows"]), _intp(d["dy_cols"])
        self.pde_a, self.pde_b, self.pde_c = _intp(d["pde_a"]), _intp(d["pde_b"]), _intp(d["pde_c"])
        self.cdy_coef, self.cdy_b, self.cdy_c = _f64(d["cdy_coef"]), _intp(d["cdy_b"]), _intp(d["cdy_c"])
        self.n_cdy = d["n_cdy"]
        self.jac_rows, self.jac_cols, self.df_const = _intp(d["df_rows"]), _intp(d["df_cols"]), _f64(d["df_const"])
        self.jrh_coef, self.jrh_b, self.jrh_c = _f64(d["jrh_coef"]), _intp(d["jrh_b"]), _intp(d["jrh_c"])
        self.pcdy_a, self.pcdy_b, self.pcdy_c = _intp(d["pcdy_a"]), _intp(d["pcdy_b"]), _intp(d["pcdy_c"])
        self.mass_rows, self.mass_cols, self.mass_vals = (
            _intp(d["E_rows"]), _intp(d["E_cols"]), _f64(d["E_vals"]))
        self.jval = np.zeros(self.jac_rows.shape[0])
        self.jq = np.zeros((2, n))
        self.pieces = np.zeros((self.m, 6))
        self.e, self.D, self.Re = np.zeros(n), np.zeros(n), np.zeros(n)
        self.yp, self.s, self.bu = np.zeros(self.n_ports), np.zeros(self.n_ports), np.zeros(self.n_ports)
        self.u = np.zeros(self.m)
        self.hessv, self.dev = np.zeros(self.de_rows.shape[0]), np.zeros(self.de_rows.shape[0])
        self.dyv = np.zeros(self.dy_rows.shape[0])
        self.cdyv = np.zeros(self.n_cdy)
        self.vk, self.mv = np.zeros(self.n_kin), np.zeros(self.n_kin)
        self.override = False
        self.e_dg, self.xm, self.dg_f = np.zeros(n), np.zeros(n), np.zeros(n)
        self.dg_weight = np.ones(n)
        self.dg_h0 = [np.zeros(ek.nb) for ek in self.energy]
        self.dg_h1 = [np.zeros(ek.nb) for ek in self.energy]

    def set_pieces(self, pieces):
        """Inputs on the coming segment: ``(m, 6)`` rows ``(c0, c1, t0, amp, omega, phase)``."""
        cdef double[:, ::1] p = _f64(np.reshape(pieces, (self.m, 6)))
        self.pieces[:, :] = p

    cdef int point(self, double t, const double* x, double* f, double* H, double* p_sup, double* p_diss,
                   bint jac) noexcept:
        """Everything at one state: ``f``, ``H``, the two powers and, with ``jac``, the Jacobian
        program (``jval``, ``jq``). Kernel outputs stay in the kernels' work arrays."""
        cdef Py_ssize_t i, j, p, b, o, l, a, col, r
        cdef int n = self.n
        cdef double energy = 0.0, acc, sc
        cdef EnergyKernel ek
        cdef PortKernel pk
        cdef DynPort dp
        cdef double* gp
        cdef double* dgp
        # inputs
        for i in range(self.m):
            self.u[i] = (self.pieces[i, 0] + self.pieces[i, 1] * (t - self.pieces[i, 2])
                         + self.pieces[i, 3] * sin(self.pieces[i, 4] * t + self.pieces[i, 5]))
        # efforts and energy
        for i in range(n):
            self.D[i] = x[i] - self.x_rest[i]
        self.K.matvec(&self.D[0], &self.e[0])
        for i in range(n):
            energy += self.D[i] * self.e[i]
        energy *= 0.5
        if self.n_kin:
            for a in range(self.n_kin):
                self.vk[a] = x[self.kin[a]]
                self.e[self.kin[a]] = self.vk[a]
            self.mass.matvec(&self.vk[0], &self.mv[0])
            acc = 0.0
            for a in range(self.n_kin):
                acc += self.vk[a] * self.mv[a]
            energy += 0.5 * acc
        if jac:
            memset(&self.hessv[0], 0, self.hessv.shape[0] * sizeof(double))
        energy_list = self.energy
        port_list = self.ports
        for j in range(len(energy_list)):
            ek = <EnergyKernel>energy_list[j]
            for b in range(ek.nb):
                for l in range(ek.nl):
                    ek.w[b, l] = x[ek.idx[b, l]]
            if ek.fn(ek.nb, ek.npar, &ek.par[0, 0], ek.nl, &ek.w[0, 0], &ek.h[0], &ek.grad[0, 0],
                     &ek.hess[0] if jac else NULL):
                return FAILED
            for b in range(ek.nb):
                energy += ek.h[b]
                for l in range(ek.nl):
                    self.e[ek.idx[b, l]] += ek.grad[b, l]
            if jac:
                for p in range(ek.hess_at.shape[0]):
                    self.hessv[ek.hess_at[p]] += ek.hess[p]
        H[0] = energy
        if self.override:
            memcpy(&self.e[0], &self.e_dg[0], n * sizeof(double))
        # port matrix, port outputs, sources
        memcpy(&self.p_val[0], &self.p_const[0], self.p_val.shape[0] * sizeof(double))
        for j in range(len(port_list)):
            pk = <PortKernel>port_list[j]
            for b in range(pk.nb):
                for l in range(pk.nl):
                    pk.w[b, l] = x[pk.idx[b, l]]
            if pk.fn(pk.nb, pk.npar, &pk.par[0, 0], pk.nl, pk.n_own, &pk.w[0, 0], &pk.g[0],
                     &pk.dg[0] if jac else NULL):
                return FAILED
            for i in range(len(pk.ports)):
                dp = <DynPort>pk.ports[i]
                for a in range(dp.nu):
                    gp = &pk.g[(dp.used[a] * pk.nslots + dp.slot) * pk.n_own]
                    for o in range(pk.n_own):
                        self.p_val[dp.g_at[a, o]] += gp[o]
        memset(&self.yp[0], 0, self.n_ports * sizeof(double))
        for p in range(self.p_val.shape[0]):
            self.yp[self.p_cols[p]] += self.p_val[p] * self.e[self.p_rows[p]]
        self.C.matvec(&self.yp[0], &self.s[0])
        self.B.matvec(&self.u[0], &self.bu[0])
        acc = 0.0
        for i in range(self.n_ports):
            self.s[i] += self.bu[i]
            acc += self.yp[i] * self.bu[i]
        p_sup[0] = acc  # y . u = (B^T y_p) . u
        self.JR.matvec(&self.e[0], f)
        for p in range(self.p_val.shape[0]):
            f[self.p_rows[p]] += self.p_val[p] * self.s[self.p_cols[p]]
        self.R.matvec(&self.e[0], &self.Re[0])
        cdef DissKernel dk
        cdef double* Rb
        damping_list = self.damping
        for j in range(len(damping_list)):
            dk = <DissKernel>damping_list[j]
            for b in range(dk.nb):
                for l in range(dk.nl):
                    dk.w[b, l] = x[dk.idx[b, l]]
            if dk.fn(dk.nb, dk.npar, &dk.par[0, 0], dk.na, dk.nl, &dk.w[0, 0], &dk.R[0], &dk.dR[0] if jac else NULL):
                return FAILED
            for b in range(dk.nb):
                Rb = &dk.R[b * dk.na * dk.na]
                for i in range(dk.na):
                    acc = 0.0
                    for o in range(dk.na):
                        acc += Rb[i * dk.na + o] * self.e[dk.acted[b, o]]
                    f[dk.acted[b, i]] -= acc
                    self.Re[dk.acted[b, i]] += acc
        acc = 0.0
        for i in range(n):
            acc += self.e[i] * self.Re[i]
        p_diss[0] = acc
        if not jac:
            return OK
        # -- the Jacobian program (phs_blocks/core/plan.py) --
        for p in range(self.dev.shape[0]):
            self.dev[p] = self.de_const[p] + self.hessv[p]
        memset(&self.dyv[0], 0, self.dyv.shape[0] * sizeof(double))
        for p in range(self.pde_c.shape[0]):
            self.dyv[self.pde_c[p]] += self.p_val[self.pde_a[p]] * self.dev[self.pde_b[p]]
        for j in range(len(port_list)):
            pk = <PortKernel>port_list[j]
            for i in range(len(pk.ports)):
                dp = <DynPort>pk.ports[i]
                for a in range(dp.nu):
                    dgp = &pk.dg[(dp.used[a] * pk.nslots + dp.slot) * pk.n_own * pk.nl]
                    for l in range(pk.nl):
                        acc = 0.0
                        for o in range(pk.n_own):
                            acc += self.e[dp.own[a, o]] * dgp[o * pk.nl + l]
                        self.dyv[dp.dy_at[a, l]] += acc
        memset(&self.cdyv[0], 0, self.n_cdy * sizeof(double))
        for p in range(self.cdy_c.shape[0]):
            self.cdyv[self.cdy_c[p]] += self.cdy_coef[p] * self.dyv[self.cdy_b[p]]
        memcpy(&self.jval[0], &self.df_const[0], self.jval.shape[0] * sizeof(double))
        for p in range(self.jrh_c.shape[0]):
            self.jval[self.jrh_c[p]] += self.jrh_coef[p] * self.hessv[self.jrh_b[p]]
        for p in range(self.pcdy_c.shape[0]):
            self.jval[self.pcdy_c[p]] += self.p_val[self.pcdy_a[p]] * self.cdyv[self.pcdy_b[p]]
        for j in range(len(port_list)):
            pk = <PortKernel>port_list[j]
            for i in range(len(pk.ports)):
                dp = <DynPort>pk.ports[i]
                for a in range(dp.nu):
                    dgp = &pk.dg[(dp.used[a] * pk.nslots + dp.slot) * pk.n_own * pk.nl]
                    sc = self.s[dp.column[a]]
                    for o in range(pk.n_own):
                        for l in range(pk.nl):
                            self.jval[dp.ds_at[a, o * pk.nl + l]] += dgp[o * pk.nl + l] * sc
        memset(&self.jq[0, 0], 0, 2 * n * sizeof(double))
        for p in range(self.dyv.shape[0]):
            self.jq[0, self.dy_cols[p]] += self.dyv[p] * self.bu[self.dy_rows[p]]
        for p in range(self.dev.shape[0]):
            self.jq[1, self.de_cols[p]] += 2.0 * self.dev[p] * self.Re[self.de_rows[p]]
        cdef double* dRb
        cdef Py_ssize_t m
        for j in range(len(damping_list)):  # the acted states are velocities: d e[acted] = I
            dk = <DissKernel>damping_list[j]
            for b in range(dk.nb):
                Rb = &dk.R[b * dk.na * dk.na]
                dRb = &dk.dR[b * dk.na * dk.na * dk.nl]
                for i in range(dk.na):
                    for o in range(dk.na):
                        self.jval[dk.R_at[b, i * dk.na + o]] -= Rb[i * dk.na + o]
                for i in range(dk.na):
                    for l in range(dk.nl):
                        acc = 0.0
                        for o in range(dk.na):
                            acc += dRb[(i * dk.na + o) * dk.nl + l] * self.e[dk.acted[b, o]]
                        self.jval[dk.dR_at[b, i * dk.nl + l]] -= acc
                        self.jq[1, dk.idx[b, l]] += self.e[dk.acted[b, i]] * acc
        return OK

    cdef int fun(self, int k, const double* t, const double* Y, double* F) except -1:
        cdef int j, i, N = self.N, n = self.n
        cdef double H
        self.nfev += k
        for j in range(k):
            if self.point(t[j], Y + j * N, F + j * N, &H, F + j * N + n, F + j * N + n + 1, False):
                return FAILED
            for i in range(N):
                if not isfinite(F[j * N + i]):
                    return FAILED
        return OK

    cdef int jac(self, double t, const double* y) except -1:
        cdef double H, ps, pd
        self.njev += 1
        cdef double[::1] f = np.empty(self.n)
        if self.point(t, y, &f[0], &H, &ps, &pd, True):
            return FAILED
        return OK

    def evaluate(self, double t, x, bint jacobian=False):
        """``(f, H, p_supplied, p_dissipated, e)`` at a descriptor state ``x (n,)`` with the
        inputs of the current pieces; with ``jacobian`` also ``(df values, d p_supplied, d p_dissipated)``."""
        cdef double[::1] xv = _f64(x)
        cdef double[::1] f = np.empty(self.n)
        cdef double H, ps, pd
        if self.point(t, &xv[0], &f[0], &H, &ps, &pd, jacobian):
            raise FloatingPointError("state outside the model's domain")
        out = (np.asarray(f), H, ps, pd, np.array(self.e))
        if jacobian:
            out += (np.array(self.jval), np.array(self.jq[0]), np.array(self.jq[1]))
        return out

    def observe(self, x):
        """Efforts, energy and port outputs ``y_p`` at a descriptor state (inputs do not enter)."""
        cdef double[::1] xv = _f64(x)
        cdef double[::1] f = np.empty(self.n)
        cdef double H, ps, pd
        if self.point(0.0, &xv[0], &f[0], &H, &ps, &pd, False):
            raise FloatingPointError("state outside the model's domain")
        return np.array(self.e), H, np.array(self.yp)


    def set_dg_weight(self, weight):
        """The metric of the discrete gradient's correction (``1 / scale**2`` per state)."""
        _copy1(self.dg_weight, _f64(weight))

    cdef int dg_effort(self, const double* x0, const double* x1) noexcept:
        """The midpoint discrete gradient (Gonzalez) into ``e_dg`` and the midpoint into ``xm``:
        exact for the quadratic and kinetic energies, per nonlinear block the gradient at the
        midpoint plus the correction along the step that makes ``e_dg . dx = H(x1) - H(x0)``."""
        cdef Py_ssize_t i, j, b, l, g
        cdef int n = self.n
        cdef double num, den, dw, c, h0, h1
        cdef EnergyKernel ek
        cdef double[::1] hb, hb1
        for i in range(n):
            self.xm[i] = 0.5 * (x0[i] + x1[i])
            self.D[i] = self.xm[i] - self.x_rest[i]
        self.K.matvec(&self.D[0], &self.e_dg[0])
        for i in range(self.n_kin):
            self.e_dg[self.kin[i]] = self.xm[self.kin[i]]
        energy_list = self.energy
        for j in range(len(energy_list)):
            ek = <EnergyKernel>energy_list[j]
            hb, hb1 = self.dg_h0[j], self.dg_h1[j]
            for b in range(ek.nb):
                for l in range(ek.nl):
                    ek.w[b, l] = x0[ek.idx[b, l]]
            if ek.fn(ek.nb, ek.npar, &ek.par[0, 0], ek.nl, &ek.w[0, 0], &hb[0], &ek.grad[0, 0], NULL):
                return FAILED
            for b in range(ek.nb):
                for l in range(ek.nl):
                    ek.w[b, l] = x1[ek.idx[b, l]]
            if ek.fn(ek.nb, ek.npar, &ek.par[0, 0], ek.nl, &ek.w[0, 0], &hb1[0], &ek.grad[0, 0], NULL):
                return FAILED
            for b in range(ek.nb):
                for l in range(ek.nl):
                    ek.w[b, l] = self.xm[ek.idx[b, l]]
            if ek.fn(ek.nb, ek.npar, &ek.par[0, 0], ek.nl, &ek.w[0, 0], &ek.h[0], &ek.grad[0, 0], NULL):
                return FAILED
            for b in range(ek.nb):
                num = hb1[b] - hb[b]  # H_b(x1) - H_b(x0) - grad(xm) . dx
                den = 0.0
                for l in range(ek.nl):
                    dw = x1[ek.idx[b, l]] - x0[ek.idx[b, l]]
                    num -= ek.grad[b, l] * dw
                    den += self.dg_weight[ek.idx[b, l]] * dw * dw
                # a mismatch at the rounding level of the energies themselves is no signal
                if den > 0 and fabs(num) > 8 * EPS * (fabs(hb[b]) + fabs(hb1[b])):
                    c = num / den
                else:
                    c = 0.0
                for l in range(ek.nl):
                    i = ek.idx[b, l]
                    self.e_dg[i] += ek.grad[b, l] + c * self.dg_weight[i] * (x1[i] - x0[i])
        return OK

    def dg(self, double t, x0, x1):
        """The discrete-gradient right-hand side of a step from ``x0`` to ``x1`` at its midpoint
        time ``t``: ``f = (J - R(xm)) e_dg + P(xm) (C P(xm)^T e_dg + B u(t))``, and the powers
        ``y . u`` and ``e_dg . R(xm) e_dg`` at the discrete efforts. Returns ``(f, p_supplied,
        p_dissipated)``; raises FloatingPointError outside the model's domain."""
        cdef double[::1] a = _f64(x0)
        cdef double[::1] b = _f64(x1)
        cdef double H, ps, pd
        cdef int status
        if self.dg_effort(&a[0], &b[0]) != OK:
            raise FloatingPointError("state outside the model's domain")
        self.override = True
        try:
            status = self.point(t, &self.xm[0], &self.dg_f[0], &H, &ps, &pd, False)
        finally:
            self.override = False
        self.nfev += 1
        if status != OK:
            raise FloatingPointError("state outside the model's domain")
        return np.array(self.dg_f), ps, pd

    def dg_efforts(self, x0, x1):
        """The discrete gradient of a step (``e_dg``)."""
        cdef double[::1] a = _f64(x0)
        cdef double[::1] b = _f64(x1)
        if self.dg_effort(&a[0], &b[0]) != OK:
            raise FloatingPointError("state outside the model's domain")
        return np.array(self.e_dg)


# ---------------------------------------------------------------------------------------------
# Banded LU with partial pivoting (the unblocked LAPACK xGBTF2 / xGBTRS algorithm in plain loops:
# for the narrow bands here, LAPACK's per-column BLAS-2 calls cost more than the arithmetic).
# Storage as LAPACK's: column-major (ldab, n), A(i, j) at ab[kl + ku + i - j + j * ldab].
# ---------------------------------------------------------------------------------------------
ctypedef fused scalar:
    double
    double complex


cdef inline double magnitude(scalar x) noexcept nogil:
    if scalar is double:
        return fabs(x)
    else:
        return fabs(x.real) + fabs(x.imag)


cdef int band_factor(scalar* ab, int n, int kl, int ku, int ldab, int* ipiv, scalar* inv_diag) noexcept nogil:
    """In-place LU, and the reciprocals of U's diagonal (the solves then only multiply).
    Returns 0, or 1 + the first zero pivot's column (the factorisation is completed anyway)."""
    cdef int kv = kl + ku, j, i, c, km, jp, ju = 0, info = 0
    cdef double best, v
    cdef scalar inv, a, t
    cdef scalar* col
    cdef scalar* target
    for j in range(n):
        col = ab + j * ldab + kv  # col[i] = A(j + i, j)
        km = kl if kl < n - 1 - j else n - 1 - j
        jp = 0
        best = magnitude(col[0])
        for i in range(1, km + 1):
            v = magnitude(col[i])
            if v > best:
                best, jp = v, i
        ipiv[j] = j + jp
        if best == 0.0:
            inv_diag[j] = 1.0 / col[0]  # inf: a singular matrix gives non-finite solutions
            if info == 0:
                info = j + 1
            continue
        if j + ku + jp > ju:
            ju = j + ku + jp if j + ku + jp < n - 1 else n - 1
        if jp != 0:
            for c in range(j, ju + 1):
                t = ab[kv + j - c + c * ldab]
                ab[kv + j - c + c * ldab] = ab[kv + j + jp - c + c * ldab]
                ab[kv + j + jp - c + c * ldab] = t
        inv = 1.0 / col[0]
        inv_diag[j] = inv
        for i in range(1, km + 1):
            col[i] = col[i] * inv
        for c in range(j + 1, ju + 1):
            a = ab[kv + j - c + c * ldab]
            if a != 0:
                target = ab + kv + j - c + c * ldab
                for i in range(1, km + 1):
                    target[i] -= col[i] * a
    return info


cdef void band_solve(const scalar* ab, int n, int kl, int ku, int ldab, const int* ipiv,
                     const scalar* inv_diag, scalar* b) noexcept nogil:
    """``b <- A^-1 b`` from :func:`band_factor`'s factors."""
    cdef int kv = kl + ku, j, i, l, lm, first
    cdef scalar t
    cdef const scalar* col
    if kl > 0:
        for j in range(n - 1):
            lm = kl if kl < n - 1 - j else n - 1 - j
            l = ipiv[j]
            if l != j:
                t = b[l]
                b[l] = b[j]
                b[j] = t
            t = b[j]
            if t != 0:
                col = ab + kv + j * ldab
                for i in range(1, lm + 1):
                    b[j + i] -= col[i] * t
    for j in range(n - 1, -1, -1):
        t = b[j] * inv_diag[j]
        b[j] = t
        if t != 0:
            first = j - kv if j - kv > 0 else 0
            col = ab + kv - j + j * ldab  # col[i] = U(i, j)
            for i in range(first, j):
                b[i] -= col[i] * t


# ---------------------------------------------------------------------------------------------
# The integrator
# ---------------------------------------------------------------------------------------------
cdef inline double rms(const double* x, const double* scale, Py_ssize_t size, Py_ssize_t period) noexcept nogil:
    cdef Py_ssize_t i
    cdef double acc = 0.0, v
    for i in range(size):
        v = x[i] / scale[i % period]
        acc += v * v
    return sqrt(acc / size)


cdef class RadauCore:
    """Radau IIA for a :class:`Problem`; the state and its snapshots are plain arrays.

    Parameters
    ----------
    problem : Problem
    tableau : mapping with ``s, c, gamma, mu, T, TI, error, dense`` (``radau.radau_tableau``)
    rtol : float; atol : (N,) array; max_step : float
    t0 : float; y0 : (N,) array; first_step : float or nan (chosen when nan)
    perm : (n,) ordering of the ``x`` components for the band (``perm[new] = old``)
    """

    cdef Problem pb
    cdef int s, N, n, nq, npairs
    cdef double gamma
    cdef double[::1] c, err_w, atol
    cdef double complex[::1] mu
    cdef double[:, ::1] T, TI, Pd, A
    cdef public double rtol, max_step, newton_tol, faccon
    cdef public long nlu, nstep, nreject
    # state
    cdef public double t, h_abs, h_abs_old, error_norm_old, t_old, t_q
    cdef public bint have_f, have_Q, current_jac, restarted, have_J
    cdef double[::1] y, f, y_old, Jv
    cdef double[:, ::1] Q, Jq
    # band LU
    cdef int kl, ku, ldab
    cdef Py_ssize_t[::1] perm, iperm, jpos, epos
    cdef double lu_h
    cdef double[::1] lu_real, mass_lu, inv_real, inv_mass
    cdef int[::1] piv_real, mass_piv
    cdef double complex[:, ::1] lu_c, inv_c
    cdef int[:, ::1] piv_c
    cdef bint have_mass_lu
    # work
    cdef double[:, ::1] Z, W, F, G, dW, MW, Ys
    cdef double[::1] times, scale, tmp, err, ZE, ynew, zsum
    cdef double complex[::1] zb, zt

    def __init__(self, Problem problem, tableau, double rtol, atol, double max_step, double t0, y0,
                 double first_step, perm):
        cdef Py_ssize_t i, p, r, cc
        self.pb = problem
        self.N, self.n, self.nq = problem.N, problem.n, problem.nq
        s = int(tableau["s"])
        self.s, self.npairs = s, (s - 1) // 2
        self.c = _f64(tableau["c"])
        self.gamma = float(tableau["gamma"])
        self.mu = np.ascontiguousarray(tableau["mu"], dtype=complex)
        self.T, self.TI = _f64(tableau["T"]), _f64(tableau["TI"])
        self.err_w, self.Pd = _f64(tableau["error"]), _f64(tableau["dense"])
        self.A = _f64(tableau["A"])
        self.rtol = rtol
        self.atol = _f64(np.broadcast_to(np.asarray(atol, float), (self.N,)))
        self.max_step = max_step
        self.newton_tol = max(10 * EPS / rtol, min(0.03, sqrt(rtol)))
        self.faccon = 1.0
        self.nlu = self.nstep = self.nreject = 0
        # band layout
        n = self.n
        self.perm, self.iperm, self.kl, self.ku, self.ldab, self.jpos, self.epos = _band_layout(problem, perm)
        self.lu_real = np.zeros(self.ldab * n)
        self.piv_real = np.zeros(n, dtype=np.intc)
        self.mass_lu = np.zeros(self.ldab * n)
        self.mass_piv = np.zeros(n, dtype=np.intc)
        self.lu_c = np.zeros((max(self.npairs, 1), self.ldab * n), dtype=complex)
        self.inv_real, self.inv_mass = np.zeros(n), np.zeros(n)
        self.inv_c = np.zeros((max(self.npairs, 1), n), dtype=complex)
        self.piv_c = np.zeros((max(self.npairs, 1), n), dtype=np.intc)
        self.lu_h = NAN
        self.have_mass_lu = False
        # work
        N = self.N
        self.Z, self.W, self.F = np.zeros((s, N)), np.zeros((s, N)), np.zeros((s + 1, N))
        self.G, self.dW, self.MW = np.zeros((s, N)), np.zeros((s, N)), np.zeros((s, N))
        self.Ys = np.zeros((s + 1, N))
        self.times = np.zeros(s + 1)
        self.scale, self.tmp, self.err = np.zeros(N), np.zeros(N), np.zeros(N)
        self.ZE, self.ynew, self.zsum = np.zeros(N), np.zeros(N), np.zeros(N)
        self.zb, self.zt = np.zeros(N, dtype=complex), np.zeros(N, dtype=complex)
        # state
        self.y, self.f, self.y_old = _f64(np.array(y0, float)), np.zeros(N), np.zeros(N)
        self.Q = np.zeros((N, s))
        self.Jv = np.zeros(problem.jac_rows.shape[0])
        self.Jq = np.zeros((self.nq, n))
        self.t = t0
        self.have_Q = self.have_J = self.current_jac = self.restarted = False
        self.h_abs_old = self.error_norm_old = NAN
        self.t_old = self.t_q = NAN
        self.times[0] = t0
        if self.pb.fun(1, &self.times[0], &self.y[0], &self.f[0]) != OK:
            raise FloatingPointError("the right-hand side is not finite at the initial state")
        self.have_f = True
        self.h_abs = first_step if not isnan(first_step) else self._initial_step(t0)

    # -- linear algebra --------------------------------------------------------------------
    cdef int _factor_mass(self) except -1:
        cdef Py_ssize_t p
        cdef int n = self.n
        memset(&self.mass_lu[0], 0, self.mass_lu.shape[0] * sizeof(double))
        for p in range(self.epos.shape[0]):
            self.mass_lu[self.epos[p]] += self.pb.mass_vals[p]
        band_factor(&self.mass_lu[0], n, self.kl, self.ku, self.ldab, &self.mass_piv[0], &self.inv_mass[0])
        self.nlu += 1
        self.have_mass_lu = True
        return 0

    cdef void _solve_mass(self, double* b) noexcept:
        """``b <- E^-1 b`` (quadratures: identity)."""
        cdef Py_ssize_t i
        cdef int n = self.n
        for i in range(n):
            self.tmp[self.iperm[i]] = b[i]
        band_solve(&self.mass_lu[0], n, self.kl, self.ku, self.ldab, &self.mass_piv[0], &self.inv_mass[0],
                   &self.tmp[0])
        for i in range(n):
            b[i] = self.tmp[self.iperm[i]]

    cdef int _factorise(self, double h) except -1:
        cdef Py_ssize_t p, j
        cdef int n = self.n
        cdef double g = self.gamma / h
        cdef double complex m
        memset(&self.lu_real[0], 0, self.lu_real.shape[0] * sizeof(double))
        for p in range(self.jpos.shape[0]):
            self.lu_real[self.jpos[p]] -= self.Jv[p]
        for p in range(self.epos.shape[0]):
            self.lu_real[self.epos[p]] += g * self.pb.mass_vals[p]
        band_factor(&self.lu_real[0], n, self.kl, self.ku, self.ldab, &self.piv_real[0], &self.inv_real[0])
        self.nlu += 1
        for j in range(self.npairs):
            m = self.mu[j] / h
            memset(&self.lu_c[j, 0], 0, self.lu_c.shape[1] * sizeof(double complex))
            for p in range(self.jpos.shape[0]):
                self.lu_c[j, self.jpos[p]] -= self.Jv[p]
            for p in range(self.epos.shape[0]):
                self.lu_c[j, self.epos[p]] += m * self.pb.mass_vals[p]
            band_factor(&self.lu_c[j, 0], n, self.kl, self.ku, self.ldab, &self.piv_c[j, 0], &self.inv_c[j, 0])
            self.nlu += 1
        self.lu_h = h
        return 0

    cdef void _solve_real(self, double* b, double h) noexcept:
        """``b <- (gamma/h E - J)^-1 b`` with the quadratures by substitution."""
        cdef Py_ssize_t i, k
        cdef int n = self.n
        cdef double acc
        for i in range(n):
            self.tmp[self.iperm[i]] = b[i]
        band_solve(&self.lu_real[0], n, self.kl, self.ku, self.ldab, &self.piv_real[0], &self.inv_real[0],
                   &self.tmp[0])
        for i in range(n):
            b[i] = self.tmp[self.iperm[i]]
        for k in range(self.nq):
            acc = b[n + k]
            for i in range(n):
                acc += self.Jq[k, i] * b[i]
            b[n + k] = acc * h / self.gamma

    cdef void _solve_pair(self, int j, double complex* b, double h) noexcept:
        cdef Py_ssize_t i, k
        cdef int n = self.n
        cdef double complex acc
        for i in range(n):
            self.zt[self.iperm[i]] = b[i]
        band_solve(&self.lu_c[j, 0], n, self.kl, self.ku, self.ldab, &self.piv_c[j, 0], &self.inv_c[j, 0],
                   &self.zt[0])
        for i in range(n):
            b[i] = self.zt[self.iperm[i]]
        for k in range(self.nq):
            acc = b[n + k]
            for i in range(n):
                acc += self.Jq[k, i] * b[i]
            b[n + k] = acc * h / self.mu[j]

    cdef void _mass_mult(self, const double* x, double* out) noexcept:
        """``out = E_aug x``."""
        cdef Py_ssize_t p
        memset(out, 0, self.n * sizeof(double))
        for p in range(self.epos.shape[0]):
            out[self.pb.mass_rows[p]] += self.pb.mass_vals[p] * x[self.pb.mass_cols[p]]
        for p in range(self.nq):
            out[self.n + p] = x[self.n + p]

    cdef int _jac(self, double t, const double* y) except -1:
        cdef int status = self.pb.jac(t, y)
        if status != OK:
            return status
        memcpy(&self.Jv[0], &self.pb.jval[0], self.Jv.shape[0] * sizeof(double))
        if self.nq:
            memcpy(&self.Jq[0, 0], &self.pb.jq[0, 0], self.nq * self.n * sizeof(double))
        self.lu_h = NAN
        self.have_J = True
        return OK

    # -- steps -----------------------------------------------------------------------------
    cdef double _initial_step(self, double t0) except -1.0:
        """Hairer, Norsett & Wanner's starting step for ``y' = E^-1 f`` at the current state."""
        cdef Py_ssize_t i
        cdef int N = self.N
        cdef double d0, d1, d2, h0, h1
        cdef int order = 2 * self.s - 1
        if not self.have_mass_lu:
            self._factor_mass()
        for i in range(N):
            self.scale[i] = self.atol[i] + fabs(self.y[i]) * self.rtol
        yp0 = np.array(self.f)
        cdef double[::1] yp = yp0
        self._solve_mass(&yp[0])
        d0 = rms(&self.y[0], &self.scale[0], N, N)
        d1 = rms(&yp[0], &self.scale[0], N, N)
        h0 = 1e-6 if (d0 < 1e-5 or d1 < 1e-5) else 0.01 * d0 / d1
        h0 = min(h0, self.max_step)
        for i in range(N):
            self.Ys[0, i] = self.y[i] + h0 * yp[i]
        self.times[0] = t0 + h0
        if self.pb.fun(1, &self.times[0], &self.Ys[0, 0], &self.F[0, 0]) != OK:
            d2 = INFINITY
        else:
            self._solve_mass(&self.F[0, 0])
            for i in range(N):
                self.tmp[i] = self.F[0, i] - yp[i]
            d2 = rms(&self.tmp[0], &self.scale[0], N, N) / h0
        if d1 <= 1e-15 and d2 <= 1e-15:
            h1 = max(1e-6, h0 * 1e-3)
        elif isfinite(d2):
            h1 = pow(0.01 / max(d1, d2), 1.0 / (order + 1))
        else:
            h1 = h0
        return min(100 * h0, min(h1, self.max_step))

    cdef void _dense_at(self, double t, double* out) noexcept:
        cdef Py_ssize_t i, k
        cdef double x = (t - self.t_old) / (self.t_q - self.t_old), p, acc
        for i in range(self.N):
            acc = 0.0
            p = 1.0
            for k in range(self.s):
                p *= x
                acc += self.Q[i, k] * p
            out[i] = acc + self.y_old[i]

    cdef int _newton(self, double t, double h, int* n_iter, double* rate_out) except -1:
        """Simplified Newton on the transformed collocation system; 1 when converged."""
        cdef Py_ssize_t i, j, k, a, b, it
        cdef int s = self.s, N = self.N, npairs = self.npairs
        cdef double dW_norm, dW_norm_old = -1.0, rate = -1.0, faccon, acc
        cdef double complex m
        cdef int status
        # W = TI Z0 (Z holds Z0)
        for i in range(s):
            for k in range(N):
                acc = 0.0
                for j in range(s):
                    acc += self.TI[i, j] * self.Z[j, k]
                self.W[i, k] = acc
        for i in range(s):
            self.times[i + 1] = t + h * self.c[i]
        faccon = pow(max(self.faccon, EPS), 0.8)
        for it in range(NEWTON_MAXITER):
            n_iter[0] = it + 1
            rate_out[0] = rate
            for i in range(s):
                for k in range(N):
                    self.Ys[i + 1, k] = self.y[k] + self.Z[i, k]
            if not self.have_f:
                self.times[0] = t
                memcpy(&self.Ys[0, 0], &self.y[0], N * sizeof(double))
                status = self.pb.fun(s + 1, &self.times[0], &self.Ys[0, 0], &self.F[0, 0])
                if status != OK:
                    return 0
                memcpy(&self.f[0], &self.F[0, 0], N * sizeof(double))
                self.have_f = True
            else:
                status = self.pb.fun(s, &self.times[1], &self.Ys[1, 0], &self.F[1, 0])
                if status != OK:
                    return 0
            # G = TI F (stages in F[1:])
            for i in range(s):
                for k in range(N):
                    acc = 0.0
                    for j in range(s):
                        acc += self.TI[i, j] * self.F[j + 1, k]
                    self.G[i, k] = acc
            for i in range(s):
                self._mass_mult(&self.W[i, 0], &self.MW[i, 0])
            for k in range(N):
                self.dW[0, k] = self.G[0, k] - self.gamma / h * self.MW[0, k]
            self._solve_real(&self.dW[0, 0], h)
            for j in range(npairs):
                a, b = 1 + 2 * j, 2 + 2 * j
                m = self.mu[j] / h
                for k in range(N):
                    self.zb[k] = (self.G[a, k] + 1j * self.G[b, k]) - m * (self.MW[a, k] + 1j * self.MW[b, k])
                self._solve_pair(j, &self.zb[0], h)
                for k in range(N):
                    self.dW[a, k] = self.zb[k].real
                    self.dW[b, k] = self.zb[k].imag
            dW_norm = rms(&self.dW[0, 0], &self.scale[0], s * N, N)
            if dW_norm_old >= 0:
                rate = dW_norm / dW_norm_old
                rate_out[0] = rate
                if rate >= 0.99:
                    return 0
                faccon = rate / (1 - rate)
                if faccon * dW_norm * pow(rate, NEWTON_MAXITER - 1 - it) > self.newton_tol:
                    return 0
            for i in range(s):
                for k in range(N):
                    self.W[i, k] += self.dW[i, k]
            for i in range(s):
                for k in range(N):
                    acc = 0.0
                    for j in range(s):
                        acc += self.T[i, j] * self.W[j, k]
                    self.Z[i, k] = acc
            if faccon * dW_norm <= self.newton_tol:
                self.faccon = faccon
                return 1
            dW_norm_old = max(dW_norm, EPS)
        return 0

    cdef int _quadrature(self, double h) except -1:
        """The quadratures' stage increments from the converged stages: ``Z_q = h A p(y + Z_x)``
        (the Newton iterates lag one evaluation behind; nothing else reads ``q``). 1 when the
        powers could be evaluated."""
        cdef Py_ssize_t i, j, k
        cdef int s = self.s, N = self.N, n = self.n
        cdef double acc
        for i in range(s):
            for k in range(N):
                self.Ys[i + 1, k] = self.y[k] + self.Z[i, k]
        if self.pb.fun(s, &self.times[1], &self.Ys[1, 0], &self.F[1, 0]) != OK:
            return 0
        for i in range(s):
            for k in range(n, N):
                acc = 0.0
                for j in range(s):
                    acc += self.A[i, j] * self.F[j + 1, k]
                self.Z[i, k] = h * acc
        return 1

    cdef double _predict_factor(self, double h_abs, double h_abs_old, double error_norm,
                                double error_norm_old) noexcept:
        cdef double k, multiplier
        if error_norm == 0:
            return MAX_FACTOR
        k = 1.0 / (self.s + 1)
        if isnan(error_norm_old) or isnan(h_abs_old):
            multiplier = 1.0
        else:
            multiplier = h_abs / h_abs_old * pow(error_norm_old / error_norm, k)
        return min(1.0, multiplier) * pow(error_norm, -k)

    cpdef int step(self, double t_bound) except -1:
        """One accepted step ending at ``t_bound`` at the latest; 0, or a status code."""
        cdef Py_ssize_t i, j, k
        cdef int s = self.s, N = self.N, n_iter = 0, converged
        cdef double t = self.t, t_new, h, h_abs, h_abs_old, error_norm_old, error_norm, safety, rate = -1.0
        cdef double factor, acc
        cdef double min_step = 10 * fabs(nextafter(t, INFINITY) - t)
        cdef bint rejected = False, recompute_jac
        h_abs, h_abs_old, error_norm_old = self.h_abs, self.h_abs_old, self.error_norm_old
        if not (h_abs > 0 and isfinite(h_abs)) or isnan(t_bound):
            return NONFINITE
        if h_abs > self.max_step:
            h_abs, h_abs_old, error_norm_old = self.max_step, NAN, NAN
        elif h_abs < min_step:
            h_abs, h_abs_old, error_norm_old = min_step, NAN, NAN
        if not self.have_J:
            if self._jac(t, &self.y[0]) != OK:
                return FAILED
            self.current_jac = True
        while True:
            if h_abs < min_step:
                return UNDERFLOW
            t_new = min(t + h_abs, t_bound)
            h = t_new - t
            h_abs = h
            if self.have_Q:
                for i in range(s):
                    self._dense_at(t + h * self.c[i], &self.Z[i, 0])
                    for k in range(N):
                        self.Z[i, k] -= self.y[k]
            else:
                memset(&self.Z[0, 0], 0, s * N * sizeof(double))
            for k in range(N):
                self.scale[k] = self.atol[k] + fabs(self.y[k]) * self.rtol
            while True:
                if self.lu_h != h:
                    self._factorise(h)
                converged = self._newton(t, h, &n_iter, &rate)
                if converged or self.current_jac:
                    break
                if self._jac(t, &self.y[0]) != OK:
                    return FAILED
                self.current_jac = True
                if self.have_Q:  # the predictor again
                    for i in range(s):
                        self._dense_at(t + h * self.c[i], &self.Z[i, 0])
                        for k in range(N):
                            self.Z[i, k] -= self.y[k]
                else:
                    memset(&self.Z[0, 0], 0, s * N * sizeof(double))
            if converged and self.nq and not self._quadrature(h):
                converged = 0
            if not converged:
                h_abs *= 0.5
                self.nreject += 1
                continue
            for k in range(N):
                self.ynew[k] = self.y[k] + self.Z[s - 1, k]
                acc = 0.0
                for j in range(s):
                    acc += self.Z[j, k] * self.err_w[j]
                self.zsum[k] = acc
            self._mass_mult(&self.zsum[0], &self.ZE[0])
            for k in range(N):
                self.ZE[k] /= h
                self.err[k] = self.f[k] + self.ZE[k]
            self._solve_real(&self.err[0], h)
            for k in range(N):
                self.scale[k] = self.atol[k] + max(fabs(self.y[k]), fabs(self.ynew[k])) * self.rtol
            error_norm = rms(&self.err[0], &self.scale[0], N, N)
            safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter)
            if (rejected or not self.have_Q or self.restarted) and error_norm > 1:
                for k in range(N):
                    self.Ys[0, k] = self.y[k] + self.err[k]
                self.times[0] = t
                if self.pb.fun(1, &self.times[0], &self.Ys[0, 0], &self.tmp[0]) != OK:
                    error_norm = INFINITY
                else:
                    for k in range(N):
                        self.err[k] = self.tmp[k] + self.ZE[k]
                    self._solve_real(&self.err[0], h)
                    error_norm = rms(&self.err[0], &self.scale[0], N, N)
            if error_norm > 1 or not isfinite(error_norm):
                factor = self._predict_factor(h_abs, h_abs_old, error_norm, error_norm_old)
                h_abs *= max(MIN_FACTOR, safety * factor) if isfinite(factor) else MIN_FACTOR
                rejected = True
                self.nreject += 1
                continue
            break
        recompute_jac = n_iter > 2 and rate >= 0 and rate > 1e-3
        factor = min(MAX_FACTOR, safety * self._predict_factor(h_abs, h_abs_old, error_norm, error_norm_old))
        if not recompute_jac and factor < 1.2:
            factor = 1.0
        # the step is accepted: the dense output, then the new state
        for k in range(N):
            for i in range(s):
                acc = 0.0
                for j in range(s):
                    acc += self.Z[j, k] * self.Pd[j, i]
                self.Q[k, i] = acc
        memcpy(&self.y_old[0], &self.y[0], N * sizeof(double))
        memcpy(&self.y[0], &self.ynew[0], N * sizeof(double))
        self.have_f = False
        self.t_old, self.t, self.t_q = t, t_new, t_new
        self.h_abs, self.h_abs_old, self.error_norm_old = h_abs * factor, h_abs, error_norm
        self.have_Q = True
        self.restarted = False
        self.nstep += 1
        if recompute_jac:
            if self._jac(t_new, &self.y[0]) != OK:
                self.have_J = False  # evaluated again before the next step (which then fails)
            self.current_jac = True
        else:
            self.current_jac = False
        return OK

    def run(self, double t_bound, double t_stop, times, double[:, ::1] out, Py_ssize_t k, double tol,
            progress=None):
        """Step until ``t >= t_stop`` (steps end at ``t_bound`` at the latest), writing the states at
        ``times[k:]`` passed on the way into ``out`` (rows). Returns ``(k, status)``."""
        cdef double[::1] tv = _f64(times)
        cdef Py_ssize_t nt = tv.shape[0]
        cdef int status
        while self.t < t_stop:
            status = self.step(t_bound)
            if status != OK:
                return k, status
            while k < nt and tv[k] <= self.t + tol:
                self._dense_at(min(tv[k], self.t), &out[k, 0])
                k += 1
            if progress is not None:
                progress(self.t)
        return k, OK

    def dense(self, times):
        """States at ``times`` inside the last step, shape ``(N, len(times))``."""
        tv = np.atleast_1d(np.asarray(times, float))
        out = np.empty((tv.size, self.N))
        cdef double[:, ::1] o = out
        cdef Py_ssize_t i
        if not self.have_Q:
            out[:] = np.asarray(self.y)
            return out.T
        for i in range(tv.size):
            self._dense_at(tv[i], &o[i, 0])
        return out.T

    @property
    def y_now(self):
        return np.array(self.y)

    def dense_at(self, double t):
        """The state at one time inside the last step, ``(N,)``."""
        out = np.empty(self.N)
        cdef double[::1] o = out
        if not self.have_Q:
            o[:] = self.y
        else:
            self._dense_at(t, &o[0])
        return out

    def restart_at(self, double t, y):
        """Continue from ``(t, y)`` inside the last step after the right-hand side changed (an
        input jump): the Jacobian (marked stale) and the last polynomial (the Newton predictor)
        are kept; the first step is the starting-step estimate, at most the step before."""
        _copy1(self.y, _f64(y))
        self.t = t
        self.times[0] = t
        if self.pb.fun(1, &self.times[0], &self.y[0], &self.f[0]) != OK:
            raise FloatingPointError("the right-hand side is not finite at the restart state")
        self.have_f = True
        self.h_abs = min(self._initial_step(t), self.h_abs)
        self.current_jac = False
        self.error_norm_old = self.h_abs_old = NAN
        self.restarted = True

    def get_state(self) -> dict:
        """The integrator's memory as plain arrays and numbers (copies)."""
        return dict(t=self.t, y=np.array(self.y), f=np.array(self.f) if self.have_f else None,
                    h_abs=self.h_abs, h_abs_old=self.h_abs_old, error_norm_old=self.error_norm_old,
                    t_old=self.t_old, t_q=self.t_q, y_old=np.array(self.y_old),
                    Q=np.array(self.Q) if self.have_Q else None,
                    J=(np.array(self.Jv), np.array(self.Jq)) if self.have_J else None,
                    current_jac=bool(self.current_jac), restarted=bool(self.restarted), faccon=self.faccon)

    def set_state(self, d: dict) -> None:
        """Continue from a :meth:`get_state` snapshot (LU factors are rebuilt on demand)."""
        self.t, self.h_abs = d["t"], d["h_abs"]
        self.h_abs_old, self.error_norm_old = d["h_abs_old"], d["error_norm_old"]
        self.t_old, self.t_q = d["t_old"], d["t_q"]
        _copy1(self.y, _f64(d["y"]))
        _copy1(self.y_old, _f64(d["y_old"]))
        self.have_f = d["f"] is not None
        if self.have_f:
            _copy1(self.f, _f64(d["f"]))
        self.have_Q = d["Q"] is not None
        if self.have_Q:
            _copy2(self.Q, _f64(d["Q"]))
        self.have_J = d["J"] is not None
        if self.have_J:
            _copy1(self.Jv, _f64(d["J"][0]))
            if self.nq:
                _copy2(self.Jq, _f64(d["J"][1]))
        self.current_jac, self.restarted, self.faccon = d["current_jac"], d["restarted"], d["faccon"]
        self.lu_h = NAN

    def band(self):
        """``(kl, ku)`` of the Newton matrices in the chosen ordering."""
        return self.kl, self.ku


# ---------------------------------------------------------------------------------------------
# The discrete-gradient step (phs_blocks.simulate.discrete_gradient drives it)
# ---------------------------------------------------------------------------------------------
cdef class DGCore:
    """Simplified Newton for one midpoint discrete-gradient step of a :class:`PlanProblem`,

        E (x1 - x0) - h f_dg(t + h/2, x0, x1) = 0,

    on ``E - (h/2) df/dx`` (the Jacobian at the step's start) in band LU after the ordering
    ``perm``, two factorisations kept (slots 0 and 1: a step and its halves). The update is
    measured against ``natural`` (each state's natural magnitude)."""

    cdef PlanProblem pb
    cdef int n, kl, ku, ldab
    cdef Py_ssize_t[::1] perm, iperm, jpos, epos
    cdef double[::1] Jv, natural, r, tmp, f
    cdef double[:, ::1] lu, inv
    cdef int[:, ::1] piv
    cdef double[::1] lu_h
    cdef public long nlu, njev, nfev

    def __init__(self, PlanProblem problem, perm, natural):
        cdef int n = problem.n
        self.pb, self.n = problem, n
        self.perm, self.iperm, self.kl, self.ku, self.ldab, self.jpos, self.epos = _band_layout(problem, perm)
        self.Jv = np.zeros(problem.jac_rows.shape[0])
        self.natural = _f64(natural)
        self.r, self.tmp, self.f = np.zeros(n), np.zeros(n), np.zeros(n)
        self.lu, self.inv = np.zeros((2, self.ldab * n)), np.zeros((2, n))
        self.piv = np.zeros((2, n), dtype=np.intc)
        self.lu_h = np.full(2, NAN)
        self.nlu = self.njev = self.nfev = 0

    def jacobian(self, double t, x):
        """Evaluate ``df/dx`` at ``x`` (inputs at ``t``); False outside the model's domain or when
        not finite. The factorisations are then stale."""
        cdef double[::1] xv = _f64(x)
        cdef Py_ssize_t p
        self.njev += 1
        if self.pb.jac(t, &xv[0]) != OK:
            return False
        for p in range(self.Jv.shape[0]):
            if not isfinite(self.pb.jval[p]):
                return False
            self.Jv[p] = self.pb.jval[p]
        self.lu_h[0] = self.lu_h[1] = NAN
        return True

    def factor(self, int slot, double h):
        """Band LU of ``E - (h/2) J`` into ``slot``; False when singular."""
        cdef Py_ssize_t p
        cdef int info
        if self.lu_h[slot] == h:
            return True
        memset(&self.lu[slot, 0], 0, self.lu.shape[1] * sizeof(double))
        for p in range(self.jpos.shape[0]):
            self.lu[slot, self.jpos[p]] -= 0.5 * h * self.Jv[p]
        for p in range(self.epos.shape[0]):
            self.lu[slot, self.epos[p]] += self.pb.mass_vals[p]
        info = band_factor(&self.lu[slot, 0], self.n, self.kl, self.ku, self.ldab, &self.piv[slot, 0],
                           &self.inv[slot, 0])
        self.nlu += 1
        self.lu_h[slot] = h if info == 0 else NAN
        return info == 0

    cdef int _rhs(self, double tm, const double* x0, const double* x1, double* ps, double* pd) noexcept:
        cdef double H
        cdef int status
        if self.pb.dg_effort(x0, x1) != OK:
            return FAILED
        self.pb.override = True
        status = self.pb.point(tm, &self.pb.xm[0], &self.f[0], &H, ps, pd, False)
        self.pb.override = False
        self.nfev += 1
        return status

    def solve(self, int slot, double t, double h, x0, double[::1] x1, double tol, int maxiter):
        """Newton from the guess ``x1`` (updated in place) with the factorisation in ``slot``.
        Returns ``(converged, supplied, dissipated)``: the step's ``h y.u`` and ``h e.R e`` at
        the discrete efforts of the final iterate."""
        cdef double[::1] a = _f64(x0)
        cdef Py_ssize_t i, p
        cdef int n = self.n, it
        cdef double tm = t + 0.5 * h, ps = 0.0, pd = 0.0, norm = INFINITY, norm_old = -1.0, v
        cdef bint done = False
        for it in range(maxiter):
            if self._rhs(tm, &a[0], &x1[0], &ps, &pd) != OK:
                return False, 0.0, 0.0
            for i in range(n):
                self.tmp[i] = x1[i] - a[i]
            for i in range(n):
                self.r[i] = -h * self.f[i]
            for p in range(self.epos.shape[0]):
                self.r[self.pb.mass_rows[p]] += self.pb.mass_vals[p] * self.tmp[self.pb.mass_cols[p]]
            for i in range(n):
                self.tmp[self.iperm[i]] = self.r[i]
            band_solve(&self.lu[slot, 0], n, self.kl, self.ku, self.ldab, &self.piv[slot, 0], &self.inv[slot, 0],
                       &self.tmp[0])
            norm = 0.0
            for i in range(n):
                v = self.tmp[self.iperm[i]]
                x1[i] -= v
                v = v / (self.natural[i] + fabs(a[i]))
                norm += v * v
            norm = sqrt(norm / n)
            if not isfinite(norm):
                return False, 0.0, 0.0
            if norm <= tol:
                done = True
                break
            if norm_old >= 0 and norm >= norm_old:
                if norm <= 1e3 * tol:  # stagnating at the rounding level
                    done = True
                    break
                return False, 0.0, 0.0
            norm_old = norm
        if not done and norm > 1e3 * tol:
            return False, 0.0, 0.0
        if self._rhs(tm, &a[0], &x1[0], &ps, &pd) != OK or not (isfinite(ps) and isfinite(pd)):
            return False, 0.0, 0.0
        return True, h * ps, h * pd
