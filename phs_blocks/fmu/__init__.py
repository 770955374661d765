"""FMI 2.0 co-simulation FMUs of scenarios (``phs-blocks fmu build``), built with pythonfmu.

``build_fmu(scenario, path)`` writes the FMU; :mod:`.interface` defines its variables,
:mod:`.slave` is the code that runs inside it, :mod:`.hosts` runs FMUs in fmpy and OSP libcosim.
Nothing here imports pythonfmu, fmpy or libcosimpy until it is used.
"""

from .build import build_fmu
from .interface import Interface, fmu_interface

__all__ = ["Interface", "build_fmu", "fmu_interface"]
