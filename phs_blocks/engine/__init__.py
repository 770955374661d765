"""phs_blocks' simulation engine, in plain C99 (``*.c``, ``*.h`` in this folder; no Python.h).

One implementation of the evaluation of an assembled model (the frozen plan and its Jacobian
program, the kernels of the shipped nonlinear blocks), banded LU, Radau IIA (3, 5, 7 stages),
the discrete-gradient method, the input signals of the scenario format, piecewise runs and
co-simulation steppers. It is built by ``pip install`` into one shared library that every
CPython 3.11+ loads through ctypes (:mod:`.library`) and that standalone FMUs carry. Blocks
written only in Python are evaluated through callbacks from the same C integrators.
"""

from .binding import (
    Evaluator,
    Integrator,
    IntegratorFailure,
    IntegratorState,
    Model,
    RunFailure,
    RunOutput,
    Settings,
    Stepper,
    run,
)
from .library import kernel_id

__all__ = ["Evaluator", "Integrator", "IntegratorFailure", "IntegratorState", "Model", "RunFailure", "RunOutput",
           "Settings", "Stepper", "run", "kernel_id"]
