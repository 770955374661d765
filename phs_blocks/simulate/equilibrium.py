"""Static equilibria under constant inputs: Newton on the equilibrium equations, with continuation
in the load, not integration to steady state.

At rest every velocity is zero, so the rows of ``E xt' = f(xt, u)`` split three ways:

* the momentum rows (force balance) and every row that depends on more than the velocities
  (the drift circuit): their ``f = 0`` are the equilibrium equations;
* the displacement rows ``q' = v``: satisfied by ``v = 0``, whatever ``q`` is (``q`` is fixed
  by the force balance);
* rows driven by the velocities only, ``x_r' = A_r(x) v`` (a chamber's top film,
  ``l_p' = eta d(theta, l_p) theta'``): ``x_r`` is not fixed by ``f = 0`` at all but by the path
  the structure took to get there (a Casimir of the interconnection). Along the quasi-static
  loading path ``dx_r = A_r(x) dq``; each continuation step integrates it by the midpoint rule,
  with the load steps kept small where such states move.

The loading path starts at rest (``u = 0``) and scales the inputs up to their target, which is
also the physical quasi-static path; ``start=`` continues from an equilibrium already found
instead (the path then runs from its inputs to the new ones).

:class:`EquilibriumEquations` gives the same equations linearised at a solution (the balance
rows and the path rows' ``dx_r = A_r dq``), for sensitivities of an equilibrium.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.linalg import lapack

from ..core.errors import EquilibriumError
from ..core.system import PortHamiltonianSystem
from ..core.evaluate import evaluator
from .tolerances import state_scales

#: Most continuation steps (accepted and rejected) of one equilibrium: a load the structure
#: cannot carry in fewer is refused (docs/scenario-reference.md, "Limits").
MAX_CONTINUATION_STEPS = 1_000
#: After this many steps, a continuation whose pace forecasts more than FORECAST_FACTOR times
#: the bound stops at once (a tip moment that would wind the strip round a million times).
FORECAST_AFTER = 50
FORECAST_FACTOR = 4


@dataclass
class Equilibrium:
    """A static equilibrium: the descriptor state, its efforts, energy and conjugate outputs."""

    xt: np.ndarray
    u: np.ndarray
    e: np.ndarray
    H: float
    y: np.ndarray
    stats: dict = field(default_factory=dict)


class _Jacobian:
    """``f`` and ``df/dxt`` (sparse) at a state, by the C engine."""

    def __init__(self, system: PortHamiltonianSystem) -> None:
        self.system = system
        self.plan = system.plan
        self.pattern = system.plan.jacobian.df

    def __call__(self, xt: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, sp.csr_matrix]:
        ev = evaluator(self.plan)
        f, _, _, _ = ev.point(xt, u, jacobian=True)
        return f, self.pattern.to_matrix(ev.jacobian()[0], dense=False)


class _Rows:
    """The classification of the rows and unknowns of a system (see the module docstring)."""

    def __init__(self, system: PortHamiltonianSystem, jacobian: _Jacobian) -> None:
        plan = system.plan
        n = plan.n
        self.kinetic = plan.kinetic
        self.unknown = np.setdiff1d(np.arange(n), self.kinetic)
        self.displacement_of = {int(k): int(d) for k, d in system.rate_pairs}
        displacement_rows = set(self.displacement_of.values())
        scales = state_scales(system, {name: 1.0 for name in system.input_names})
        probe = system.to_descriptor(system.x0)
        rng = np.random.default_rng(0)
        probe[self.unknown] += 1e-3 * scales[self.unknown] * rng.uniform(-1, 1, self.unknown.size)
        probe[self.kinetic] = 0.0
        D = jacobian(probe, np.zeros(len(system.input_names)))[1].tocsr()
        others = [r for r in self.unknown if r not in displacement_rows]
        on_unknowns = np.asarray(abs(D[:, self.unknown]).sum(axis=1)).ravel() != 0
        self.path = np.array([r for r in others if not on_unknowns[r]], dtype=int)
        self.balance = np.concatenate([self.kinetic, np.setdiff1d(others, self.path)]).astype(int)
        A = D[self.path][:, self.kinetic].tocoo()
        for r, j in zip(self.path[A.row], self.kinetic[A.col]):
            if int(j) not in self.displacement_of:
                raise EquilibriumError(
                    f"state {system.state_names[r]} moves with velocity {system.state_names[j]}, "
                    "which names no displacement (State.rate_of): its equilibrium is undetermined")
        if self.balance.size + self.path.size != self.unknown.size:
            raise EquilibriumError(
                f"{self.balance.size + self.path.size} equilibrium equations for {self.unknown.size} unknowns")
        where = {int(s): i for i, s in enumerate(self.unknown)}
        # dq (kinetic order) = S dz: the displacement paired with each velocity
        pairs = [(j, where[self.displacement_of[int(k)]]) for j, k in enumerate(self.kinetic)
                 if int(k) in self.displacement_of]
        rows_, cols_ = zip(*pairs) if pairs else ((), ())
        self.S = sp.csr_matrix((np.ones(len(pairs)), (rows_, cols_)), shape=(self.kinetic.size, self.unknown.size))
        self.path_in_z = np.array([where[int(r)] for r in self.path], dtype=int)
        self.scales = scales[self.unknown]
        self.paired_scales = np.maximum(self.S @ self.scales, 1e-300)


def solve_equilibrium(system: PortHamiltonianSystem, u, *, tol: float = 1e-10, max_path_step: float = 5.0,
                      max_load_step: float = 50.0, max_iterations: int = 30,
                      start: Equilibrium | None = None, max_steps: int = MAX_CONTINUATION_STEPS) -> Equilibrium:
    """The equilibrium under constant inputs ``u`` (ordered as ``system.input_names``), reached
    quasi-statically from rest.

    Parameters
    ----------
    tol : float
        Newton converges when every unknown changes by less than ``tol`` times its natural scale
        (or its magnitude, if larger).
    max_path_step : float
        Largest change of a displacement per load step, in natural scales (0.01 rad for a
        rotation), where path-driven states (top films) exist; ``max_load_step`` elsewhere (it
        keeps the continuation on the loading path's branch).
    start : Equilibrium, optional
        An equilibrium of the same system to continue from, in place of the rest state: the
        load then goes from ``start.u`` to ``u`` in a straight line, the path-driven states
        following it. (A HASEL chamber's top film is a function of the chamber's own angle along
        any path, so this reaches the equilibrium the path from rest reaches, to the midpoint
        rule's error; in general a path-driven state remembers the path.)
    max_steps : int
        Most continuation steps, accepted and rejected (:data:`MAX_CONTINUATION_STEPS`).

    Raises
    ------
    EquilibriumError
        When the continuation cannot proceed (no equilibrium on the loading path) or needs
        more than ``max_steps`` steps.
    """
    u = np.asarray(u, float).reshape(len(system.input_names))
    if not np.all(np.isfinite(u)):
        raise EquilibriumError("the inputs must be finite")
    jacobian, rows = _prepared(system)
    xt = system.to_descriptor(system.x0)
    u_from = np.zeros_like(u)
    if start is not None:
        xt, u_from = np.array(system.state_vector(start.xt, "start.xt"), float), np.asarray(start.u, float)
        if u_from.shape != u.shape:
            raise EquilibriumError(f"start has {u_from.size} inputs, the system {u.size}")
    xt[rows.kinetic] = 0.0
    lam, step = 0.0, (0.1 if rows.path.size else 1.0)
    limit = max_path_step if rows.path.size else max_load_step
    stats = dict(load_steps=0, newton_iterations=0, rejected=0)
    while lam < 1.0:
        taken = stats["load_steps"] + stats["rejected"]
        # The bound, and its forecast: steps so far over the load fraction reached (a rotation
        # grows about linearly with the load, and each step moves it by at most the limit).
        if taken >= max_steps or (taken >= FORECAST_AFTER and lam > 0 and taken / lam > FORECAST_FACTOR * max_steps):
            need = f"; at this pace it would need about {taken / lam:.2g}" if lam > 0 else ""
            raise EquilibriumError(
                f"no equilibrium within {max_steps} continuation steps: {taken} steps reached {lam:.3g} of the "
                f"inputs{need} (a load this large moves the structure further than quasi-static continuation "
                "follows; reduce it)")
        target = min(1.0, lam + step)
        new, iterations = _newton(jacobian, rows, xt, u_from + target * (u - u_from), tol, max_iterations)
        stats["newton_iterations"] += iterations
        moved = np.inf if new is None else np.max(np.abs(rows.S @ (new - xt)[rows.unknown]) / rows.paired_scales,
                                                   initial=0.0)
        if new is None or moved > limit:
            stats["rejected"] += 1
            step /= 2 if new is None else max(2.0, moved / limit)
            if step < 1e-9:
                raise EquilibriumError(
                    f"no equilibrium on the loading path beyond {lam:.6g} of the inputs (Newton does not converge)")
            continue
        xt, lam = new, target
        stats["load_steps"] += 1
        if moved < limit / 4:
            step *= 1.5
    e, H, y = system.observe(xt)
    return Equilibrium(xt=xt, u=u, e=e, H=H, y=y, stats=stats)


#: Newton systems of at most this many unknowns are solved dense (LAPACK), larger ones sparse.
DENSE_UNKNOWNS = 400


def _prepared(system: PortHamiltonianSystem) -> tuple[_Jacobian, _Rows]:
    """The system's Jacobian, row classification and Newton pattern (kept on its plan)."""
    kept = system.plan.cache.get("equilibrium")
    if kept is None or kept[0].system is not system:
        jacobian = _Jacobian(system)
        rows = _Rows(system, jacobian)
        rows.newton = _NewtonPattern(system, rows) if rows.unknown.size <= DENSE_UNKNOWNS else None
        kept = system.plan.cache["equilibrium"] = (jacobian, rows)
    return kept


class _NewtonPattern:
    """Where the values of ``df/dxt`` (on the plan's pattern, as the engine gives them) land in
    the dense Newton matrix ``[df_balance/dz; I_path - A S]`` and in ``A S`` (``A`` the path
    rows' columns of the velocities, ``S`` the velocity -> displacement pairing): gathers and
    scatters fixed once, so that an iteration builds no sparse matrix."""

    def __init__(self, system: PortHamiltonianSystem, rows: _Rows) -> None:
        pattern = system.plan.jacobian.df
        r, c = np.asarray(pattern.rows, np.int64), np.asarray(pattern.cols, np.int64)
        n = system.plan.n
        n_z, n_bal, n_path = rows.unknown.size, rows.balance.size, rows.path.size
        self.shape = (n_bal + n_path, n_z)
        self.unique = np.unique(r * n + c).size == r.size
        row_in = np.full(n, -1)
        row_in[rows.balance] = np.arange(n_bal)
        col_in = np.full(n, -1)
        col_in[rows.unknown] = np.arange(n_z)
        keep = (row_in[r] >= 0) & (col_in[c] >= 0)
        self.balance = (np.flatnonzero(keep), row_in[r[keep]], col_in[c[keep]])
        # A S: a path row's entry in velocity j lands in the column of j's displacement
        path_in = np.full(n, -1)
        path_in[rows.path] = np.arange(n_path)
        z_of_velocity = np.full(n, -1)
        where = {int(s): i for i, s in enumerate(rows.unknown)}
        for k in rows.kinetic:
            d = rows.displacement_of.get(int(k))
            if d is not None:
                z_of_velocity[int(k)] = where[d]
        keep = (path_in[r] >= 0) & (z_of_velocity[c] >= 0)
        self.path = (np.flatnonzero(keep), path_in[r[keep]], z_of_velocity[c[keep]])
        self.path_in_z = rows.path_in_z

    def _scatter(self, out: np.ndarray, where: tuple[np.ndarray, np.ndarray, np.ndarray], values: np.ndarray,
                 offset: int = 0) -> None:
        src, i, j = where
        if self.unique:
            out[offset + i, j] = values[src]
        else:
            np.add.at(out, (offset + i, j), values[src])

    def matrix(self, balance_values: np.ndarray) -> np.ndarray:
        """The balance rows of the Newton matrix (the path rows left zero)."""
        out = np.zeros(self.shape)
        self._scatter(out, self.balance, balance_values)
        return out

    def path_rows(self, out: np.ndarray, path_values: np.ndarray, n_balance: int) -> np.ndarray:
        """Write ``I_path - A S`` into the path rows of ``out``; returns ``A S`` (path x unknowns)."""
        AS = np.zeros((self.path_in_z.size, self.shape[1]))
        self._scatter(AS, self.path, path_values)
        out[n_balance:] = -AS
        out[n_balance + np.arange(self.path_in_z.size), self.path_in_z] += 1.0
        return AS


def _newton(jacobian: _Jacobian, rows: _Rows, xt_old: np.ndarray, u: np.ndarray, tol: float, max_iterations: int):
    """One load step: Newton from the last equilibrium; (state, iterations) or (None, iterations)."""
    if getattr(rows, "newton", None) is None:
        return _newton_sparse(jacobian, rows, xt_old, u, tol, max_iterations)
    pattern: _NewtonPattern = rows.newton
    ev = evaluator(jacobian.plan)
    z_old = xt_old[rows.unknown]
    z = z_old.copy()
    xt = xt_old.copy()
    n_bal = rows.balance.size
    for it in range(1, max_iterations + 1):
        xt[rows.unknown] = z
        with np.errstate(all="ignore"):
            try:
                f, _, _, _ = ev.point(xt, u, jacobian=True)
                Jz = pattern.matrix(ev.jacobian()[0])
                F = f[rows.balance]
                if rows.path.size:
                    ev.point(0.5 * (xt + xt_old), u, jacobian=True)
                    AS = pattern.path_rows(Jz, ev.jacobian()[0], n_bal)
                    F = np.concatenate([F, z[rows.path_in_z] - z_old[rows.path_in_z] - AS @ (z - z_old)])
            except FloatingPointError:
                return None, it
            if not np.all(np.isfinite(F)) or not np.all(np.isfinite(Jz)):
                return None, it
            _, _, dz, info = lapack.dgesv(Jz, -F, overwrite_a=1, overwrite_b=1)  # LU with partial pivoting
            if info != 0:
                return None, it
        if not np.all(np.isfinite(dz)):
            return None, it
        z = z + dz
        if np.all(np.abs(dz) <= tol * np.maximum(rows.scales, np.abs(z))):
            xt[rows.unknown] = z
            return xt, it
    return None, max_iterations


def _newton_sparse(jacobian: _Jacobian, rows: _Rows, xt_old: np.ndarray, u: np.ndarray, tol: float,
                   max_iterations: int):
    """:func:`_newton` on sparse matrices (SuperLU), for systems of many unknowns."""
    z_old = xt_old[rows.unknown]
    z = z_old.copy()
    xt = xt_old.copy()
    n_z = rows.unknown.size
    I_path = sp.csr_matrix((np.ones(rows.path.size), (np.arange(rows.path.size), rows.path_in_z)),
                           shape=(rows.path.size, n_z))
    for it in range(1, max_iterations + 1):
        xt[rows.unknown] = z
        with np.errstate(all="ignore"):
            try:
                f, D = jacobian(xt, u)
                residual = [f[rows.balance]]
                jac = [D[rows.balance][:, rows.unknown]]
                if rows.path.size:
                    A = jacobian(0.5 * (xt + xt_old), u)[1][rows.path][:, rows.kinetic]
                    residual.append(z[rows.path_in_z] - z_old[rows.path_in_z] - A @ (rows.S @ (z - z_old)))
                    jac.append(I_path - A @ rows.S)  # (the derivative of A along the step is left out)
            except FloatingPointError:
                return None, it
            F = np.concatenate(residual)
            Jz = sp.vstack(jac).tocsc()
            if not np.all(np.isfinite(F)) or not np.all(np.isfinite(Jz.data)):
                return None, it
            try:
                dz = spla.spsolve(Jz, -F)
            except (RuntimeError, ValueError):
                return None, it
        if not np.all(np.isfinite(dz)):
            return None, it
        z = z + dz
        if np.all(np.abs(dz) <= tol * np.maximum(rows.scales, np.abs(z))):
            xt[rows.unknown] = z
            return xt, it
    return None, max_iterations


class EquilibriumEquations:
    """The equations :func:`solve_equilibrium` solves, linearised at a solution (for sensitivities).

    The unknowns ``z = xt[unknown]`` (every state but the velocities, which are zero at rest)
    satisfy ``f(xt, u)[balance] = 0`` and, on the path rows, ``dx_r = A_r(x) dq`` (a chamber's
    top film: ``dl_p = eta d(theta, l_p) dtheta``). At a solution the tangent of both is
    ``T = [df_balance/dz; I_path - A S]`` (``S`` picks the displacement paired with each
    velocity), so a change ``dp`` of the inputs or of parameters moves the equilibrium by
    ``dz = -T^-1 dF/dp``, where ``dF/dp`` is ``df_balance/dp`` on the balance rows and zero on
    the path rows (for parameters that leave ``A_r`` unchanged).

    Parameters
    ----------
    system : PortHamiltonianSystem
    """

    def __init__(self, system: PortHamiltonianSystem) -> None:
        self.system = system
        self.jacobian = _Jacobian(system)
        self._rows = _Rows(system, self.jacobian)

    @property
    def unknown(self) -> np.ndarray:
        """Indices (into ``xt``) of the unknowns ``z``."""
        return self._rows.unknown

    @property
    def balance(self) -> np.ndarray:
        """Rows of ``f`` that vanish at an equilibrium."""
        return self._rows.balance

    @property
    def path(self) -> np.ndarray:
        """States (and rows) set by the loading path, not by ``f = 0``."""
        return self._rows.path

    def tangent(self, xt: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, sp.csc_matrix]:
        """``(f, T)`` at the equilibrium ``(xt, u)``: the descriptor form's ``f(xt, u)`` (all
        rows) and the tangent ``T`` (rows: ``balance`` then ``path``; columns: ``unknown``)."""
        rows = self._rows
        f, D = self.jacobian(np.asarray(xt, float), np.asarray(u, float))
        D = D.tocsr()
        blocks = [D[rows.balance][:, rows.unknown]]
        if rows.path.size:
            n_path = rows.path.size
            I_path = sp.csr_matrix((np.ones(n_path), (np.arange(n_path), rows.path_in_z)),
                                   shape=(n_path, rows.unknown.size))
            blocks.append(I_path - D[rows.path][:, rows.kinetic] @ rows.S)
        return f, sp.vstack(blocks).tocsc()
