"""Levenberg-Marquardt identification in log-parameters, kept off unidentifiable ridges.

1. The scaled Jacobian at the scenario's values classifies directions of the log-parameter
   space as identifiable or not (:mod:`.identifiability`).
2. Levenberg-Marquardt (scipy ``least_squares``, ``method="lm"``) moves only along the
   identifiable directions; the unidentifiable ones are held at the scenario's values, so no
   arbitrary point of a ridge is returned. The Jacobian is a forward difference in
   log-parameters, one simulation per free direction, run in parallel processes.
3. The analysis is repeated at the result; if the set of unidentifiable directions changed, the
   fit is repeated from there with the new split (at most :data:`MAX_ROUNDS` times).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable, Sequence

import numpy as np
from scipy.optimize import least_squares

from ..core.errors import IdentificationError
from ..scenario import Scenario
from .data import Experiment, MeasuredData, experiment, read_data
from .simulation_pool import SimulationPool
from .identifiability import MAX_UNCERTAINTY, RESOLUTION, Identifiability, analyse
from .parameters import Parameter, apply_parameters, parse_parameters

if TYPE_CHECKING:
    import pandas
    import xarray

MAX_ROUNDS = 3
#: Levenberg-Marquardt termination: a step below 1e-5 of the log-parameters' distance from the
#: start (a relative change of 1e-5) ends the fit; the rest are scipy's defaults.
_TOLERANCES = dict(ftol=1e-8, xtol=1e-5, gtol=1e-8)
#: Normalised residual norm given to a failed simulation (a fit of -900 %).
FAILED_RESIDUAL = 10.0


def fit_percent(measured: np.ndarray, model: np.ndarray) -> float:
    """The paper's fit, ``100 (1 - ||y - y_hat|| / ||y - mean(y)||)``, in %."""
    y = np.asarray(measured, float)
    return float(100.0 * (1.0 - np.linalg.norm(y - np.asarray(model, float)) / np.linalg.norm(y - y.mean())))


@dataclass(frozen=True)
class Progress:
    """What :func:`identify` reports while it runs.

    ``stage`` is ``"start"`` (fit at the start values), ``"iteration"`` (a Levenberg-Marquardt
    iteration), ``"analysis"`` (identifiability at a point) or ``"done"``.
    """

    stage: str
    iteration: int
    fit: float
    values: dict[str, float]
    simulations: int
    elapsed: float
    analysis: Identifiability | None = None


@dataclass
class Validation:
    """The identified model on another data set."""

    experiment: Experiment
    model_tip: np.ndarray
    fit: float


@dataclass
class IdentificationResult:
    """Identified values, their uncertainty and the fits.

    Attributes
    ----------
    parameters : tuple of Parameter
    values : ndarray
        Identified values (SI units), in the order of ``parameters``.
    analysis : Identifiability
        At the identified values.
    analysis_start : Identifiability
        At the start values.
    experiment : Experiment
        The identification data and the scenario driven by them.
    model_tip, start_tip : ndarray
        Simulated tip deflection at the data times with the identified and the start values.
    fit, fit_start : float
        Fit % with the identified and the start values.
    validation : Validation or None
    """

    parameters: tuple[Parameter, ...]
    values: np.ndarray
    analysis: Identifiability
    analysis_start: Identifiability
    experiment: Experiment
    model_tip: np.ndarray
    start_tip: np.ndarray
    fit: float
    fit_start: float
    validation: Validation | None = None
    iterations: int = 0
    rounds: int = 0
    simulations: int = 0
    wall_time: float = 0.0
    jobs: int = 1
    message: str = ""
    settings: dict = field(default_factory=dict)

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    @property
    def start(self) -> np.ndarray:
        return np.array([p.start for p in self.parameters])

    @property
    def params(self) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.names, self.values)}

    @property
    def std_errors(self) -> dict[str, float | None]:
        return self.analysis.std_errors(self.values)

    @property
    def noise_std(self) -> float:
        """Estimated measurement noise per sample, m."""
        y = self.experiment.tip
        return float(self.analysis.noise * np.linalg.norm(y - y.mean()))

    def to_pandas(self, table: str = "parameters") -> "pandas.DataFrame":
        """The identified parameters, or the fitted tip deflection, as a pandas DataFrame.

        Parameters
        ----------
        table : {"parameters", "tip"}
            ``"parameters"``: one row per parameter (index ``parameter``, the names as given),
            columns ``value``, ``start``, ``std_error`` (NaN where the data do not determine
            the parameter), ``relative_std_error`` and ``unit``. ``"tip"``: one row per data
            sample (index ``time`` on the simulation's clock, s), columns ``measured``,
            ``model`` (identified values) and ``start`` (start values), in m.

        Returns
        -------
        pandas.DataFrame
            With ``df.attrs["units"]``: for ``"tip"`` ``{column: unit}``; for ``"parameters"``,
            whose units differ by row, ``{parameter: unit}`` (the ``unit`` column; ``value``,
            ``start`` and ``std_error`` are in it, ``relative_std_error`` is dimensionless).
            ``df.attrs["fit"]`` and ``df.attrs["fit_start"]``: the fits, %.

        Raises
        ------
        MissingDependencyError
            pandas is not installed.
        IdentificationError
            ``table`` is neither ``"parameters"`` nor ``"tip"``.
        """
        from ..frames import require

        pd = require("pandas", "IdentificationResult.to_pandas")
        if table == "parameters":
            se = self.std_errors
            errors = np.array([np.nan if se[n] is None else se[n] for n in self.names], dtype=float)
            df = pd.DataFrame({"value": np.asarray(self.values, float), "start": self.start, "std_error": errors,
                               "relative_std_error": errors / np.asarray(self.values, float),
                               "unit": [p.unit for p in self.parameters]},
                              index=pd.Index(list(self.names), name="parameter"))
            df.attrs["units"] = {p.name: p.unit for p in self.parameters}
        elif table == "tip":
            df = pd.DataFrame({"measured": np.asarray(self.experiment.tip, float),
                               "model": np.asarray(self.model_tip, float), "start": np.asarray(self.start_tip, float)},
                              index=pd.Index(np.asarray(self.experiment.time, float), name="time"))
            df.attrs["units"] = {"time": "s", "measured": "m", "model": "m", "start": "m"}
        else:
            raise IdentificationError(f"table is 'parameters' or 'tip', got {table!r}",
                                      "IdentificationResult.to_pandas")
        df.attrs["fit"] = float(self.fit)
        df.attrs["fit_start"] = float(self.fit_start)
        return df

    def to_xarray(self) -> "xarray.Dataset":
        """Both tables of :meth:`to_pandas` as one xarray Dataset.

        Returns
        -------
        xarray.Dataset
            Variables ``value``, ``start``, ``std_error`` (NaN where undetermined) along
            ``parameter`` (each parameter's unit in the coordinate ``unit``), the correlation
            matrix ``correlation`` (``parameter`` x ``parameter_2``), and ``measured``,
            ``model``, ``start_tip`` along ``time`` (m; ``time`` in s); attributes ``fit`` and
            ``fit_start`` (%).

        Raises
        ------
        MissingDependencyError
            xarray is not installed.
        """
        from ..frames import require

        xr = require("xarray", "IdentificationResult.to_xarray")
        se = self.std_errors
        errors = np.array([np.nan if se[n] is None else se[n] for n in self.names], dtype=float)
        names = list(self.names)
        data = {
            "value": ("parameter", np.asarray(self.values, float)),
            "start": ("parameter", self.start),
            "std_error": ("parameter", errors),
            "correlation": (("parameter", "parameter_2"), np.asarray(self.analysis.correlation, float), {"units": "1"}),
            "measured": ("time", np.asarray(self.experiment.tip, float), {"units": "m"}),
            "model": ("time", np.asarray(self.model_tip, float), {"units": "m"}),
            "start_tip": ("time", np.asarray(self.start_tip, float), {"units": "m"}),
        }
        coords = {"parameter": names, "parameter_2": names,
                  "unit": ("parameter", [p.unit for p in self.parameters]),
                  "time": ("time", np.asarray(self.experiment.time, float), {"units": "s"})}
        return xr.Dataset(data, coords=coords, attrs={"fit": float(self.fit), "fit_start": float(self.fit_start)})

    def scenario(self) -> Scenario:
        """The identification experiment with the identified values: runs as it is and
        reproduces :attr:`model_tip`."""
        sc = apply_parameters(self.experiment.scenario, self.parameters, self.values)
        listing = ", ".join(f"{n} = {v:.6g}" for n, v in self.params.items())
        t0 = float(self.experiment.data.time[0])
        clock = f" (time 0 is the data's {t0:g} s)" if t0 else ""
        text = (f"Identified by phs-blocks identify from {self.experiment.data.source} "
                f"(fit {self.fit:.2f} %): {listing}. Inputs: the measured ones{clock}.")
        return sc.replace(name=f"{sc.name}-identified", description=text)


class _Objective:
    """Normalised residuals of an experiment as a function of the log-parameters, with the
    last evaluations remembered (Levenberg-Marquardt asks for the Jacobian where it has just
    evaluated the residual)."""

    def __init__(self, experiment: Experiment, pool: SimulationPool, step: float) -> None:
        y = experiment.tip
        self.y = y
        self.scale = float(np.linalg.norm(y - y.mean()))
        self.pool = pool
        self.step = step
        #: Directions of the Jacobian to compute along with every residual, when there are
        #: workers to spare: Levenberg-Marquardt accepts most steps and then asks for the
        #: Jacobian there, which is then ready (one parallel round per iteration, not two).
        self.speculate: np.ndarray | None = None
        self._cache: dict[bytes, tuple[np.ndarray, np.ndarray | None]] = {}

    def residuals(self, thetas: Sequence[np.ndarray]) -> list[tuple[np.ndarray, np.ndarray | None]]:
        """``(r, tip)`` per log-parameter vector; a failed run gives a large ``r`` and no tip."""
        keys = [np.asarray(t, float).tobytes() for t in thetas]
        found = {k: self._cache[k] for k in keys if k in self._cache}
        missing = [i for i, k in enumerate(keys) if k not in found]
        if missing:
            tips = self.pool.map([np.exp(thetas[i]) for i in missing])
            if len(self._cache) > 256:
                self._cache.clear()
            for i, tip in zip(missing, tips):
                if tip is None:
                    r = np.full(self.y.size, FAILED_RESIDUAL / np.sqrt(self.y.size))
                else:
                    r = (tip - self.y) / self.scale
                self._cache[keys[i]] = found[keys[i]] = (r, tip)
        return [found[k] for k in keys]

    def residual(self, theta: np.ndarray) -> np.ndarray:
        if self.speculate is not None and self.pool.jobs > 1:
            return self.residuals(self.stencil(theta, self.speculate))[0][0]
        return self.residuals([theta])[0][0]

    def stencil(self, theta: np.ndarray, basis: np.ndarray) -> list[np.ndarray]:
        """``theta`` and its forward-difference neighbours along the columns of ``basis``."""
        return [theta] + [theta + self.step * basis[:, j] for j in range(basis.shape[1])]

    def jacobian(self, theta: np.ndarray, basis: np.ndarray) -> np.ndarray:
        """Forward differences of ``r`` along the columns of ``basis`` (log-parameter directions)."""
        points = self.stencil(theta, basis)
        out = self.residuals(points)
        if any(tip is None for _, tip in out):
            raise IdentificationError(
                f"the simulation failed at parameters {np.exp(theta).tolist()} (or next to them) "
                "while differentiating; check the scenario's start values")
        r0 = out[0][0]
        return np.column_stack([(r - r0) / self.step for r, _ in out[1:]])


def _same_subspace(a: np.ndarray, b: np.ndarray) -> bool:
    if a.shape[1] != b.shape[1]:
        return False
    if a.shape[1] == 0:
        return True
    cosines = np.linalg.svd(a.T @ b, compute_uv=False)
    return bool(np.min(cosines) > 0.95)


def identify(
    scenario: Scenario,
    data: MeasuredData | str | Path,
    parameters: str | Sequence[str] | Sequence[Parameter],
    *,
    validation: MeasuredData | str | Path | None = None,
    jobs: int | None = None,
    scheduler: Any = None,
    input_tolerance: float = 2e-3,
    resolution: float = RESOLUTION,
    max_uncertainty: float = MAX_UNCERTAINTY,
    max_iterations: int = 50,
    progress: Callable[[Progress], None] | None = None,
) -> IdentificationResult:
    """Identify ``parameters`` of ``scenario`` from measured tip deflections.

    Parameters
    ----------
    scenario : Scenario
        Starting values and everything that is not identified.
    data : MeasuredData or path
        Identification data (see :func:`~phs_blocks.identify.data.read_data`).
    parameters : str or sequence
        ``"L_ind,a_K,K_f"``, a list of names, or parsed :class:`Parameter` objects.
    validation : MeasuredData or path, optional
        Validation data: the identified model's fit on them is reported.
    jobs : int, optional
        Worker processes for the simulations (default: the number of cores).
    scheduler : str or distributed.Client, optional
        A Dask scheduler's address (``tcp://host:8786``) or a client of one: the simulations go
        to its workers.
    input_tolerance : float
        Relative tolerance of the measured inputs' piecewise-linear reduction
        (:func:`~phs_blocks.identify.data.piecewise_linear`).
    resolution, max_uncertainty : float
        Identifiability criterion (:mod:`~phs_blocks.identify.identifiability`).
    max_iterations : int
        Residual evaluations allowed to each Levenberg-Marquardt run.
    progress : callable, optional
        Called with a :class:`Progress` at the start, every iteration and the end.
    """
    started = time.perf_counter()
    if isinstance(parameters, str) or (parameters and not isinstance(parameters[0], Parameter)):
        parameters = parse_parameters(parameters, scenario)
    parameters = tuple(parameters)
    names = [p.name for p in parameters]
    if not isinstance(data, MeasuredData):
        data = read_data(data, scenario)
    if validation is not None and not isinstance(validation, MeasuredData):
        validation = read_data(validation, scenario)
    if data.time.size <= len(parameters):
        raise IdentificationError(f"{data.time.size} samples cannot determine {len(parameters)} parameters",
                                  data.source)
    exp = experiment(scenario, data, input_tolerance)
    step = float(np.clip(np.sqrt(scenario.simulation.rtol), 1e-4, 3e-2))
    theta0 = np.log([p.start for p in parameters])
    identity = np.eye(len(parameters))
    counters = {"iterations": 0}

    with SimulationPool(exp, parameters, jobs, scheduler) as pool:
        objective = _Objective(exp, pool, step)

        def report(stage: str, theta: np.ndarray, analysis: Identifiability | None = None) -> None:
            if progress is not None:
                fit = 100 * (1 - np.linalg.norm(objective.residual(theta)))
                progress(Progress(stage, counters["iterations"], float(fit), dict(zip(names, np.exp(theta))),
                                  pool.simulations, time.perf_counter() - started, analysis))

        def analysis_at(theta: np.ndarray, noise: float | None = None) -> Identifiability:
            J = objective.jacobian(theta, identity)
            return analyse(J, objective.residual(theta), names, resolution, max_uncertainty, noise)

        start_tip = objective.residuals(objective.stencil(theta0, identity))[0][1]  # one parallel round
        if start_tip is None:
            raise IdentificationError("the simulation fails at the scenario's start values", scenario.source)
        report("start", theta0)
        analysis_start = analysis_at(theta0, noise=0.0)
        report("analysis", theta0, analysis_start)
        analysis, theta, rounds, message = analysis_start, theta0, 0, ""
        while rounds < MAX_ROUNDS:
            rounds += 1
            free = analysis.free_basis
            if free.shape[1] == 0:
                theta, message = theta0, "no direction of the parameters is identifiable from these data"
                break
            basis = identity if free.shape[1] == len(parameters) else free
            anchor = theta0 + basis @ (basis.T @ (theta - theta0))

            objective.speculate = basis

            def fun(z: np.ndarray) -> np.ndarray:
                return objective.residual(anchor + basis @ z)

            def jac(z: np.ndarray) -> np.ndarray:
                counters["iterations"] += 1
                J = objective.jacobian(anchor + basis @ z, basis)
                report("iteration", anchor + basis @ z)
                return J

            solution = least_squares(fun, np.zeros(basis.shape[1]), jac=jac, method="lm", x_scale="jac",
                                     max_nfev=max_iterations, **_TOLERANCES)
            objective.speculate = None
            theta, message = anchor + basis @ solution.x, solution.message
            new = analysis_at(theta)
            report("analysis", theta, new)
            same = _same_subspace(new.fixed_basis, analysis.fixed_basis)
            analysis = new
            if same:
                break
        else:
            message += f" (the identifiable directions still changed after {MAX_ROUNDS} rounds)"
        r, tip = objective.residuals([theta])[0]
        fit = 100 * (1 - np.linalg.norm(r))
        report("done", theta)
        simulations, workers = pool.simulations, pool.jobs

    values = np.exp(theta)
    checked = None
    if validation is not None:
        vexp = experiment(scenario, validation, input_tolerance)
        with SimulationPool(vexp, parameters, jobs=1) as validation_pool:  # a worker: single-threaded BLAS
            vtip = validation_pool.map([values])[0]
        if vtip is None:
            raise IdentificationError("the identified model fails to simulate the validation data", validation.source)
        checked = Validation(vexp, vtip, fit_percent(validation.tip, vtip))
    return IdentificationResult(
        parameters=parameters, values=values, analysis=analysis, analysis_start=analysis_start, experiment=exp,
        model_tip=tip, start_tip=start_tip, fit=float(fit), fit_start=fit_percent(data.tip, start_tip),
        validation=checked, iterations=counters["iterations"], rounds=rounds, simulations=simulations,
        wall_time=time.perf_counter() - started, jobs=workers, message=message,
        settings=dict(input_tolerance=input_tolerance, resolution=resolution, max_uncertainty=max_uncertainty,
                      finite_difference_step=step, max_iterations=max_iterations),
    )
