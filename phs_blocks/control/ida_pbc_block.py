"""The dynamic part of the IDA-PBC shape controller, as a port-Hamiltonian block.

States, one ``delta[i]`` per controlled chamber angle (rad), ``delta_tip`` (m) and ``xi`` (m):

* ``delta[i]`` is the stretch of a virtual torsional spring ``k_c = k_D a`` whose far end is
  dragged through a virtual damper ``c_c = k_D`` (``a`` = ``velocity_filter``, 1/s). Driven by
  the chamber's angular velocity, ``delta' = theta' - a delta``, its effort ``k_c delta`` is a
  damping torque ``k_D theta'`` low-pass filtered at ``a``: damping injection that needs only
  the measured angle (``delta = theta - theta_f`` with ``theta_f' = a (theta - theta_f)``).
* ``delta_tip`` is the same filter on the tip deflection, ``delta_tip' = v_tip - a_t delta_tip``
  (``a_t`` = ``tip_filter``): ``a_t delta_tip`` is the tip velocity low-pass filtered at ``a_t``,
  which the law feeds back (gain ``k_v``, s) as damping of the beam's slow bending mode. Its
  energy ``k_t delta_tip^2/2`` (``tip_stiffness``, N/m) only scales the audit; ``R = a_t/k_t``.
* ``xi`` integrates the tip error, ``xi' = k_I (r - y_tip)`` (m/s when the error is in m): it
  shifts the reference along the family of equilibria so that a constant tip load leaves no
  offset. Its energy ``k_xi xi^2 / 2`` (``xi_stiffness``, N/m) only scales the audit.

``H_c = sum_i k_c delta_i^2 / 2 + k_t delta_tip^2 / 2 + k_xi xi^2 / 2``, ``J_c = 0``,
``R_c = diag(1/k_D, ..., 1/k_D, a_t/k_t, 0)``, ``G_c = I``: ``x_c' = (J_c - R_c) grad H_c + G_c u_c``,
``y_c = G_c^T grad H_c``. The static part of the law (the energy-shaping feedforward, the
proportional term and the quasi-static inversion from torque to voltage) lives in
:mod:`phs_blocks.control.ida_pbc`; docs/control.md derives both.

:meth:`IdaPbcController.step` advances the states over one sampling period by the implicit
midpoint rule, which is the discrete gradient of the quadratic ``H_c``: the controller's own
energy balance ``H_c(k+1) - H_c(k) = supplied - dissipated`` then holds to rounding.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..core.block import Block, Port, State, check_parameters
from ..core.errors import ParameterError
from ..core.values import BlockValues, scalar_remake


@dataclass(frozen=True)
class ControllerStep:
    """One sampling period of the controller's states and its energy audit terms (J)."""

    x: np.ndarray
    supplied: float
    dissipated: float


_IDA_PBC = ["k_P", "k_D", "k_I", "velocity_filter", "k_v", "tip_filter", "tip_stiffness", "xi_stiffness"]


def _ida_pbc(b) -> BlockValues:
    n = b.n_angles
    slots = [("K", i, i) for i in range(n + 2)] + [("R", i, i) for i in range(n + 1)]
    return BlockValues("IdaPbcController", list(_IDA_PBC), np.array([getattr(b, k) for k in _IDA_PBC], float),
                       np.array([n], float), slots, scalar_remake(_IDA_PBC),
                       fixed={"n_angles": (float(n), "the number of controlled angles fixes the controller's states")})


@dataclass(frozen=True)
class IdaPbcController(Block):
    """IDA-PBC controller states: filtered damping injection per angle and the tip integrator.

    Parameters
    ----------
    n_angles : int
        Controlled chamber angles.
    k_P : float
        Proportional (energy-shaping) stiffness on each chamber angle, N m/rad.
    k_D : float
        Injected damping on each chamber angle, N m s/rad.
    k_I : float
        Integral gain on the tip error, 1/s (0: no integral action).
    velocity_filter : float
        Bandwidth ``a`` of the damping injection's velocity filter, 1/s.
    k_v : float
        Gain of the filtered tip velocity (s): the reference is shifted by ``-k_v v_f``.
    tip_filter : float
        Bandwidth ``a_t`` of the tip velocity filter, 1/s.
    tip_stiffness : float
        ``k_t`` of ``delta_tip``'s energy, N/m (scales the audit only).
    xi_stiffness : float
        ``k_xi`` of the integrator's energy ``k_xi xi^2/2``, N/m (scales the audit only).
    """

    n_angles: int
    k_P: float
    k_D: float
    k_I: float
    velocity_filter: float = 50.0
    k_v: float = 0.0
    tip_filter: float = 30.0
    tip_stiffness: float = 1.0
    xi_stiffness: float = 1.0

    #: the C formulas of this class's values (engine/blocks_linear.c)
    value_formulas = _ida_pbc

    def __post_init__(self) -> None:
        if not (isinstance(self.n_angles, int) and self.n_angles >= 1):
            raise ParameterError(f"needs at least one angle, got {self.n_angles!r}", "IdaPbcController.n_angles")
        check_parameters(self, positive=("k_D", "velocity_filter", "tip_filter", "tip_stiffness", "xi_stiffness"),
                         nonnegative=("k_P", "k_I", "k_v"))

    @property
    def k_c(self) -> float:
        """Stiffness of the virtual spring of the damping injection, N m/rad."""
        return self.k_D * self.velocity_filter

    def states(self) -> tuple[State, ...]:
        angles = tuple(State(f"delta[{i}]", "rad", description=f"damping-injection spring on angle {i}")
                       for i in range(1, self.n_angles + 1))
        return angles + (State("delta_tip", "m", description="tip velocity filter (tip minus filtered tip)"),
                         State("xi", "m", description="integral of the tip error (reference shift)"))

    def ports(self) -> tuple[Port, ...]:
        rates = tuple(Port(f"rate[{i}]", ("torque", "N m"), ("angular velocity", "rad/s"), "flow",
                           description=f"angular velocity of angle {i} in, damping torque out")
                      for i in range(1, self.n_angles + 1))
        return rates + (Port("tip_rate", ("force", "N"), ("velocity", "m/s"), "flow",
                             description="tip velocity in, filter effort out"),
                        Port("error", ("force", "N"), ("velocity", "m/s"), "flow",
                             description="k_I times the tip error in, integrator effort out"),)

    def stiffness(self) -> np.ndarray:
        return np.diag([self.k_c] * self.n_angles + [self.tip_stiffness, self.xi_stiffness])

    def structure(self) -> tuple[np.ndarray, np.ndarray]:
        n = self.n_angles + 2
        return np.zeros((n, n)), np.diag([1.0 / self.k_D] * self.n_angles + [self.tip_filter / self.tip_stiffness, 0.0])

    def port_vector(self, port: str) -> np.ndarray:
        g = np.zeros(self.n_angles + 2)
        where = {"tip_rate": self.n_angles, "error": self.n_angles + 1}
        g[where[port] if port in where else int(port[5:-1]) - 1] = 1.0
        return g

    def natural_scales(self, input_magnitudes) -> np.ndarray:
        return np.array([1e-3] * (self.n_angles + 2))

    # -- the controller as it runs -----------------------------------------------------------
    def energy(self, x: np.ndarray) -> float:
        """``H_c`` in J."""
        x = np.asarray(x, float)
        return float(0.5 * x @ (self.stiffness() @ x))

    def damping_torque(self, x: np.ndarray) -> np.ndarray:
        """The damping-injection torques ``-k_c delta`` (N m), one per angle."""
        return -self.k_c * np.asarray(x, float)[: self.n_angles]

    def tip_velocity(self, x: np.ndarray) -> float:
        """The filtered tip velocity ``a_t delta_tip``, m/s."""
        return float(self.tip_filter * np.asarray(x, float)[self.n_angles])

    def step(self, x: np.ndarray, d_theta: np.ndarray, d_tip: float, error_flow: float, h: float) -> ControllerStep:
        """Advance over one period ``h``: the angles moved by ``d_theta`` (rad), the tip by
        ``d_tip`` (m), the integrator
        fed ``error_flow`` (m/s, ``k_I`` times the error, 0 while the integration is held).

        Implicit midpoint on ``x' = (J_c - R_c) K x + G_c u`` with ``G_c u h`` the increments:
        ``supplied = (K x_mid) . (G_c u h)``, ``dissipated = h (K x_mid) . R_c (K x_mid)``.
        """
        x = np.asarray(x, float)
        K = np.diag(self.stiffness())
        _, R = self.structure()
        rdiag = np.diag(R)
        increment = np.concatenate([np.asarray(d_theta, float).reshape(self.n_angles), [d_tip, h * error_flow]])
        # (x1 - x0) = -h R K (x0 + x1)/2 + increment  (R K diagonal)
        a = 0.5 * h * rdiag * K
        x1 = ((1 - a) * x + increment) / (1 + a)
        effort = K * 0.5 * (x + x1)
        return ControllerStep(x1, float(effort @ increment), float(h * effort @ (rdiag * effort)))
