"""A sweep's rows as they finish, in a file: an interrupted study keeps them and resumes.

The journal is JSON lines: a header with the plan's fingerprint (the base scenario's hash, the
varied keys and every variant's values, the metrics, the mode, the seed), then one line per
finished variant ``{"i": index, "m": metrics, "e": error}``, flushed as it is written. JSON
writes a float as its shortest repr, so a resumed table holds the same numbers to the bit.
A line cut short by the interruption is ignored (that variant runs again).
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from ..core.errors import SweepError
from .metrics import Outcome

if TYPE_CHECKING:
    from .study import SweepPlan

FORMAT = "phs_blocks sweep journal 1"


def fingerprint(plan: SweepPlan) -> str:
    """SHA-256 of what decides a sweep's rows."""
    mode = {"static": plan.static, "hold": getattr(plan.runner, "hold", None)}
    text = json.dumps({"scenario": plan.scenario.digest(), "keys": list(plan.keys),
                       "values": [list(map(repr, v)) for v in plan.values], "metrics": list(plan.metrics),
                       "mode": mode, "seed": plan.seed}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def _read(path: Path) -> tuple[dict[str, Any] | None, dict[int, Outcome]]:
    lines = path.read_text(encoding="utf-8").split("\n")
    try:
        header = json.loads(lines[0])
    except (json.JSONDecodeError, IndexError):
        return None, {}
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        return None, {}
    done: dict[int, Outcome] = {}
    for line in lines[1:]:
        try:
            row = json.loads(line)
            done[int(row["i"])] = Outcome({k: float(v) for k, v in row["m"].items()}, str(row["e"]))
        except (json.JSONDecodeError, KeyError, TypeError, ValueError):
            continue  # an empty line, or one cut short when the sweep was interrupted
    return header, done


def journal_seed(path: str | Path) -> int | None:
    """The seed an earlier sweep recorded in its journal (None without a journal or a seed)."""
    path = Path(path)
    if not path.is_file():
        return None
    header, _ = _read(path)
    seed = header.get("seed") if header else None
    return int(seed) if isinstance(seed, int) else None


class Journal:
    """An open journal: :attr:`done` holds the rows of an earlier, interrupted run of the sweep."""

    def __init__(self, path: Path, done: dict[int, Outcome], handle) -> None:
        self.path = path
        self.done = done
        self._handle = handle

    @classmethod
    def open(cls, path: str | Path, plan: SweepPlan, resume: bool) -> Journal:
        """Start ``path`` afresh, or with ``resume`` read what it holds and append to it.

        Raises
        ------
        SweepError
            Resuming from the journal of another sweep.
        """
        path = Path(path)
        key = fingerprint(plan)
        done: dict[int, Outcome] = {}
        if resume and path.is_file():
            header, done = _read(path)
            if header is None or header.get("fingerprint") != key:
                raise SweepError("this journal is of another sweep (its scenario, values, seed or metrics "
                                 "differ): run without resuming to start again", str(path))
            done = {i: o for i, o in done.items() if 0 <= i < len(plan.values) and plan.variants[i] is not None}
            handle = path.open("a", encoding="utf-8")
            if path.read_bytes()[-1:] not in (b"\n", b""):
                handle.write("\n")  # end a line cut short
        else:
            path.parent.mkdir(parents=True, exist_ok=True)
            handle = path.open("w", encoding="utf-8")
            handle.write(json.dumps({"format": FORMAT, "fingerprint": key, "seed": plan.seed,
                                     "variants": len(plan.values)}) + "\n")
            handle.flush()
        return cls(path, done, handle)

    def write(self, index: int, outcome: Outcome) -> None:
        self._handle.write(json.dumps({"i": index, "m": outcome.metrics, "e": outcome.error}) + "\n")
        self._handle.flush()

    def close(self) -> None:
        self._handle.close()
