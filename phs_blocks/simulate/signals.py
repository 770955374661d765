"""Input signals: small frozen dataclasses of time (s) -> value (V, N, ...).

Each signal is right-continuous, knows its left limits (so a segment ending at a jump sees the
value before it), its breakpoints (jumps and kinks, where the integrator restarts) and the
largest magnitude it reaches (for tolerances).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..engine import library as _library
from ..engine.binding import hold


class Signal:
    """Base class. ``signal(t)`` is the value; ``signal.at(t, left=True)`` the left limit."""

    def at(self, t: float, left: bool = False) -> float:
        raise NotImplementedError

    def __call__(self, t: float) -> float:
        return self.at(t)

    def breakpoints(self, t_end: float) -> list[float]:
        """Times in ``(0, t_end)`` where the value or its slope jumps."""
        return []

    def magnitude(self, t_end: float) -> float:
        """Largest ``|value|`` over ``[0, t_end]``."""
        return max(abs(self.at(t)) for t in [0.0, t_end, *self.breakpoints(t_end)])

    def sample(self, t: np.ndarray) -> np.ndarray:
        """Values at many times (right-continuous)."""
        return np.array([self.at(float(s)) for s in np.asarray(t, float)])

    def peak(self, t_end: float) -> float:
        """The value of largest magnitude over ``[0, t_end]``, with its sign (the positive one
        of a tie): the level a pulse or step holds, what a static analysis applies."""
        return _largest(self._extremes(t_end))

    def _extremes(self, t_end: float) -> list[float]:
        # piecewise constant or linear: the extremes are at the ends and either side of a breakpoint
        points = self.breakpoints(t_end)
        return [self.at(0.0), self.at(t_end, left=True), *(self.at(t) for t in points),
                *(self.at(t, left=True) for t in points)]


def _largest(values: list[float]) -> float:
    return max(values, key=lambda v: (abs(v), v))


def _after(t: float, t0: float, left: bool) -> bool:
    return t > t0 if left else t >= t0


def _inside(times: list[float], t_end: float) -> list[float]:
    return [t for t in times if 0.0 < t < t_end]


@dataclass(frozen=True)
class Constant(Signal):
    value: float = 0.0

    def at(self, t: float, left: bool = False) -> float:
        return self.value


@dataclass(frozen=True)
class Step(Signal):
    """``initial`` before ``t_on``, ``initial + amplitude`` from ``t_on`` on."""

    amplitude: float
    t_on: float = 0.0
    initial: float = 0.0

    def at(self, t: float, left: bool = False) -> float:
        return self.initial + (self.amplitude if _after(t, self.t_on, left) else 0.0)

    def breakpoints(self, t_end: float) -> list[float]:
        return _inside([self.t_on], t_end)


@dataclass(frozen=True)
class Pulse(Signal):
    """``amplitude`` on ``[t_on, t_off)``, zero elsewhere."""

    amplitude: float
    t_on: float
    t_off: float

    def at(self, t: float, left: bool = False) -> float:
        on = _after(t, self.t_on, left) and not _after(t, self.t_off, left)
        return self.amplitude if on else 0.0

    def breakpoints(self, t_end: float) -> list[float]:
        return _inside([self.t_on, self.t_off], t_end)


@dataclass(frozen=True)
class Ramp(Signal):
    """Zero before ``t_on``, rising with ``slope`` until ``t_off``, then held."""

    slope: float
    t_on: float = 0.0
    t_off: float = math.inf

    def at(self, t: float, left: bool = False) -> float:
        return self.slope * (min(max(t, self.t_on), self.t_off) - self.t_on)

    def breakpoints(self, t_end: float) -> list[float]:
        return _inside([self.t_on, self.t_off], t_end)


@dataclass(frozen=True)
class Sine(Signal):
    """``offset + amplitude sin(2 pi frequency t + phase)``; ``phase`` in rad."""

    amplitude: float
    frequency: float
    offset: float = 0.0
    phase: float = 0.0

    def at(self, t: float, left: bool = False) -> float:
        return self.offset + self.amplitude * math.sin(2 * math.pi * self.frequency * t + self.phase)

    def magnitude(self, t_end: float) -> float:
        return abs(self.offset) + abs(self.amplitude)

    def _extremes(self, t_end: float) -> list[float]:
        # the crests 2 pi f t + phase = pi/2 + k pi that fall inside [0, t_end]
        values = [self.at(0.0), self.at(t_end)]
        if self.frequency > 0:
            turns = 2 * math.pi * self.frequency
            first = math.ceil((self.phase - math.pi / 2) / math.pi)
            last = math.floor((turns * t_end + self.phase - math.pi / 2) / math.pi)
            values += [self.offset + self.amplitude * (1.0 if k % 2 == 0 else -1.0)
                       for k in range(first, min(last, first + 1) + 1)]
        return values


@dataclass(frozen=True)
class Square(Signal):
    """``offset + amplitude`` during the first ``duty`` fraction of each period, ``offset`` after."""

    amplitude: float
    period: float
    duty: float = 0.5
    offset: float = 0.0

    def at(self, t: float, left: bool = False) -> float:
        if t < 0 or (left and t <= 0):
            return self.offset
        # the edges k period and k period + duty period, rounded exactly as breakpoints() rounds
        # them, so that the left limit at a breakpoint is the value before it
        period, high_for = self.period, self.duty * self.period
        k = math.floor(t / period)
        if t < k * period or (left and t <= k * period):
            k -= 1
        elif t >= (k + 1) * period and not (left and t == (k + 1) * period):
            k += 1
        fall = k * period + high_for
        high = t <= fall if left else t < fall
        return self.offset + (self.amplitude if high else 0.0)

    def breakpoints(self, t_end: float) -> list[float]:
        n = int(math.ceil(t_end / self.period)) + 1
        edges = [k * self.period + d for k in range(n) for d in (0.0, self.duty * self.period)]
        return _inside(sorted(set(edges)), t_end)

    def magnitude(self, t_end: float) -> float:
        return max(abs(self.offset), abs(self.offset + self.amplitude))


@dataclass(frozen=True)
class Table(Signal):
    """Piecewise-linear interpolation of ``points`` ``((t, value), ...)``, held outside them."""

    points: tuple[tuple[float, float], ...]

    def __post_init__(self) -> None:
        pts = tuple((float(t), float(v)) for t, v in self.points)
        if len(pts) < 1:
            raise ValueError("a table needs at least one point")
        if any(b[0] <= a[0] for a, b in zip(pts, pts[1:])):
            raise ValueError("table times must be strictly increasing")
        object.__setattr__(self, "points", pts)
        object.__setattr__(self, "_t", np.array([p[0] for p in pts]))
        object.__setattr__(self, "_v", np.array([p[1] for p in pts]))

    def at(self, t: float, left: bool = False) -> float:
        return float(np.interp(t, self._t, self._v))

    def sample(self, t: np.ndarray) -> np.ndarray:
        return np.interp(np.asarray(t, float), self._t, self._v)

    def breakpoints(self, t_end: float) -> list[float]:
        return _inside(list(self._t), t_end)

    def magnitude(self, t_end: float) -> float:
        inside = self._v[(self._t >= 0) & (self._t <= t_end)]
        ends = [abs(self.at(0.0)), abs(self.at(t_end))]
        return float(max(ends + list(np.abs(inside))))


#: Scenario ``kind`` -> signal class.
SIGNAL_KINDS: dict[str, type[Signal]] = {
    "constant": Constant,
    "step": Step,
    "pulse": Pulse,
    "ramp": Ramp,
    "sine": Sine,
    "square": Square,
    "table": Table,
}


# -- the signals as the C engine reads them ---------------------------------------------------------
def engine_spec(signal: Signal, t_end: float) -> tuple[Any, tuple]:
    """``(spec, keep)``: the engine's description of ``signal`` (a ctypes ``SignalSpec``) and the
    objects it points into (keep them alive while the engine uses it). A signal of a class of
    your own is called back (its breakpoints up to ``t_end`` listed once)."""
    L = _library
    kind = type(signal)
    spec = L.SignalSpec()
    keep: tuple = ()
    if kind is Constant:
        spec.kind, params = L.SIG_CONSTANT, (signal.value,)
    elif kind is Step:
        spec.kind, params = L.SIG_STEP, (signal.amplitude, signal.t_on, signal.initial)
    elif kind is Pulse:
        spec.kind, params = L.SIG_PULSE, (signal.amplitude, signal.t_on, signal.t_off)
    elif kind is Ramp:
        spec.kind, params = L.SIG_RAMP, (signal.slope, signal.t_on, signal.t_off)
    elif kind is Sine:
        spec.kind, params = L.SIG_SINE, (signal.amplitude, signal.frequency, signal.offset, signal.phase)
    elif kind is Square:
        spec.kind, params = L.SIG_SQUARE, (signal.amplitude, signal.period, signal.duty, signal.offset)
    elif kind is Table:
        times, values = np.ascontiguousarray(signal._t, float), np.ascontiguousarray(signal._v, float)
        spec.kind, params = L.SIG_TABLE, ()
        spec.n_points, spec.times, spec.values = times.size, L.dptr(times), L.dptr(values)
        keep = (times, values)
    else:
        def call(ctx, t, left, error):
            try:
                return float(signal.at(t, bool(left)))
            except BaseException as err:  # noqa: BLE001  (raised again when the engine returns)
                hold(err)
                error[0] = 1
                return 0.0

        times = np.ascontiguousarray(sorted(set(signal.breakpoints(t_end))), float) if np.isfinite(t_end) else \
            np.zeros(0)
        fn = L.SIGNAL_FN(call)
        spec.kind, params = L.SIG_CALLBACK, ()
        spec.n_points, spec.times, spec.fn = times.size, L.dptr(times), fn
        keep = (times, fn)
    for i, value in enumerate(params):
        spec.p[i] = float(value)
    return spec, keep
