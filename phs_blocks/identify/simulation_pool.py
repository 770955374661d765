"""Simulating an experiment for many parameter vectors, reusing one interconnection graph.

:class:`Evaluator` builds the experiment's interconnection once; each evaluation swaps the
blocks whose parameters changed (:meth:`Interconnection.replace`), assembles (milliseconds) and
simulates. :class:`SimulationPool` runs evaluations in worker processes, each with its own
evaluator built once by the pool's initializer, or on a Dask scheduler's workers (the
experiment sent to each worker once; each task builds its evaluator, about a millisecond).
"""

from __future__ import annotations

import os
from concurrent.futures import ProcessPoolExecutor
from typing import Any, Sequence

import numpy as np

from ..core.errors import ParameterError, PhsBlocksError, ScenarioError, SolverError
from .data import Experiment
from .parameters import Parameter, apply_parameters, parameter_blocks


class Evaluator:
    """The measured experiment as a function of the parameter values.

    Parameters
    ----------
    experiment : Experiment
    parameters : sequence of Parameter
    """

    def __init__(self, experiment: Experiment, parameters: Sequence[Parameter]) -> None:
        self.experiment = experiment
        self.parameters = tuple(parameters)
        self.model = experiment.scenario.interconnection()
        self._blocks = dict(self.model.blocks())

    def tip(self, values: Sequence[float]) -> np.ndarray:
        """Simulated tip deflection (m) at the data's sample times for parameter ``values`` (SI)."""
        scenario = apply_parameters(self.experiment.scenario, self.parameters, values)
        for name, block in parameter_blocks(scenario, self.parameters).items():
            if block != self._blocks[name]:
                self.model.replace(name, block)
                self._blocks[name] = block
        result = scenario.simulate(system=self.model.assemble())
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


# The evaluator of a pool's worker process, built once by the pool initializer. This is the one
# piece of process state in the package: it lives only in worker processes, never in the parent.
_worker_evaluator: Evaluator | None = None


def _start_worker(experiment: Experiment, parameters: tuple[Parameter, ...]) -> None:
    global _worker_evaluator
    single_threaded_blas()
    _worker_evaluator = Evaluator(experiment, parameters)


def single_threaded_blas() -> None:
    """Limit BLAS to one thread in this (worker) process: the pool gives the parallelism, and
    the integrator's small LU factorisations run several times slower when BLAS threads compete
    with the other workers for the cores."""
    from threadpoolctl import threadpool_limits

    threadpool_limits(limits=1, user_api="blas")


def _worker_tip(values: np.ndarray) -> np.ndarray | None:
    return _worker_evaluator.try_tip(values)


def cluster_tip(experiment: Experiment, parameters: tuple[Parameter, ...], values: np.ndarray) -> np.ndarray | None:
    """One evaluation as a Dask task: pure, nothing kept on the worker."""
    return Evaluator(experiment, parameters).try_tip(values)


class SimulationPool:
    """Evaluate many parameter vectors of one experiment in worker processes.

    Parameters
    ----------
    experiment : Experiment
    parameters : sequence of Parameter
    jobs : int, optional
        Worker processes (default: the number of cores). With one, the runs are made in this
        process by one evaluator (no worker to start: a worker's imports cost about as much as
        twenty runs of the paper scenario); every run limits BLAS to one thread itself.
    scheduler : str or distributed.Client, optional
        A Dask scheduler's address (``tcp://host:8786``) or a client of one: the runs go to its
        workers instead (``jobs`` is then the number of threads they offer). Needs
        dask.distributed.

    Use as a context manager so the workers are shut down.
    """

    def __init__(self, experiment: Experiment, parameters: Sequence[Parameter], jobs: int | None = None,
                 scheduler: Any = None) -> None:
        self.simulations = 0
        self._executor: ProcessPoolExecutor | None = None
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
        if jobs == 1:
            self._local = Evaluator(experiment, self._parameters)
            return
        self._executor = ProcessPoolExecutor(
            max_workers=jobs, initializer=_start_worker, initargs=(experiment, self._parameters))

    def map(self, values: Sequence[np.ndarray]) -> list[np.ndarray | None]:
        """Tip deflections at the data times for each parameter vector (None: failed run)."""
        values = [np.asarray(v, float) for v in values]
        self.simulations += len(values)
        if self._cluster is not None:
            client = self._cluster.client
            futures = client.map(cluster_tip, [self._experiment] * len(values), [self._parameters] * len(values),
                                 values, pure=False)
            return client.gather(futures)
        if self._local is not None:
            return [self._local.try_tip(v) for v in values]
        if self._executor is None:
            raise RuntimeError("the pool is closed")
        return list(self._executor.map(_worker_tip, values))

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
