"""The engine's shared library, loaded through ctypes, and the C signatures of its functions.

The library (``libphs_engine.so``, ``.dylib`` or ``phs_engine.dll`` beside this file) is plain
C99 without Python.h, built by ``pip install``: one build serves every CPython 3.11+, and an
FMU carries the same file. ctypes releases the GIL for the duration of every call, so runs on
several threads proceed in parallel.
"""

from __future__ import annotations

import ctypes as C
import sys
from pathlib import Path

from ..core.errors import EngineError

HERE = Path(__file__).resolve().parent

#: The library's file name on this platform.
LIBRARY_NAME = ("phs_engine.dll" if sys.platform == "win32" else
                "libphs_engine.dylib" if sys.platform == "darwin" else "libphs_engine.so")

#: The C engine's status codes (phs_engine.h).
OK, FAILED, UNDERFLOW, NONFINITE, NOMEM, BADARG, BADDATA, CALLBACK, MAXSTEPS, SINGULAR = range(10)
ENERGY, PORTS, DISSIPATION = 0, 1, 2
RADAU, DISCRETE_GRADIENT = 0, 1
SIG_CONSTANT, SIG_STEP, SIG_PULSE, SIG_RAMP, SIG_SINE, SIG_SQUARE, SIG_TABLE, SIG_CALLBACK = range(8)

_dp = C.POINTER(C.c_double)
_ip = C.POINTER(C.c_int64)
_ip32 = C.POINTER(C.c_int)
_vp = C.c_void_p

ENERGY_FN = C.CFUNCTYPE(C.c_int, _vp, C.c_int, C.c_int, _dp, C.c_int, _dp, _dp, _dp, _dp)
PORTS_FN = C.CFUNCTYPE(C.c_int, _vp, C.c_int, C.c_int, _dp, C.c_int, C.c_int, _dp, _dp, _dp)
DISSIPATION_FN = C.CFUNCTYPE(C.c_int, _vp, C.c_int, C.c_int, _dp, C.c_int, C.c_int, _dp, _dp, _dp)
SIGNAL_FN = C.CFUNCTYPE(C.c_double, _vp, C.c_double, C.c_int, C.POINTER(C.c_int))
PROGRESS_FN = C.CFUNCTYPE(C.c_int, _vp, C.c_double)
FUN_FN = C.CFUNCTYPE(C.c_int, _vp, C.c_int, _dp, _dp, _dp)
JAC_FN = C.CFUNCTYPE(C.c_int, _vp, C.c_double, _dp, _dp, _dp)


class Settings(C.Structure):
    _fields_ = [("method", C.c_int), ("stages", C.c_int), ("rtol", C.c_double), ("max_step", C.c_double),
                ("max_steps", C.c_int64)]


class SignalSpec(C.Structure):
    _fields_ = [("kind", C.c_int), ("p", C.c_double * 6), ("n_points", C.c_int), ("times", _dp),
                ("values", _dp), ("fn", SIGNAL_FN), ("ctx", _vp)]


class RunStats(C.Structure):
    _fields_ = [("steps", C.c_int64), ("rejected", C.c_int64), ("f_evals", C.c_int64), ("jacobians", C.c_int64),
                ("factorisations", C.c_int64), ("segments", C.c_int64)]


_SIGNATURES = {
    "phs_status_text": (C.c_char_p, [C.c_int]),
    "phs_engine_version": (C.c_int, []),
    "phs_kernel_id": (C.c_int, [C.c_char_p, C.POINTER(C.c_int)]),
    "phs_kernel_energy": (C.c_int, [C.c_int, C.c_int, C.c_int, _dp, C.c_int, _dp, _dp, _dp, _dp]),
    "phs_kernel_ports": (C.c_int, [C.c_int, C.c_int, C.c_int, _dp, C.c_int, C.c_int, _dp, _dp, _dp]),
    "phs_kernel_dissipation": (C.c_int, [C.c_int, C.c_int, C.c_int, _dp, C.c_int, C.c_int, _dp, _dp, _dp]),
    "phs_model_load": (C.c_int, [C.c_char_p, C.c_size_t, C.POINTER(_vp), C.c_char_p, C.c_size_t]),
    "phs_model_free": (None, [_vp]),
    "phs_model_sizes": (C.c_int, [_vp, _ip]),
    "phs_model_set_energy_kernel": (C.c_int, [_vp, C.c_int, ENERGY_FN, _vp]),
    "phs_model_set_ports_kernel": (C.c_int, [_vp, C.c_int, PORTS_FN, _vp]),
    "phs_model_set_dissipation_kernel": (C.c_int, [_vp, C.c_int, DISSIPATION_FN, _vp]),
    "phs_model_groups": (C.c_int, [_vp, C.c_int]),
    "phs_model_group_kernel": (C.c_int, [_vp, C.c_int, C.c_int]),
    "phs_model_band": (C.c_int, [_vp, C.POINTER(C.c_int), C.POINTER(C.c_int)]),
    "phs_eval_new": (C.c_int, [_vp, C.POINTER(_vp)]),
    "phs_eval_free": (None, [_vp]),
    "phs_eval_point": (C.c_int, [_vp, _dp, _dp, _dp, _dp, _dp, _dp, C.c_int]),
    "phs_eval_results": (C.c_int, [_vp, _dp, _dp, _dp, _dp]),
    "phs_eval_jacobian": (C.c_int, [_vp, _dp, _dp, _dp]),
    "phs_observe": (C.c_int, [_vp, C.c_int, _dp, _dp, _dp, _dp]),
    "phs_eval_dissipation": (C.c_int, [_vp, _dp, _dp]),
    "phs_eval_dissipation_size": (C.c_int, [_vp]),
    "phs_eval_discrete_gradient": (C.c_int, [_vp, _dp, _dp, _dp, _dp]),
    "phs_eval_dg_rhs": (C.c_int, [_vp, _dp, _dp, _dp, _dp, _dp, _dp, _dp]),
    "phs_signal_check": (C.c_int, [C.POINTER(SignalSpec)]),
    "phs_signal_at": (C.c_double, [C.POINTER(SignalSpec), C.c_double, C.c_int]),
    "phs_signal_sample": (C.c_int, [C.POINTER(SignalSpec), C.c_int64, _dp, _dp]),
    "phs_signal_breakpoints": (C.c_int64, [C.POINTER(SignalSpec), C.c_double, _dp, C.c_int64]),
    "phs_signal_piece": (C.c_int, [C.POINTER(SignalSpec), C.c_double, C.c_double, _dp]),
    "phs_segments": (C.c_int64, [C.POINTER(SignalSpec), C.c_int, C.c_double, C.c_double, _dp, C.c_int64]),
    "phs_integrator_new": (C.c_int, [_vp, C.POINTER(Settings), _dp, C.c_double, _dp, _dp, C.c_double,
                                     C.POINTER(_vp)]),
    "phs_integrator_new_problem": (C.c_int, [C.c_int, C.c_int, FUN_FN, JAC_FN, _vp, C.c_int, _ip, _ip, _dp,
                                             C.POINTER(Settings), _dp, C.c_double, _dp, C.c_double,
                                             C.POINTER(_vp)]),
    "phs_integrator_free": (None, [_vp]),
    "phs_integrator_size": (C.c_int, [_vp]),
    "phs_integrator_t": (C.c_double, [_vp]),
    "phs_integrator_h": (C.c_double, [_vp]),
    "phs_integrator_y": (C.c_int, [_vp, _dp]),
    "phs_integrator_step": (C.c_int, [_vp, C.c_double]),
    "phs_integrator_run": (C.c_int, [_vp, C.c_double, C.c_double, C.c_int64, _dp, _dp, _ip, C.c_double,
                                     PROGRESS_FN, _vp]),
    "phs_integrator_dense": (C.c_int, [_vp, C.c_double, _dp]),
    "phs_integrator_set_pieces": (C.c_int, [_vp, _dp]),
    "phs_integrator_restart": (C.c_int, [_vp, C.c_double, _dp]),
    "phs_integrator_state_size": (C.c_int64, [_vp]),
    "phs_integrator_get_state": (C.c_int, [_vp, C.c_char_p, C.c_int64]),
    "phs_integrator_set_state": (C.c_int, [_vp, C.c_char_p, C.c_int64]),
    "phs_integrator_stats": (C.c_int, [_vp, _ip]),
    "phs_failure_message": (None, [C.c_int, C.c_int, C.c_double, C.c_char_p, C.c_size_t]),
    "phs_integrator_eval": (_vp, [_vp]),
    "phs_integrator_last_step": (C.c_int, [_vp, _dp, _dp]),
    "phs_radau_tableau": (C.c_int, [C.c_int, _dp, _dp, _dp, _dp, _dp, _dp, _dp, _dp, _dp]),
    "phs_run": (C.c_int, [_vp, C.POINTER(Settings), _dp, C.POINTER(SignalSpec), C.c_double, C.c_double, _dp,
                          C.c_int64, _dp, _dp, C.POINTER(RunStats), PROGRESS_FN, _vp, C.c_char_p, C.c_size_t]),
    "phs_stepper_new": (C.c_int, [_vp, C.POINTER(Settings), _dp, C.c_double, _dp, C.POINTER(_vp)]),
    "phs_stepper_free": (None, [_vp]),
    "phs_stepper_set_inputs": (C.c_int, [_vp, _dp]),
    "phs_stepper_advance": (C.c_int, [_vp, C.c_double]),
    "phs_stepper_t": (C.c_double, [_vp]),
    "phs_stepper_y": (C.c_int, [_vp, _dp]),
    "phs_stepper_inputs": (C.c_int, [_vp, _dp]),
    "phs_stepper_observe": (C.c_int, [_vp, _dp, _dp, _dp]),
    "phs_stepper_state_size": (C.c_int64, [_vp]),
    "phs_stepper_get_state": (C.c_int, [_vp, C.c_char_p, C.c_int64]),
    "phs_stepper_set_state": (C.c_int, [_vp, C.c_char_p, C.c_int64]),
    "phs_stepper_stats": (C.c_int, [_vp, _ip]),
    "phs_stepper_eval": (_vp, [_vp]),
    "phs_stepper_set_signals": (C.c_int, [_vp, C.POINTER(SignalSpec)]),
    "phs_stepper_follow": (C.c_int, [_vp, _ip32, C.c_double, C.c_double, C.c_double]),
}


def _load() -> C.CDLL:
    path = HERE / LIBRARY_NAME
    if not path.is_file():
        raise EngineError(
            f"phs_blocks' C engine is not built ({path.name} is missing beside {HERE}): reinstall phs_blocks with a "
            "C compiler at hand (`pip install .` builds it; on Debian or Ubuntu: apt install gcc; on Windows: the "
            "Visual Studio Build Tools or MinGW-w64)")
    try:
        lib = C.CDLL(str(path))
    except OSError as err:
        raise EngineError(f"phs_blocks' C engine {path} does not load: {err}") from None
    for name, (restype, argtypes) in _SIGNATURES.items():
        fn = getattr(lib, name)
        fn.restype = restype
        fn.argtypes = argtypes
    return lib


lib = _load()


def status_text(status: int) -> str:
    """The engine's text of a status code."""
    return lib.phs_status_text(int(status)).decode()


def kernel_id(name: str) -> tuple[int, int]:
    """``(id, kind)`` of the builtin kernel ``name``; id 0 when there is none."""
    kind = C.c_int(-1)
    return int(lib.phs_kernel_id(name.encode(), C.byref(kind))), int(kind.value)


def dptr(a) -> C.POINTER(C.c_double):  # type: ignore[valid-type]
    """A pointer to the data of a C-contiguous float64 array (None for None)."""
    return None if a is None else a.ctypes.data_as(_dp)


def iptr(a) -> C.POINTER(C.c_int64):  # type: ignore[valid-type]
    return None if a is None else a.ctypes.data_as(_ip)
