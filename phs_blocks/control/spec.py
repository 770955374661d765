"""A controller as data: the ``controller:`` section of a scenario (:class:`ControllerSpec`),
validated at construction; the scenario package parses the section into one."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.errors import ControlError, ParameterError
from ..simulate.signals import Constant, Signal
from .ida_pbc_block import IdaPbcController
from .pi import PI_GAINS

KINDS = ("ida_pbc", "pi")
#: Default gains of each controller kind (SI units: N m/rad, N m s/rad, 1/s, 1/s; V/m, V/(m s), 1/s).
DEFAULT_GAINS: dict[str, dict[str, float]] = {
    "ida_pbc": {"k_P": 0.5, "k_D": 0.02, "velocity_filter": 50.0, "k_v": 0.04, "tip_filter": 30.0,
                "k_I": 5.0, "model_lag": 0.05, "reference_filter": 15.0, "gain_lag": 0.1, "k_S": 2.0},
    "pi": dict(PI_GAINS),  # the PI controller FMU's start values
}

#: Bounds of ``controller.family_points`` (each point is one equilibrium solved before the run).
MIN_FAMILY_POINTS = 3
MAX_FAMILY_POINTS = 500


@dataclass(frozen=True)
class ControllerSpec:
    """A scenario's ``controller`` section.

    Parameters
    ----------
    kind : {"ida_pbc", "pi"}
    reference : Signal
        Tip deflection to follow, m.
    gains : tuple of (name, value)
        Gains of the kind (missing ones take :data:`DEFAULT_GAINS`).
    period : float
        Sampling period, s.
    u_min, u_max : float
        Amplifier limits, V.
    inputs : tuple of str
        Inputs the controller drives (empty: every chamber's).
    family_points : int
        Equilibria solved for the feedforward family.
    shape : tuple of float
        A rest shape to hold instead of a tip reference: one angle per controlled chamber, rad
        (``ida_pbc``; ``reference`` is then unused).
    shape_profiles : tuple of (float, tuple of float)
        A shape reference that changes in time instead: ``(t, angles)`` pairs, ``t`` (s) not
        decreasing; the first profile is held until its time, the reference then moves linearly
        from each profile to the next, and the last is held after its time (a morph).
    """

    kind: str = "ida_pbc"
    reference: Signal = Constant(0.0)
    gains: tuple[tuple[str, float], ...] = ()
    period: float = 0.005
    u_min: float = 0.0
    u_max: float = 1000.0
    inputs: tuple[str, ...] = ()
    family_points: int = 17
    shape: tuple[float, ...] = ()
    shape_profiles: tuple[tuple[float, tuple[float, ...]], ...] = ()

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise ControlError(f"kind must be one of {', '.join(KINDS)}, got {self.kind!r}", "controller.kind")
        unknown = [k for k, _ in self.gains if k not in DEFAULT_GAINS[self.kind]]
        if unknown:
            raise ControlError(f"{self.kind} has no gain {unknown[0]!r} (gains: {', '.join(DEFAULT_GAINS[self.kind])})",
                               f"controller.gains.{unknown[0]}")
        if not (np.isfinite(self.period) and self.period > 0):
            raise ControlError(f"the period must be positive, got {self.period!r}", "controller.period")
        if not (0.0 <= self.u_min < self.u_max < np.inf):
            raise ControlError(f"need 0 <= u_min < u_max, got [{self.u_min:g}, {self.u_max:g}] V (HASELs are "
                               "driven by one polarity)", "controller.u_max")
        points = self.family_points
        if isinstance(points, (bool, np.bool_)) or not isinstance(points, (int, np.integer)):
            raise ControlError(f"family_points must be a whole number, got {type(points).__name__} ({points!r})"[:120],
                               "controller.family_points")
        if not MIN_FAMILY_POINTS <= points <= MAX_FAMILY_POINTS:
            shown = f"{points}" if abs(points) < 10**20 else f"a {len(str(abs(int(points))))}-digit integer"
            raise ControlError(f"family_points must be from {MIN_FAMILY_POINTS} to {MAX_FAMILY_POINTS} (equilibria "
                               f"solved for the feedforward), got {shown}", "controller.family_points")
        if self.shape and (self.kind != "ida_pbc" or not all(np.isfinite(self.shape))):
            raise ControlError("a shape is a list of finite angles (rad) for the ida_pbc controller", "controller.shape")
        if self.shape_profiles:
            if self.shape or self.kind != "ida_pbc":
                raise ControlError("give one shape or a list of shape profiles for the ida_pbc controller",
                                   "controller.shape")
            times = [t for t, _ in self.shape_profiles]
            sizes = {len(a) for _, a in self.shape_profiles}
            if not (all(np.isfinite(times)) and times[0] >= 0 and all(np.diff(times) >= 0)):
                raise ControlError(f"the profiles' times must rise from 0 on, got {times}", "controller.shape")
            if len(sizes) != 1 or not all(np.all(np.isfinite(a)) for _, a in self.shape_profiles) or 0 in sizes:
                raise ControlError("every profile is a list of finite angles (rad), one per controlled chamber",
                                   "controller.shape")
        if self.kind == "ida_pbc":
            try:
                self.block(1)
            except ParameterError as err:
                gain = (err.path or "").rsplit(".", 1)[-1]
                raise ControlError(f"gain {gain}: {err.message}", f"controller.gains.{gain}") from None

    @property
    def profiles(self) -> tuple[tuple[float, tuple[float, ...]], ...]:
        """The shape reference as ``(t, angles)`` pairs (``shape`` alone: one profile from 0;
        empty for a tip reference)."""
        if self.shape_profiles:
            return self.shape_profiles
        return ((0.0, self.shape),) if self.shape else ()

    @property
    def gain_values(self) -> dict[str, float]:
        return {**DEFAULT_GAINS[self.kind], **dict(self.gains)}

    def block(self, n_angles: int) -> IdaPbcController:
        """The controller's port-Hamiltonian states (``ida_pbc`` only)."""
        g = self.gain_values
        return IdaPbcController(n_angles=n_angles, k_P=g["k_P"], k_D=g["k_D"], k_I=g["k_I"],
                                velocity_filter=g["velocity_filter"], k_v=g["k_v"], tip_filter=g["tip_filter"])
