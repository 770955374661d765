"""The engine's model file: named arrays of numbers, the format ``phs_model_load`` reads.

Layout (little-endian): ``PHSMODEL``, uint32 format version (1), uint32 number of entries, then
per entry uint32 name length, the name (ASCII), uint8 type (1 float64, 2 int64), three padding
bytes, uint64 element count and the elements. Integers and booleans are stored as int64,
everything else as float64. The same bytes load in-process and inside a standalone FMU.
"""

from __future__ import annotations

import struct
from typing import Mapping

import numpy as np

MAGIC = b"PHSMODEL"
VERSION = 1
FLOAT64, INT64 = 1, 2


def write(entries: Mapping[str, object]) -> bytes:
    """The model file of ``entries`` (name -> number or array)."""
    parts = [MAGIC, struct.pack("<II", VERSION, len(entries))]
    for name, value in entries.items():
        array = np.asarray(value)
        if array.dtype.kind in "iub":
            data, kind = np.ascontiguousarray(array, dtype="<i8").ravel(), INT64
        else:
            data, kind = np.ascontiguousarray(array, dtype="<f8").ravel(), FLOAT64
        key = name.encode("ascii")
        parts += [struct.pack("<I", len(key)), key, struct.pack("<B3xQ", kind, data.size), data.tobytes()]
    return b"".join(parts)


def read(blob: bytes) -> dict[str, np.ndarray]:
    """The entries of a model file (for tests and tools; the engine reads it in C)."""
    if blob[:8] != MAGIC:
        raise ValueError("not a phs_blocks model file")
    version, count = struct.unpack_from("<II", blob, 8)
    if version != VERSION:
        raise ValueError(f"model file format {version}, expected {VERSION}")
    at, out = 16, {}
    for _ in range(count):
        (length,) = struct.unpack_from("<I", blob, at)
        name = blob[at + 4:at + 4 + length].decode("ascii")
        at += 4 + length
        kind, size = struct.unpack_from("<B3xQ", blob, at)
        at += 12
        out[name] = np.frombuffer(blob, dtype="<f8" if kind == FLOAT64 else "<i8", count=size, offset=at).copy()
        at += 8 * size
    return out


def signal_entries(index: int, spec) -> dict[str, object]:
    """The entries ``signal.<index>.*`` of an input signal (an engine ``SignalSpec`` of a
    closed-form kind): ``kind``, ``p`` (6 numbers) and, for a table, ``times`` and ``values``."""
    out: dict[str, object] = {f"signal.{index}.kind": int(spec.kind), f"signal.{index}.p": list(spec.p)}
    if spec.n_points:
        out[f"signal.{index}.times"] = np.ctypeslib.as_array(spec.times, (spec.n_points,)).copy()
        out[f"signal.{index}.values"] = np.ctypeslib.as_array(spec.values, (spec.n_points,)).copy()
    return out
