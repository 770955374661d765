"""Exceptions for user errors.

Every error a user can cause (a bad scenario, an invalid interconnection, bad data) is a
:class:`PhsBlocksError`. It carries a ``path`` naming where the problem is (a key path such as
``chambers[2].start``, a port such as ``beam.torque[3]``, or ``file:line``) so that the command
line can print one actionable line and exit with status 2.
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


class InterconnectionError(PhsBlocksError):
    """An interconnection graph that cannot be assembled into a port-Hamiltonian system."""


class LayoutError(InterconnectionError):
    """Chambers that overlap, stick out of the beam or have no mesh node at their coupling point."""
