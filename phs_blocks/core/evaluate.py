"""Evaluation of an :class:`~phs_blocks.core.plan.EvaluationPlan` at given states, by the C engine.

Functions over the plan (the descriptor form ``E xt' = (J - R) e + P s``, ``s = C y_p + B u``):
:func:`evaluate` (rates, energy, outputs, powers and, at one state, the analytic Jacobian from
the plan's Jacobian program), :func:`observe` (efforts, energy, outputs), the discrete gradient,
and the state-dependent matrices ``P(x)`` and ``R(x)``. Each thread gets its own evaluation
workspace over the plan's one engine model.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..engine import Evaluator
from .engine_model import engine_model
from .plan import EvaluationPlan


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


def evaluator(plan: EvaluationPlan) -> Evaluator:
    """This thread's evaluation workspace of the plan."""
    local = plan.cache.get("evaluators")
    if local is None:
        local = plan.cache.setdefault("evaluators", threading.local())
    ev = getattr(local, "evaluator", None)
    if ev is None:
        ev = local.evaluator = Evaluator(engine_model(plan))
    return ev


def _input_map(plan: EvaluationPlan) -> np.ndarray:
    B = plan.cache.get("input_map_dense")
    if B is None:
        B = plan.cache["input_map_dense"] = plan.input_map.toarray()
    return B


def observe(plan: EvaluationPlan, xt: np.ndarray) -> tuple[np.ndarray, np.ndarray | float, np.ndarray]:
    """Efforts, energy and conjugate outputs ``y = B^T P^T e`` (no rates, no dissipation) at one
    descriptor state (n,) or at ``k`` of them (k, n)."""
    single = np.ndim(xt) == 1
    e, H, yp = evaluator(plan).observe(np.atleast_2d(xt))
    y = yp @ _input_map(plan)
    return (e[0], float(H[0]), y[0]) if single else (e, H, y)


def efforts(plan: EvaluationPlan, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Efforts ``e (k, n)`` and energies ``H (k,)`` of states ``X (k, n)``."""
    e, H, _ = evaluator(plan).observe(np.atleast_2d(X))
    return e, H


def evaluate(plan: EvaluationPlan, xt: np.ndarray, u: np.ndarray, jacobian: bool = False) -> Evaluation:
    """Evaluate the descriptor form ``E xt' = f(xt, u)``.

    Parameters
    ----------
    xt : ndarray (n,) or (k, n)
        Descriptor state(s).
    u : ndarray (m,) or (k, m)
        Inputs.
    jacobian : bool
        Also the Jacobian and the power gradients (one state only).

    Raises
    ------
    FloatingPointError
        At a state outside the model's domain.
    """
    single = np.ndim(xt) == 1
    if jacobian and not single:
        raise ValueError("the Jacobian is evaluated at one state at a time")
    ev = evaluator(plan)
    B = _input_map(plan)
    X = np.atleast_2d(np.asarray(xt, float))
    U = np.broadcast_to(np.asarray(u, float), (X.shape[0], B.shape[1]))
    rows = []
    for x, uk in zip(X, U):
        f, H, ps, pd = ev.point(x, uk, jacobian)
        e, yp, _, _ = ev.results()
        rows.append((e, f, H, yp @ B, ps, pd))
    if not single:
        e, f, H, y, ps, pd = (np.array(c) for c in zip(*rows))
        return Evaluation(e=e, f=f, H=H, y=y, p_supplied=ps, p_dissipated=pd)
    e, f, H, y, ps, pd = rows[0]
    out = Evaluation(e=e, f=f, H=H, y=y, p_supplied=ps, p_dissipated=pd)
    if jacobian:
        df, ds, dd = ev.jacobian()
        out.df, out.dp_supplied, out.dp_dissipated = plan.jacobian.df.to_matrix(df, plan.dense), ds, dd
    return out


def discrete_gradient(plan: EvaluationPlan, x0: np.ndarray, x1: np.ndarray, weight: np.ndarray | None = None
                      ) -> np.ndarray:
    """The midpoint discrete gradient of Gonzalez for a step from ``x0`` to ``x1``: ``e . (x1 -
    x0) = H(x1) - H(x0)``, exact for the quadratic and kinetic energies, per nonlinear block the
    gradient at the midpoint plus the correction along the step in the metric ``weight``."""
    return evaluator(plan).discrete_gradient(x0, x1, weight)


def port_matrix(plan: EvaluationPlan, xt: np.ndarray) -> sp.csr_matrix:
    """All port maps (constant and state-dependent) at one state as a sparse ``(n, n_ports)`` matrix."""
    ev = evaluator(plan)
    ev.point(np.asarray(xt, float), np.zeros(plan.n_inputs))
    return plan.ports.to_matrix(ev.results()[3], dense=False)


def dissipation_matrix(plan: EvaluationPlan, xt: np.ndarray) -> sp.csr_matrix:
    """The whole ``R`` at a descriptor state: the constant part plus the state-dependent parts."""
    R = plan.R
    if not plan.dissipation_groups:
        return sp.csr_matrix(R)
    values = evaluator(plan).dissipation(np.asarray(xt, float))
    at = 0
    for group in plan.dissipation_groups:
        a = group.acted
        nb, na = a.shape
        rows, cols = np.repeat(a, na, axis=1).ravel(), np.tile(a, (1, na)).ravel()
        R = R + sp.csr_matrix((values[at:at + nb * na * na], (rows, cols)), shape=R.shape)
        at += nb * na * na
    return sp.csr_matrix(R)
