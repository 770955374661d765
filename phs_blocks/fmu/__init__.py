"""FMI 2.0 and 3.0 co-simulation FMUs of scenarios (``phs-blocks fmu build``) and of
interconnections, built with pythonfmu / pythonfmu3 and phs_blocks' own FMI binary
(:mod:`.binary`, ``native/``).

``build_fmu(scenario_or_interconnection, path)`` writes the FMU (:mod:`.user_code` carries the
user's block modules, :mod:`.assembly` an interconnection); :mod:`.interface` defines its variables,
:mod:`.model` is what runs inside it (:mod:`.slave`, :mod:`.slave3` bind it to pythonfmu(3)),
:mod:`.hosts` runs FMUs in fmpy, OSP libcosim and C hosts, :mod:`.ssp` writes SSP packages.
Nothing here imports pythonfmu, fmpy or libcosimpy until it is used.
"""

from .build import build_fmu
from .interface import Interface, fmu_interface

__all__ = ["Interface", "build_fmu", "fmu_interface"]
