"""The compiled kernels of the shipped blocks, when the extension ``_kernels`` is built."""

from __future__ import annotations

from ..core.plan import CompiledKernel

try:
    from . import _kernels
except ImportError as err:  # not built here: the blocks run on their numpy hooks
    _kernels = None
    IMPORT_ERROR: str | None = f"{type(err).__name__}: {err}"
else:
    IMPORT_ERROR = None


def kernel(*, energy: str | None = None, ports: str | None = None, dissipation: str | None = None,
           parameters: tuple[str, ...] = ()) -> CompiledKernel | None:
    """The named kernels of ``_kernels.pyx`` with the parameter columns they read, or None."""
    if _kernels is None:
        return None
    capsules = _kernels.capsules()
    pick = lambda name: capsules[name] if name else None  # noqa: E731
    return CompiledKernel(energy=pick(energy), ports=pick(ports), dissipation=pick(dissipation),
                          parameters=parameters)
