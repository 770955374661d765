"""From a scenario to its interconnection graph and assembled port-Hamiltonian system."""

from __future__ import annotations

from typing import TYPE_CHECKING, Callable

from ..core.system import PortHamiltonianSystem
from ..interconnect import Interconnection, curling_actuator, low_scale_actuator
from ..simulate.signals import Constant, Signal
from .sections import TIP_FORCE, TIP_MOMENT
from .user_blocks import attach

if TYPE_CHECKING:
    from .spec import Scenario


def interconnection(scenario: Scenario, where: Callable[..., str | None] | None = None) -> Interconnection:
    """The interconnection graph (printable, checkable) of ``scenario``: the actuator, then the
    ``blocks``, ``connections`` and ``expose`` of the scenario.

    ``where(section, key)`` gives the ``file:line`` of an entry for the errors of connecting.
    """
    if scenario.beam is not None:
        beam = scenario.beam.block(scenario.chambers)
        model = curling_actuator(beam, scenario.chambers, tip_force=TIP_FORCE, name=scenario.name)
        if TIP_MOMENT in scenario.signals:
            model.expose(f"beam.{beam.tip_torque_port}", TIP_MOMENT)
        aliases = {"[tip]": f"[{beam.n_free_nodes}]"}
    else:
        assert scenario.sheet is not None  # a scenario has a beam or a sheet
        model = low_scale_actuator(scenario.chambers, scenario.sheet.inertia, scenario.sheet.damping,
                                   name=scenario.name)
        aliases = {}
    if scenario.blocks or scenario.connections or scenario.expose:
        attach(model, scenario.blocks, scenario.connections, scenario.expose, aliases, *([where] if where else []))
    return model


def build(scenario: Scenario, *, reuse: bool = True) -> PortHamiltonianSystem:
    """The whole port-Hamiltonian system of ``scenario``.

    ``reuse``: take the system of an earlier scenario of the same model, or recompute its values
    in C on an earlier one's structure (:mod:`.cache`: bit for bit what assembly gives); False
    assembles it."""
    if not reuse:
        return assemble(scenario)
    from .cache import cached_build

    return cached_build(scenario, assemble)


def assemble(scenario: Scenario) -> PortHamiltonianSystem:
    """The system of ``scenario``, assembled from its interconnection graph."""
    return interconnection(scenario).assemble()


def input_signals(scenario: Scenario, system: PortHamiltonianSystem) -> list[Signal]:
    """The scenario's signals in the order of ``system.input_names`` (an undefined ``tip_force``
    or exposed input is zero)."""
    signals = scenario.signals
    return [signals.get(name, Constant(0.0)) for name in system.input_names]
