"""The plant as the control laws see it: the controlled chambers' electrics and where the
measurements are in an assembled curling actuator's state (what the actuator FMU outputs as
``theta_i``, ``l_p_i``, ``i_L_i``, ``V_i`` and ``tip_deflection``).

:func:`plant_of` reads it from the assembled system, the chambers and the result columns' probes
(``{column: (source, index, unit)}``, as a scenario's columns give them); nothing here knows
about scenario files.
"""

from __future__ import annotations

from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any, Mapping, Sequence

import numpy as np

from ..blocks import ChamberElectrics
from ..blocks.chamber_geometry import coupling, passive_area
from ..core.errors import ControlError
from ..core.system import PortHamiltonianSystem
from ..interconnect import Chamber


@dataclass(frozen=True)
class ChamberModel:
    """What the law knows of the controlled chambers: their electrics, ``eta``, and which
    driven input each one has (``group``)."""

    chambers: tuple                     # the controlled chambers (Chamber)
    group: tuple[int, ...]              # controlled chamber -> position among the driven inputs
    n_inputs: int

    @property
    def params(self) -> SimpleNamespace:
        if "_params" not in self.__dict__:
            object.__setattr__(self, "_params", ChamberElectrics.stack([c.electrics() for c in self.chambers]))
        return self.__dict__["_params"]

    @property
    def eta(self) -> np.ndarray:
        return np.array([c.eta for c in self.chambers])

    def capacitance(self, theta: np.ndarray, l_p: np.ndarray) -> np.ndarray:
        """``C(theta, l_p)`` (10), F."""
        p = self.params
        return p.C_rest + p.slope * (passive_area(theta, l_p, p.L_v, order=0).value - p.A_T)

    def kappa(self, theta: np.ndarray, l_p: np.ndarray) -> np.ndarray:
        """``dC/dtheta + eta d dC/dl_p``, F/rad: chamber torque per ``V^2/2``."""
        p = self.params
        A = passive_area(theta, l_p, p.L_v, order=1)
        d = coupling(theta, l_p, p.L_v, order=0).value
        return p.slope * (A.t + self.eta * d * A.l)


@dataclass(frozen=True)
class Plant:
    """Indices of the controlled actuator's measurements, and its chamber model."""

    system: PortHamiltonianSystem
    driven: tuple[int, ...]             # system input indices
    chambers: tuple[int, ...]           # controlled chambers (0-based)
    model: ChamberModel
    theta: list                         # ("x", i) or ("x-x", (i, j)) per controlled chamber
    l_p: np.ndarray
    phi: np.ndarray
    Q: np.ndarray
    tip: int
    tip_velocity: int
    tip_force: int | None
    points: tuple = ()                  # (u index or None, v index, psi index, s) per controlled chamber

    def displacements(self, xt: np.ndarray) -> np.ndarray:
        """``(chambers, 2)``: how far each controlled chamber's measured node (its coupling
        point) has moved from its place on the undeformed strip, m (what the actuator FMU
        outputs as ``x_<i> - s_i`` and ``y_<i>``)."""
        return np.array([[0.0 if iu is None else xt[iu], xt[iv]] for iu, iv, _, _ in self.points])

    def point_rotations(self, xt: np.ndarray) -> np.ndarray:
        """The strip's rotation at each controlled chamber's measured node, rad."""
        return np.array([xt[ip] for _, _, ip, _ in self.points])

    def angles(self, xt: np.ndarray) -> np.ndarray:
        return np.array([xt[i] if kind == "x" else xt[i[0]] - xt[i[1]] for kind, i in self.theta])

    def measure(self, xt: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float]:
        """``(theta, l_p, i_L, V, tip)`` at the descriptor state ``xt``: what the actuator FMU
        outputs as ``theta_i``, ``l_p_i``, ``i_L_i``, ``V_i`` and ``tip_deflection``."""
        theta, l_p = self.angles(xt), xt[self.l_p]
        m = self.model
        return theta, l_p, xt[self.phi] / m.params.L_ind, xt[self.Q] / m.capacitance(theta, l_p), float(xt[self.tip])


def plant_of(system: PortHamiltonianSystem, chambers: Sequence[Chamber], probes: Mapping[str, tuple[str, Any, str]],
             inputs: Sequence[str] = (), points: Sequence[tuple[int | None, int, int, float]] = ()) -> Plant:
    """The plant of a curling actuator for a controller driving ``inputs`` (default: every
    chamber's input).

    Parameters
    ----------
    system : PortHamiltonianSystem
        The assembled actuator (chamber ``i`` named ``chamber<i+1>``, the beam ``beam``).
    chambers : sequence of Chamber
        Its chambers, in order.
    probes : mapping
        ``{column: (source, index, unit)}`` of its result columns: ``theta_<i>``,
        ``tip_deflection`` and ``tip_velocity`` are read.
    inputs : sequence of str
        The driven inputs.
    points : sequence, optional
        Per chamber, the node a shape controller measures: ``(u index or None, v index, psi
        index, s)`` (the scenario's ``chamber_points``); without them the shape mode cannot run.

    Raises
    ------
    ControlError
        For an actuator without a tip (the low-scale model) or an input that drives no chamber.
    """
    if "tip_deflection" not in probes:
        raise ControlError("tip control needs a beam (the low-scale model has no tip)", "controller")
    chamber_inputs = [c.input for c in chambers]
    names = tuple(dict.fromkeys(inputs or chamber_inputs))
    for name in names:
        if name not in chamber_inputs:
            known = ", ".join(dict.fromkeys(chamber_inputs))
            raise ControlError(f"input {name!r} drives no chamber (chamber inputs: {known})", "controller.inputs")
    controlled = tuple(i for i, c in enumerate(chambers) if c.input in names)
    pr = probes
    model = ChamberModel(tuple(chambers[i] for i in controlled),
                         tuple(names.index(chambers[i].input) for i in controlled), len(names))
    return Plant(
        system=system,
        driven=tuple(system.input_names.index(n) for n in names),
        chambers=controlled,
        model=model,
        theta=[pr[f"theta_{i + 1}"][:2] for i in controlled],
        l_p=np.array([system.index(f"chamber{i + 1}.hydraulics.l_p") for i in controlled]),
        phi=np.array([system.index(f"chamber{i + 1}.electrics.phi") for i in controlled]),
        Q=np.array([system.index(f"chamber{i + 1}.electrics.Q") for i in controlled]),
        tip=pr["tip_deflection"][1],
        tip_velocity=pr["tip_velocity"][1],
        tip_force=system.input_names.index("tip_force") if "tip_force" in system.input_names else None,
        points=tuple(points[i] for i in controlled) if points else (),
    )
