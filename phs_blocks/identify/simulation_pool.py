"""Simulating an experiment for many parameter vectors on one structure.

:class:`Evaluator` runs the experiment's scenario with the parameters' values: the scenario's
system is recomputed in C on the structure assembled once (:mod:`phs_blocks.scenario.cache`;
a parameter that moves a mesh node assembles). :class:`SimulationPool` runs evaluations in
threads of this process (the runs are in C with the GIL released), or on a Dask scheduler's
workers (the experiment sent to each worker once).
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import Any, Sequence

import numpy as np

from ..core.errors import ParameterError, PhsBlocksError, ScenarioError, SolverError
from .data import Experiment
from .parameters import Parameter, apply_parameters


class Evaluator:
    """The measured experiment as a function of the parameter values (safe to call from
    several threads at once).

    Parameters
    ----------
    experiment : Experiment
    parameters : sequence of Parameter
    """

    def __init__(self, experiment: Experiment, parameters: Sequence[Parameter]) -> None:
        self.experiment = experiment
        self.parameters = tuple(parameters)
        from ..scenario.cache import prepare

        prepare(experiment.scenario)  # the structure, assembled once

    def tip(self, values: Sequence[float]) -> np.ndarray:
        """Simulated tip deflection (m) at the data's sample times for parameter ``values`` (SI)."""
        scenario = apply_parameters(self.experiment.scenario, self.parameters, values)
        result = scenario.simulate()
        return np.interp(self.experiment.time, result.time, result["tip_deflection"])

    def try_tip(self, values: Sequence[float]) -> np.ndarray | None:
        """:meth:`tip`, or None where the simulation fails (the integrator gives up, the output
        is not finite, or the model refuses the values): such parameters are far from any that fit."""
        try:
            with np.errstate(all="ignore"):
                tip = self.tip(values)
        except (SolverError, ArithmeticError, np.linalg.LinAlgError, ParameterError, ScenarioError):
            return None
        return tip if np.all(np.isfinite(tip)) else None


def single_threaded_blas() -> None:
    """Limit BLAS to one thread in this (worker) process: the pool gives the parallelism, and
    small factorisations run several times slower when BLAS threads compete with the other
    workers for the cores."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")


def cluster_tip(experiment: Experiment, parameters: tuple[Parameter, ...], values: np.ndarray) -> np.ndarray | None:
    """One evaluation as a Dask task: pure, nothing kept on the worker."""
    return Evaluator(experiment, parameters).try_tip(values)


class SimulationPool:
    """Evaluate many parameter vectors of one experiment in threads, or on a Dask cluster.

    Parameters
    ----------
    experiment : Experiment
    parameters : sequence of Parameter
    jobs : int, optional
        Threads (default: the number of cores); with one, the runs are made in the calling
        thread. The runs are in C with the GIL released, on systems recomputed in C on one
        structure; BLAS is limited to one thread while they run.
    scheduler : str or distributed.Client, optional
        A Dask scheduler's address (``tcp://host:8786``) or a client of one: the runs go to its
        workers instead (``jobs`` is then the number of threads they offer). Needs
        dask.distributed.

    Use as a context manager so the threads or the cluster are shut down.
    """

    def __init__(self, experiment: Experiment, parameters: Sequence[Parameter], jobs: int | None = None,
                 scheduler: Any = None) -> None:
        self.simulations = 0
        self._executor: ThreadPoolExecutor | None = None
        self._local: Evaluator | None = None
        self._cluster = None
        self._parameters = tuple(parameters)
        if scheduler is not None:
            from ..sweeps.cluster import connect

            self._cluster = connect(scheduler)
            self.jobs = self._cluster.threads
            self._experiment = self._cluster.client.scatter(experiment, broadcast=True)
            return
        jobs = (os.cpu_count() or 1) if jobs is None else int(jobs)
        if jobs < 1:
            raise PhsBlocksError(f"--jobs must be at least 1, got {jobs}", "--jobs")
        self.jobs = jobs
        self._local = Evaluator(experiment, self._parameters)
        if jobs > 1:
            self._executor = ThreadPoolExecutor(max_workers=jobs, thread_name_prefix="phs-identify")

    def map(self, values: Sequence[np.ndarray]) -> list[np.ndarray | None]:
        """Tip deflections at the data times for each parameter vector (None: failed run)."""
        values = [np.asarray(v, float) for v in values]
        self.simulations += len(values)
        if self._cluster is not None:
            client = self._cluster.client
            futures = client.map(cluster_tip, [self._experiment] * len(values), [self._parameters] * len(values),
                                 values, pure=False)
            return client.gather(futures)
        if self._local is None:
            raise RuntimeError("the pool is closed")
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1, user_api="blas"):
            if self._executor is None or len(values) == 1:
                return [self._local.try_tip(v) for v in values]
            return list(self._executor.map(self._local.try_tip, values))

    def close(self) -> None:
        self._local = None
        if self._executor is not None:
            self._executor.shutdown(cancel_futures=True)
            self._executor = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None

    def __enter__(self) -> "SimulationPool":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
