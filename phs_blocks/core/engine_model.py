"""An evaluation plan as the C engine's model: its model file, and the Python callbacks of the
block classes whose nonlinear hooks exist only in Python.

A block class runs on a builtin C kernel when :meth:`~phs_blocks.core.block.Block.compiled_kernel`
names one (all shipped blocks); otherwise the engine calls the class's Python hooks
(``energy_terms``, ``port_terms``, ``dissipation_terms``) through a callback, once per evaluated
state, from the same C integrators. :func:`python_groups` lists such classes (what a run says
once), and the model of a plan is built once and cached on it.
"""

from __future__ import annotations

import warnings
from typing import Any, Callable

import numpy as np
import scipy.sparse as sp

from ..engine import Model, kernel_id
from ..engine import library as L
from ..engine.binding import hold
from ..engine.model_file import write
from .errors import PythonBlocksWarning
from .ordering import band_order
from .plan import EvaluationPlan


def _kernel_name(block_class, attribute: str) -> str | None:
    kernel = block_class.compiled_kernel()
    return None if kernel is None else getattr(kernel, attribute, None)


def _builtin(block_class, attribute: str) -> tuple[int, tuple[str, ...]]:
    """``(kernel id, parameter columns)`` of a class's builtin kernel, or ``(0, ())``."""
    name = _kernel_name(block_class, attribute)
    if not name:
        return 0, ()
    kid, _ = kernel_id(name)
    if kid == 0:
        raise ValueError(f"{block_class.__name__}.compiled_kernel names {name!r}, which the engine does not have")
    return kid, tuple(block_class.compiled_kernel().parameters)


def python_groups(plan: EvaluationPlan) -> list[str]:
    """Names of the block classes of ``plan`` evaluated through Python callbacks."""
    names = []
    for groups, attribute in ((plan.energy_groups, "energy"), (plan.port_groups, "ports"),
                              (plan.dissipation_groups, "dissipation")):
        for g in groups:
            if _builtin(g.block_class, attribute)[0] == 0 and g.block_class.__name__ not in names:
                names.append(g.block_class.__name__)
    return names


def _columns(params, names) -> np.ndarray:
    return np.column_stack([np.asarray(getattr(params, name), float) for name in names])


def _csr(matrix) -> dict[str, np.ndarray]:
    out = sp.csr_matrix(matrix, dtype=float)
    out.sum_duplicates()
    out.sort_indices()
    return {"indptr": out.indptr, "indices": out.indices, "data": out.data}


def entries(plan: EvaluationPlan) -> dict[str, Any]:
    """The plan as the named arrays of the engine's model file (see ``engine/model.c``)."""
    prog = plan.jacobian
    E = sp.coo_matrix(plan.E)
    out: dict[str, Any] = dict(n=plan.n, m=plan.n_inputs, n_ports=plan.n_ports, x_rest=plan.x_rest,
                               kinetic=plan.kinetic)
    for name, matrix in (("K", plan.K), ("JR", plan.JR), ("R", plan.R), ("C", plan.connection),
                         ("B", plan.input_map), ("mass", plan.mass)):
        for part, values in _csr(matrix).items():
            out[f"{name}.{part}"] = values
    out.update(
        p_rows=plan.ports.rows, p_cols=plan.ports.cols, p_const=plan.ports_constant,
        de_rows=prog.de.rows, de_cols=prog.de.cols, de_const=prog.de_constant,
        dy_rows=prog.dy.rows, dy_cols=prog.dy.cols,
        df_rows=prog.df.rows, df_cols=prog.df.cols, df_const=prog.df_constant,
        n_cdy=prog.cdy.nnz,
        pde_a=prog.p_de.a, pde_b=prog.p_de.b, pde_c=prog.p_de.c,
        cdy_coef=prog.c_dy.coef, cdy_b=prog.c_dy.b, cdy_c=prog.c_dy.c,
        jrh_coef=prog.jr_hessian.coef, jrh_b=prog.jr_hessian.b, jrh_c=prog.jr_hessian.c,
        pcdy_a=prog.p_cdy.a, pcdy_b=prog.p_cdy.b, pcdy_c=prog.p_cdy.c,
        E_rows=E.row, E_cols=E.col, E_vals=E.data,
        n_energy=len(plan.energy_groups), n_port_groups=len(plan.port_groups),
        n_dissipation=len(plan.dissipation_groups),
        order=band_order(plan.n, (prog.df.rows, prog.df.cols), (E.row, E.col)),
    )
    for i, g in enumerate(plan.energy_groups):
        kid, names = _builtin(g.block_class, "energy")
        par = _columns(g.params, names) if kid else np.zeros((g.local_index.shape[0], 0))
        nb, nl = g.local_index.shape
        out.update({f"energy.{i}.dims": [nb, nl, par.shape[1]], f"energy.{i}.kernel": kid,
                    f"energy.{i}.par": par, f"energy.{i}.idx": g.local_index, f"energy.{i}.hess_at": g.hessian_at})
    for i, g in enumerate(plan.port_groups):
        kid, names = _builtin(g.block_class, "ports")
        par = _columns(g.params, names) if kid else np.zeros((g.local_index.shape[0], 0))
        nb, nl = g.local_index.shape
        out.update({f"ports.{i}.dims": [nb, nl, par.shape[1], g.own_index.shape[1], len(g.port_names), len(g.ports)],
                    f"ports.{i}.kernel": kid, f"ports.{i}.par": par, f"ports.{i}.idx": g.local_index})
        for d, p in enumerate(g.ports):
            out.update({f"ports.{i}.{d}.slot": p.slot, f"ports.{i}.{d}.used": p.used,
                        f"ports.{i}.{d}.column": p.column, f"ports.{i}.{d}.own": p.own,
                        f"ports.{i}.{d}.g_at": p.g_at, f"ports.{i}.{d}.dy_at": p.dy_at,
                        f"ports.{i}.{d}.ds_at": p.ds_at})
    for i, g in enumerate(plan.dissipation_groups):
        kid, names = _builtin(g.block_class, "dissipation")
        nb, na = g.acted.shape
        par = _columns(g.params, names) if kid else np.zeros((nb, 0))
        out.update({f"dissipation.{i}.dims": [nb, na, g.local_index.shape[1], par.shape[1]],
                    f"dissipation.{i}.kernel": kid, f"dissipation.{i}.par": par,
                    f"dissipation.{i}.acted": g.acted, f"dissipation.{i}.idx": g.local_index,
                    f"dissipation.{i}.R_at": g.R_at, f"dissipation.{i}.dR_at": g.dR_at})
    return out


def model_file(plan: EvaluationPlan) -> bytes:
    """The plan's model file (cached on the plan)."""
    blob = plan.cache.get("engine_file")
    if blob is None:
        blob = plan.cache["engine_file"] = write(entries(plan))
    return blob


def engine_model(plan: EvaluationPlan) -> Model:
    """The plan loaded into the engine, with callbacks for its Python-only block classes (cached
    on the plan; shareable by threads)."""
    model = plan.cache.get("engine_model")
    if model is None:
        model = plan.cache["engine_model"] = Model(model_file(plan), python_kernels(plan))
    return model


def python_kernels(plan: EvaluationPlan) -> list:
    """The ctypes callbacks of the plan's groups whose hooks exist only in Python:
    ``[(kind, group, fn)]`` for :class:`~phs_blocks.engine.Model`."""
    kernels = []
    for i, g in enumerate(plan.energy_groups):
        if _builtin(g.block_class, "energy")[0] == 0:
            kernels.append((L.ENERGY, i, L.ENERGY_FN(_energy_callback(g.block_class, g.params))))
    for i, g in enumerate(plan.port_groups):
        if _builtin(g.block_class, "ports")[0] == 0:
            kernels.append((L.PORTS, i, L.PORTS_FN(_ports_callback(g.block_class, g.params, g.port_names))))
    for i, g in enumerate(plan.dissipation_groups):
        if _builtin(g.block_class, "dissipation")[0] == 0:
            kernels.append((L.DISSIPATION, i, L.DISSIPATION_FN(_dissipation_callback(g.block_class, g.params))))
    return kernels


def say_python_blocks(plan: EvaluationPlan, stacklevel: int = 3) -> list[str]:
    """Warn once per plan when some of its blocks run through Python callbacks; their names."""
    names = plan.cache.get("python_groups")
    if names is None:
        names = plan.cache["python_groups"] = python_groups(plan)
        if names:
            warnings.warn(f"block class{'es' if len(names) > 1 else ''} {', '.join(names)} "
                          f"{'have' if len(names) > 1 else 'has'} nonlinear hooks only in Python: the C engine "
                          "calls them back at every evaluation (a compiled kernel would be faster)",
                          PythonBlocksWarning, stacklevel=stacklevel)
    return names


# -- callbacks -----------------------------------------------------------------------------------
def _guard(body: Callable[[], None]) -> int:
    """0 when ``body`` ran; 1 for a state outside the model's domain; -1 (the run stops and the
    exception is raised again when the engine returns) for any other error."""
    try:
        with np.errstate(all="ignore"):
            body()
        return 0
    except FloatingPointError:
        return 1
    except BaseException as err:  # noqa: BLE001
        hold(err)
        return -1


def _energy_callback(block_class, params):
    def callback(ctx, nb, npar, par, nl, w, h, grad, hess):
        def body():
            W = np.ctypeslib.as_array(w, (nb, nl)).copy()
            hh, dh, d2h = block_class.energy_terms(params, W, bool(hess))
            np.ctypeslib.as_array(h, (nb,))[:] = np.reshape(hh, (nb,))
            np.ctypeslib.as_array(grad, (nb, nl))[:] = np.reshape(dh, (nb, nl))
            if hess:
                np.ctypeslib.as_array(hess, (nb, nl, nl))[:] = np.reshape(d2h, (nb, nl, nl))
        return _guard(body)
    return callback


def _ports_callback(block_class, params, port_names):
    def callback(ctx, nb, npar, par, nl, n_own, w, g, dg):
        def body():
            W = np.ctypeslib.as_array(w, (nb, nl)).copy()
            terms = block_class.port_terms(params, W, bool(dg))
            G = np.ctypeslib.as_array(g, (nb, len(port_names), n_own))
            G[:] = 0.0
            dG = np.ctypeslib.as_array(dg, (nb, len(port_names), n_own, nl)) if dg else None
            if dG is not None:
                dG[:] = 0.0
            for slot, name in enumerate(port_names):
                value, derivative = terms[name]
                G[:, slot] = np.reshape(value, (nb, n_own))
                if dG is not None:
                    dG[:, slot] = np.reshape(derivative, (nb, n_own, nl))
        return _guard(body)
    return callback


def _dissipation_callback(block_class, params):
    def callback(ctx, nb, npar, par, na, nl, w, R, dR):
        def body():
            W = np.ctypeslib.as_array(w, (nb, nl)).copy()
            Rm, dRm = block_class.dissipation_terms(params, W, bool(dR))
            np.ctypeslib.as_array(R, (nb, na, na))[:] = np.reshape(Rm, (nb, na, na))
            if dR:
                np.ctypeslib.as_array(dR, (nb, na, na, nl))[:] = np.reshape(dRm, (nb, na, na, nl))
        return _guard(body)
    return callback
