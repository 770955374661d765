"""Simulation: input signals, the integration methods of the C engine and runs with an energy audit."""

from .base import SolverError, SolverSettings
from .result import Result
from .run import Trajectory, output_times, segments, simulate_system
from .stepper import Stepper, StepperState
from .tolerances import state_scales
from .signals import SIGNAL_KINDS, Constant, Pulse, Ramp, Signal, Sine, Square, Step, Table

__all__ = [
    "Result",
    "SolverError",
    "SolverSettings",
    "Trajectory",
    "simulate_system",
    "output_times",
    "segments",
    "state_scales",
    "Stepper",
    "StepperState",
    "Signal",
    "SIGNAL_KINDS",
    "Constant",
    "Step",
    "Pulse",
    "Ramp",
    "Sine",
    "Square",
    "Table",
]
