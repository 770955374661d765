"""The compiled engine from Python: plans as arrays, input pieces, and :class:`CompiledRadau`.

The extension ``_radau`` (Cython, built by ``pip install``) runs the Radau IIA step loop and the
evaluation of a plan whose nonlinear blocks provide compiled kernels
(:meth:`~phs_blocks.core.block.Block.compiled_kernel`) with inputs that are, on every segment
between breakpoints, ``c0 + c1 (t - t0) + amp sin(omega t + phase)`` (every shipped signal kind).
Anything else runs on the numpy path; :func:`why_not_compiled` says why.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Any, Callable, Sequence

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import reverse_cuthill_mckee

from ..blocks import compiled as _block_kernels
from ..core.plan import EvaluationPlan
from .radau import SolverError, radau_tableau
from .signals import Constant, Pulse, Ramp, Signal, Sine, Square, Step, Table

try:
    from . import _radau
except ImportError as err:  # not built: the numpy path
    _radau = None
    IMPORT_ERROR: str | None = f"{type(err).__name__}: {err}"
else:
    IMPORT_ERROR = None

#: Signal kinds that are linear between their breakpoints.
_LINEAR = (Constant, Step, Pulse, Ramp, Square, Table)


def available() -> bool:
    """True when the compiled engine and the compiled block kernels are built and load."""
    return _radau is not None and _block_kernels.IMPORT_ERROR is None


def build_error() -> str | None:
    """Why the extensions do not load (None when they do)."""
    if _radau is None:
        return f"phs_blocks.simulate._radau: {IMPORT_ERROR}"
    if _block_kernels.IMPORT_ERROR is not None:
        return f"phs_blocks.blocks._kernels: {_block_kernels.IMPORT_ERROR}"
    return None


def signal_piece(signal: Signal, a: float, b: float) -> tuple[float, ...] | None:
    """``(c0, c1, t0, amp, omega, phase)`` of a signal on the segment ``(a, b]`` between two of
    its breakpoints, or None when the signal has no such form."""
    if type(signal) is Sine:
        return (signal.offset, 0.0, a, signal.amplitude, 2 * math.pi * signal.frequency, signal.phase)
    if type(signal) in _LINEAR:
        if not (math.isfinite(b) and b > a):
            return (signal.at(a), 0.0, a, 0.0, 0.0, 0.0)
        # two interior points: edges are where rounding decides which side a value belongs to
        t1, t2 = a + (b - a) / 3, a + 2 * (b - a) / 3
        v1, v2 = signal.at(t1), signal.at(t2)
        slope = (v2 - v1) / (t2 - t1)
        return (v1 - slope * (t1 - a), slope, a, 0.0, 0.0, 0.0)
    return None


def pieces(signals: Sequence[Signal], a: float, b: float) -> np.ndarray:
    """The pieces of all inputs on ``(a, b]`` as an ``(m, 6)`` array."""
    rows = [signal_piece(s, a, b) for s in signals]
    if any(r is None for r in rows):
        raise ValueError("a signal without a compiled form")
    return np.array(rows, float).reshape(len(signals), 6)


def why_not_compiled(plan: EvaluationPlan, signals: Sequence[Signal] = ()) -> str | None:
    """Why a run of ``plan`` with ``signals`` cannot use the compiled engine (None if it can)."""
    error = build_error()
    if error:
        return f"the compiled engine is not built ({error})"
    for group in plan.energy_groups:
        k = group.block_class.compiled_kernel()
        if k is None or k.energy is None:
            return f"block class {group.block_class.__name__} has a nonlinear energy without a compiled kernel"
    for group in plan.port_groups:
        k = group.block_class.compiled_kernel()
        if k is None or k.ports is None:
            return f"block class {group.block_class.__name__} has state-dependent ports without a compiled kernel"
    for group in plan.dissipation_groups:
        k = group.block_class.compiled_kernel()
        if k is None or k.dissipation is None:
            return f"block class {group.block_class.__name__} has state-dependent dissipation without a compiled kernel"
    for s in signals:
        if signal_piece(s, 0.0, 1.0) is None:
            return f"input signal {type(s).__name__} has no compiled form"
    return None


def _parameters(block_class, params, names: Sequence[str]) -> np.ndarray:
    return np.column_stack([np.asarray(getattr(params, name), float) for name in names])


def plan_arrays(plan: EvaluationPlan) -> dict[str, Any]:
    """The plan as the mapping of arrays that ``_radau.PlanProblem`` reads (cached on the plan)."""
    cached = plan.cache.get("compiled_arrays")
    if cached is not None:
        return cached
    prog = plan.jacobian
    energy = []
    for g in plan.energy_groups:
        k = g.block_class.compiled_kernel()
        energy.append(dict(capsule=k.energy, par=_parameters(g.block_class, g.params, k.parameters),
                           idx=g.local_index, hess_at=g.hessian_at))
    ports = []
    for g in plan.port_groups:
        k = g.block_class.compiled_kernel()
        dynamic = [dict(slot=p.slot, used=p.used, column=p.column, own=p.own, g_at=p.g_at, dy_at=p.dy_at,
                        ds_at=p.ds_at) for p in g.ports]
        ports.append(dict(capsule=k.ports, par=_parameters(g.block_class, g.params, k.parameters),
                          idx=g.local_index, n_own=g.own_index.shape[1], n_slots=len(g.port_names),
                          dynamic=dynamic))
    dissipation = []
    for g in plan.dissipation_groups:
        k = g.block_class.compiled_kernel()
        dissipation.append(dict(capsule=k.dissipation, par=_parameters(g.block_class, g.params, k.parameters),
                                acted=g.acted, idx=g.local_index, R_at=g.R_at, dR_at=g.dR_at))
    E = sp.coo_matrix(plan.E)

    def csr(m):
        out = sp.csr_matrix(m, dtype=float)
        out.sum_duplicates()
        return out

    arrays = dict(
        n=plan.n, m=plan.n_inputs, n_ports=plan.n_ports, x_rest=plan.x_rest, kinetic=plan.kinetic,
        K=csr(plan.K), JR=csr(plan.JR), R=csr(plan.R), C=csr(plan.connection), B=csr(plan.input_map),
        mass=csr(plan.mass), p_rows=plan.ports.rows, p_cols=plan.ports.cols, p_const=plan.ports_constant,
        energy=energy, ports=ports, dissipation=dissipation,
        de_rows=prog.de.rows, de_cols=prog.de.cols, de_const=prog.de_constant,
        dy_rows=prog.dy.rows, dy_cols=prog.dy.cols,
        pde_a=prog.p_de.a, pde_b=prog.p_de.b, pde_c=prog.p_de.c,
        cdy_coef=prog.c_dy.coef, cdy_b=prog.c_dy.b, cdy_c=prog.c_dy.c, n_cdy=prog.cdy.nnz,
        df_rows=prog.df.rows, df_cols=prog.df.cols, df_const=prog.df_constant,
        jrh_coef=prog.jr_hessian.coef, jrh_b=prog.jr_hessian.b, jrh_c=prog.jr_hessian.c,
        pcdy_a=prog.p_cdy.a, pcdy_b=prog.p_cdy.b, pcdy_c=prog.p_cdy.c,
        E_rows=E.row, E_cols=E.col, E_vals=E.data,
        order=band_order(plan.n, (prog.df.rows, prog.df.cols), (E.row, E.col)),
    )
    plan.cache["compiled_arrays"] = arrays
    return arrays


#: Relabellings tried by :func:`band_order` (reverse Cuthill-McKee depends on where it starts).
ORDER_TRIALS = 16


def band_order(n: int, *coordinates: tuple[np.ndarray, np.ndarray]) -> np.ndarray:
    """A bandwidth-reducing ordering: Cuthill-McKee of the symmetrised pattern started from a
    pseudo-peripheral state (an end of the strip: started in the middle, every level of the
    search holds both halves and the band doubles), against reverse Cuthill-McKee of several
    deterministic relabellings; the least band-LU work ``n kl (kl + ku)`` wins. The search costs
    a few milliseconds; it is remembered per pattern, so re-assembling a model with new
    parameter values (identification, sweeps) does not repeat it."""
    rows = np.concatenate([np.asarray(r, dtype=np.intp) for r, _ in coordinates])
    cols = np.concatenate([np.asarray(c, dtype=np.intp) for _, c in coordinates])
    return np.array(_band_order(n, rows.tobytes(), cols.tobytes()))


@lru_cache(maxsize=64)
def _band_order(n: int, rows_bytes: bytes, cols_bytes: bytes) -> tuple[int, ...]:
    rows, cols = np.frombuffer(rows_bytes, dtype=np.intp), np.frombuffer(cols_bytes, dtype=np.intp)
    graph = sp.csr_matrix((np.ones(2 * rows.size), (np.r_[rows, cols], np.r_[cols, rows])), shape=(n, n))
    graph.sum_duplicates()

    def cost(order: np.ndarray) -> int:
        position = np.empty(n, dtype=np.intp)
        position[order] = np.arange(n)
        d = position[rows] - position[cols]
        kl, ku = max(int(d.max(initial=0)), 0), max(int(-d.min(initial=0)), 0)
        return kl * (kl + ku + 1)

    candidates = [_cuthill_mckee(graph, start) for start in _peripheral_states(graph)]
    rng = np.random.default_rng(0)
    for trial in range(ORDER_TRIALS):
        label = np.arange(n) if trial == 0 else rng.permutation(n)
        relabelled = graph[label][:, label].tocsr()
        candidates.append(label[np.asarray(reverse_cuthill_mckee(relabelled, symmetric_mode=True), dtype=np.intp)])
    best = min(candidates, key=cost)
    return tuple(int(i) for i in best)


def _peripheral_states(graph: sp.csr_matrix) -> list[int]:
    """Both ends of a pseudo-diameter of every connected part (George and Liu's search: from a
    state of least degree, walk to a least-degree state of the last breadth-first level until the
    eccentricity stops growing); the parts' ends in the order of their lowest state."""
    from scipy.sparse.csgraph import connected_components, shortest_path

    degree = np.diff(graph.indptr)
    _, part = connected_components(graph, directed=False)
    ends = []
    for p in np.unique(part):
        members = np.flatnonzero(part == p)
        start = int(members[np.argmin(degree[members])])
        eccentricity = -1
        for _ in range(8):
            distance = shortest_path(graph, unweighted=True, indices=start, directed=False)
            far = distance[members].max()
            if far <= eccentricity:
                break
            eccentricity = far
            last = members[distance[members] == far]
            previous, start = start, int(last[np.argmin(degree[last])])
        ends.extend([previous, start])
    return ends


def _cuthill_mckee(graph: sp.csr_matrix, start: int) -> np.ndarray:
    """Cuthill-McKee from ``start`` (neighbours by increasing degree); each further connected part
    from its least-degree state."""
    n = graph.shape[0]
    indptr, indices = graph.indptr, graph.indices
    degree = np.diff(indptr)
    seen = np.zeros(n, dtype=bool)
    order: list[int] = []
    for root in [start] + list(np.argsort(degree, kind="stable")):
        if seen[root]:
            continue
        seen[root] = True
        queue = [int(root)]
        head = 0
        while head < len(queue):
            node = queue[head]
            head += 1
            neighbours = indices[indptr[node]:indptr[node + 1]]
            fresh = neighbours[~seen[neighbours]]
            if fresh.size:
                fresh = np.unique(fresh)
                fresh = fresh[np.argsort(degree[fresh], kind="stable")]
                seen[fresh] = True
                queue.extend(fresh.tolist())
        order.extend(queue)
    return np.array(order, dtype=np.intp)


def plan_problem(plan: EvaluationPlan):
    """A fresh ``_radau.PlanProblem`` of the plan (its own input pieces and work arrays)."""
    return _radau.PlanProblem(plan_arrays(plan))


def py_problem(fun: Callable, jac: Callable, mass) -> Any:
    """A ``_radau.PyProblem``: ``E y' = fun(t, Y)`` given by Python callables (dense)."""
    return _radau.PyProblem(fun, jac, mass)


@dataclass(frozen=True)
class CompiledRadauState:
    """A snapshot of :class:`CompiledRadau` (plain arrays and numbers; picklable)."""

    data: dict

    @property
    def t(self) -> float:
        return self.data["t"]

    @property
    def y(self) -> np.ndarray:
        return self.data["y"]

    @property
    def h_abs(self) -> float:
        return self.data["h_abs"]


class CompiledRadau:
    """Radau IIA (3, 5 or 7 stages) in compiled code on a ``_radau`` problem.

    Same algorithm and parameters as :class:`phs_blocks.simulate.radau.Radau`; ``order`` is the
    band ordering of the ``x`` components (RCM of the Jacobian and mass patterns by default).
    """

    def __init__(self, problem, t0: float, y0: np.ndarray, rtol: float, atol: np.ndarray, *,
                 stages: int = 5, first_step: float | None = None, max_step: float = np.inf,
                 order: np.ndarray | None = None) -> None:
        tab = radau_tableau(stages)
        tableau = dict(s=tab.s, c=tab.c, gamma=tab.gamma, mu=tab.mu, T=tab.T, TI=tab.TI, error=tab.error,
                       dense=tab.dense, A=tab.A)
        if order is None:
            jr, jc, mr, mc = problem.pattern()
            order = band_order(problem.n, (jr, jc), (mr, mc))
        self.problem = problem
        self.core = _radau.RadauCore(problem, tableau, float(rtol), np.asarray(atol, float), float(max_step),
                                     float(t0), np.asarray(y0, float),
                                     float("nan") if first_step is None else float(first_step), order)

    # -- the integrator protocol -------------------------------------------------------------
    @property
    def t(self) -> float:
        return self.core.t

    @property
    def y(self) -> np.ndarray:
        return self.core.y_now

    def _check(self, status: int) -> None:
        if status == 2:
            raise SolverError(f"step size underflow at t = {self.core.t:.9g} s (the model may be singular there)")
        if status == 3:
            raise SolverError(f"the step size at t = {self.core.t:.9g} s is not finite ({self.core.h_abs!r})")
        if status:
            raise SolverError(f"the model left its domain at t = {self.core.t:.9g} s "
                              "(the Jacobian could not be evaluated at an accepted state)")

    def step(self, t_bound: float) -> None:
        """One accepted step, ending at ``t_bound`` at the latest."""
        self._check(self.core.step(float(t_bound)))

    def run(self, t_stop: float, t_bound: float, times: np.ndarray, out: np.ndarray, k: int,
            tol: float = 0.0, progress: Callable[[float], None] | None = None) -> int:
        """Step until ``t >= t_stop`` (steps end at ``t_bound`` at the latest), writing the states
        at ``times[k:]`` passed on the way into the rows of ``out``; returns the next ``k``."""
        k, status = self.core.run(float(t_bound), float(t_stop), times, out, int(k), float(tol), progress)
        self._check(status)
        return k

    def dense(self, t) -> np.ndarray:
        """States at times ``t`` inside the last step, ``(N, len(t))``."""
        return self.core.dense(t)

    def state_at(self, t: float) -> np.ndarray:
        """The state at one time inside the last step, ``(N,)``."""
        return self.core.dense_at(float(t))

    def restart_at(self, t: float, y: np.ndarray) -> None:
        self.core.restart_at(float(t), np.asarray(y, float))

    def get_state(self) -> CompiledRadauState:
        return CompiledRadauState(self.core.get_state())

    def set_state(self, state: CompiledRadauState) -> None:
        self.core.set_state(state.data)

    def stats(self) -> dict[str, int]:
        return dict(steps=self.core.nstep, rejected=self.core.nreject, f_evals=self.problem.nfev,
                    jacobians=self.problem.njev, factorisations=self.core.nlu)
