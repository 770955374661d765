"""Test harness: run an FMU of a scenario in a co-simulation host: fmpy, OSP libcosim through libcosimpy, or
a small C host (:func:`compile_c_host`, :func:`run_c_host`).

Both drive the FMU's inputs with the scenario's own input signals, so that a run can be
compared with the scenario's in-process simulation (:meth:`Scenario.simulate`). Piecewise-
constant signals (constant, step, pulse, square) reach the FMU exactly: fmpy and libcosim cut the
communication steps at their jumps; other signals are held over each communication step.
:func:`write_osp_system_structure` writes the system-structure file libcosim builds a system of
several FMUs from.

Load an FMU in a fresh process when it was built in this one (pythonfmu runs the module code
the build imported); the scripts next to this module do. The tests and the FMU scripts of
``tools/`` import it from here.
"""

from __future__ import annotations

import os
import subprocess
import sys
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path

import numpy as np

from phs_blocks.fmu.interface import PIECEWISE_CONSTANT, input_table
from phs_blocks.scenario import Scenario
from phs_blocks.simulate.signals import Constant, Signal

OSP_NAMESPACE = "http://opensimulationplatform.com/MSMI/OSPSystemStructure"


def build_in_subprocess(scenario: str | Path | None, output: str | Path, kind: str = "auto") -> Path:
    """Build an FMU with ``phs-blocks fmu build`` in a fresh interpreter: the kind a build makes
    (``auto``: standalone when the model qualifies), or ``standalone`` / ``python``.

    Use it when this process will load the FMU (building imports the FMU's modules).

    Raises
    ------
    RuntimeError
        With the command's message if the build fails.
    """
    root = str(Path(__file__).resolve().parents[2])
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [root, os.environ.get("PYTHONPATH")])))
    flag = [] if kind == "auto" else [f"--{kind}"]
    command = [sys.executable, "-m", "phs_blocks.cli", "fmu", "build", *flag, *([str(scenario)] if scenario else []),
               "-o", str(output)]
    done = subprocess.run(command, capture_output=True, text=True, env=env, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(command)} failed: {done.stderr.strip() or done.stdout.strip()}")
    return Path(output)


def compare(time: np.ndarray, columns: Mapping[str, np.ndarray], reference) -> dict[str, dict[str, float]]:
    """Largest difference of each column to ``reference`` (a :class:`~phs_blocks.Result`) at the
    reference's times from ``time[0]`` on (a co-simulation may have extra rows at input events:
    the last row at a time is taken).

    Returns
    -------
    dict
        ``{column: {"max_abs": ..., "peak": ..., "relative": max_abs / peak, "samples": n}}``.

    Raises
    ------
    ValueError
        If the co-simulation has no sample at one of the reference's times.
    """
    time = np.asarray(time, float)
    tol = 1e-9 * max(1.0, float(np.max(np.abs(reference.time))))
    times = reference.time[reference.time >= time[0] - tol]
    index = np.searchsorted(time, times + tol, side="right") - 1
    found = np.abs(time[index] - times) <= tol
    if not found.all():
        missing = times[~found]
        raise ValueError(f"no co-simulation sample at t = {missing[0]:g} s ({missing.size} times)")
    rows = reference.time.size - times.size
    out = {}
    for name, values in columns.items():
        if name == "time" or name not in reference:
            continue
        ref = np.asarray(reference[name])[rows:]
        diff = float(np.max(np.abs(np.asarray(values)[index] - ref)))
        peak = float(np.max(np.abs(ref)))
        out[name] = {"max_abs": diff, "peak": peak, "relative": diff / peak if peak > 0 else diff,
                     "samples": int(times.size)}
    return out


def fmu_inputs(fmu: str | Path) -> list[str]:
    """Names of the FMU's inputs, from its model description."""
    from fmpy import read_model_description

    return [v.name for v in read_model_description(str(fmu)).modelVariables if v.causality == "input"]


def input_events(scenario: Scenario, names: Sequence[str], t_end: float) -> list[tuple[float, list[float]]]:
    """``[(t, values)]``: the inputs ``names`` from ``t`` on, at 0 and at every jump before
    ``t_end`` (inputs the scenario does not define are zero).

    Raises
    ------
    ValueError
        If a signal is not piecewise constant.
    """
    signals = _signals(scenario, names)
    for name, s in zip(names, signals):
        if not isinstance(s, PIECEWISE_CONSTANT):
            raise ValueError(f"input {name} ({type(s).__name__}) is not piecewise constant")
    times = sorted({0.0, *(t for s in signals for t in s.breakpoints(t_end))})
    return [(t, [s.at(t) for s in signals]) for t in times]


def _signals(scenario: Scenario, names: Sequence[str]) -> list[Signal]:
    return [scenario.signals.get(name, Constant(0.0)) for name in names]


def fmpy_input(scenario: Scenario, names: Sequence[str], t_end: float, step: float) -> np.ndarray:
    """fmpy's structured input array for the FMU inputs ``names``
    (:func:`~phs_blocks.fmu.interface.input_table`)."""
    return input_table(scenario, names, t_end, step)


def fmpy_instance(unzipdir: str | Path, model_description, name: str,
                  logger: Callable[[str, int, str], None] | None = None):
    """An instantiated fmpy ``FMU2Slave`` called ``name``, with logging on.

    pythonfmu passes the FMU's log messages on only when the host turns logging on;
    ``logger(instance, status, message)`` receives them (default: fmpy prints them).
    """
    from ctypes import byref

    from fmpy import calloc, free
    from fmpy.fmi2 import (
        FMU2Slave,
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
    )
    from fmpy.logging import addLoggerProxy

    fmu = FMU2Slave(guid=model_description.guid, unzipDirectory=str(unzipdir),
                    modelIdentifier=model_description.coSimulation.modelIdentifier, instanceName=name)
    callbacks = None
    if logger is not None:
        def log(env, instance, status, category, message):
            text = message.decode(errors="replace") if isinstance(message, bytes) else str(message)
            who = instance.decode(errors="replace") if isinstance(instance, bytes) else str(instance)
            logger(who, int(status), text)

        callbacks = fmi2CallbackFunctions()
        callbacks.logger = fmi2CallbackLoggerTYPE(log)
        callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
        callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
        addLoggerProxy(byref(callbacks))
    fmu.instantiate(callbacks=callbacks, loggingOn=True)
    return fmu


def run_fmpy(
    fmu: str | Path,
    scenario: Scenario,
    *,
    t_end: float | None = None,
    step: float | None = None,
    outputs: Sequence[str] | None = None,
    start_values: Mapping[str, float] | None = None,
    logger: Callable[[str], None] | None = None,
) -> dict[str, np.ndarray]:
    """Simulate ``fmu`` with fmpy's ``simulate_fmu``, inputs from ``scenario``'s signals.

    Parameters
    ----------
    fmu : path
    scenario : Scenario
        Its inputs drive the FMU; ``t_end`` and ``step`` default to its ``t_end`` and output
        interval.
    step : float, optional
        Communication step in s.
    outputs : sequence of str, optional
        Variables to record (default: all outputs).
    start_values : mapping, optional
        Parameter values (name -> value).
    logger : callable, optional
        Called with each message the FMU logs.

    Returns
    -------
    dict
        ``time`` and one array per recorded variable.
    """
    from fmpy import simulate_fmu

    t_end = scenario.simulation.t_end if t_end is None else t_end
    step = scenario.simulation.output_interval if step is None else step
    names = fmu_inputs(fmu)
    kwargs = {}
    if logger is not None:  # pythonfmu passes messages on only with debug logging on
        kwargs["logger"] = lambda env, instance, status, category, message: logger(
            message.decode() if isinstance(message, bytes) else str(message))
        kwargs["debug_logging"] = True
    result = simulate_fmu(str(fmu), start_time=0.0, stop_time=t_end, output_interval=step,
                          input=fmpy_input(scenario, names, t_end, step), output=outputs,
                          start_values=dict(start_values or {}), **kwargs)
    return {name: np.asarray(result[name]) for name in result.dtype.names}


def run_libcosim(
    fmu: str | Path,
    scenario: Scenario,
    *,
    t_end: float | None = None,
    step: float | None = None,
    outputs: Sequence[str] = ("tip_deflection",),
    start_values: Mapping[str, float] | None = None,
) -> dict[str, np.ndarray]:
    """Simulate ``fmu`` alone in OSP libcosim (fixed-step master), inputs from ``scenario``.

    The inputs are set with libcosim's override manipulator at each jump of the (piecewise-
    constant) signals; the outputs are recorded by a time-series observer at every step.

    Returns
    -------
    dict
        ``time`` (s, from the first step on) and one array per output.
    """
    from libcosimpy.CosimEnums import CosimVariableType
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimManipulator import CosimManipulator
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    t_end = scenario.simulation.t_end if t_end is None else t_end
    step = scenario.simulation.output_interval if step is None else step
    step_ns, end_ns = nanoseconds(step), nanoseconds(t_end)
    n_steps = end_ns // step_ns
    execution = CosimExecution.from_step_size(step_ns)
    slave = CosimLocalSlave(fmu_path=str(Path(fmu).resolve()), instance_name="actuator")
    index = execution.add_local_slave(slave)
    references = slave_references(execution, index)
    for name, value in (start_values or {}).items():
        execution.real_initial_value(index, references[name], float(value))
    observer = CosimObserver.create_time_series(buffer_size=n_steps + 10)
    execution.add_observer(observer)
    for name in outputs:
        observer.start_time_series(index, references[name], CosimVariableType.REAL)
    manipulator = CosimManipulator.create_override()
    execution.add_manipulator(manipulator)
    names = [v for v in fmu_inputs(fmu)]
    events = input_events(scenario, names, t_end)
    for k, (t, values) in enumerate(events):
        manipulator.slave_real_values(index, [references[n] for n in names], values)
        until = end_ns if k + 1 == len(events) else nanoseconds(events[k + 1][0])
        if not execution.simulate_until(until):
            raise RuntimeError(f"libcosim stopped before t = {until * 1e-9:g} s: {execution.status()}")
    out: dict[str, np.ndarray] = {}
    for name in outputs:
        times, _, values = observer.time_series_real_samples(index, references[name], 1, n_steps)
        out.setdefault("time", np.asarray(times, float) * 1e-9)
        out[name] = np.asarray(values, float)
    return out


def nanoseconds(t: float) -> int:
    """``t`` (s) in integer nanoseconds, libcosim's time unit."""
    return round(t * 1e9)


def slave_references(execution, index: int) -> dict[str, int]:
    """Variable name -> value reference of libcosim slave ``index``."""
    return {v.name.decode(): v.reference for v in execution.slave_variables(index)}


def write_osp_system_structure(
    path: str | Path,
    simulators: Mapping[str, str | Path],
    connections: Sequence[tuple[str, str, str, str]],
    base_step: float,
    initial_values: Mapping[str, Mapping[str, float]] | None = None,
    step_sizes: Mapping[str, float] | None = None,
) -> Path:
    """Write an ``OspSystemStructure.xml`` (libcosim's system-structure format).

    Parameters
    ----------
    path : path
        The file to write (libcosim wants the name ``OspSystemStructure.xml``).
    simulators : mapping
        Simulator name -> FMU path (written relative to the file's folder when possible).
    connections : sequence of (simulator, output, simulator, input)
    base_step : float
        Communication step of the fixed-step master, s.
    initial_values : mapping, optional
        Simulator name -> {variable: value} (parameters and inputs, set before initialisation).
    step_sizes : mapping, optional
        Simulator name -> its own step (a multiple of ``base_step``; default ``base_step``).

    Returns
    -------
    Path
    """
    path = Path(path)
    ET.register_namespace("", OSP_NAMESPACE)

    def q(tag: str) -> str:
        return f"{{{OSP_NAMESPACE}}}{tag}"

    root = ET.Element(q("OspSystemStructure"), version="0.1")
    ET.SubElement(root, q("StartTime")).text = "0.0"
    ET.SubElement(root, q("BaseStepSize")).text = repr(float(base_step))
    ET.SubElement(root, q("Algorithm")).text = "fixedStep"
    sims = ET.SubElement(root, q("Simulators"))
    for name, fmu in simulators.items():
        fmu = Path(fmu).resolve()
        try:
            source = fmu.relative_to(path.parent.resolve()).as_posix()
        except ValueError:
            source = fmu.as_posix()
        step = float((step_sizes or {}).get(name, base_step))
        sim = ET.SubElement(sims, q("Simulator"), name=name, source=source, stepSize=repr(step))
        values = (initial_values or {}).get(name, {})
        if values:
            block = ET.SubElement(sim, q("InitialValues"))
            for variable, value in values.items():
                item = ET.SubElement(block, q("InitialValue"), variable=variable)
                ET.SubElement(item, q("Real"), value=repr(float(value)))
    block = ET.SubElement(root, q("Connections"))
    for source_sim, output, target_sim, input_ in connections:
        connection = ET.SubElement(block, q("VariableConnection"))
        ET.SubElement(connection, q("Variable"), simulator=source_sim, name=output)
        ET.SubElement(connection, q("Variable"), simulator=target_sim, name=input_)
    ET.indent(root)
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)
    return path


def compile_c_host(source: str | Path, target: str | Path) -> Path:
    """Compile a C FMI host (``c_host/fmu_host.c`` next to this module) with ``cc``.

    Raises
    ------
    RuntimeError
        With the compiler's message.
    """
    done = subprocess.run(["cc", "-O2", "-o", str(target), str(source), "-ldl"], capture_output=True, text=True,
                          check=False)
    if done.returncode != 0:
        raise RuntimeError(f"compiling {source} failed: {done.stderr.strip()}")
    return Path(target)


def libpython() -> str:
    """The shared libpython of this interpreter (what pythonfmu's binary needs preloaded)."""
    import sysconfig

    return os.path.join(sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LDLIBRARY"))


def run_c_host(host: str | Path, unzipdir: str | Path, *, value: float = 1000.0, t_on: float = 0.5,
               t_end: float = 1.5, step: float = 0.01, runs: int = 1, input_name: str = "u_H",
               output_name: str = "tip_deflection", preload: bool = False,
               timeout: float = 600) -> subprocess.CompletedProcess:
    """Run the C host ``host`` (``fmu_host.c`` for FMI 2.0, ``fmu_host3.c`` for FMI 3.0) on the
    extracted FMU ``unzipdir``: ``runs`` instantiations one after the other in one process,
    ``input_name`` = ``value`` from ``t_on`` on.

    The host's stdout has ``run time output`` per step; its return code is the process's
    (negative: killed by that signal, a crash). ``PYTHONPATH`` names this interpreter's
    site-packages; ``preload`` also preloads libpython (pythonfmu's binary needs it).
    """
    import sysconfig

    from fmpy import read_model_description

    unzipdir = Path(unzipdir)
    md = read_model_description(str(unzipdir / "modelDescription.xml"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmi3 = md.fmiVersion.startswith("3")
    folder = "x86_64-linux" if fmi3 else "linux64"
    binary = unzipdir / "binaries" / folder / f"{md.coSimulation.modelIdentifier}.so"
    resources = str((unzipdir / "resources").resolve()) + "/" if fmi3 else (unzipdir / "resources").resolve().as_uri()
    paths = sysconfig.get_paths()
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(dict.fromkeys([paths["purelib"], paths["platlib"]])))
    env.pop("LD_PRELOAD", None)
    if preload:
        env["LD_PRELOAD"] = libpython()
    command = [str(host), str(binary), resources, md.guid, str(vr[input_name]),
               str(vr[output_name]), repr(value), repr(t_on), repr(t_end), repr(step), str(runs)]
    return subprocess.run(command, capture_output=True, text=True, env=env, timeout=timeout, check=False)
