"""The sections of a scenario as data: the strip (:class:`BeamSpec`), the low-scale model's sheet
(:class:`SheetSpec`), the run (:class:`SimulationSpec`), and the names, units and limits the
scenario format knows (docs/scenario-reference.md)."""

from __future__ import annotations

from dataclasses import dataclass

from ..blocks import EulerBernoulliBeam, GeometricallyExactBeam
from ..interconnect import Chamber, mesh_nodes
from ..simulate import SolverSettings

TIP_FORCE = "tip_force"
TIP_MOMENT = "tip_moment"

#: ``beam.theory``: the linear Euler-Bernoulli strip of the paper, or the geometrically exact one.
THEORIES = {"linear": EulerBernoulliBeam, "geometrically_exact": GeometricallyExactBeam}

#: Limits on what one run may need, checked when a scenario is read (beyond them a run would
#: exhaust memory or never end): output instants (rows of results.csv), beam elements, and
#: integration steps (t_end / max_step, one per input edge or breakpoint, two per sine period).
MAX_OUTPUTS = 1_000_000
MAX_ELEMENTS = 2_000
MAX_STEPS = 1_000_000

#: Beam parameters (model.md names, fields of :class:`BeamSpec`), their units and meaning.
BEAM_PARAMETERS: dict[str, tuple[str, str]] = {
    "E": ("Pa", "Young's modulus of the strip"),
    "rho": ("kg/m3", "density of the strip"),
    "A": ("m2", "cross-section area of the strip"),
    "I": ("m4", "second moment of area of the strip"),
    "a_M": ("1/s", "Rayleigh damping, mass-proportional part (D = a_M M + a_K K)"),
    "a_K": ("s", "Rayleigh damping, stiffness-proportional part (D = a_M M + a_K K)"),
}

#: Physical parameters that may be zero; every other one must be positive.
NONNEGATIVE_PARAMETERS = frozenset({"beta", "a_M", "a_K"})

#: Chamber parameters (model.md names), their units and meaning.
CHAMBER_PARAMETERS: dict[str, tuple[str, str]] = {
    "L_p": ("m", "top film length"),
    "L_v": ("m", "bottom film length"),
    "L_e": ("m", "electrode length"),
    "X_h": ("m", "chamber height"),
    "w": ("m", "chamber width"),
    "h_f": ("m", "film thickness"),
    "eps_r": ("1", "relative permittivity"),
    "eps0": ("F/m", "vacuum permittivity"),
    "R": ("ohm", "source resistance"),
    "r": ("ohm", "drift resistance"),
    "L_ind": ("H", "drift inductance"),
    "K_l": ("N/m", "top-film stiffness"),
    "K_f": ("N m/rad", "fluid torsional stiffness"),
    "alpha": ("1", "input gain amplitude"),
    "beta": ("1", "input gain angular factor"),
}


@dataclass(frozen=True)
class BeamSpec:
    """The strip (SI units). ``nodes`` or ``max_element_length`` fixes the mesh; ``theory`` is
    ``"linear"`` (Euler-Bernoulli) or ``"geometrically_exact"`` (large rotations)."""

    length: float
    E: float
    rho: float
    A: float
    I: float
    a_M: float = 0.0
    a_K: float = 0.0
    nodes: tuple[float, ...] | None = None
    max_element_length: float | None = None
    width: float | None = None
    thickness: float | None = None
    theory: str = "linear"

    def mesh(self, chambers: tuple[Chamber, ...]) -> tuple[float, ...]:
        if self.nodes is not None:
            return self.nodes
        return mesh_nodes(self.length, chambers, self.max_element_length)

    def block(self, chambers: tuple[Chamber, ...]) -> EulerBernoulliBeam | GeometricallyExactBeam:
        return THEORIES[self.theory](
            nodes=self.mesh(chambers), E=self.E, I=self.I, rho=self.rho, A=self.A, a_M=self.a_M, a_K=self.a_K
        )


@dataclass(frozen=True)
class SheetSpec:
    """The low-scale model's lumped sheet: inertia (kg m^2) and damping (N m s/rad) per chamber."""

    inertia: tuple[float, ...]
    damping: tuple[float, ...]


@dataclass(frozen=True)
class SimulationSpec:
    """Time span (s), output interval (s) and solver settings of a run."""

    t_end: float
    output_interval: float
    rtol: float = 1e-6
    stages: int | None = None
    max_step: float = float("inf")
    method: str = "radau"

    def solver(self) -> SolverSettings:
        stages = self.stages or (5 if self.rtol >= 1e-5 else 7)
        return SolverSettings(rtol=self.rtol, stages=stages, max_step=self.max_step, method=self.method)


