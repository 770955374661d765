"""Radau IIA collocation (3, 5 or 7 stages; order 5, 9, 13) for ``E y' = f(t, y)``, constant ``E``.

Implicit, A- and L-stable and stiffly accurate: the chamber's R*C (~4 ns) is damped out in one
step of any length, while the error estimate follows the slow dynamics. The Newton matrices
``(mu/h) E - J`` are factorised with dense LAPACK for small systems and SuperLU for sparse
ones, so the cost per step grows linearly with the number of states when ``E`` and ``J`` are
sparse. The stages of a step are evaluated in one vectorised call of the right-hand side, so
more stages (higher order, fewer steps) cost little more per step.

The algorithm follows Hairer & Wanner (Solving ODEs II, IV.8, and their RADAU code): simplified
Newton on the eigen-decomposed collocation system (one real and ``(s-1)/2`` complex linear
systems), the embedded error estimate of order ``s`` filtered by ``(gamma E/h - J)^-1``, and the
step-size controller of ``scipy.integrate.Radau``. The method's constants are derived from the
collocation conditions at import (for 3 stages they equal scipy's).

All of the integrator's memory is in a :class:`RadauState`, so a run can be rolled back or
serialised and resumed (LU factors are rebuilt on demand).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Callable

import numpy as np
import numpy.polynomial.legendre as legendre
from scipy.linalg import lapack
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..core.errors import SolverError

NEWTON_MAXITER = 7
MIN_FACTOR = 0.2
MAX_FACTOR = 10.0
EPS = np.finfo(float).eps


@dataclass(frozen=True)
class RadauTableau:
    """Constants of the ``s``-stage Radau IIA method in the form the solver uses.

    ``c``: nodes; ``T``, ``TI``: transformation with ``TI A^-1 T`` block diagonal (the real
    eigenvalue ``gamma`` first, then 2x2 blocks of the pairs ``mu``, stored as ``a - ib``);
    ``error``: weights of the embedded estimate; ``dense``: collocation polynomial coefficients.
    """

    s: int
    c: np.ndarray
    gamma: float
    mu: np.ndarray
    T: np.ndarray
    TI: np.ndarray
    error: np.ndarray
    dense: np.ndarray
    A: np.ndarray


@lru_cache(maxsize=None)
def radau_tableau(s: int) -> RadauTableau:
    """Derive the ``s``-stage Radau IIA constants (``s`` odd)."""
    if s % 2 == 0 or s < 3:
        raise ValueError("Radau IIA with an odd number of stages >= 3")
    # Nodes: zeros of P_s - P_(s-1) (shifted Legendre polynomials on [0, 1]), the right Radau
    # points; A_ij = int_0^c_i l_j in the Legendre basis (a monomial Vandermonde matrix loses
    # four digits at s = 7, which became an error floor of 2e-13).
    radau = np.zeros(s + 1)
    radau[s], radau[s - 1] = 1.0, -1.0
    c = np.sort(np.real(legendre.legroots(radau)) + 1) / 2
    c[-1] = 1.0
    x = 2 * c - 1
    V = legendre.legvander(x, s - 1)
    integrals = np.column_stack([0.5 * legendre.legval(x, legendre.legint(np.eye(s)[k], lbnd=-1))
                                 for k in range(s)])
    A = integrals @ np.linalg.inv(V)
    powers = np.arange(1, s + 1)
    V = np.vander(c, s, increasing=True)  # c_i^(k-1), for the embedded and dense formulas
    w, vec = np.linalg.eig(np.linalg.inv(A))
    real = int(np.argmin(np.abs(w.imag)))
    columns = [vec[:, real].real]
    mu = []
    for i in sorted((i for i in range(s) if w[i].imag > 1e-12), key=lambda i: w[i].real):
        columns += [vec[:, i].real, vec[:, i].imag]
        mu.append(np.conj(w[i]))
    T = np.column_stack(columns)
    gamma = float(w[real].real)
    # Embedded method of order s with weight 1/gamma on f(t0, y0).
    rhs = 1.0 / powers
    rhs[0] -= 1.0 / gamma
    b_hat = np.linalg.solve(V.T, rhs)
    error = np.linalg.solve(A.T, b_hat - A[-1]) * gamma
    dense = np.linalg.inv(c[:, None] ** powers).T  # Z_i = sum_k Q_k c_i^k
    return RadauTableau(s, c, gamma, np.array(mu), T, np.linalg.inv(T), error, dense, A)


def rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.vdot(x, x).real / x.size))


@dataclass(frozen=True)
class RadauState:
    """The integrator's complete memory at an accepted step.

    ``f`` is ``fun(t, y)`` or None when not evaluated yet; ``Q`` the dense-output polynomial of
    the last step over ``[t_old, t_q]`` (None before the first step; ``t_q`` is ``t`` unless the
    state was moved inside that step by :meth:`Radau.restart_at`); ``J`` the Jacobian in use and
    ``current_jac`` whether it was evaluated at ``(t, y)``.
    """

    t: float
    y: np.ndarray
    f: np.ndarray | None
    h_abs: float
    h_abs_old: float | None = None
    error_norm_old: float | None = None
    t_old: float | None = None
    y_old: np.ndarray | None = None
    Q: np.ndarray | None = None
    J: object = None
    current_jac: bool = False
    t_q: float | None = None
    restarted: bool = False


class Radau:
    """Radau IIA for ``E y' = fun(t, y)``.

    Parameters
    ----------
    fun : callable ``(t, Y) -> F``
        Right-hand side, vectorised: times ``t (k,)`` and states ``Y (k, n)`` give ``F (k, n)``.
    jac : callable ``(t, y) -> df/dy`` (ndarray or scipy.sparse)
    mass : ndarray or scipy.sparse
        The constant, nonsingular ``E`` (sparse selects sparse linear algebra).
    t0, y0 : initial time and state
    rtol : float
        Relative tolerance.
    atol : ndarray
        Absolute tolerance per component.
    stages : {3, 5, 7}
        Radau IIA stages (orders 5, 9, 13).
    first_step : float, optional
        Initial step; chosen from the local dynamics when omitted.
    max_step : float
        Largest step allowed.
    quadratures : int
        The last ``quadratures`` components are integrals ``q' = p(y)`` that nothing depends on
        (identity mass): their stage increments are taken from the converged stages.
    """

    def __init__(
        self,
        fun: Callable[[np.ndarray, np.ndarray], np.ndarray],
        jac: Callable[[float, np.ndarray], object],
        mass,
        t0: float,
        y0: np.ndarray,
        rtol: float,
        atol: np.ndarray,
        *,
        stages: int = 5,
        first_step: float | None = None,
        max_step: float = np.inf,
        quadratures: int = 0,
    ) -> None:
        self.fun, self.jac = fun, jac
        self.quadratures = int(quadratures)
        self.tableau = radau_tableau(stages)
        self.sparse = sp.issparse(mass)
        self.mass = sp.csc_matrix(mass) if self.sparse else np.asarray(mass, float)
        self.rtol = float(rtol)
        self.atol = np.broadcast_to(np.asarray(atol, float), np.shape(y0)).copy()
        self.max_step = max_step
        self.newton_tol = max(10 * EPS / self.rtol, min(0.03, self.rtol**0.5))
        self.nfev = self.njev = self.nlu = self.nstep = self.nreject = 0
        self.faccon = 1.0
        self._lu = None  # (h, real LU, [complex LUs])
        self._mass_lu = None
        y0 = np.array(y0, float)
        f0 = self._fun(np.array([t0]), y0[None])[0]
        h0 = first_step if first_step is not None else self._initial_step(t0, y0, f0)
        self.state = RadauState(t=float(t0), y=y0, f=f0, h_abs=float(h0))

    # -- linear algebra ------------------------------------------------------------------
    def _factor(self, A):
        """LU factors: SuperLU for sparse, LAPACK getrf for dense (called directly: the
        scipy.linalg wrappers cost more than a 70x70 factorisation)."""
        self.nlu += 1
        if self.sparse:
            return spla.splu(sp.csc_matrix(A))
        getrf = lapack.zgetrf if np.iscomplexobj(A) else lapack.dgetrf
        lu, piv, info = getrf(A, overwrite_a=True)
        if info < 0:
            raise SolverError(f"LAPACK getrf: illegal argument {-info}")
        return lu, piv

    def _solve(self, lu, b: np.ndarray) -> np.ndarray:
        if self.sparse:
            return lu.solve(b)
        lu, piv = lu
        if np.iscomplexobj(lu):
            x, _ = lapack.zgetrs(lu, piv, b)
        else:
            x, _ = lapack.dgetrs(lu, piv, b)
        return x

    def _factorise(self, h: float, J) -> None:
        tab = self.tableau
        real = self._factor(tab.gamma / h * self.mass - J)
        pairs = [self._factor(mu / h * self.mass - J) for mu in tab.mu]
        self._lu = (h, real, pairs)

    def _fun(self, t: np.ndarray, Y: np.ndarray) -> np.ndarray:
        self.nfev += Y.shape[0]
        return self.fun(t, Y)

    def _jac(self, t: float, y: np.ndarray):
        self.njev += 1
        self._lu = None
        return self.jac(t, y)

    # -- steps ---------------------------------------------------------------------------
    def _initial_step(self, t0: float, y0: np.ndarray, f0: np.ndarray) -> float:
        """Hairer, Norsett & Wanner's starting step (Solving ODEs I, II.4) for ``y' = E^-1 f``."""
        if self._mass_lu is None:
            self._mass_lu = self._factor(self.mass.copy())
        scale = self.atol + np.abs(y0) * self.rtol
        yp0 = self._solve(self._mass_lu, f0)
        d0, d1 = rms(y0 / scale), rms(yp0 / scale)
        h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
        h0 = min(h0, self.max_step)
        f1 = self._fun(np.array([t0 + h0]), (y0 + h0 * yp0)[None])[0]
        d2 = rms((self._solve(self._mass_lu, f1) - yp0) / scale) / h0
        order = 2 * self.tableau.s - 1
        if d1 <= 1e-15 and d2 <= 1e-15:
            h1 = max(1e-6, h0 * 1e-3)
        else:
            h1 = (0.01 / max(d1, d2)) ** (1 / (order + 1))
        return min(100 * h0, h1, self.max_step)

    def _newton(self, t: float, y: np.ndarray, h: float, Z0: np.ndarray, scale: np.ndarray, f):
        """Solve the collocation system; returns (converged, iterations, Z, rate, f(t, y)).

        As in RADAU5, the contraction factor of the previous solve (``self.faccon``) lets the
        first iteration already be accepted, so an easy step costs one stage evaluation.
        """
        tab = self.tableau
        lu_h, lu_real, lu_pairs = self._lu
        W = tab.TI @ Z0
        Z = Z0
        times = t + h * tab.c
        dW_norm_old = rate = None
        faccon = max(self.faccon, EPS) ** 0.8
        mass = self.mass
        for k in range(NEWTON_MAXITER):
            try:
                with np.errstate(invalid="ignore", over="ignore", divide="ignore"):  # trial states
                    if f is None:  # f(t, y) rides along with the first stage evaluation
                        F = self._fun(np.concatenate([[t], times]), np.vstack([y, y + Z]))
                        f, F = F[0], F[1:]
                    else:
                        F = self._fun(times, y + Z)
            except FloatingPointError:
                return False, k + 1, Z, rate, f
            if not np.all(np.isfinite(F)):
                return False, k + 1, Z, rate, f
            G = tab.TI @ F
            MW = (mass @ W.T).T  # E applied to every transformed stage at once
            dW = np.empty_like(W)
            dW[0] = self._solve(lu_real, G[0] - tab.gamma / h * MW[0])
            for j, (mu, lu) in enumerate(zip(tab.mu, lu_pairs)):
                a, b = 1 + 2 * j, 2 + 2 * j
                dw = self._solve(lu, (G[a] + 1j * G[b]) - (mu / h) * (MW[a] + 1j * MW[b]))
                dW[a], dW[b] = dw.real, dw.imag
            dW_norm = rms(dW / scale)
            if dW_norm_old is not None:
                rate = dW_norm / dW_norm_old
                if rate >= 0.99:
                    return False, k + 1, Z, rate, f
                faccon = rate / (1 - rate)
                if faccon * dW_norm * rate ** (NEWTON_MAXITER - 1 - k) > self.newton_tol:
                    return False, k + 1, Z, rate, f  # will not converge in time
            W += dW
            Z = tab.T @ W
            if faccon * dW_norm <= self.newton_tol:
                self.faccon = faccon
                return True, k + 1, Z, rate, f
            dW_norm_old = max(dW_norm, EPS)
        return False, NEWTON_MAXITER, Z, rate, f

    def _quadrature(self, t: float, y: np.ndarray, h: float, Z: np.ndarray) -> bool:
        """The quadratures' stage increments ``h A p(y + Z)`` from the converged stages (in place;
        the Newton iterates lag one evaluation behind). False when the powers are not finite."""
        tab = self.tableau
        try:
            with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
                F = self._fun(t + h * tab.c, y + Z)
        except FloatingPointError:
            return False
        q = slice(y.size - self.quadratures, y.size)
        if not np.all(np.isfinite(F[:, q])):
            return False
        Z[:, q] = h * (tab.A @ F[:, q])
        return True

    def _predict_factor(self, h_abs, h_abs_old, error_norm, error_norm_old) -> float:
        if error_norm == 0:
            return MAX_FACTOR
        k = 1.0 / (self.tableau.s + 1)
        if error_norm_old is None or h_abs_old is None:
            multiplier = 1.0
        else:
            multiplier = h_abs / h_abs_old * (error_norm_old / error_norm) ** k
        return min(1.0, multiplier) * error_norm**-k

    def step(self, t_bound: float) -> None:
        """Take one accepted step, ending at ``t_bound`` at the latest."""
        s = self.state
        tab = self.tableau
        t, y, f = s.t, s.y, s.f
        min_step = 10 * abs(np.nextafter(t, np.inf) - t)
        h_abs, h_abs_old, error_norm_old = s.h_abs, s.h_abs_old, s.error_norm_old
        if not (h_abs > 0 and np.isfinite(h_abs)):
            raise SolverError(f"the step size at t = {t:.9g} s is not finite ({h_abs!r})")
        if h_abs > self.max_step:
            h_abs, h_abs_old, error_norm_old = self.max_step, None, None
        elif h_abs < min_step:
            h_abs, h_abs_old, error_norm_old = min_step, None, None
        J, current_jac = s.J, s.current_jac
        if J is None:
            J, current_jac = self._jac(t, y), True
        rejected = False
        while True:
            if h_abs < min_step:
                raise SolverError(f"step size underflow at t = {t:.9g} s (the model may be singular there)")
            t_new = min(t + h_abs, t_bound)
            h = t_new - t
            h_abs = h
            Z0 = np.zeros((tab.s, y.size)) if s.Q is None else self._dense(s, t + h * tab.c).T - y
            scale = self.atol + np.abs(y) * self.rtol
            while True:
                if self._lu is None or self._lu[0] != h:
                    self._factorise(h, J)
                converged, n_iter, Z, rate, f = self._newton(t, y, h, Z0, scale, f)
                if converged or current_jac:
                    break
                J, current_jac = self._jac(t, y), True
            if converged and self.quadratures:
                converged = self._quadrature(t, y, h, Z)
            if not converged:
                h_abs *= 0.5
                self.nreject += 1
                continue
            y_new = y + Z[-1]
            ZE = self.mass @ (Z.T @ tab.error) / h
            error = self._solve(self._lu[1], f + ZE)
            scale = self.atol + np.maximum(np.abs(y), np.abs(y_new)) * self.rtol
            error_norm = rms(error / scale)
            safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter)
            if (rejected or s.Q is None or s.restarted) and error_norm > 1:
                # first step or after a rejection: the refined estimate of RADAU5 (ESTRAD), so a
                # jump of the inputs does not read as local error
                try:
                    f_err = self._fun(np.array([t]), (y + error)[None])[0]
                    error_norm = rms(self._solve(self._lu[1], f_err + ZE) / scale)
                except FloatingPointError:
                    error_norm = np.inf
            if error_norm > 1 or not np.isfinite(error_norm):
                factor = self._predict_factor(h_abs, h_abs_old, error_norm, error_norm_old)
                h_abs *= max(MIN_FACTOR, safety * factor) if np.isfinite(factor) else MIN_FACTOR
                rejected = True
                self.nreject += 1
                continue
            break
        recompute_jac = n_iter > 2 and rate is not None and rate > 1e-3
        factor = min(MAX_FACTOR, safety * self._predict_factor(h_abs, h_abs_old, error_norm, error_norm_old))
        if not recompute_jac and factor < 1.2:
            factor = 1.0
        if recompute_jac:
            J, current_jac = self._jac(t_new, y_new), True
        else:
            current_jac = False
        self.nstep += 1
        self.state = RadauState(
            t=t_new,
            y=y_new,
            f=None,
            h_abs=h_abs * factor,
            h_abs_old=h_abs,
            error_norm_old=error_norm,
            t_old=t,
            y_old=y,
            Q=Z.T @ tab.dense,
            J=J,
            current_jac=current_jac,
            t_q=t_new,
        )

    # -- dense output ------------------------------------------------------------------------
    @staticmethod
    def _dense(s: RadauState, t: np.ndarray) -> np.ndarray:
        x = (np.atleast_1d(t) - s.t_old) / (s.t_q - s.t_old)
        p = np.cumprod(np.tile(x, (s.Q.shape[1], 1)), axis=0)
        return s.Q @ p + s.y_old[:, None]

    def dense(self, t) -> np.ndarray:
        """States at times ``t`` inside the last step, shape ``(n, len(t))``."""
        if self.state.Q is None:
            return np.repeat(self.state.y[:, None], np.size(t), axis=1)
        return self._dense(self.state, t)

    # -- state ---------------------------------------------------------------------------
    def get_state(self) -> RadauState:
        """A snapshot of the integrator's memory (immutable; arrays are copies)."""
        s = self.state
        copy = lambda a: None if a is None else a.copy()  # noqa: E731
        return replace(s, y=s.y.copy(), f=copy(s.f), y_old=copy(s.y_old), Q=copy(s.Q), J=copy(s.J))

    def set_state(self, state: RadauState) -> None:
        """Continue from a snapshot taken by :meth:`get_state`."""
        self.state = state
        self._lu = None

    def restart_at(self, t: float, y: np.ndarray) -> None:
        """Continue from ``(t, y)`` inside the last step after the right-hand side changed (an
        input jump). The Jacobian (marked stale) and the last collocation polynomial (as the
        Newton predictor) are kept; the first step is the starting-step estimate for the new
        right-hand side, at most the step that suited before (fewer rejections at the jump)."""
        s = self.state
        y = np.array(y, float)
        f = self._fun(np.array([t]), y[None])[0]
        h = min(self._initial_step(float(t), y, f), s.h_abs)
        self.state = replace(s, t=float(t), y=y, f=f, h_abs=h, current_jac=False,
                             error_norm_old=None, h_abs_old=None, restarted=True)
