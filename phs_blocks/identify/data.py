"""Measured data: reading and checking a lab CSV, and turning it into an experiment to simulate.

A data file has a ``time`` column (s, strictly increasing; the model starts at rest at the first
sample, whatever its time stamp), one column per
voltage input of the scenario (e.g. ``u_H``, V), optionally ``tip_force`` (N), and the measured
``tip_deflection`` (m). Columns that a simulation writes (``tip_rotation``, ``theta_1``, ``H``,
...) are ignored, so a ``results.csv`` of ``phs-blocks simulate`` is valid data. Lines starting
with ``#`` are comments.

A measured input is piecewise linear between its samples, but thousands of breakpoints would
restart the integrator thousands of times (and noise makes each restart expensive). So each input
is reduced to the breakpoints it really has (:func:`piecewise_linear`): knots where the signal
departs from a straight line by more than a tolerance (its noise level or a small fraction of its
peak), with the knot values fitted to all samples by least squares.
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy import ndimage

from ..core.errors import DataError, PhsBlocksError
from ..core.paths import readable_file
from ..scenario import Scenario, SimulationSpec
from ..simulate import Table

TIME = "time"
TIP = "tip_deflection"

#: Simulation output columns that may sit in a data file and are not inputs.
_RESULT_COLUMN = re.compile(r"^(tip_rotation|tip_velocity|tip_angular_velocity|tip_x|tip_y|H|E_supplied|"
                            r"E_dissipated|(theta|l_p|Q|V|i_L)_\d+|y_\w+|\w+\.\S+)$")

#: Knots are placed where an input departs from a straight line by more than this many noise
#: standard deviations (or the relative tolerance, whichever is larger).
NOISE_FACTOR = 3.0
#: Samples in the median filter that knots are chosen on (for noisy inputs).
MEDIAN_WINDOW = 5


@dataclass(frozen=True)
class MeasuredData:
    """One measured experiment (SI units).

    Attributes
    ----------
    source : str
        The file it came from.
    time : ndarray
        Sample times, s.
    inputs : tuple of (str, ndarray)
        Each measured input column by name.
    tip : ndarray
        Measured tip deflection, m.
    """

    source: str
    time: np.ndarray
    inputs: tuple[tuple[str, np.ndarray], ...]
    tip: np.ndarray


def read_data(path: str | Path, scenario: Scenario) -> MeasuredData:
    """Read and check a data CSV against the inputs of ``scenario``.

    Raises
    ------
    DataError
        Missing file or column, a column that is not an input of the scenario, a value that is
        not a finite number (``file:line``), times not strictly increasing or negative, or a
        constant tip deflection.
    """
    try:
        path = readable_file(path, "--data")
    except PhsBlocksError as err:
        raise DataError(err.message, err.path) from None
    where = str(path)
    try:
        with open(path, newline="", encoding="utf-8-sig") as f:
            rows = [(i + 1, row) for i, row in enumerate(csv.reader(f))
                    if row and any(c.strip() for c in row) and not row[0].lstrip().startswith("#")]
    except FileNotFoundError:
        raise DataError("file not found", where) from None
    except (OSError, UnicodeDecodeError, csv.Error) as err:
        raise DataError(f"cannot read: {err}", where) from None
    if not rows:
        raise DataError("the file is empty", where)
    header_line, header = rows[0]
    header = [h.strip() for h in header]
    for name in header:
        if header.count(name) > 1:
            raise DataError(f"column {name!r} appears twice", f"{where}:{header_line}")
    inputs_needed = sorted({c.input for c in scenario.chambers})
    scenario_inputs = [name for name, _ in scenario.inputs]
    for name in (TIME, TIP, *inputs_needed):
        if name not in header:
            role = {TIME: "the sample times (s)", TIP: "the measured tip deflection (m)"}.get(name, "an input (V)")
            raise DataError(f"missing column {name!r}, {role} (columns: {', '.join(header)})", f"{where}:{header_line}")
    input_columns = []
    for name in header:
        if name in (TIME, TIP) or _RESULT_COLUMN.match(name):
            continue
        if name not in scenario_inputs:
            raise DataError(
                f"column {name!r} is not an input of the scenario (its inputs: {', '.join(scenario_inputs)})",
                f"{where}:{header_line}")
        input_columns.append(name)
    columns = [TIME, *input_columns, TIP]
    index = [header.index(c) for c in columns]
    body = rows[1:]
    if len(body) < 3:
        raise DataError(f"need at least 3 samples, found {len(body)}", where)
    values = np.empty((len(body), len(columns)))
    for k, (line, row) in enumerate(body):
        for j, (name, col) in enumerate(zip(columns, index)):
            text = row[col].strip() if col < len(row) else ""
            try:
                v = float(text)
            except ValueError:
                what = "is empty" if not text else f"is not a number: {text!r}"
                raise DataError(f"column {name!r} {what}", f"{where}:{line}") from None
            if not math.isfinite(v):
                raise DataError(f"column {name!r} is {text} (values must be finite numbers)", f"{where}:{line}")
            values[k, j] = v
    time = values[:, 0]
    lines = [line for line, _ in body]
    steps = np.diff(time)
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0)) + 1
        raise DataError(f"time is not strictly increasing ({time[k - 1]:g} s then {time[k]:g} s)",
                        f"{where}:{lines[k]}")
    tip = values[:, -1]
    if np.ptp(tip) == 0:
        raise DataError("tip_deflection is constant: there is nothing to fit", where)
    return MeasuredData(where, time, tuple((c, values[:, j + 1]) for j, c in enumerate(input_columns)), tip)


# -- inputs ----------------------------------------------------------------------------------
@dataclass(frozen=True)
class ConditionedInput:
    """A measured input reduced to its breakpoints.

    Attributes
    ----------
    name : str
        Input name.
    table : Table
        The piecewise-linear signal the model is driven with.
    samples : int
        Measured samples.
    noise_std : float
        Estimated noise standard deviation of the samples (input units).
    tolerance : float
        Largest departure from a straight line left between knots (before the refit).
    rms_deviation, max_deviation : float
        Of the samples from the table.
    """

    name: str
    table: Table
    samples: int
    noise_std: float
    tolerance: float
    rms_deviation: float
    max_deviation: float

    @property
    def breakpoints(self) -> int:
        return len(self.table.points)


def noise_std(values: np.ndarray) -> float:
    """Robust noise standard deviation of evenly spread samples: the median absolute deviation
    of second differences (``var(u[k+1] - 2u[k] + u[k-1]) = 6 sigma^2`` for white noise)."""
    if values.size < 3:
        return 0.0
    d2 = np.diff(values, 2)
    mad = np.median(np.abs(d2 - np.median(d2)))
    return float(1.4826 * mad / math.sqrt(6.0))


def knots(t: np.ndarray, u: np.ndarray, tolerance: float) -> np.ndarray:
    """Indices of the samples kept by Ramer-Douglas-Peucker with vertical distance ``tolerance``.

    The first and last samples are always kept; a segment is split at its sample farthest from
    the chord while that distance exceeds ``tolerance``.
    """
    keep = np.zeros(t.size, bool)
    keep[[0, -1]] = True
    stack = [(0, t.size - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        inner = slice(a + 1, b)
        chord = u[a] + (u[b] - u[a]) * (t[inner] - t[a]) / (t[b] - t[a])
        dev = np.abs(u[inner] - chord)
        k = int(np.argmax(dev))
        if dev[k] > tolerance:
            j = a + 1 + k
            keep[j] = True
            stack += [(a, j), (j, b)]
    return np.flatnonzero(keep)


def _refit(t: np.ndarray, u: np.ndarray, index: np.ndarray) -> np.ndarray:
    """Least-squares values at the knots ``t[index]`` of the piecewise-linear fit to ``(t, u)``."""
    tk = t[index]
    seg = np.clip(np.searchsorted(tk, t, side="right") - 1, 0, tk.size - 2)
    w = (t - tk[seg]) / (tk[seg + 1] - tk[seg])
    rows = np.arange(t.size)
    basis = sp.csr_matrix((np.concatenate([1 - w, w]), (np.concatenate([rows, rows]), np.concatenate([seg, seg + 1]))),
                          shape=(t.size, tk.size))
    normal = (basis.T @ basis).tocsc()
    return spla.spsolve(normal, basis.T @ u)


def piecewise_linear(name: str, t: np.ndarray, u: np.ndarray, relative_tolerance: float = 2e-3) -> ConditionedInput:
    """Reduce a measured input to the breakpoints it really has.

    Parameters
    ----------
    name : str
        Input name (for the report).
    t, u : ndarray
        Sample times (s) and values.
    relative_tolerance : float
        Knots are added where the samples depart from a straight line by more than
        ``max(relative_tolerance * max|u|, 3 * noise_std)``; 0 keeps every sample that is not
        on a line with its neighbours (the exact piecewise-linear interpolant).

    Returns
    -------
    ConditionedInput
        With the knot values fitted to all samples by least squares (so noise averages out).
    """
    t = np.asarray(t, float)
    u = np.asarray(u, float)
    sigma = noise_std(u)
    peak = float(np.max(np.abs(u)))
    if relative_tolerance > 0:
        tolerance = max(relative_tolerance * peak, NOISE_FACTOR * sigma)
    else:
        tolerance = 1e-12 * max(peak, 1.0)
    # Knots are chosen on a median-filtered copy (noise halved, jumps kept) so that noise peaks
    # do not become knots; the values are then fitted to the raw samples.
    noisy = sigma > 0 and relative_tolerance > 0
    smooth = ndimage.median_filter(u, size=MEDIAN_WINDOW, mode="nearest") if noisy else u
    index = knots(t, smooth, tolerance)
    values = _refit(t, u, index) if relative_tolerance > 0 else u[index]
    table = Table(tuple(zip(t[index].tolist(), values.tolist())))
    deviation = table.sample(t) - u
    return ConditionedInput(name, table, int(t.size), sigma, float(tolerance),
                            float(np.sqrt(np.mean(deviation**2))), float(np.max(np.abs(deviation))))


# -- experiments -----------------------------------------------------------------------------
@dataclass(frozen=True)
class Experiment:
    """A scenario driven by measured inputs, and the tip deflection it should reproduce.

    Attributes
    ----------
    scenario : Scenario
        The scenario with the measured inputs (as conditioned tables) and its time span set to
        the data's.
    data : MeasuredData
    inputs : tuple of ConditionedInput
    """

    scenario: Scenario
    data: MeasuredData
    inputs: tuple[ConditionedInput, ...]

    @property
    def time(self) -> np.ndarray:
        """Sample times on the simulation's clock (s): 0 at the first sample."""
        return self.data.time - self.data.time[0]

    @property
    def tip(self) -> np.ndarray:
        return self.data.tip


def experiment(scenario: Scenario, data: MeasuredData, relative_tolerance: float = 2e-3) -> Experiment:
    """``scenario`` driven by the inputs of ``data`` over the data's time span.

    The simulation starts at rest at the first sample (its clock is the data's time minus the
    first time stamp). Inputs the data do not have (``tip_force``) keep the scenario's signals.
    The output interval is the data's sampling step (the model is read at the sample times by
    linear interpolation, exact for evenly sampled data; for other data it is read 4 times finer).
    """
    time = data.time - data.time[0]
    conditioned = tuple(piecewise_linear(name, time, values, relative_tolerance)
                        for name, values in data.inputs)
    measured = {c.name: c.table for c in conditioned}
    inputs = tuple((name, measured.get(name, signal)) for name, signal in scenario.inputs)
    t_end = float(time[-1])
    steps = np.diff(time)
    interval = min(float(np.median(steps)), t_end)
    on_grid = np.allclose(time / interval, np.round(time / interval), rtol=0, atol=1e-6)
    if not on_grid:  # uneven sampling, or not from t = 0: read the model on a finer grid
        interval = min(interval / 4, float(np.min(steps)))
    sim = scenario.simulation
    simulation = SimulationSpec(t_end=t_end, output_interval=interval, rtol=sim.rtol, stages=sim.stages,
                                max_step=sim.max_step)
    return Experiment(scenario.replace(inputs=inputs, simulation=simulation), data, conditioned)

