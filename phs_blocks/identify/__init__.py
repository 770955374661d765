"""Parameter identification from measured tip deflections (Levenberg-Marquardt in log-parameters).

>>> result = identify(scenario, "measured.csv", "L_ind,a_K,K_f,alpha", validation="other.csv")
>>> result.params, result.std_errors, result.analysis.unidentifiable, result.fit

``phs-blocks identify`` (:mod:`.command`) is the command-line shell over :func:`identify`.
"""

from ..core.errors import DataError, IdentificationError
from ..core.errors import IdentifiedParameterError as ParameterError
from .data import ConditionedInput, Experiment, MeasuredData, experiment, piecewise_linear, read_data
from .fit import IdentificationResult, Progress, Validation, fit_percent, identify
from .identifiability import Identifiability, Ridge, analyse
from .parameters import Parameter, apply_parameters, parse_parameters

__all__ = [
    "identify",
    "IdentificationResult",
    "Validation",
    "Progress",
    "fit_percent",
    "read_data",
    "MeasuredData",
    "experiment",
    "Experiment",
    "piecewise_linear",
    "ConditionedInput",
    "analyse",
    "Identifiability",
    "Ridge",
    "parse_parameters",
    "apply_parameters",
    "Parameter",
    "DataError",
    "ParameterError",
    "IdentificationError",
]
