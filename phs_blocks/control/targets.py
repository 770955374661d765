"""What the laws aim at: the family of equilibria with every driven input at one voltage (the
IDA-PBC feedforward along a tip reference), and the equilibrium of a rest shape (per-chamber
voltages by Newton over the equilibrium solver)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.interpolate import PchipInterpolator

from ..core.errors import ControlError, EquilibriumError
from ..simulate.equilibrium import solve_equilibrium
from .plant import Plant


@dataclass(frozen=True)
class Family:
    """Equilibria with every driven input at one voltage ``u`` (no load): tip, angles, torques,
    solved up to ``EXTEND * u_max`` (room for the integrator on a weaker plant); the reachable
    tips are those of ``[u_min, u_max]``."""

    u: np.ndarray
    tip: np.ndarray
    theta: np.ndarray
    torque: np.ndarray
    u_min: float
    u_max: float

    @property
    def y_min(self) -> float:
        return float(np.interp(self.u_min, self.u, self.tip))

    @property
    def y_max(self) -> float:
        return float(np.interp(self.u_max, self.u, self.tip))

    def at(self, r: float) -> tuple[np.ndarray, np.ndarray]:
        """``(theta*, tau*)`` of the equilibrium with tip ``r`` (clipped to the family)."""
        if not hasattr(self, "_interp"):
            object.__setattr__(self, "_interp", PchipInterpolator(self.tip, np.hstack([self.theta, self.torque])))
        value = self._interp(min(max(r, self.tip[0]), self.tip[-1]))
        n = self.theta.shape[1]
        return value[:n], value[n:]

    def voltage(self, r: float) -> float:
        """The voltage holding tip ``r`` at equilibrium (clipped to the family)."""
        return float(np.interp(r, self.tip, self.u))


#: The family of equilibria reaches this multiple of ``u_max``.
EXTEND = 2.0


def equilibrium_family(plant: Plant, u_max: float, points: int, u_min: float = 0.0) -> Family:
    """Solve the family on ``u = EXTEND u_max sqrt(k/(points-1))`` (even steps in ``u^2``,
    nearly even in tip).

    Raises
    ------
    ControlError
        If the tip does not rise with the voltage along the family.
    """
    system = plant.system
    us = EXTEND * u_max * np.sqrt(np.linspace(0.0, 1.0, points))
    tips, thetas, torques = [], [], []
    for u in us:
        vec = np.zeros(len(system.input_names))
        vec[list(plant.driven)] = u
        eq = solve_equilibrium(system, vec)
        theta, l_p = plant.angles(eq.xt), eq.xt[plant.l_p]
        V = np.array([eq.e[system.index(f"chamber{i + 1}.electrics.Q")] for i in plant.chambers])
        tips.append(eq.xt[plant.tip])
        thetas.append(theta)
        torques.append(plant.model.kappa(theta, l_p) * V**2 / 2)
    tip = np.array(tips)
    if not np.all(np.diff(tip) > 0):
        raise ControlError("the tip deflection at equilibrium does not rise with the voltage: tip control by "
                           "this family is not possible", "controller")
    return Family(us, tip, np.array(thetas), np.array(torques), u_min, u_max)


@dataclass(frozen=True)
class ShapeTarget:
    """A rest shape to hold: the equilibrium (no load) whose chamber angles are a given profile.

    Attributes
    ----------
    theta, torque : ndarray
        The controlled chambers' angles (rad) and torques (N m) at the equilibrium held.
    u : ndarray
        The voltage of each driven input there, V (within the limits).
    tip : float
        Its tip deflection, m.
    reachable : bool
        Whether the profile asked for is the one held: every voltage within ``[u_min, u_max]``
        and every chamber angle matched (chambers sharing a voltage hold only some profiles).
    message : str
        What is not reachable, in words ("" when reachable).
    needed : ndarray
        The voltages the profile needs without the limits (the least-squares ones where chambers
        share a voltage), V.
    saturated : tuple of int
        Driven inputs (positions among them) whose needed voltage is outside the limits.
    unheld : tuple of int
        Controlled chambers (positions among them) whose angle the voltages held miss by more
        than the tolerance.
    wanted : ndarray
        The angles asked for, rad.
    d_theta, d_torque : ndarray
        ``(chambers, inputs)``: derivatives of the held equilibrium's angles (rad/V^2) and
        torques (N m/V^2) with respect to each input's squared voltage: the directions along
        which the shape integrators move the desired equilibrium.
    state : ndarray
        The held equilibrium's descriptor state.
    displacement : ndarray
        ``(chambers, 2)``: each controlled chamber's measured node's displacement there, m.
    normal : ndarray
        ``(chambers, 2)``: the strip's unit normal at those nodes there.
    d_normal : ndarray
        ``(chambers, inputs)``: derivative of each node's displacement along its normal with
        respect to each input's squared voltage, m/V^2.
    """

    theta: np.ndarray
    torque: np.ndarray
    u: np.ndarray
    tip: float
    reachable: bool
    message: str = ""
    needed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    saturated: tuple[int, ...] = ()
    unheld: tuple[int, ...] = ()
    wanted: np.ndarray = field(default_factory=lambda: np.zeros(0))
    d_theta: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    d_torque: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    state: np.ndarray = field(default_factory=lambda: np.zeros(0))
    displacement: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    normal: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    d_normal: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))


#: A chamber's angle counts as held when within this fraction of the profile's largest angle.
HELD_TOLERANCE = 1e-3


def shape_target(plant: Plant, theta: tuple[float, ...], u_min: float, u_max: float,
                 iterations: int = 12) -> ShapeTarget:
    """The equilibrium with the chamber angles ``theta``: Gauss-Newton on the driven inputs'
    squared voltages ``w = u^2`` (the angles are nearly linear in it) with a finite-difference
    Jacobian of the equilibrium solver; least squares where chambers share an input.

    When the voltages it needs are outside ``[u_min, u_max]``, those inputs are held at their
    limit and the others solved again (the nearest profile within the limits). Unless every
    chamber is then still within the tolerance of its angle, the result says which inputs
    saturate (``saturated``) and which chambers miss their angle (``unheld``), with
    ``reachable=False``.

    Raises
    ------
    ControlError
        For a profile of the wrong length.
    """
    system = plant.system
    group = np.asarray(plant.model.group)
    n_in = int(plant.model.n_inputs)
    target = np.asarray(theta, float)
    if target.size != group.size:
        raise ControlError(f"{target.size} angles for {group.size} controlled chambers", "controller.shape")
    driven = np.asarray(plant.driven)
    scale = max(float(np.max(np.abs(target))), 1e-6)

    def solve(w):
        vec = np.zeros(len(system.input_names))
        vec[driven] = np.sqrt(np.maximum(w, 0.0))
        return solve_equilibrium(system, vec)

    def torque_of(eq):
        th, l_p = plant.angles(eq.xt), eq.xt[plant.l_p]
        return plant.model.kappa(th, l_p) * eq.e[plant.Q] ** 2 / 2

    def jacobian(w, eq, free, normal=None):
        jt, jq = np.zeros((group.size, n_in)), np.zeros((group.size, n_in))
        jn = np.zeros((group.size, n_in))
        base_t, base_q = plant.angles(eq.xt), torque_of(eq)
        base_d = plant.displacements(eq.xt) if normal is not None else None
        for j in range(n_in):
            if not free[j]:
                continue
            dw = np.zeros(n_in)
            dw[j] = 1e-3 * max(abs(w[j]), (0.01 * u_max) ** 2)
            if w[j] + dw[j] > hi[j] and w[j] - dw[j] >= lo[j]:
                dw[j] = -dw[j]  # stay within the bounds
            other = solve(w + dw)
            jt[:, j] = (plant.angles(other.xt) - base_t) / dw[j]
            jq[:, j] = (torque_of(other) - base_q) / dw[j]
            if normal is not None:
                jn[:, j] = np.sum(normal * (plant.displacements(other.xt) - base_d), axis=1) / dw[j]
        return (jt, jq, jn) if normal is not None else (jt, jq)

    def gauss_newton(w, free):
        for _ in range(iterations):
            eq = solve(w)
            residual = plant.angles(eq.xt) - target
            jt, _ = jacobian(w, eq, free)
            step = np.zeros(n_in)
            if np.any(free):
                step[free] = np.linalg.lstsq(jt[:, free], -residual, rcond=None)[0]
            w = np.clip(w + step, lo, hi)
            if np.max(np.abs(step)) <= 1e-10 * max(float(np.max(np.abs(w))), (0.01 * u_max) ** 2):
                break
        return w

    # the angles are even in u: w < 0 means nothing, and the solve's slope vanishes there
    lo, hi = np.zeros(n_in), np.full(n_in, (2 * u_max) ** 2)
    message = ""
    w = np.full(n_in, (0.5 * u_max) ** 2)
    try:
        w = gauss_newton(w, np.ones(n_in, bool))
    except (EquilibriumError, np.linalg.LinAlgError) as err:
        message = f"no equilibrium: {err}"
    needed = np.sign(w) * np.sqrt(np.abs(w))
    tol = 1e-9 * u_max
    saturated = tuple(int(j) for j in np.nonzero((needed < u_min - tol) | (needed > u_max + tol))[0])
    lo, hi = np.full(n_in, u_min**2), np.full(n_in, u_max**2)
    w = np.clip(w, lo, hi)
    if saturated and not message:  # the others again, the saturated ones at their limit
        free = np.ones(n_in, bool)
        free[list(saturated)] = False
        try:
            w = gauss_newton(w, free)
        except (EquilibriumError, np.linalg.LinAlgError) as err:
            message = f"no equilibrium within the limits: {err}"
    eq = solve(w)
    th = plant.angles(eq.xt)
    if plant.points:
        psi = plant.point_rotations(eq.xt)
        normal = np.stack([-np.sin(psi), np.cos(psi)], axis=-1)
        displacement = plant.displacements(eq.xt)
        jt, jq, jn = jacobian(w, eq, np.ones(n_in, bool), normal)
    else:
        normal, displacement = np.zeros((group.size, 2)), np.zeros((group.size, 2))
        jt, jq = jacobian(w, eq, np.ones(n_in, bool))
        jn = np.zeros((group.size, n_in))
    unheld = tuple(int(i) for i in np.nonzero(np.abs(th - target) > HELD_TOLERANCE * scale)[0])
    if not unheld:  # beyond a limit, but the profile is held within the tolerance there all the same
        saturated = ()
    reachable = not message and not unheld
    if not message and saturated:
        message = "needs " + ", ".join(f"input {j + 1} at {needed[j]:.1f} V" for j in saturated)
    if not message and unheld:
        message = "chambers sharing a voltage cannot hold it"
    u = np.sqrt(np.maximum(w, 0.0))
    return ShapeTarget(th, torque_of(eq), u, float(eq.xt[plant.tip]), bool(reachable), message, needed,
                       saturated, unheld, target, jt, jq, np.array(eq.xt), displacement, normal, jn)


@dataclass(frozen=True)
class ShapeReference:
    """A shape reference over time: profiles held at times ``times`` (s, rising), the target
    moving linearly from one profile's equilibrium to the next in between (angles, torques and
    their sensitivities interpolated), the first held before its time, the last after."""

    times: np.ndarray
    targets: tuple[ShapeTarget, ...]

    def weights(self, t: float) -> tuple[int, int, float]:
        """``(k, k+1, s)``: the profiles around ``t`` and the fraction ``s`` of the way."""
        times = self.times
        if t <= times[0] or len(times) == 1:
            return 0, 0, 0.0
        if t >= times[-1]:
            return len(times) - 1, len(times) - 1, 0.0
        k = int(np.searchsorted(times, t, side="right") - 1)
        return k, k + 1, float((t - times[k]) / (times[k + 1] - times[k]))

    def at(self, t: float) -> dict[str, np.ndarray]:
        """The reference at ``t``: ``theta``, ``torque``, ``d_theta``, ``d_torque``,
        ``displacement``, ``normal``, ``d_normal`` (as :class:`ShapeTarget`'s) and ``tip``."""
        a, b, s = self.weights(t)
        A, B = self.targets[a], self.targets[b]
        out = {k: (1 - s) * getattr(A, k) + s * getattr(B, k)
               for k in ("theta", "torque", "d_theta", "d_torque", "displacement", "normal", "d_normal", "tip")}
        norm = np.linalg.norm(out["normal"], axis=-1, keepdims=True)
        out["normal"] = np.divide(out["normal"], norm, out=np.zeros_like(out["normal"]), where=norm > 0)
        return out

    def reachable(self, t: float) -> bool:
        """Whether the profiles the reference is between at ``t`` are both reachable."""
        a, b, _ = self.weights(t)
        return self.targets[a].reachable and self.targets[b].reachable


def shape_reference(plant: Plant, profiles: tuple[tuple[float, tuple[float, ...]], ...], u_min: float,
                    u_max: float) -> ShapeReference:
    """The :class:`ShapeReference` of ``(t, angles)`` profiles: each profile's equilibrium by
    :func:`shape_target` (a profile repeated is solved once)."""
    solved: dict[tuple[float, ...], ShapeTarget] = {}
    for _, angles in profiles:
        key = tuple(float(a) for a in angles)
        if key not in solved:
            solved[key] = shape_target(plant, key, u_min, u_max)
    return ShapeReference(np.array([float(t) for t, _ in profiles]),
                          tuple(solved[tuple(float(a) for a in angles)] for _, angles in profiles))
