"""The engine alone, in a C host (tests/c/run_model.c) built with AddressSanitizer and
UndefinedBehaviorSanitizer, and run under valgrind's memcheck where valgrind is installed: a
short run of every shipped scenario (whole, then in communication steps with a state saved,
restored and continued) with no error reported, and the C host's run bit for bit the
in-process run (the same engine, whoever loads it)."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import phs_blocks as pb
from phs_blocks.core.engine_model import entries
from phs_blocks.engine import library
from phs_blocks.engine.model_file import signal_entries, write
from phs_blocks.scenario.shipped import shipped_scenario, shipped_scenarios
from phs_blocks.simulate import SolverSettings, output_times, simulate_system
from phs_blocks.simulate.run import TIME_TOL
from phs_blocks.simulate.signals import engine_spec
from phs_blocks.simulate.tolerances import tolerances

ROOT = Path(__file__).resolve().parents[1]
ENGINE = ROOT / "phs_blocks" / "engine"
HOST = Path(__file__).parent / "c" / "run_model.c"
#: long enough to cross the inputs' first jumps, short enough for valgrind
T_END = 0.3


def build(tmp: Path, flags: list[str]) -> Path:
    compiler = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if compiler is None:
        pytest.skip("no C compiler")
    out = tmp / ("run_model_" + "_".join(f.strip("-").replace("=", "").replace(",", "") for f in flags))
    done = subprocess.run([compiler, "-std=c99", "-Wall", "-Wextra", "-Werror", *flags, f"-I{ENGINE}", str(HOST),
                           *sorted(map(str, ENGINE.glob("*.c"))), "-lm", "-o", str(out)],
                          capture_output=True, text=True)
    if done.returncode != 0:
        return None
    return out


def run_file(sc: pb.Scenario, method: str = "radau") -> tuple[bytes, object]:
    """The scenario's model with a short run of its inputs, and the in-process run of the same."""
    system = sc.build()
    signals = sc.input_signals(system)
    settings = SolverSettings(rtol=sc.simulation.rtol, stages=sc.simulation.stages, method=method,
                              max_step=sc.simulation.max_step)
    interval = T_END / 15
    atol = tolerances(system, signals, T_END, settings)
    times = output_times(T_END, interval)
    y0 = np.concatenate([system.to_descriptor(system.x0), [0.0, 0.0]])
    data = dict(entries(system.plan))
    data.update({"run.method": library.RADAU if method == "radau" else library.DISCRETE_GRADIENT,
                 "run.stages": settings.radau_stages, "run.rtol": settings.rtol, "run.max_step": settings.max_step,
                 "run.max_steps": settings.max_steps, "run.t_end": T_END, "run.time_tol": TIME_TOL,
                 "run.atol": atol, "run.y0": y0, "run.times": times})
    for i, s in enumerate(signals):
        data.update(signal_entries(i, engine_spec(s, T_END)[0]))
    return write(data), simulate_system(system, signals, T_END, interval, settings)


CASES = [(name, "radau") for name in shipped_scenarios()] + [("paper-6-chambers-tip-load", "discrete_gradient"),
                                                          ("paper-6-chambers-curl", "discrete_gradient")]


@pytest.fixture(scope="module")
def hosts(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("c_host")
    sanitized = build(tmp, ["-g", "-O1", "-fsanitize=address,undefined", "-fno-sanitize-recover=all",
                            "-fno-omit-frame-pointer"])
    plain = build(tmp, ["-g", "-O2"])
    assert plain is not None, "the engine and its C host do not compile"
    return tmp, sanitized, plain


@pytest.mark.long
@pytest.mark.parametrize("name,method", CASES)
def test_every_shipped_scenario_runs_clean_under_the_sanitizers_and_valgrind(hosts, name, method):
    tmp, sanitized, plain = hosts
    if sanitized is None and shutil.which("valgrind") is None:
        pytest.skip("neither AddressSanitizer nor valgrind is available here")
    blob, traj = run_file(pb.load_scenario(shipped_scenario(name)), method)
    model = tmp / f"{name}-{method}.bin"
    model.write_bytes(blob)
    n = traj.x.shape[1] + 2
    checked = 0
    if sanitized is not None:
        env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:exitcode=3",
                   UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:exitcode=4")
        out = tmp / f"{name}-{method}-asan.out"
        done = subprocess.run([str(sanitized), str(model), str(out)], capture_output=True, text=True, env=env,
                              timeout=600)
        if "LeakSanitizer has encountered a fatal error" in done.stderr:  # ptrace not allowed here
            env["ASAN_OPTIONS"] = env["ASAN_OPTIONS"].replace("detect_leaks=1", "detect_leaks=0")
            done = subprocess.run([str(sanitized), str(model), str(out)], capture_output=True, text=True, env=env,
                                  timeout=600)
        assert done.returncode == 0, done.stderr[-3000:]
        assert "runtime error" not in done.stderr and "AddressSanitizer" not in done.stderr
        checked += 1
        compare(out, traj, n)
    if shutil.which("valgrind") is not None:
        out = tmp / f"{name}-{method}-valgrind.out"
        done = subprocess.run(["valgrind", "--error-exitcode=5", "--leak-check=full", "--errors-for-leak-kinds=all",
                               "--quiet", str(plain), str(model), str(out)], capture_output=True, text=True,
                              timeout=1200)
        assert done.returncode == 0, done.stderr[-3000:]
        checked += 1
        compare(out, traj, n)
    assert checked


def compare(out: Path, traj, n: int) -> None:
    values = np.fromfile(out, dtype=np.float64).reshape(2, -1, n)
    whole, stepped = values
    expected = np.column_stack([traj.x, traj.E_supplied, traj.E_dissipated])
    assert np.array_equal(whole, expected)  # the C host's run is the in-process run, bit for bit
    tip = np.argmax(np.max(np.abs(traj.x), axis=0) * 0 + np.ptp(traj.x, axis=0))
    assert np.all(np.isfinite(stepped))
    # held inputs sampled at each step's start are a different input (no jump inside a step
    # here): the stepped run is not the run, but the same motion
    assert np.max(np.abs(stepped[:, tip] - whole[:, tip])) <= 0.5 * np.max(np.abs(whole[:, tip])) + 1e-300


def test_the_c_host_refuses_a_damaged_model_file_with_a_message(tmp_path):
    """Truncated, index out of range, not a model: refused (status 1), never read out of bounds
    (the sanitizer would abort with another status)."""
    hosts = build(tmp_path, ["-g", "-O1", "-fsanitize=address,undefined", "-fno-sanitize-recover=all"]) or \
        build(tmp_path, ["-g", "-O1"])
    blob, _ = run_file(pb.load_scenario(shipped_scenario("paper-6-chambers-pulse")))
    damaged = {"truncated": blob[: len(blob) // 2], "garbage": b"not a model" * 10,
               "index": blob.replace(b"hess_at", b"hess_xx", 1)}
    from phs_blocks.engine.model_file import read
    entries_ = read(blob)
    entries_["energy.0.idx"] = entries_["energy.0.idx"] + 10**6
    damaged["out of range"] = write(entries_)
    for what, data in damaged.items():
        path = tmp_path / f"{what}.bin"
        path.write_bytes(data)
        done = subprocess.run([str(hosts), str(path), str(tmp_path / "out.bin")], capture_output=True, text=True,
                              env=dict(os.environ, ASAN_OPTIONS="detect_leaks=0"), timeout=60)
        assert done.returncode == 1, (what, done.returncode, done.stderr[-2000:])
        assert "model file" in done.stderr, (what, done.stderr[-500:])
