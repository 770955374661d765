"""A reference evaluation of an :class:`~phs_blocks.core.plan.EvaluationPlan` in numpy, for the tests.

The blocks' Python hooks over the plan, written apart from the C engine (which runs the
blocks' C kernels): the engine's evaluation, Jacobian program and discrete gradient are checked
against it at random states.

Originally the product's numpy path; kept here as the tests' second opinion.

Functions over the plan (the descriptor form ``E xt' = (J - R) e + P s``, ``s = C y_p + B u``):
:func:`efforts`, :func:`evaluate` (rates, energy, outputs, powers; batched over states) and,
inside it, the analytic Jacobian by executing the plan's Jacobian program. This is the path
for blocks written only in Python; the compiled engine executes the same plan.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from phs_blocks.core.plan import EvaluationPlan


@dataclass
class Evaluation:
    """Everything the simulator needs at one descriptor state.

    Attributes
    ----------
    e : effort (gradient of H), ``f`` : ``(J - R) e + G u``, ``H`` : energy,
    y : outputs conjugate to the inputs, ``p_supplied = y . u``, ``p_dissipated = e . R e``.
    With ``jacobian=True`` also ``df`` (d f / d xt: dense for small systems, else sparse),
    ``dp_supplied`` and ``dp_dissipated`` (gradients of the powers with respect to ``xt``).
    """

    e: np.ndarray
    f: np.ndarray
    H: float
    y: np.ndarray
    p_supplied: float
    p_dissipated: float
    df: np.ndarray | sp.csr_matrix | None = None
    dp_supplied: np.ndarray | None = None
    dp_dissipated: np.ndarray | None = None


class _Linear:
    """A constant matrix applied to a batch of row vectors: ``X (k, n) -> X @ A^T``."""

    def __init__(self, matrix: sp.spmatrix, dense: bool) -> None:
        self.AT = matrix.toarray().T.copy() if dense else None
        self.A = None if dense else sp.csr_matrix(matrix)

    def __call__(self, X: np.ndarray) -> np.ndarray:
        if self.AT is not None:
            return X @ self.AT
        return np.asarray((self.A @ X.T).T)


def _ops(plan: EvaluationPlan) -> dict:
    """Hot-path forms of the plan's constant matrices (built once per plan, not pickled)."""
    ops = plan.cache.get("numpy")
    if ops is None:
        P0 = plan.ports.to_matrix(plan.ports_constant, dense=False)
        k = plan.kinetic
        contiguous = k.size and np.array_equal(k, np.arange(k[0], k[0] + k.size))
        ops = dict(
            K=_Linear(plan.K, plan.dense),
            out=_Linear(sp.vstack([plan.JR, plan.R, P0.T]), plan.dense),  # e -> [(J-R) e, R e, P0^T e]
            P0=_Linear(P0, plan.dense),
            P0T=_Linear(P0.T, plan.dense),
            mass=_Linear(plan.mass, plan.dense),
            CT=plan.connection.toarray().T,
            B=plan.input_map.toarray(),
            kinetic=slice(int(k[0]), int(k[0]) + k.size) if contiguous else k,
        )
        plan.cache["numpy"] = ops
    return ops


def efforts(plan: EvaluationPlan, X: np.ndarray, hessian: bool = False):
    """Efforts ``e (k, n)``, energies ``H (k,)`` and, with ``hessian``, the nonlinear Hessian
    values on the pattern of ``de`` (of the first state) for states ``X (k, n)``."""
    ops = _ops(plan)
    D = X - plan.x_rest
    e = ops["K"](D)  # zero in the kinetic columns
    energy = 0.5 * np.einsum("ij,ij->i", D, e)
    if plan.kinetic.size:
        k = ops["kinetic"]
        V = X[:, k]
        e[:, k] = V
        energy += 0.5 * np.einsum("ij,ij->i", V, ops["mass"](V))
    hess = np.zeros(plan.jacobian.de.nnz) if hessian else None
    for group in plan.energy_groups:
        idx = group.local_index
        h, dh, d2h = group.block_class.energy_terms(group.params, X[:, idx], hessian)
        energy += h.sum(axis=-1)
        if group.unique:
            e[:, idx] += dh
        else:
            for row, d in zip(e, dh):
                row += np.bincount(idx.ravel(), weights=d.ravel(), minlength=plan.n)
        if hessian:
            hess += np.bincount(group.hessian_at.ravel(), weights=d2h[0].ravel(), minlength=hess.size)
    return e, energy, hess


_efforts = efforts


def discrete_gradient(plan: EvaluationPlan, x0: np.ndarray, x1: np.ndarray, weight: np.ndarray | None = None
                      ) -> np.ndarray:
    """The midpoint discrete gradient of Gonzalez for a step from ``x0`` to ``x1``: ``e . (x1 -
    x0) = H(x1) - H(x0)`` (with ``E`` applied to the kinetic part), the midpoint efforts for the
    quadratic and kinetic energies and, per nonlinear block, the gradient at the midpoint plus a
    correction along the step in the metric ``weight`` (one per state)."""
    x0, x1 = np.asarray(x0, float), np.asarray(x1, float)
    weight = np.ones(plan.n) if weight is None else np.asarray(weight, float)
    ops = _ops(plan)
    xm = 0.5 * (x0 + x1)
    e = ops["K"]((xm - plan.x_rest)[None])[0]
    if plan.kinetic.size:
        e[ops["kinetic"]] = xm[ops["kinetic"]]
    eps = np.finfo(float).eps
    for group in plan.energy_groups:
        idx = group.local_index
        h = [group.block_class.energy_terms(group.params, x[None][:, idx], False) for x in (x0, x1, xm)]
        h0, h1, grad = h[0][0][0], h[1][0][0], h[2][1][0]
        dw = x1[idx] - x0[idx]
        w = weight[idx]
        num = h1 - h0 - np.sum(grad * dw, axis=-1)
        den = np.sum(w * dw * dw, axis=-1)
        ok = (den > 0) & (np.abs(num) > 8 * eps * (np.abs(h0) + np.abs(h1)))
        c = np.where(ok, num / np.where(den > 0, den, 1.0), 0.0)
        np.add.at(e, idx, grad + c[:, None] * w * dw)
    return e


def port_values(plan: EvaluationPlan, X: np.ndarray, derivatives: bool = False) -> list[dict]:
    """``{port: (g, dg)}`` of every port group for states ``X (k, n)``."""
    return [g.block_class.port_terms(g.params, X[:, g.local_index], derivatives) for g in plan.port_groups]


def _dynamic(plan: EvaluationPlan, values: list[dict]):
    """``(port, g of the blocks using it (k, n_used, n_own), dg or None)`` of every dynamic port."""
    for group, terms in zip(plan.port_groups, values):
        for port in group.ports:
            g, dg = terms[port.name]
            g = g if port.all_used else g[:, port.used]
            dg = None if dg is None else (dg if port.all_used else dg[:, port.used])
            yield port, g, dg


def observe(plan: EvaluationPlan, xt: np.ndarray) -> tuple[np.ndarray, np.ndarray | float, np.ndarray]:
    """Efforts, energy and conjugate outputs ``y = B^T P^T e`` (no rates, no dissipation).

    ``xt`` is one descriptor state (n,) or ``k`` of them (k, n), evaluated in one pass; what a
    run's output grid and an FMU's outputs need, much cheaper than :func:`evaluate`.
    """
    single = np.ndim(xt) == 1
    X = np.atleast_2d(np.asarray(xt, float))
    e, energy, _ = efforts(plan, X)
    y_ports = _ops(plan)["P0T"](e)
    for port, g, _ in _dynamic(plan, port_values(plan, X)):
        y_ports[:, port.column] += (g * e[:, port.own]).sum(axis=-1)
    y = y_ports @ _ops(plan)["B"]
    return (e[0], float(energy[0]), y[0]) if single else (e, energy, y)


def evaluate(plan: EvaluationPlan, xt: np.ndarray, u: np.ndarray, jacobian: bool = False,
             efforts: np.ndarray | None = None) -> Evaluation:
    """Evaluate the descriptor form ``E xt' = f(xt, u)``.

    Parameters
    ----------
    xt : ndarray (n,) or (k, n)
        Descriptor state(s); ``k`` states are evaluated in one vectorised pass.
    u : ndarray (m,) or (k, m)
        Inputs.
    jacobian : bool
        Also the Jacobian and the power gradients (one state only).
    efforts : ndarray (n,), optional
        Efforts to use in place of the gradient of the energy at ``xt`` (the discrete gradient
        of a step; the structure matrices are still those at ``xt``; no Jacobian).
    """
    single = np.ndim(xt) == 1
    if jacobian and not single:
        raise ValueError("the Jacobian is evaluated at one state at a time")
    ops = _ops(plan)
    n = plan.n
    X = np.atleast_2d(xt)
    U = np.broadcast_to(np.asarray(u, float), (X.shape[0], ops["B"].shape[1]))
    e, energy, hess = _efforts(plan, X, hessian=jacobian)
    if efforts is not None:
        if jacobian:
            raise ValueError("no Jacobian with replaced efforts")
        e = np.broadcast_to(np.asarray(efforts, float), X.shape).copy()
    values = port_values(plan, X, derivatives=jacobian)
    out = ops["out"](e)
    f, Re, y_ports = out[:, :n], out[:, n:2 * n], out[:, 2 * n:]
    dynamic = list(_dynamic(plan, values))
    for port, g, _ in dynamic:
        y_ports[:, port.column] += (g * e[:, port.own]).sum(axis=-1)
    source = y_ports @ ops["CT"] + U @ ops["B"].T
    f += ops["P0"](source)
    for port, g, _ in dynamic:
        f[:, port.own] += g * source[:, port.column][..., None]
    damping = _dissipation(plan, X, e, f, Re, jacobian)
    y = y_ports @ ops["B"]
    p_supplied = np.einsum("ij,ij->i", y, U)
    p_dissipated = np.einsum("ij,ij->i", e, Re)
    if not single:
        return Evaluation(e=e, f=f, H=energy, y=y, p_supplied=p_supplied, p_dissipated=p_dissipated)
    ev = Evaluation(e=e[0], f=f[0], H=float(energy[0]), y=y[0], p_supplied=float(p_supplied[0]),
                    p_dissipated=float(p_dissipated[0]))
    if jacobian:
        ev.df, ev.dp_supplied, ev.dp_dissipated = _jacobian(plan, e[0], hess, dynamic, source[0], Re[0], U[0],
                                                            damping)
    return ev


def _dissipation(plan: EvaluationPlan, X, e, f, Re, derivatives: bool) -> list:
    """State-dependent dissipation: ``f[acted] -= R e[acted]`` and ``Re[acted] += R e[acted]``
    (in place); returns ``(group, R, dR, e[acted])`` of the first state for the Jacobian."""
    out = []
    for group in plan.dissipation_groups:
        Rm, dR = group.block_class.dissipation_terms(group.params, X[:, group.local_index], derivatives)
        e_act = e[:, group.acted]
        r = np.einsum("knij,knj->kni", Rm, e_act)
        for k in range(X.shape[0]):
            force = np.bincount(group.acted.ravel(), weights=r[k].ravel(), minlength=plan.n)
            f[k] -= force
            Re[k] += force
        out.append((group, Rm[0], None if dR is None else dR[0], e_act[0]))
    return out


def dissipation_matrix(plan: EvaluationPlan, xt: np.ndarray) -> sp.csr_matrix:
    """The whole ``R`` at a descriptor state: the constant part plus the state-dependent parts."""
    R = plan.R
    X = np.atleast_2d(xt)
    for group in plan.dissipation_groups:
        Rm, _ = group.block_class.dissipation_terms(group.params, X[:, group.local_index], False)
        a = group.acted
        na = a.shape[1]
        rows, cols = np.repeat(a, na, axis=1).ravel(), np.tile(a, (1, na)).ravel()
        R = R + sp.csr_matrix((Rm[0].ravel(), (rows, cols)), shape=R.shape)
    return sp.csr_matrix(R)


def _jacobian(plan: EvaluationPlan, e, hess, dynamic, source, Re, u, damping):
    """Execute the Jacobian program at one state (see :mod:`phs_blocks.core.plan`)."""
    prog = plan.jacobian
    de = prog.de_constant + hess
    P = plan.ports_constant.copy()
    for port, g, _ in dynamic:
        np.add.at(P, port.g_at, g[0])
    t = prog.p_de
    dy = np.bincount(t.c, weights=P[t.a] * de[t.b], minlength=prog.dy.nnz)
    for port, _, dg in dynamic:
        np.add.at(dy, port.dy_at, np.einsum("uo,uol->ul", e[port.own], dg[0]))
    t = prog.c_dy
    cdy = np.bincount(t.c, weights=t.coef * dy[t.b], minlength=prog.cdy.nnz)
    df = prog.df_constant.copy()
    t = prog.jr_hessian
    df += np.bincount(t.c, weights=t.coef * hess[t.b], minlength=df.size)
    t = prog.p_cdy
    df += np.bincount(t.c, weights=P[t.a] * cdy[t.b], minlength=df.size)
    for port, _, dg in dynamic:
        np.add.at(df, port.ds_at, dg[0] * source[port.column][:, None, None])
    bu = plan.input_map @ u
    dp_supplied = np.bincount(prog.dy.cols, weights=dy * bu[prog.dy.rows], minlength=plan.n)
    dp_dissipated = 2.0 * np.bincount(prog.de.cols, weights=de * Re[prog.de.rows], minlength=plan.n)
    for group, Rm, dR, e_act in damping:  # the acted states are velocities: d e[acted] = I
        np.add.at(df, group.R_at, -Rm)
        np.add.at(df, group.dR_at, -np.einsum("nijl,nj->nil", dR, e_act))
        np.add.at(dp_dissipated, group.local_index, np.einsum("ni,nijl,nj->nl", e_act, dR, e_act))
    return prog.df.to_matrix(df, plan.dense), dp_supplied, dp_dissipated


def port_matrix(plan: EvaluationPlan, xt: np.ndarray) -> sp.csr_matrix:
    """All port maps (constant and state-dependent) at one state as a sparse ``(n, n_ports)`` matrix."""
    P = plan.ports_constant.copy()
    for port, g, _ in _dynamic(plan, port_values(plan, np.atleast_2d(xt))):
        np.add.at(P, port.g_at, g[0])
    return plan.ports.to_matrix(P, dense=False)
