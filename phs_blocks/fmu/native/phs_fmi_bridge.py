"""The Python half of phs_blocks' FMI binaries (``fmi2_python.c``, ``fmi3_python.c``): one
:class:`Bridge` per FMU instance, driving a pythonfmu-style slave (a subclass of
``pythonfmu.Fmi2Slave`` or ``pythonfmu3.Fmi3Slave``).

The binary loads this file from the FMU's ``resources/`` with ``runpy.run_path`` and calls
:func:`create` from ``fmi2Instantiate``, then one method per FMI call, passing C arrays as
addresses. Only the standard library is used here. Every method returns an FMI status (plus
:data:`PENDING` when messages wait in :meth:`Bridge.drain`) and never raises:

* a call's status is the worst status the slave logged during it (a refused value, logged as
  an error, makes ``fmi2SetReal`` return ``fmi2Error``), ``Discard`` for a ``do_step`` that
  returned False (or an ``Fmi3StepResult`` whose status says so), ``Error`` for an exception
  (logged with its traceback);
* a slave may offer ``fmi_deserialize(data)``, which raises on bytes that are no state of it,
  so that ``fmi2DeSerializeFMUstate`` itself fails (pythonfmu's ``_fmu_state_from_bytes`` must
  not raise).
"""

from __future__ import annotations

import ctypes
import importlib
import re
import sys
import traceback
from pathlib import Path

OK, WARNING, DISCARD, ERROR = 0, 1, 2, 3
#: Added to a returned status when messages are queued.
PENDING = 16
_uint, _double = ctypes.c_uint, ctypes.c_double
_CATEGORY = {OK: "logAll", WARNING: "logStatusWarning", DISCARD: "logStatusDiscard", ERROR: "logStatusError"}


def create(resources: str, instance_name: str, guid: str, visible: int, logging_on: int):
    """``(bridge, messages)``, or ``(None, messages)`` saying why the instance cannot be made."""
    try:
        bridge = Bridge(resources, instance_name, guid, bool(visible))
    except BaseException as err:  # noqa: BLE001  (SystemExit in a slave's import included)
        return None, [(ERROR, "logStatusError", f"cannot instantiate {instance_name!r}: {_describe(err, resources)}")]
    return bridge, bridge.drain()


def _describe(err: BaseException, resources: str) -> str:
    if isinstance(err, ModuleNotFoundError) and err.name:
        wanted = ""
        requirements = Path(resources) / "requirements.txt"
        if requirements.is_file():
            lines = [ln.strip() for ln in requirements.read_text(encoding="utf-8").splitlines()]
            wanted = ", ".join(ln for ln in lines if ln and not ln.startswith("#"))
        return (f"the Python running this FMU ({sys.executable or 'embedded'}, Python "
                f"{sys.version.split()[0]}) has no package {err.name.split('.')[0]!r}; install "
                + (f"what resources/requirements.txt lists ({wanted})" if wanted else "it")
                + f" into it (its sys.path: {', '.join(sys.path[:6])})")
    return f"{type(err).__name__}: {err}\n{traceback.format_exc(limit=6)}"


def _slave_class(resources: str):
    """The class pythonfmu would take: the one deriving from Fmi2Slave most deeply."""
    name = (Path(resources) / "slavemodule.txt").read_text(encoding="utf-8").strip()
    if resources not in sys.path:
        sys.path.insert(0, resources)
    module = importlib.import_module(name)
    classes = [c for c in vars(module).values() if isinstance(c, type)
               and any(b.__name__ in ("Fmi2Slave", "Fmi3Slave") for b in c.__mro__[1:])]
    if not classes:
        raise TypeError(f"module {name} defines no subclass of Fmi2Slave or Fmi3Slave")
    return max(classes, key=lambda c: len(c.__mro__))


def _check_guid(resources: str, guid: str) -> None:
    description = Path(resources).parent / "modelDescription.xml"
    if not guid or not description.is_file():
        return
    found = re.search(rb'\s(?:guid|instantiationToken)="([^"]*)"', description.read_bytes())
    if found and found.group(1).decode() != guid:
        raise ValueError(f"the GUID {guid} given at instantiation is not this FMU's ({found.group(1).decode()})")


class Bridge:
    """One FMU instance: the slave, its FMU states (by handle) and queued messages."""

    def __init__(self, resources: str, instance_name: str, guid: str, visible: bool) -> None:
        self.resources, self.instance_name, self.visible = resources, instance_name, visible
        self.messages: list[tuple[int, str, str]] = []
        self.states: dict[int, object] = {}
        self.next_handle = 1
        self.strings: list = []
        _check_guid(resources, guid)
        self.cls = _slave_class(resources)
        self.slave = self._new_slave()

    def _new_slave(self):
        return self.cls(instance_name=self.instance_name, resources=self.resources, visible=self.visible,
                        logger=None)

    # -- plumbing --------------------------------------------------------------------------------
    def _log(self, status: int, message: str) -> None:
        self.messages.append((status, _CATEGORY.get(status, "logAll"), message))

    def _run(self, what: str, function, *args) -> int:
        """Call ``function(*args)``; the status is the worst the slave logged meanwhile."""
        try:
            result = function(*args)
            status = DISCARD if result is False else min(int(getattr(result, "status", OK)), ERROR)
        except Exception as err:  # noqa: BLE001
            self._log(ERROR, f"{what} failed: {type(err).__name__}: {err}\n{traceback.format_exc(limit=6)}")
            status = ERROR
        queue = getattr(self.slave, "log_queue", None) or []
        for item in queue:
            level = int(getattr(item.status, "value", item.status))
            self.messages.append((level, str(item.category or _CATEGORY.get(level, "logAll")), str(item.msg)))
            if status != DISCARD:
                status = max(status, min(level, ERROR))
        queue.clear()
        return status + (PENDING if self.messages else 0)

    def drain(self) -> list[tuple[int, str, str]]:
        out, self.messages = self.messages, []
        queue = getattr(getattr(self, "slave", None), "log_queue", None)
        if queue:
            for item in queue:
                level = int(getattr(item.status, "value", item.status))
                out.append((level, str(item.category or _CATEGORY.get(level, "logAll")), str(item.msg)))
            queue.clear()
        return out

    def _fail(self, message: str, status: int = ERROR) -> int:
        self._log(status, message)
        return status + PENDING

    # -- FMI calls -------------------------------------------------------------------------------
    def free(self) -> int:
        self.states.clear()
        self.slave = None
        return OK + (PENDING if self.messages else 0)

    def reset(self) -> int:
        try:
            self.slave = self._new_slave()
        except Exception as err:  # noqa: BLE001
            return self._fail(f"fmi2Reset failed: {type(err).__name__}: {err}")
        return OK

    def setup_experiment(self, tol_defined: int, tolerance: float, stop_defined: int, start: float,
                         stop: float) -> int:
        return self._run("fmi2SetupExperiment", self.slave.setup_experiment, start,
                         stop if stop_defined else None, tolerance if tol_defined else None)

    def enter_initialization_mode(self) -> int:
        return self._run("fmi2EnterInitializationMode", self.slave.enter_initialization_mode)

    def exit_initialization_mode(self) -> int:
        return self._run("fmi2ExitInitializationMode", self.slave.exit_initialization_mode)

    def terminate(self) -> int:
        return self._run("fmi2Terminate", self.slave.terminate)

    def do_step(self, t: float, h: float) -> int:
        slave = self.slave
        try:
            done = slave.do_step(t, h)
        except Exception:  # noqa: BLE001  (the slow path logs it)
            return self._run("fmi2DoStep", lambda: bool(slave.do_step(t, h)))
        if self.messages or getattr(slave, "log_queue", None):
            return self._run("fmi2DoStep", lambda: bool(done))
        return OK if done else DISCARD

    def _get(self, what: str, getter, ctype, vr: int, n: int, out: int, convert=None) -> int:
        def get():
            refs = (ctypes.c_uint * n).from_address(vr)[:]
            values = getter(refs)
            (ctype * n).from_address(out)[:] = [convert(v) for v in values] if convert else values

        return self._run(what, get) if n else OK

    def _set(self, what: str, setter, ctype, vr: int, n: int, values: int, convert=None) -> int:
        def set_():
            refs = (ctypes.c_uint * n).from_address(vr)[:]
            raw = (ctype * n).from_address(values)[:]
            setter(refs, [convert(v) for v in raw] if convert else raw)

        return self._run(what, set_) if n else OK

    def get_real(self, vr: int, n: int, out: int) -> int:
        if n == 1:  # the common case, every communication step: one output
            return self._get_one_real("fmi2GetReal", self.slave.get_real, vr, out)
        return self._get("fmi2GetReal", self.slave.get_real, ctypes.c_double, vr, n, out)

    def _get_one_real(self, what: str, getter, vr: int, out: int) -> int:
        try:
            _double.from_address(out).value = getter([_uint.from_address(vr).value])[0]
        except Exception:  # noqa: BLE001  (the slow path logs it)
            return self._get(what, getter, ctypes.c_double, vr, 1, out)
        if self.messages or getattr(self.slave, "log_queue", None):
            return self._run(what, lambda: None)
        return OK

    def set_real(self, vr: int, n: int, values: int) -> int:
        return self._set("fmi2SetReal", self.slave.set_real, ctypes.c_double, vr, n, values)

    def get_integer(self, vr: int, n: int, out: int) -> int:
        return self._get("fmi2GetInteger", self.slave.get_integer, ctypes.c_int, vr, n, out, int)

    def set_integer(self, vr: int, n: int, values: int) -> int:
        return self._set("fmi2SetInteger", self.slave.set_integer, ctypes.c_int, vr, n, values)

    def get_boolean(self, vr: int, n: int, out: int) -> int:
        return self._get("fmi2GetBoolean", self.slave.get_boolean, ctypes.c_int, vr, n, out, lambda v: int(bool(v)))

    def set_boolean(self, vr: int, n: int, values: int) -> int:
        return self._set("fmi2SetBoolean", self.slave.set_boolean, ctypes.c_int, vr, n, values, bool)

    def get_string(self, vr: int, n: int, out: int) -> int:
        def get():
            refs = (ctypes.c_uint * n).from_address(vr)[:]
            self.strings = [ctypes.create_string_buffer(str(s).encode()) for s in self.slave.get_string(refs)]
            (ctypes.c_void_p * n).from_address(out)[:] = [ctypes.addressof(b) for b in self.strings]

        return self._run("fmi2GetString", get) if n else OK

    def set_string(self, vr: int, n: int, values: int) -> int:
        def set_():
            refs = (ctypes.c_uint * n).from_address(vr)[:]
            raw = (ctypes.c_char_p * n).from_address(values)[:]
            self.slave.set_string(refs, [(b or b"").decode() for b in raw])

        return self._run("fmi2SetString", set_) if n else OK

    # -- FMU states ------------------------------------------------------------------------------
    def _handle(self, address: int) -> int | None:
        handle = ctypes.c_void_p.from_address(address).value if address else None
        return handle if handle in self.states else None

    def _store(self, address: int, state) -> None:
        pointer = ctypes.c_void_p.from_address(address)
        handle = pointer.value if pointer.value in self.states else self.next_handle
        if handle == self.next_handle:
            self.next_handle += 1
        self.states[handle] = state
        pointer.value = handle

    def get_state(self, address: int) -> int:
        return self._run("fmi2GetFMUstate", lambda: self._store(address, self.slave._get_fmu_state()))

    def set_state(self, handle: int) -> int:
        if handle not in self.states:
            return self._fail(f"fmi2SetFMUstate: {handle:#x} is not an FMU state of this instance")
        return self._run("fmi2SetFMUstate", self.slave._set_fmu_state, self.states[handle])

    def free_state(self, address: int) -> int:
        handle = self._handle(address)
        if handle is not None:
            del self.states[handle]
        if address:
            ctypes.c_void_p.from_address(address).value = None
        return OK

    def _bytes(self, handle: int) -> bytes:
        if handle not in self.states:
            raise ValueError(f"{handle:#x} is not an FMU state of this instance")
        cached = getattr(self, "_serialized", (None, None))
        if cached[0] is not self.states[handle]:
            self._serialized = (self.states[handle], self.slave._fmu_state_to_bytes(self.states[handle]))
        return self._serialized[1]

    def serialized_size(self, handle: int, address: int) -> int:
        def size():
            ctypes.c_size_t.from_address(address).value = len(self._bytes(handle))

        return self._run("fmi2SerializedFMUstateSize", size)

    def serialize(self, handle: int, address: int, size: int) -> int:
        def write():
            data = self._bytes(handle)
            if size < len(data):
                raise ValueError(f"the buffer has {size} bytes, the state needs {len(data)}")
            ctypes.memmove(address, data, len(data))

        return self._run("fmi2SerializeFMUstate", write)

    def deserialize(self, address: int, size: int, out: int) -> int:
        def read():
            data = ctypes.string_at(address, size)
            reader = getattr(self.slave, "fmi_deserialize", None) or self.slave._fmu_state_from_bytes
            self._store(out, reader(data))

        return self._run("fmi2DeSerializeFMUstate", read)

    # -- status queries and what is not supported --------------------------------------------------
    def real_status(self, kind: int, address: int) -> int:
        if kind != 2:  # fmi2LastSuccessfulTime
            return self._fail(f"fmi2GetRealStatus: status kind {kind} is not supported", DISCARD)
        time = getattr(self.slave, "last_successful_time", None)
        if time is None:
            return self._fail("fmi2GetRealStatus: this slave does not report its time", DISCARD)
        ctypes.c_double.from_address(address).value = float(time)
        return OK

    def boolean_status(self, kind: int, address: int) -> int:
        if kind != 3:  # fmi2Terminated
            return self._fail(f"fmi2GetBooleanStatus: status kind {kind} is not supported", DISCARD)
        ctypes.c_int.from_address(address).value = 0
        return OK

    def unsupported(self, name: str) -> int:
        return self._fail(f"{name} is not supported by this FMU")

    # -- FMI 3.0 (fmi3_python.c) -------------------------------------------------------------------
    def enter_initialization_mode3(self, tol_defined: int, tolerance: float, start: float, stop_defined: int,
                                   stop: float) -> int:
        """``fmi3EnterInitializationMode`` carries the experiment: the slave's ``setup_experiment``
        gets it (all of it when it takes stop time and tolerance, as phs_blocks' slaves do)."""
        import inspect

        setup = self.slave.setup_experiment
        takes = len(inspect.signature(setup).parameters)
        args = (start, stop if stop_defined else None, tolerance if tol_defined else None)[: max(1, takes)]
        status = self._run("fmi3EnterInitializationMode", setup, *args)
        if status % PENDING >= ERROR:
            return status
        return max(status % PENDING, self._run("fmi3EnterInitializationMode", self.slave.enter_initialization_mode)
                   % PENDING) + (PENDING if self.messages else 0)

    def do_step3(self, t: float, h: float, event: int, terminate: int, early: int, last: int) -> int:
        result: list = []

        def step():
            outcome = self.slave.do_step(t, h)
            result.append(outcome)
            return outcome

        status = self._run("fmi3DoStep", step)
        ok = status % PENDING <= WARNING
        ctypes.c_bool.from_address(event).value = False
        ctypes.c_bool.from_address(early).value = False
        ctypes.c_bool.from_address(terminate).value = bool(result and getattr(result[0], "terminateSimulation", False))
        ctypes.c_double.from_address(last).value = t + h if ok else t
        return status

    def _get3(self, what: str, getter, ctype, vr: int, n: int, out: int, n_values: int, convert=None) -> int:
        def get():
            refs = (ctypes.c_uint * n).from_address(vr)[:]
            values = [convert(v) for v in getter(refs)] if convert else list(getter(refs))
            if len(values) != n_values:
                raise ValueError(f"{n_values} values asked for, the slave has {len(values)}")
            (ctype * n_values).from_address(out)[:] = values

        return self._run(what, get) if n else OK

    def _set3(self, what: str, setter, ctype, vr: int, n: int, values: int, n_values: int, convert=None) -> int:
        def set_():
            if n_values != n:
                raise ValueError(f"{n_values} values for {n} variables: this FMU has no arrays")
            refs = (ctypes.c_uint * n).from_address(vr)[:]
            raw = (ctype * n_values).from_address(values)[:]
            setter(refs, [convert(v) for v in raw] if convert else raw)

        return self._run(what, set_) if n else OK

    def get_float64(self, vr: int, n: int, out: int, n_values: int) -> int:
        if n == 1 == n_values:
            return self._get_one_real("fmi3GetFloat64", self.slave.get_float64, vr, out)
        return self._get3("fmi3GetFloat64", self.slave.get_float64, ctypes.c_double, vr, n, out, n_values)

    def set_float64(self, vr: int, n: int, values: int, n_values: int) -> int:
        return self._set3("fmi3SetFloat64", self.slave.set_float64, ctypes.c_double, vr, n, values, n_values)

    def get_int32(self, vr: int, n: int, out: int, n_values: int) -> int:
        return self._get3("fmi3GetInt32", self.slave.get_int32, ctypes.c_int32, vr, n, out, n_values, int)

    def set_int32(self, vr: int, n: int, values: int, n_values: int) -> int:
        return self._set3("fmi3SetInt32", self.slave.set_int32, ctypes.c_int32, vr, n, values, n_values)

    def get_int64(self, vr: int, n: int, out: int, n_values: int) -> int:
        return self._get3("fmi3GetInt64", self.slave.get_int64, ctypes.c_int64, vr, n, out, n_values, int)

    def set_int64(self, vr: int, n: int, values: int, n_values: int) -> int:
        return self._set3("fmi3SetInt64", self.slave.set_int64, ctypes.c_int64, vr, n, values, n_values)

    def get_boolean3(self, vr: int, n: int, out: int, n_values: int) -> int:
        return self._get3("fmi3GetBoolean", self.slave.get_boolean, ctypes.c_bool, vr, n, out, n_values, bool)

    def set_boolean3(self, vr: int, n: int, values: int, n_values: int) -> int:
        return self._set3("fmi3SetBoolean", self.slave.set_boolean, ctypes.c_bool, vr, n, values, n_values, bool)

    def get_string3(self, vr: int, n: int, out: int, n_values: int) -> int:
        return self.get_string(vr, n, out) if n == n_values else self._fail("fmi3GetString: this FMU has no arrays")

    def set_string3(self, vr: int, n: int, values: int, n_values: int) -> int:
        return self.set_string(vr, n, values) if n == n_values else self._fail("fmi3SetString: this FMU has no arrays")
