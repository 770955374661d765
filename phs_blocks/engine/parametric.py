"""The engine's parametric models through ctypes: named parameters, rebuilds, variants, the
recomputed arrays, natural scales and tolerances (``values.c``, ``blocks_linear.c``,
``tolerances.c``; the data are written by :mod:`phs_blocks.core.values`)."""

from __future__ import annotations

import ctypes as C
from dataclasses import dataclass

import numpy as np

from ..core.errors import EngineError
from . import library as L
from .binding import Model, clear, release
from .library import dptr, lib

_dp = C.POINTER(C.c_double)
_ip = C.POINTER(C.c_int)
_vp = C.c_void_p

_SIGNATURES = {
    "phs_model_parameter_count": (C.c_int, [_vp]),
    "phs_model_parameter_index": (C.c_int, [_vp, C.c_char_p]),
    "phs_model_parameter": (C.c_int, [_vp, C.c_int, C.POINTER(C.c_char_p), _dp, _dp, C.POINTER(C.c_int),
                                      C.POINTER(C.c_char_p)]),
    "phs_model_set_parameter": (C.c_int, [_vp, C.c_int, C.c_double, C.c_char_p, C.c_size_t]),
    "phs_model_rebuild": (C.c_int, [_vp, C.c_char_p, C.c_size_t]),
    "phs_model_variant": (C.c_int, [_vp, C.c_int, _ip, _dp, C.POINTER(_vp), C.c_char_p, C.c_size_t]),
    "phs_model_values": (C.c_int64, [_vp, C.c_char_p, _dp, C.c_int64]),
    "phs_model_scales": (C.c_int, [_vp, _dp, _dp, C.c_char_p, C.c_size_t]),
    "phs_model_input_energy": (C.c_int, [_vp, _dp, _dp, _dp]),
    "phs_model_tolerances": (C.c_int, [_vp, _dp, C.c_double, C.c_double, _dp, C.c_char_p, C.c_size_t]),
    "phs_block_class": (C.c_int, [C.c_char_p]),
    "phs_block_values": (C.c_int, [C.c_int, C.c_int, _dp, C.c_int, _dp, C.c_int, _dp, C.c_char_p, C.c_size_t]),
    "phs_block_scales": (C.c_int, [C.c_int, C.c_int, _dp, C.c_int, _dp, C.c_int, _dp, C.c_int, _dp, C.c_char_p,
                                   C.c_size_t]),
}
for _name, (_restype, _argtypes) in _SIGNATURES.items():
    _fn = getattr(lib, _name)
    _fn.restype = _restype
    _fn.argtypes = _argtypes

FIXED, POSITIVE, NONNEGATIVE, BLOCK = 1, 2, 4, 8


class ParameterRefused(EngineError):
    """The engine refused a parameter value or a rebuild (the message says why)."""


def _f64(a, size: int | None = None) -> np.ndarray:
    out = np.ascontiguousarray(a, dtype=np.float64)
    if size is not None and out.size != size:
        raise ValueError(f"expected {size} numbers, got {out.size}")
    return out


@dataclass(frozen=True)
class ParameterInfo:
    """One named parameter of a parametric model."""

    index: int
    name: str
    value: float
    start: float
    flags: int
    why: str

    @property
    def fixed(self) -> bool:
        return bool(self.flags & FIXED)


def parameter_count(model: Model) -> int:
    return int(lib.phs_model_parameter_count(model.handle))


def parameters(model: Model) -> list[ParameterInfo]:
    """Every named parameter of ``model`` (empty for a model that is not parametric)."""
    out = []
    for i in range(parameter_count(model)):
        name, why = C.c_char_p(), C.c_char_p()
        value, start, flags = C.c_double(), C.c_double(), C.c_int()
        lib.phs_model_parameter(model.handle, i, C.byref(name), C.byref(value), C.byref(start), C.byref(flags),
                                C.byref(why))
        out.append(ParameterInfo(i, name.value.decode(), float(value.value), float(start.value), int(flags.value),
                                 (why.value or b"").decode()))
    return out


def index_of(model: Model, name: str) -> int:
    return int(lib.phs_model_parameter_index(model.handle, name.encode()))


def set_parameter(model: Model, name: str, value: float) -> None:
    """Set a named parameter (applied by :func:`rebuild`); raises ParameterRefused."""
    i = index_of(model, name)
    if i < 0:
        raise KeyError(f"the model has no parameter {name!r}")
    err = C.create_string_buffer(512)
    if lib.phs_model_set_parameter(model.handle, i, float(value), err, len(err)) != L.OK:
        raise ParameterRefused(err.value.decode(errors="replace"))


def rebuild(model: Model) -> None:
    err = C.create_string_buffer(1024)
    if lib.phs_model_rebuild(model.handle, err, len(err)) != L.OK:
        raise ParameterRefused(err.value.decode(errors="replace"))


def variant(model: Model, values: dict[str, float]) -> Model:
    """A new model with ``model``'s structure and parameters, ``values`` (name -> value) set and
    rebuilt; it keeps ``model`` (and so its structure) alive."""
    index = np.array([index_of(model, name) for name in values], dtype=np.intc)
    for name, i in zip(values, index):
        if i < 0:
            raise KeyError(f"the model has no parameter {name!r}")
    vals = _f64([float(v) for v in values.values()])
    handle = C.c_void_p()
    err = C.create_string_buffer(1024)
    status = lib.phs_model_variant(model.handle, len(index), index.ctypes.data_as(_ip), dptr(vals), C.byref(handle),
                                   err, len(err))
    if status != L.OK:
        raise ParameterRefused(err.value.decode(errors="replace") or L.status_text(status))
    return Model.adopt(handle, model)


def values(model: Model, name: str) -> np.ndarray:
    """The model's array ``name`` (``K.data``, ``df_const``, ``energy.0.par``, ...)."""
    count = int(lib.phs_model_values(model.handle, name.encode(), None, 0))
    if count < 0:
        raise KeyError(f"the model has no array {name!r}")
    out = np.empty(count)
    lib.phs_model_values(model.handle, name.encode(), dptr(out), count)
    return out


def scales(model: Model, magnitudes) -> np.ndarray:
    """The natural scales of the model's states (C) for the inputs' magnitudes."""
    mag = _f64(magnitudes, model.m)
    out = np.empty(model.n)
    err = C.create_string_buffer(512)
    if lib.phs_model_scales(model.handle, dptr(mag), dptr(out), err, len(err)) != L.OK:
        raise EngineError(err.value.decode(errors="replace"))
    return out


def input_energy(model: Model, magnitudes, state_scales) -> float:
    """The energy the inputs put in (0 when it cannot be formed); an exception a Python block
    raised during the evaluations is raised again."""
    mag = _f64(magnitudes, model.m)
    s = _f64(state_scales, model.n)
    energy = C.c_double()
    clear()
    status = lib.phs_model_input_energy(model.handle, dptr(mag), dptr(s), C.byref(energy))
    if status == L.CALLBACK:
        release()
    if status != L.OK:
        raise EngineError(f"the input energy: {L.status_text(status)}")
    return float(energy.value)


def tolerances(model: Model, magnitudes, rtol: float, atol_factor: float) -> np.ndarray:
    """The absolute tolerances (n + 2) of a run, all in C."""
    mag = _f64(magnitudes, model.m)
    out = np.empty(model.n + 2)
    err = C.create_string_buffer(512)
    clear()
    status = lib.phs_model_tolerances(model.handle, dptr(mag), float(rtol), float(atol_factor), dptr(out), err,
                                      len(err))
    if status == L.CALLBACK:
        release()
    if status != L.OK:
        raise EngineError(err.value.decode(errors="replace") or L.status_text(status))
    return out


def block_class(name: str) -> int:
    return int(lib.phs_block_class(name.encode()))


def block_values(cls: int, par, geom, nout: int) -> np.ndarray:
    """One block's outputs by its C formulas (blocks_linear.c's order)."""
    par, geom = _f64(par), _f64(geom)
    out = np.empty(nout)
    err = C.create_string_buffer(512)
    if lib.phs_block_values(cls, par.size, dptr(par), geom.size, dptr(geom), nout, dptr(out), err, len(err)) != L.OK:
        raise ParameterRefused(err.value.decode(errors="replace"))
    return out


def block_scales(cls: int, par, geom, magnitudes, nstates: int) -> np.ndarray:
    par, geom, mag = _f64(par), _f64(geom), _f64(magnitudes)
    out = np.empty(nstates)
    err = C.create_string_buffer(512)
    status = lib.phs_block_scales(cls, par.size, dptr(par), geom.size, dptr(geom), mag.size, dptr(mag), nstates,
                                  dptr(out), err, len(err))
    if status != L.OK:
        raise ParameterRefused(err.value.decode(errors="replace"))
    return out
