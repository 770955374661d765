"""The package's exceptions and warnings, all of them (other modules import them from here).

Every error a user can cause (a bad scenario, an invalid interconnection, a block that breaks
the protocol, a parameter out of range, bad data, a run that cannot continue) is a
:class:`PhsBlocksError`. It carries a ``path`` naming where the problem is (a key path such as
``chambers[2].start``, a port such as ``beam.torque[3]``, a block parameter such as
``Chamber.R``, or ``file:line``) so that the command line can print one actionable line and exit
with status 2.
"""

from __future__ import annotations


class PhsBlocksError(Exception):
    """Base class of all user-facing errors.

    Parameters
    ----------
    message : str
        What is wrong and, where useful, how to fix it.
    path : str, optional
        Where the problem is: a key path, a port or block name, or ``file:line``.
    """

    def __init__(self, message: str, path: str | None = None) -> None:
        super().__init__(message)
        self.message = message
        self.path = path

    def __str__(self) -> str:
        return f"{self.path}: {self.message}" if self.path else self.message

    def __reduce__(self):  # keep path when errors cross process boundaries
        return (type(self), (self.message, self.path))


class ParameterError(PhsBlocksError, ValueError):
    """A parameter outside its physical range (not finite, negative where it must be positive,
    a mesh that is not increasing...). ``path`` is ``Class.parameter`` (``Chamber.R``)."""


class ShapeError(PhsBlocksError, ValueError):
    """An array of the wrong length given to an assembled system (a state, an input vector)."""


class InterconnectionError(PhsBlocksError):
    """An interconnection graph that cannot be assembled into a port-Hamiltonian system."""


class BlockError(InterconnectionError):
    """A block that breaks the block protocol: declared states, references or ports that do not
    match its matrices and port maps, ``R`` not positive semidefinite, ``J`` not skew, a hook of
    the wrong shape, a misspelled protocol method. ``path`` names the block."""


class LayoutError(InterconnectionError):
    """Chambers that overlap, stick out of the beam or have no mesh node at their coupling point."""


class EngineError(PhsBlocksError):
    """phs_blocks' C engine is not built, does not load, or refused its input (the message says
    what to install or what was wrong)."""


class SolverError(PhsBlocksError):
    """The integrator could not continue (step size underflow, a non-finite state, the model
    leaving its domain, the step limit)."""


class EquilibriumError(PhsBlocksError):
    """No equilibrium was found (the load may exceed what the structure can carry statically)."""


class ScenarioError(PhsBlocksError):
    """An invalid scenario: a key path, what is wrong with it and, if known, the file and line."""

    def __init__(self, message: str, path: str | None = None, location: str | None = None) -> None:
        super().__init__(message, path)
        self.location = location

    def __str__(self) -> str:
        where = f"{self.location}: " if self.location else ""
        return f"{where}{self.path}: {self.message}" if self.path else f"{where}{self.message}"

    def __reduce__(self):
        return (type(self), (self.message, self.path, self.location))


class ControlError(PhsBlocksError):
    """The closed loop cannot be set up (no controllable chamber, a family that does not rise)."""


class ControlWarning(UserWarning):
    """The closed loop ran, but the reference left what the actuator can hold at equilibrium."""


class SweepError(PhsBlocksError):
    """A sweep that cannot run: a name that sets nothing, malformed values, no cluster.

    ``path`` names the offending parameter (as the user wrote it) or option.
    """


class DataError(PhsBlocksError):
    """A data file that cannot be used: the path names the file, line or column."""


class IdentificationError(PhsBlocksError):
    """An identification that cannot be carried out with these data."""


class IdentifiedParameterError(ParameterError):
    """A parameter list that cannot be identified (unknown name, zero start value, overlap);
    ``phs_blocks.identify.ParameterError``."""


class DesignError(PhsBlocksError):
    """An inverse design that cannot be posed: a missing or malformed target file, a design
    variable that names nothing or cannot be designed, bounds with ``LO > HI``. ``path`` names
    the file (``target.csv:3``) or the variable as the user wrote it (``chambers[0].start``)."""


class MissingDependencyError(PhsBlocksError, ImportError):
    """An optional package a method needs is not installed (``Result.to_xarray`` without
    xarray); the message says what to ``pip install``, ``path`` names the method."""


class DampingWarning(UserWarning):
    """A geometrically exact strip damped less than its elements' rotation modes need (see
    ``GeometricallyExactBeam.bending_damping``)."""


class PythonBlocksWarning(UserWarning):
    """A model has blocks whose nonlinear hooks run in Python (a callback per evaluation)."""
