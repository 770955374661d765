"""Python objects over the C engine: a model, its evaluation, integrators, runs and steppers.

Each object owns one C object (freed with it). Arrays cross as float64 C-contiguous numpy
arrays; Python callbacks (blocks written only in Python, signals without a closed form,
progress) are ctypes functions. An exception raised inside a callback stops the C call and is
raised again, unchanged, when the call returns.
"""

from __future__ import annotations

import ctypes as C
import threading
from dataclasses import dataclass, field
from typing import Any, Callable, Sequence

import numpy as np

from ..core.errors import EngineError
from . import library as L
from .library import dptr, iptr, lib

_pending = threading.local()


def hold(error: BaseException) -> None:
    """Keep an exception raised inside a callback until the C call returns (this thread)."""
    if getattr(_pending, "error", None) is None:
        _pending.error = error


def release() -> None:
    """Raise the exception a callback kept during the C call that just returned, if any."""
    error = getattr(_pending, "error", None)
    if error is not None:
        _pending.error = None
        raise error


def clear() -> None:
    _pending.error = None


def _f64(a, size: int | None = None) -> np.ndarray:
    out = np.ascontiguousarray(a, dtype=np.float64)
    if size is not None and out.size != size:
        raise ValueError(f"expected {size} numbers, got {out.size}")
    return out


class Model:
    """A loaded model file (the frozen plan), shareable by threads.

    ``kernels`` are Python callbacks for the model's external groups: ``[(kind, group, fn)]``
    with ``fn`` a ctypes function of the kind's signature (kept alive with the model).
    """

    def __init__(self, blob: bytes, kernels: Sequence[tuple[int, int, Any]] = ()) -> None:
        handle = C.c_void_p()
        err = C.create_string_buffer(512)
        status = lib.phs_model_load(blob, len(blob), C.byref(handle), err, len(err))
        if status != L.OK:
            raise EngineError(f"the engine refused the model: {err.value.decode(errors='replace')}")
        self._handle = handle
        self._kernels = list(kernels)
        setters = {L.ENERGY: lib.phs_model_set_energy_kernel, L.PORTS: lib.phs_model_set_ports_kernel,
                   L.DISSIPATION: lib.phs_model_set_dissipation_kernel}
        for kind, group, fn in self._kernels:
            if setters[kind](handle, group, fn, None) != L.OK:
                raise EngineError(f"cannot set the kernel of group {group} (kind {kind})")
        self._describe()

    @classmethod
    def adopt(cls, handle: C.c_void_p, base: "Model") -> "Model":
        """A Model owning ``handle``, a C model made from ``base`` (a variant, which shares
        ``base``'s structure and kernels: ``base`` is kept alive with it)."""
        self = cls.__new__(cls)
        self._handle = handle
        self._kernels = base._kernels
        self._base = base
        self._describe()
        return self

    def _describe(self) -> None:
        handle = self._handle
        sizes = (C.c_int64 * 8)()
        lib.phs_model_sizes(handle, sizes)
        self.n, self.m, self.n_ports, self.n_kinetic, self.n_df, self.n_p, self.n_de, self.n_dy = map(int, sizes)
        kl, ku = C.c_int(), C.c_int()
        lib.phs_model_band(handle, C.byref(kl), C.byref(ku))
        self.band = (int(kl.value), int(ku.value))

    @property
    def handle(self) -> C.c_void_p:
        return self._handle

    def python_groups(self) -> int:
        """How many groups run on Python callbacks."""
        return len(self._kernels)

    def __del__(self) -> None:
        handle = getattr(self, "_handle", None)
        if handle:
            lib.phs_model_free(handle)
            self._handle = None

    def __reduce__(self):
        raise TypeError("an engine Model is not picklable: pickle the plan and load it again")


def _check(status: int, what: str) -> None:
    if status == L.CALLBACK:
        release()
    if status != L.OK:
        raise EngineError(f"{what}: {L.status_text(status)}")


class Evaluator:
    """Evaluations of a model at given states (a workspace of its own, or one that ``owner``
    owns and frees)."""

    def __init__(self, model: Model, *, borrowed=None, owner: Any = None) -> None:
        self.model = model
        self._owner = owner
        if borrowed is None:
            handle = C.c_void_p()
            _check(lib.phs_eval_new(model.handle, C.byref(handle)), "cannot make an evaluator")
            self._owned = True
        else:
            handle = C.c_void_p(borrowed)
            self._owned = False
        self._handle = handle

    def __del__(self) -> None:
        handle = getattr(self, "_handle", None)
        if handle and getattr(self, "_owned", False):
            lib.phs_eval_free(handle)
        self._handle = None

    def point(self, x: np.ndarray, u: np.ndarray, jacobian: bool = False) -> tuple[np.ndarray, float, float, float]:
        """``(f, H, y.u, e.R e)`` at the descriptor state ``x`` with inputs ``u``; raises
        FloatingPointError outside the model's domain."""
        x = _f64(x, self.model.n)
        u = _f64(u, self.model.m)
        f = np.empty(self.model.n)
        H, ps, pd = C.c_double(), C.c_double(), C.c_double()
        clear()
        status = lib.phs_eval_point(self._handle, dptr(x), dptr(u), dptr(f), C.byref(H), C.byref(ps), C.byref(pd),
                                    int(bool(jacobian)))
        if status == L.FAILED:
            raise FloatingPointError("state outside the model's domain")
        _check(status, "evaluation")
        return f, float(H.value), float(ps.value), float(pd.value)

    def results(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """After :meth:`point`: efforts ``e``, port outputs ``y_p``, ``R e``, the port matrix' values."""
        m = self.model
        e, yp, Re, pv = np.empty(m.n), np.empty(m.n_ports), np.empty(m.n), np.empty(m.n_p)
        lib.phs_eval_results(self._handle, dptr(e), dptr(yp), dptr(Re), dptr(pv))
        return e, yp, Re, pv

    def jacobian(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """After ``point(..., jacobian=True)``: df values (on the plan's pattern), d(y.u)/dx, d(e.R e)/dx."""
        m = self.model
        df, ds, dd = np.empty(m.n_df), np.empty(m.n), np.empty(m.n)
        lib.phs_eval_jacobian(self._handle, dptr(df), dptr(ds), dptr(dd))
        return df, ds, dd

    def observe(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Efforts ``(k, n)``, energies ``(k,)`` and port outputs ``(k, n_ports)`` of ``k`` states."""
        m = self.model
        X = _f64(X).reshape(-1, m.n)
        k = X.shape[0]
        e, H, yp = np.empty((k, m.n)), np.empty(k), np.empty((k, m.n_ports))
        clear()
        status = lib.phs_observe(self._handle, k, dptr(X), dptr(e), dptr(H), dptr(yp))
        if status == L.FAILED:
            raise FloatingPointError("state outside the model's domain")
        _check(status, "observation")
        return e, H, yp

    def dissipation(self, x: np.ndarray) -> np.ndarray:
        """The state-dependent dissipation matrices' values of every group, concatenated."""
        x = _f64(x, self.model.n)
        out = np.empty(lib.phs_eval_dissipation_size(self._handle))
        clear()
        status = lib.phs_eval_dissipation(self._handle, dptr(x), dptr(out))
        if status == L.FAILED:
            raise FloatingPointError("state outside the model's domain")
        _check(status, "dissipation")
        return out

    def discrete_gradient(self, x0: np.ndarray, x1: np.ndarray, weight: np.ndarray | None = None) -> np.ndarray:
        """The midpoint discrete gradient of a step from ``x0`` to ``x1``."""
        n = self.model.n
        x0, x1 = _f64(x0, n), _f64(x1, n)
        weight = None if weight is None else _f64(weight, n)
        out = np.empty(n)
        clear()
        status = lib.phs_eval_discrete_gradient(self._handle, dptr(x0), dptr(x1), dptr(weight), dptr(out))
        if status == L.FAILED:
            raise FloatingPointError("state outside the model's domain")
        _check(status, "discrete gradient")
        return out

    def dg_rhs(self, x0, x1, u, weight=None) -> tuple[np.ndarray, float, float]:
        """The discrete-gradient right-hand side of a step and its two powers."""
        n = self.model.n
        x0, x1, u = _f64(x0, n), _f64(x1, n), _f64(u, self.model.m)
        weight = None if weight is None else _f64(weight, n)
        f = np.empty(n)
        ps, pd = C.c_double(), C.c_double()
        clear()
        status = lib.phs_eval_dg_rhs(self._handle, dptr(x0), dptr(x1), dptr(weight), dptr(u), dptr(f),
                                     C.byref(ps), C.byref(pd))
        if status == L.FAILED:
            raise FloatingPointError("state outside the model's domain")
        _check(status, "discrete gradient")
        return f, float(ps.value), float(pd.value)


@dataclass(frozen=True)
class Settings:
    """What the C integrators need: the method, Radau's stages, rtol, the largest step, a bound
    on the steps (accepted and rejected) of a run (0: none)."""

    method: str = "radau"
    stages: int = 7
    rtol: float = 1e-6
    max_step: float = float("inf")
    max_steps: int = 0

    def to_c(self) -> L.Settings:
        methods = {"radau": L.RADAU, "discrete_gradient": L.DISCRETE_GRADIENT}
        if self.method not in methods:
            raise ValueError(f"unknown method {self.method!r}")
        return L.Settings(methods[self.method], int(self.stages), float(self.rtol), float(self.max_step),
                          int(self.max_steps))


class IntegratorFailure(Exception):
    """An integrator's step failed: ``status`` (library codes) and the time ``t`` it failed at."""

    def __init__(self, status: int, t: float, message: str) -> None:
        super().__init__(message)
        self.status, self.t = status, t


_STATE_TAG = b"PHSI"


class Integrator:
    """One C integrator (Radau IIA or the discrete gradient) on a model's plan, inputs given as
    pieces ``(m, 6)``, or Radau on a problem given by callbacks (:meth:`of_problem`)."""

    def __init__(self, model: Model | None, settings: Settings, atol, t0: float, y0, pieces=None,
                 first_step: float | None = None, *, _handle=None, _keep=()) -> None:
        self.model = model
        self.settings = settings
        self._keep = _keep
        if _handle is None:
            N = model.n + 2
            atol, y0 = _f64(atol, N), _f64(y0, N)
            pieces = None if pieces is None else _f64(pieces, 6 * model.m)
            handle = C.c_void_p()
            s = settings.to_c()
            clear()
            status = lib.phs_integrator_new(model.handle, C.byref(s), dptr(atol), float(t0), dptr(y0),
                                            dptr(pieces), float("nan") if first_step is None else float(first_step),
                                            C.byref(handle))
            self._raise(status, float(t0), start=True)
            _handle = handle
        self._handle = _handle
        self.N = int(lib.phs_integrator_size(self._handle))
        self._y = np.empty(self.N)
        self._k = C.c_int64(0)

    @classmethod
    def of_problem(cls, fun: Callable, jac: Callable, mass, y0, atol, settings: Settings, t0: float = 0.0,
                   first_step: float | None = None) -> "Integrator":
        """Radau on ``mass y' = fun(t (k,), Y (k, n)) -> F (k, n)``, ``jac(t, y) -> (n, n)`` dense."""
        mass = _f64(np.atleast_2d(mass))
        n = mass.shape[0]

        def c_fun(ctx, k, t, Y, F):
            try:
                T = np.ctypeslib.as_array(t, (k,)).copy()
                Yv = np.ctypeslib.as_array(Y, (k, n)).copy()
                out = np.asarray(fun(T, Yv), float).reshape(k, n)
                np.ctypeslib.as_array(F, (k, n))[:] = out
                return L.OK
            except FloatingPointError:
                return L.FAILED
            except BaseException as err:  # noqa: BLE001  (raised again when the C call returns)
                hold(err)
                return L.CALLBACK

        def c_jac(ctx, t, y, jv, jq):
            try:
                J = np.asarray(jac(t, np.ctypeslib.as_array(y, (n,)).copy()), float).reshape(n * n)
                np.ctypeslib.as_array(jv, (n * n,))[:] = J
                return L.OK
            except FloatingPointError:
                return L.FAILED
            except BaseException as err:  # noqa: BLE001
                hold(err)
                return L.CALLBACK

        fn, jn = L.FUN_FN(c_fun), L.JAC_FN(c_jac)
        y0 = _f64(y0, n)
        atol = _f64(np.broadcast_to(np.asarray(atol, float), (n,)).copy(), n)
        handle = C.c_void_p()
        s = settings.to_c()
        clear()
        status = lib.phs_integrator_new_problem(n, 0, fn, jn, None, n * n, None, None, dptr(mass), C.byref(s),
                                                dptr(atol), float(t0), dptr(y0),
                                                float("nan") if first_step is None else float(first_step),
                                                C.byref(handle))
        if status == L.CALLBACK:
            release()
        if status != L.OK:
            raise FloatingPointError(f"cannot start the integrator: {L.status_text(status)}")
        return cls(None, settings, None, t0, y0, _handle=handle, _keep=(fn, jn))

    def __del__(self) -> None:
        handle = getattr(self, "_handle", None)
        if handle:
            lib.phs_integrator_free(handle)
            self._handle = None

    def _raise(self, status: int, t: float, start: bool = False) -> None:
        if status == L.OK:
            return
        if status == L.CALLBACK:
            release()
        if start and status == L.FAILED:
            raise FloatingPointError("the right-hand side is not finite at the initial state")
        err = C.create_string_buffer(400)
        method = L.DISCRETE_GRADIENT if self.settings.method == "discrete_gradient" else L.RADAU
        lib_failure_message(method, status, t, err)
        raise IntegratorFailure(status, t, err.value.decode())

    # -- the integrator protocol -------------------------------------------------------------
    @property
    def t(self) -> float:
        return float(lib.phs_integrator_t(self._handle))

    @property
    def h_abs(self) -> float:
        return float(lib.phs_integrator_h(self._handle))

    @property
    def y(self) -> np.ndarray:
        lib.phs_integrator_y(self._handle, dptr(self._y))
        return self._y.copy()

    def step(self, t_bound: float) -> None:
        clear()
        self._raise(lib.phs_integrator_step(self._handle, float(t_bound)), self.t)

    def run(self, t_stop: float, t_bound: float, times: np.ndarray, out: np.ndarray, k: int, tol: float = 0.0,
            progress: Callable[[float], None] | None = None) -> int:
        """Step until ``t >= t_stop``, writing the states at ``times[k:]`` passed into ``out``."""
        times = _f64(times)
        if out.dtype != np.float64 or not out.flags.c_contiguous or out.shape[-1] != self.N:
            raise ValueError("out must be a C-contiguous float64 array of rows of the state")
        self._k.value = int(k)
        callback = _progress(progress)
        clear()
        status = lib.phs_integrator_run(self._handle, float(t_stop), float(t_bound), times.size, dptr(times),
                                        dptr(out), C.byref(self._k), float(tol), callback, None)
        self._raise(status, self.t)
        return int(self._k.value)

    def dense(self, t) -> np.ndarray:
        """States at times inside the last step, ``(N, len(t))``."""
        t = np.atleast_1d(np.asarray(t, float))
        out = np.empty((t.size, self.N))
        for i, ti in enumerate(t):
            lib.phs_integrator_dense(self._handle, float(ti), dptr(out[i]))
        return out.T

    def state_at(self, t: float) -> np.ndarray:
        out = np.empty(self.N)
        lib.phs_integrator_dense(self._handle, float(t), dptr(out))
        return out

    def set_pieces(self, pieces) -> None:
        pieces = _f64(pieces, 6 * self.model.m)
        _check(lib.phs_integrator_set_pieces(self._handle, dptr(pieces)), "set_pieces")

    def restart_at(self, t: float, y) -> None:
        y = _f64(y, self.N)
        clear()
        status = lib.phs_integrator_restart(self._handle, float(t), dptr(y))
        if status == L.FAILED:
            raise FloatingPointError("the right-hand side is not finite at the restart state")
        self._raise(status, float(t))

    def get_state(self) -> "IntegratorState":
        size = int(lib.phs_integrator_state_size(self._handle))
        buffer = C.create_string_buffer(size)
        _check(lib.phs_integrator_get_state(self._handle, buffer, size), "get_state")
        return IntegratorState(buffer.raw, self.t, self.y, self.h_abs)

    def set_state(self, state: "IntegratorState") -> None:
        data = state.data
        _check(lib.phs_integrator_set_state(self._handle, data, len(data)), "set_state (not this integrator's?)")

    def last_step(self) -> tuple[float, np.ndarray]:
        """``(t_old, y_old)``: where the last accepted step started."""
        t_old, y_old = C.c_double(), np.empty(self.N)
        _check(lib.phs_integrator_last_step(self._handle, C.byref(t_old), dptr(y_old)), "no step taken yet")
        return float(t_old.value), y_old

    def stats(self) -> dict[str, int]:
        out = (C.c_int64 * 5)()
        lib.phs_integrator_stats(self._handle, out)
        return dict(zip(("steps", "rejected", "f_evals", "jacobians", "factorisations"), map(int, out)))


@dataclass(frozen=True)
class IntegratorState:
    """A snapshot of an integrator's whole memory (bytes; picklable): restoring it continues bit
    for bit. ``t``, ``y`` and ``h_abs`` are read off for convenience."""

    data: bytes
    t: float
    y: np.ndarray = field(repr=False)
    h_abs: float


def lib_failure_message(method: int, status: int, t: float, err) -> None:
    """The engine's wording of an integrator's failure, into the buffer ``err``."""
    lib.phs_failure_message(method, status, float(t), err, len(err))


def _progress(progress: Callable[[float], None] | None):
    """The C progress callback: calls ``progress(t)``; also where a Ctrl-C reaches a long run."""
    if progress is None:
        if threading.current_thread() is not threading.main_thread():
            return L.PROGRESS_FN()
        progress = _nothing

    def call(ctx, t):
        try:
            progress(t)
            return 0
        except BaseException as err:  # noqa: BLE001  (a KeyboardInterrupt, raised again after the call)
            hold(err)
            return 1

    return L.PROGRESS_FN(call)


def _nothing(t: float) -> None:
    return None


@dataclass
class RunOutput:
    """States at the output times ``(nt, n + 2)`` and the counters of a run."""

    Y: np.ndarray
    stats: dict


class RunFailure(Exception):
    """A run stopped: the engine's message and status."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status


def run(model: Model, settings: Settings, atol, signals: Sequence[L.SignalSpec], t_end: float, time_tol: float,
        y0, times, progress: Callable[[float], None] | None = None) -> RunOutput:
    """A whole run across the inputs' breakpoints (phs_run)."""
    N = model.n + 2
    atol, y0, times = _f64(atol, N), _f64(y0, N), _f64(times)
    if len(signals) != model.m:
        raise ValueError(f"need {model.m} signals, got {len(signals)}")
    specs = (L.SignalSpec * max(model.m, 1))(*signals)
    out = np.empty((times.size, N))
    stats = L.RunStats()
    err = C.create_string_buffer(512)
    s = settings.to_c()
    callback = _progress(progress)
    clear()
    status = lib.phs_run(model.handle, C.byref(s), dptr(atol), specs, float(t_end), float(time_tol), dptr(y0),
                         times.size, dptr(times), dptr(out), C.byref(stats), callback, None, err, len(err))
    if status == L.CALLBACK:
        release()
    if status != L.OK:
        raise RunFailure(status, err.value.decode(errors="replace"))
    counts = {name: int(getattr(stats, name)) for name, _ in L.RunStats._fields_}
    return RunOutput(out, counts)


class Stepper:
    """Communication steps on a model (phs_stepper): inputs held between steps."""

    def __init__(self, model: Model, settings: Settings, atol, t0: float, y0) -> None:
        self.model = model
        self.settings = settings
        N = model.n + 2
        handle = C.c_void_p()
        _check(lib.phs_stepper_new(model.handle, C.byref(settings.to_c()), dptr(_f64(atol, N)), float(t0),
                                   dptr(_f64(y0, N)), C.byref(handle)), "cannot make a stepper")
        self._handle = handle
        self.N = N
        self._y = np.empty(N)
        self._u = np.empty(model.m)
        self.evaluator = Evaluator(model, borrowed=lib.phs_stepper_eval(handle), owner=self)

    def __del__(self) -> None:
        handle = getattr(self, "_handle", None)
        if handle:
            lib.phs_stepper_free(handle)
            self._handle = None

    @property
    def t(self) -> float:
        return float(lib.phs_stepper_t(self._handle))

    @property
    def y(self) -> np.ndarray:
        lib.phs_stepper_y(self._handle, dptr(self._y))
        return self._y.copy()

    @property
    def inputs(self) -> np.ndarray:
        lib.phs_stepper_inputs(self._handle, dptr(self._u))
        return self._u.copy()

    def set_inputs(self, u) -> None:
        u = _f64(u, self.model.m)
        status = lib.phs_stepper_set_inputs(self._handle, dptr(u))
        if status == L.NONFINITE:
            raise ValueError("inputs must be finite")
        _check(status, "set_inputs")

    def advance(self, t_new: float) -> None:
        clear()
        status = lib.phs_stepper_advance(self._handle, float(t_new))
        if status == L.OK:
            return
        if status == L.CALLBACK:
            release()
        if status == L.BADARG:
            raise ValueError(f"cannot step back from t = {self.t} to {t_new}")
        err = C.create_string_buffer(400)
        method = L.DISCRETE_GRADIENT if self.settings.method == "discrete_gradient" else L.RADAU
        lib_failure_message(method, status, float(t_new) if status == L.NONFINITE else self.t, err)
        raise IntegratorFailure(status, self.t, err.value.decode())

    def observe(self) -> tuple[np.ndarray, float, np.ndarray]:
        e, yp = np.empty(self.model.n), np.empty(self.model.n_ports)
        H = C.c_double()
        clear()
        status = lib.phs_stepper_observe(self._handle, dptr(e), C.byref(H), dptr(yp))
        if status == L.FAILED:
            raise FloatingPointError("state outside the model's domain")
        _check(status, "observe")
        return e, float(H.value), yp

    def set_signals(self, signals: Sequence[L.SignalSpec], keep: tuple = ()) -> None:
        """The signals (one per input) that inputs may follow (copied; callback signals call
        into objects held in ``keep`` for as long as this stepper lives)."""
        if len(signals) != self.model.m:
            raise ValueError(f"need {self.model.m} signals, got {len(signals)}")
        specs = (L.SignalSpec * max(self.model.m, 1))(*signals)
        _check(lib.phs_stepper_set_signals(self._handle, specs), "set_signals")
        self._keep = keep

    def follow(self, follow: Sequence[bool], horizon: float, time_tol: float, snap: float) -> None:
        """Which inputs follow their signal from now on (phs_stepper_follow)."""
        flags = (C.c_int * max(self.model.m, 1))(*[int(bool(f)) for f in follow])
        _check(lib.phs_stepper_follow(self._handle, flags, float(horizon), float(time_tol), float(snap)), "follow")

    def get_state(self) -> bytes:
        size = int(lib.phs_stepper_state_size(self._handle))
        buffer = C.create_string_buffer(size)
        _check(lib.phs_stepper_get_state(self._handle, buffer, size), "get_state")
        return buffer.raw

    def set_state(self, data: bytes) -> None:
        clear()
        status = lib.phs_stepper_set_state(self._handle, data, len(data))
        if status == L.CALLBACK:
            release()
        if status != L.OK:
            raise ValueError("not a state of this stepper (another model or settings)")

    def stats(self) -> dict[str, int]:
        out = (C.c_int64 * 5)()
        lib.phs_stepper_stats(self._handle, out)
        return dict(zip(("steps", "rejected", "f_evals", "jacobians", "factorisations"), map(int, out)))


def signal_at(spec: L.SignalSpec, t: float, left: bool = False) -> float:
    return float(lib.phs_signal_at(C.byref(spec), float(t), int(bool(left))))


def sample(spec: L.SignalSpec, times) -> np.ndarray:
    """The signal's values at ``times``."""
    times = _f64(times)
    out = np.empty(times.size)
    clear()
    status = lib.phs_signal_sample(C.byref(spec), times.size, dptr(times), dptr(out))
    release()
    _check(status, "sample")
    return out


def breakpoints(spec: L.SignalSpec, t_end: float) -> np.ndarray:
    count = int(lib.phs_signal_breakpoints(C.byref(spec), float(t_end), None, 0))
    if count < 0:
        raise ValueError("the breakpoints cannot be listed")
    out = np.empty(count)
    count = int(lib.phs_signal_breakpoints(C.byref(spec), float(t_end), dptr(out), count))
    return out[:count]


def piece(spec: L.SignalSpec, a: float, b: float) -> np.ndarray:
    out = np.empty(6)
    _check(lib.phs_signal_piece(C.byref(spec), float(a), float(b), dptr(out)), "piece")
    return out


def kernel_energy(kernel_id: int, par: np.ndarray, w: np.ndarray, hessian: bool):
    """A builtin energy kernel on a batch: ``(h, grad, hess or None)``; FloatingPointError outside
    the domain."""
    par, w = _f64(np.atleast_2d(par)), _f64(np.atleast_2d(w))
    nb, nl = w.shape
    h, grad = np.empty(nb), np.empty((nb, nl))
    hess = np.empty((nb, nl, nl)) if hessian else None
    status = lib.phs_kernel_energy(kernel_id, nb, par.shape[1], dptr(par), nl, dptr(w), dptr(h), dptr(grad),
                                   dptr(hess))
    if status == L.FAILED:
        raise FloatingPointError("outside the domain")
    _check(status, "kernel")
    return h, grad, hess


def kernel_ports(kernel_id: int, par: np.ndarray, w: np.ndarray, n_own: int, n_slots: int, derivatives: bool):
    par, w = _f64(np.atleast_2d(par)), _f64(np.atleast_2d(w))
    nb, nl = w.shape
    g = np.empty((nb, n_slots, n_own))
    dg = np.empty((nb, n_slots, n_own, nl)) if derivatives else None
    status = lib.phs_kernel_ports(kernel_id, nb, par.shape[1], dptr(par), nl, n_own, dptr(w), dptr(g), dptr(dg))
    if status == L.FAILED:
        raise FloatingPointError("outside the domain")
    _check(status, "kernel")
    return g, dg


def kernel_dissipation(kernel_id: int, par: np.ndarray, w: np.ndarray, derivatives: bool):
    par, w = _f64(np.atleast_2d(par)), _f64(np.atleast_2d(w))
    nb, nl = w.shape
    R = np.empty((nb, nl, nl))
    dR = np.empty((nb, nl, nl, nl)) if derivatives else None
    status = lib.phs_kernel_dissipation(kernel_id, nb, par.shape[1], dptr(par), nl, nl, dptr(w), dptr(R),
                                        dptr(dR))
    if status == L.FAILED:
        raise FloatingPointError("outside the domain")
    _check(status, "kernel")
    return R, dR


__all__ = ["Model", "Evaluator", "Settings", "Integrator", "IntegratorState", "IntegratorFailure", "run",
           "RunFailure", "RunOutput", "Stepper", "hold", "release", "clear", "iptr"]


def segment_points(specs: Sequence[L.SignalSpec], t_end: float, time_tol: float) -> np.ndarray:
    """0, the inputs' breakpoints in (0, t_end) merged when closer than ``time_tol * t_end``, t_end."""
    array = (L.SignalSpec * max(len(specs), 1))(*specs)
    probe = np.empty(2)
    count = int(lib.phs_segments(array, len(specs), float(t_end), float(time_tol), dptr(probe), 2))
    if count < 2:
        raise ValueError("the inputs' breakpoints cannot be listed (t_end not finite, or far too many)")
    out = np.empty(count)
    lib.phs_segments(array, len(specs), float(t_end), float(time_tol), dptr(out), count)
    return out


@dataclass(frozen=True)
class Tableau:
    """The engine's s-stage Radau IIA constants (``radau.c``, ``tableau.c``)."""

    s: int
    c: np.ndarray
    gamma: float
    mu: np.ndarray
    T: np.ndarray
    TI: np.ndarray
    error: np.ndarray
    dense: np.ndarray
    A: np.ndarray


def radau_tableau(s: int) -> Tableau:
    c, T, TI, err, dense, A = np.empty(s), *(np.empty((s, s)) for _ in range(2)), np.empty(s), \
        *(np.empty((s, s)) for _ in range(2))
    gamma = C.c_double()
    mu_re, mu_im = np.empty(max((s - 1) // 2, 1)), np.empty(max((s - 1) // 2, 1))
    _check(lib.phs_radau_tableau(s, dptr(c), C.byref(gamma), dptr(mu_re), dptr(mu_im), dptr(T), dptr(TI),
                                 dptr(err), dptr(dense), dptr(A)), f"no Radau IIA with {s} stages")
    k = (s - 1) // 2
    return Tableau(s, c, float(gamma.value), mu_re[:k] + 1j * mu_im[:k], T, TI, err, dense, A)
