"""The standalone FMU (issue 21): the C engine inside, no Python on the host.

Checked against the in-process run (``Scenario.simulate``) in every importer that runs it: fmpy
(simulate_fmu and FMU2Slave / FMU3Slave loops of 1 ms and 10 ms added up as a master does),
the Reference-FMUs' fmusim 0.0.39 under ``env -i`` (no libpython mapped), libcosim, a C host,
and the win64 binary in the same C host under wine; its model description against the
Python-hosted FMU's; misuse that must be refused, not crash the host (in a process of its own).
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

import numpy as np
import pytest

import phs_blocks as pb
from phs_blocks.scenario import shipped_scenario
from phs_blocks.fmu.standalone import MODEL_FILE, text_entry
from phs_blocks.engine.model_file import read

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "fmu_harness"))
from fmusim import find_fmusim  # noqa: E402  (the harness that tools/build_fmusim.py runs)

sys.path.pop(0)

TOL = 1e-9  # of the peak tip deflection: the bound
PAPER = shipped_scenario()

pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def reference():
    scenario = pb.load_scenario(PAPER)
    result = scenario.simulate()
    return scenario, result


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    folder = tmp_path_factory.mktemp("standalone")
    out = {}
    for version in (2, 3):
        path = folder / f"paper{version}.fmu"
        done = subprocess.run([sys.executable, "-m", "phs_blocks.cli", "fmu", "build", "--standalone",
                               "--fmi-version", str(version), "-o", str(path)], capture_output=True, text=True,
                              check=False)
        assert done.returncode == 0, done.stderr
        assert "standalone (no Python on the host)" in done.stdout
        out[version] = path
    return out


def unpack(fmu: Path, where: Path) -> Path:
    with zipfile.ZipFile(fmu) as z:
        z.extractall(where)
    return where


def description(folder: Path) -> ET.Element:
    return ET.parse(folder / "modelDescription.xml").getroot()


def token(root: ET.Element) -> str:
    return root.get("guid") or root.get("instantiationToken")


def binary(folder: Path, version: int, windows: bool = False) -> Path:
    sub = {(2, False): "linux64", (3, False): "x86_64-linux", (2, True): "win64", (3, True): "x86_64-windows"}
    found = list((folder / "binaries" / sub[version, windows]).glob("*.dll" if windows else "*.so"))
    assert len(found) == 1
    return found[0]


def deviation(time, tip, result) -> float:
    """Largest |tip - in-process| over the in-process output instants the FMU passed, relative to
    the peak (times matched to within 1e-9 s: a master adds its steps up)."""
    ref_t, ref = result.time, result["tip_deflection"]
    index = np.searchsorted(ref_t, np.asarray(time) - 1e-9)
    keep = (index < ref_t.size) & (np.abs(ref_t[np.minimum(index, ref_t.size - 1)] - time) < 1e-9)
    assert keep.sum() >= min(len(time), ref_t.size) * 0.9
    return float(np.max(np.abs(np.asarray(tip)[keep] - ref[index[keep]])) / np.max(np.abs(ref)))


# -- what the FMU holds ------------------------------------------------------------------------
@pytest.mark.parametrize("version", [2, 3])
def test_the_fmu_holds_the_engine_the_model_file_and_sources_and_no_python(fmus, version, tmp_path):
    folder = unpack(fmus[version], tmp_path)
    names = {p.relative_to(folder).as_posix() for p in folder.rglob("*") if p.is_file()}
    assert f"resources/{MODEL_FILE}" in names and "sources/fmi/fmu_model.c" in names
    assert not any(n.endswith(".py") for n in names)
    root = description(folder)
    if version == 2:
        listed = [f.get("name") for f in root.iter("File")]
    else:
        build = ET.parse(folder / "sources" / "buildDescription.xml").getroot()
        listed = [f.get("name") for f in build.iter("SourceFile")]
    assert listed and all(f"sources/{name}" in names for name in listed)
    assert f"fmi{version}.c" in " ".join(listed)
    data = read((folder / "resources" / MODEL_FILE).read_bytes())
    assert text_entry(data["fmu.token"]) == [token(root)]  # the binary checks it at instantiation
    lib = binary(folder, version)
    ldd = subprocess.run(["ldd", str(lib)], capture_output=True, text=True, check=True).stdout
    symbols = subprocess.run(["nm", "-D", str(lib)], capture_output=True, text=True, check=True).stdout
    assert "python" not in ldd.lower()
    assert not [line for line in symbols.splitlines() if line.split()[-1].startswith("Py")]
    exported = {line.split()[-1] for line in symbols.splitlines() if " T " in line}
    assert exported and all(name.startswith(f"fmi{version}") for name in exported)  # the engine stays inside


@pytest.mark.parametrize("version", [2, 3])
def test_the_variables_are_the_python_hosted_fmus(fmus, version, tmp_path):
    python = tmp_path / "python.fmu"
    done = subprocess.run([sys.executable, "-m", "phs_blocks.cli", "fmu", "build", "--python", "--fmi-version",
                           str(version), "-o", str(python)], capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr
    ours = description(unpack(fmus[version], tmp_path / "c"))
    theirs = description(unpack(python, tmp_path / "py"))

    def variables(root):
        out = []
        for v in root.find("ModelVariables"):
            attrs = dict(v.attrib)
            for child in v:  # FMI 2.0: <Real start unit min nominal/>
                attrs.update({f"{child.tag}.{k}": x for k, x in child.attrib.items()})
            out.append(attrs)
        return out

    assert variables(ours) == variables(theirs)
    assert ours.find("DefaultExperiment").attrib == theirs.find("DefaultExperiment").attrib
    assert ours.get("modelName") == theirs.get("modelName")
    tag = "VendorAnnotations/Tool/Provenance" if version == 2 else "Annotations/Annotation/Provenance"
    provenance = ours.find(tag).attrib
    assert provenance["scenario_sha256"] == theirs.find(tag).get("scenario_sha256")
    assert "standalone" in provenance["binary"]
    units = {u.get("name") for u in ours.find("UnitDefinitions")}
    assert units == {u.get("name") for u in theirs.find("UnitDefinitions")}


# -- it runs as the in-process run ------------------------------------------------------------
@pytest.mark.parametrize("version", [2, 3])
def test_fmpy_simulates_it_as_the_in_process_run(fmus, reference, version):
    fmpy = pytest.importorskip("fmpy")
    scenario, result = reference
    out = fmpy.simulate_fmu(str(fmus[version]), output=["tip_deflection", "E_supplied", "u_H"])
    assert deviation(out["time"], out["tip_deflection"], result) < TOL
    n = min(len(out), result.time.size)
    assert np.max(np.abs(out["E_supplied"][:n] - result["E_supplied"][:n])) < TOL * np.max(result["E_supplied"])


@pytest.mark.parametrize("version", [2, 3])
@pytest.mark.parametrize("step", [0.001, 0.01])
def test_a_constant_step_master_loop_applies_the_jump_at_its_time(fmus, reference, version, step, tmp_path):
    """The pulse ends at 6 s; 600 steps of 0.01 s add up to 5.9999999999999165: the jump belongs
    to the step that starts there (issue 24), and every instant matches the in-process run."""
    pytest.importorskip("fmpy")
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    scenario, result = reference
    where = extract(str(fmus[version]), unzipdir=str(tmp_path / "x"))
    md = read_model_description(where)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    cls = FMU2Slave if version == 2 else FMU3Slave
    fmu = cls(guid=md.guid if version == 2 else md.instantiationToken, unzipDirectory=where,
              modelIdentifier=md.coSimulation.modelIdentifier, instanceName="loop")
    fmu.instantiate()
    if version == 2:
        fmu.setupExperiment(startTime=0.0, stopTime=10.0)
        fmu.enterInitializationMode()
    else:
        fmu.enterInitializationMode(startTime=0.0, stopTime=10.0)
    fmu.exitInitializationMode()
    get = fmu.getReal if version == 2 else fmu.getFloat64
    t, times, tips, u_at = 0.0, [], [], {}
    for _ in range(int(round(10.0 / step))):
        fmu.doStep(t, step)
        t += step
        tip, u = get([vr["tip_deflection"], vr["u_H"]])
        times.append(t)
        tips.append(tip)
        u_at[round(t, 9)] = u
    fmu.terminate()
    fmu.freeInstance()
    assert abs(times[int(round(6.0 / step)) - 1] - 6.0) < 1e-9 and times[int(round(6.0 / step)) - 1] != 6.0
    assert u_at[6.0] == 0.0 and u_at[round(6.0 - step, 9)] == 1000.0  # off at 6 s, not one step later
    assert deviation(times, tips, result) < TOL


def test_inputs_fed_by_the_master_are_held_over_each_step(fmus, reference, tmp_path):
    """The master owns every input (the pulse set at each step's start): no signal is followed,
    the integrator restarts at the jumps, and the run stays within the integration error."""
    pytest.importorskip("fmpy")
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    scenario, result = reference
    pulse = scenario.signals["u_H"]
    where = extract(str(fmus[2]), unzipdir=str(tmp_path / "x"))
    md = read_model_description(where)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=where, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName="fed")
    fmu.instantiate()
    fmu.setupExperiment(startTime=0.0, stopTime=10.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    t, times, tips = 0.0, [], []
    for k in range(1000):
        fmu.setReal([vr["u_H"], vr["tip_force"]], [pulse.at(round(t, 9)), 0.0])
        fmu.doStep(t, 0.01)
        t = (k + 1) * 0.01
        times.append(t)
        tips.append(fmu.getReal([vr["tip_deflection"]])[0])
    fmu.terminate()
    fmu.freeInstance()
    assert deviation(times, tips, result) < 1e-4


def test_a_restored_state_continues_bit_for_bit_in_a_new_instance(fmus, tmp_path):
    pytest.importorskip("fmpy")
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    where = extract(str(fmus[2]), unzipdir=str(tmp_path / "x"))
    md = read_model_description(where)
    vr = {v.name: v.valueReference for v in md.modelVariables}

    def instance(name):
        fmu = FMU2Slave(guid=md.guid, unzipDirectory=where, modelIdentifier=md.coSimulation.modelIdentifier,
                        instanceName=name)
        fmu.instantiate()
        fmu.setupExperiment(startTime=0.0, stopTime=10.0)
        fmu.enterInitializationMode()
        fmu.exitInitializationMode()
        return fmu

    def run(fmu, t0, t1, h=0.01):
        t, out = t0, []
        while t < t1 - h / 2:
            fmu.doStep(t, h)
            t += h
            out.append(fmu.getReal([vr["tip_deflection"], vr["E_dissipated"]]))
        return t, out

    first = instance("a")
    t, _ = run(first, 0.0, 5.0)
    state = first.getFMUstate()
    data = first.serializeFMUstate(state)
    _, straight = run(first, t, 10.0)
    first.freeFMUstate(state)
    first.freeInstance()
    second = instance("b")
    restored = second.deSerializeFMUstate(data)
    second.setFMUstate(restored)
    _, resumed = run(second, t, 10.0)
    second.freeFMUstate(restored)
    second.freeInstance()
    assert resumed == straight  # bit for bit


# -- parameters set before initialisation ----------------------------------------------------
CHANGED = {"K_f": 2.5, "E": 3.0e7}  # a stiffer film coupling, a softer strip


@pytest.fixture(scope="module")
def changed(reference):
    """The in-process run with CHANGED (assembled by Python from the changed scenario)."""
    scenario, result = reference
    out = scenario.with_values(CHANGED).simulate()
    # the values change the run: a comparison that passed on the built values would fail
    assert np.max(np.abs(out["tip_deflection"] - result["tip_deflection"])) > 0.05 * np.max(
        np.abs(result["tip_deflection"]))
    return out


def _fmpy_instance(fmu: Path, where: Path, version: int, name: str):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave
    from fmpy.fmi3 import FMU3Slave

    folder = extract(str(fmu), unzipdir=str(where))
    md = read_model_description(folder)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    cls = FMU2Slave if version == 2 else FMU3Slave
    fmu_ = cls(guid=md.guid if version == 2 else md.instantiationToken, unzipDirectory=folder,
               modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    return fmu_, vr, md


@pytest.mark.parametrize("version", [2, 3])
def test_parameters_set_before_initialisation_run_as_the_in_process_run_with_those_values(fmus, changed, version):
    fmpy = pytest.importorskip("fmpy")
    out = fmpy.simulate_fmu(str(fmus[version]), start_values=CHANGED, output=["tip_deflection", "E_supplied"])
    assert deviation(out["time"], out["tip_deflection"], changed) < TOL
    n = min(len(out), changed.time.size)
    assert np.max(np.abs(out["E_supplied"][:n] - changed["E_supplied"][:n])) < TOL * np.max(changed["E_supplied"])


@pytest.mark.parametrize("version", [2, 3])
def test_a_c_host_sets_parameters_and_runs_as_the_in_process_run(fmus, changed, version, tmp_path):
    host = _host(tmp_path, False)
    folder = unpack(fmus[version], tmp_path / "x")
    root = description(folder)
    vrs = {v.get("name"): v.get("valueReference") for v in root.find("ModelVariables")}
    resources = folder / "resources"
    location = resources.as_uri() if version == 2 else f"{resources}/"
    sets = [f"{vrs[name]}={value!r}" for name, value in CHANGED.items()]
    done = subprocess.run([*host, str(version), str(binary(folder, version)), location, token(root), "10", "0.01",
                           vrs["tip_deflection"], "1", *sets], capture_output=True, text=True, check=False,
                          timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    rows = np.array([[float(x) for x in line.split()] for line in done.stdout.split("\n") if line.strip()])
    assert rows.shape == (1000, 2)
    assert deviation(rows[:, 0], rows[:, 1], changed) < TOL


@pytest.mark.parametrize("version", [2, 3])
def test_fmu_states_of_a_rebuilt_model_restore_its_parameters_in_any_instance(fmus, changed, version, tmp_path):
    """A state saved with K_f and E set continues bit for bit in the same instance and in a new
    one whose parameters were never set (the state brings its parameters' model along)."""
    pytest.importorskip("fmpy")
    fmu, vr, md = _fmpy_instance(fmus[version], tmp_path / "x", version, "a")
    get = fmu.getReal if version == 2 else fmu.getFloat64

    def start(instance, values):
        instance.instantiate()
        if version == 2:
            instance.setupExperiment(startTime=0.0, stopTime=10.0)
            instance.enterInitializationMode()
        else:
            instance.enterInitializationMode(startTime=0.0, stopTime=10.0)
        if values:
            (instance.setReal if version == 2 else instance.setFloat64)([vr[k] for k in values], list(values.values()))
        instance.exitInitializationMode()

    def run(instance, t0, t1, h=0.01):
        read = instance.getReal if version == 2 else instance.getFloat64
        t, out, times = t0, [], []
        while t < t1 - h / 2:
            instance.doStep(t, h)
            t += h
            times.append(t)
            out.append(read([vr["tip_deflection"], vr["E_dissipated"]]))
        return t, times, out

    start(fmu, CHANGED)
    assert get([vr["K_f"], vr["E"]]) == [CHANGED["K_f"], CHANGED["E"]]
    t, times, first = run(fmu, 0.0, 5.0)
    state = fmu.getFMUState() if version == 3 else fmu.getFMUstate()
    data = fmu.serializeFMUState(state) if version == 3 else fmu.serializeFMUstate(state)
    _, times2, straight = run(fmu, t, 10.0)
    (fmu.setFMUState if version == 3 else fmu.setFMUstate)(state)
    _, _, again = run(fmu, t, 10.0)
    assert again == straight
    tips = [row[0] for row in first + straight]
    assert deviation(times + times2, tips, changed) < TOL
    fmu.terminate()
    fmu.freeInstance()
    other, _, _ = _fmpy_instance(fmus[version], tmp_path / "y", version, "b")
    start(other, {})  # built values: a different model until the state comes
    restored = other.deserializeFMUState(data) if version == 3 else other.deSerializeFMUstate(data)
    (other.setFMUState if version == 3 else other.setFMUstate)(restored)
    assert (other.getReal if version == 2 else other.getFloat64)([vr["K_f"], vr["E"]]) == list(CHANGED.values())
    _, _, resumed = run(other, t, 10.0)
    other.terminate()
    other.freeInstance()
    assert resumed == straight  # bit for bit


def test_parameters_states_and_resets_run_clean_under_the_sanitizers_and_valgrind(fmus, changed, tmp_path):
    """The FMU's C paths of a rebuild (a variant made at exitInitializationMode, a reset back to
    the built model, a state that brings its parameters' model along) under AddressSanitizer and
    UBSan, and under valgrind's memcheck where it is installed: the C host sets K_f and E, saves
    the state half way, resets, restores it and runs the second half again (fmu_host.c). FMI 2.0
    only: the paths are fmu_model.c's, which both versions share."""
    version = 2
    from phs_blocks.fmu.standalone import ENGINE, FLAGS, c_sources

    cc = shutil.which("cc")
    if cc is None:
        pytest.skip("no C compiler")
    folder = unpack(fmus[version], tmp_path / "x")
    root = description(folder)
    vrs = {v.get("name"): v.get("valueReference") for v in root.find("ModelVariables")}
    resources = folder / "resources"
    location = resources.as_uri() if version == 2 else f"{resources}/"
    sets = [f"{vrs[name]}={value!r}" for name, value in CHANGED.items()]
    sources = [str(ENGINE / name) for name in c_sources(version)]
    host_c = str(ROOT / "tests" / "c" / "fmu_host.c")
    flags = [f for f in FLAGS if f not in ("-O2", "-g0")]
    runs = []
    sanitize = ["-g", "-O1", "-fsanitize=address,undefined", "-fno-sanitize-recover=all", "-fno-omit-frame-pointer"]
    lib, host = tmp_path / "asan.so", tmp_path / "asan_host"
    built = subprocess.run([cc, "-shared", "-fPIC", *flags, *sanitize, "-o", str(lib), *sources, "-lm"],
                           capture_output=True, text=True, check=False)
    built_host = subprocess.run([cc, "-std=c99", *sanitize, "-o", str(host), host_c, "-ldl"], capture_output=True,
                                text=True, check=False)
    if built.returncode == 0 and built_host.returncode == 0:
        env = dict(os.environ, ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:exitcode=7",
                   UBSAN_OPTIONS="print_stacktrace=1:halt_on_error=1:exitcode=8", FMU_HOST_NO_FREED_CALL="1")
        runs.append(([str(host)], lib, env))
    if shutil.which("valgrind") is not None:
        plain_lib, plain_host = tmp_path / "plain.so", tmp_path / "plain_host"
        subprocess.run([cc, "-shared", "-fPIC", *flags, "-g", "-O1", "-o", str(plain_lib), *sources, "-lm"], check=True)
        subprocess.run([cc, "-std=c99", "-g", "-O1", "-o", str(plain_host), host_c, "-ldl"], check=True)
        runs.append((["valgrind", "--error-exitcode=5", "--leak-check=full", "--errors-for-leak-kinds=all", "-q",
                      str(plain_host)], plain_lib, dict(os.environ, FMU_HOST_NO_FREED_CALL="1")))
    if not runs:
        pytest.skip("neither AddressSanitizer nor valgrind is available here")
    for command, library, env in runs:
        done = subprocess.run([*command, str(version), str(library), location, token(root), "0.2", "0.01",
                               vrs["tip_deflection"], "2", *sets], capture_output=True, text=True, check=False,
                              timeout=900, env=env)
        assert done.returncode == 0, (command[0], done.stderr[-3000:])
        rows = np.array([[float(x) for x in line.split()] for line in done.stdout.split("\n") if line.strip()])
        assert rows.shape == (40, 2)
        for run in (rows[:20], rows[20:]):  # the values set, in both instances
            at = np.searchsorted(changed.time, run[:, 0] - 1e-9)
            peak = np.max(np.abs(changed["tip_deflection"]))
            assert np.max(np.abs(run[:, 1] - changed["tip_deflection"][at])) < TOL * peak


SPRING = ('\nblocks:\n  spring: {class: TorsionalSpringDamper, k: 0.05, c: 0.0}\n'
          'connections:\n  - [spring.q, "beam.psi[4]"]\n  - [spring.p, "beam.p_psi[4]"]\n')


def test_a_parameter_that_changes_the_structure_is_fixed_said_in_the_description_and_refused(tmp_path):
    """spring.c = 0 in the build leaves the damper's entries out of the pattern: fixed, the model
    description says why, setting it is refused naming it; spring.k stays settable and runs as
    the in-process run with that value."""
    fmpy = pytest.importorskip("fmpy")
    scenario = tmp_path / "spring.yaml"
    scenario.write_text(Path(PAPER).read_text().replace("t_end: 10.0", "t_end: 1.0") + SPRING)
    fmu = tmp_path / "spring.fmu"
    done = subprocess.run([sys.executable, "-m", "phs_blocks.cli", "fmu", "build", str(scenario), "--standalone",
                           "-o", str(fmu)], capture_output=True, text=True, check=False, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    root = description(unpack(fmu, tmp_path / "x"))
    text = {v.get("name"): v.get("description") for v in root.find("ModelVariables")}
    assert "fixed at build" in text["spring.c"] and "nonzero value" in text["spring.c"]
    assert "fixed at build" not in text["spring.k"] and "fixed at build" not in text["K_f"]
    from fmpy import calloc, free
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import (fmi2CallbackAllocateMemoryTYPE, fmi2CallbackFreeMemoryTYPE, fmi2CallbackFunctions,
                           fmi2CallbackLoggerTYPE)

    said: list[tuple[int, str]] = []

    def log(env, name, status, category, message):
        said.append((status, message.decode()))

    callbacks = fmi2CallbackFunctions()  # our own logger (fmpy's default one keeps a global)
    callbacks.logger = fmi2CallbackLoggerTYPE(log)
    callbacks.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    callbacks.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    fmu_, vr, md = _fmpy_instance(fmu, tmp_path / "y", 2, "s")
    fmu_.instantiate(callbacks=callbacks)
    fmu_.setupExperiment(startTime=0.0)
    fmu_.enterInitializationMode()
    with pytest.raises(FMICallException):
        fmu_.setReal([vr["spring.c"]], [1e-4])
    assert any(status == 3 and "spring.c is fixed at build" in m and "nonzero value" in m for status, m in said), said
    with pytest.raises(FMICallException):
        fmu_.exitInitializationMode()  # the refused value holds the run back until it is set back
    fmu_.reset()
    fmu_.setupExperiment(startTime=0.0)
    fmu_.enterInitializationMode()
    fmu_.setReal([vr["spring.c"]], [0.0])  # its start: accepted
    fmu_.exitInitializationMode()
    fmu_.freeInstance()
    sc = pb.load_scenario(scenario)
    expected = sc.with_values({"spring.k": 0.2}).simulate()
    got = fmpy.simulate_fmu(str(fmu), start_values={"spring.k": 0.2}, output=["tip_deflection"])
    assert deviation(got["time"], got["tip_deflection"], expected) < TOL
    base = sc.simulate()
    assert np.max(np.abs(base["tip_deflection"] - expected["tip_deflection"])) > 1e-4 * np.max(
        np.abs(expected["tip_deflection"]))


@pytest.mark.parametrize("version", [2, 3])
def test_fmusim_runs_it_under_an_empty_environment_without_libpython(fmus, reference, version, tmp_path):
    fmusim = find_fmusim()
    if fmusim is None:
        pytest.skip("no fmusim 0.0.39 (python tools/build_fmusim.py --source REFERENCE_FMUS)")
    scenario, result = reference
    out = tmp_path / "out.csv"
    done = subprocess.run(["env", "-i", "LD_DEBUG=libs", str(fmusim), "--interface-type", "cs",
                           "--output-interval", "0.01", "--stop-time", "10", "--output-file", str(out),
                           str(fmus[version])], capture_output=True, text=True, check=False, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr[-2000:]
    loaded = [line for line in done.stderr.splitlines() if "calling init:" in line]
    assert any(Path(binary(unpack(fmus[version], tmp_path / "x"), version)).name in line for line in loaded)
    assert not [line for line in loaded if "python" in line.lower()]
    table = np.genfromtxt(out, delimiter=",", names=True)
    assert deviation(table["time"], table["tip_deflection"], result) < TOL


@pytest.mark.parametrize("version", [2, 3])
def test_fmusim_sets_parameters_and_runs_as_the_in_process_run_with_them(fmus, changed, version, tmp_path):
    fmusim = find_fmusim()
    if fmusim is None:
        pytest.skip("no fmusim 0.0.39 (python tools/build_fmusim.py --source REFERENCE_FMUS)")
    out = tmp_path / "out.csv"
    starts = [a for name, value in CHANGED.items() for a in ("--start-value", name, repr(value))]
    done = subprocess.run(["env", "-i", str(fmusim), "--interface-type", "cs", *starts, "--output-interval", "0.01",
                           "--stop-time", "10", "--output-variable", "tip_deflection", "--output-file", str(out),
                           str(fmus[version])], capture_output=True, text=True, check=False, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr[-2000:]
    table = np.genfromtxt(out, delimiter=",", names=True)
    assert deviation(table["time"], table["tip_deflection"], changed) < TOL


def test_libcosim_runs_it_as_the_in_process_run(fmus, reference, tmp_path):
    pytest.importorskip("libcosimpy")
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimSlave import CosimLocalSlave
    from libcosimpy.CosimObserver import CosimObserver

    scenario, result = reference
    execution = CosimExecution.from_step_size(step_size=int(1e7))  # 10 ms in ns
    index = execution.add_local_slave(CosimLocalSlave(fmu_path=str(fmus[2]), instance_name="actuator"))
    observer = CosimObserver.create_last_value()
    execution.add_observer(observer)
    variables = {v.name.decode(): v.reference for v in execution.slave_variables(index)}
    times, tips = [], []
    for k in range(1, 1001):
        assert execution.step()
        tips.append(observer.last_real_values(index, [variables["tip_deflection"]])[0])
        times.append(k * 0.01)
    assert deviation(times, tips, result) < TOL


def _host(tmp_path: Path, windows: bool) -> list[str] | None:
    source = ROOT / "tests" / "c" / "fmu_host.c"
    if windows:
        cc = shutil.which("x86_64-w64-mingw32-gcc")
        if cc is None or shutil.which("wine") is None:
            return None
        exe = tmp_path / "fmu_host.exe"
        subprocess.run([cc, "-std=c99", "-O2", "-o", str(exe), str(source)], check=True)
        return ["wine", str(exe)]
    exe = tmp_path / "fmu_host"
    subprocess.run(["cc", "-std=c99", "-O2", "-o", str(exe), str(source), "-ldl"], check=True)
    return [str(exe)]


@pytest.mark.parametrize("windows", [False, True], ids=["linux64", "win64-wine"])
@pytest.mark.parametrize("version", [2, 3])
def test_a_c_host_runs_it_twice_and_a_freed_handle_is_refused(fmus, reference, version, windows, tmp_path):
    host = _host(tmp_path, windows)
    if host is None:
        pytest.skip("no mingw-w64 and wine (apt-get install mingw-w64 wine)")
    scenario, result = reference
    folder = unpack(fmus[version], tmp_path / "x")
    root = description(folder)
    resources = folder / "resources"
    if windows:
        location = f"file:///Z:{resources.as_posix()}" if version == 2 else f"Z:{resources.as_posix()}/"
    else:
        location = resources.as_uri() if version == 2 else f"{resources}/"
    vr = next(v.get("valueReference") for v in root.find("ModelVariables") if v.get("name") == "tip_deflection")
    env = dict(os.environ, WINEDEBUG="-all")
    done = subprocess.run([*host, str(version), str(binary(folder, version, windows)), location, token(root), "10",
                           "0.01", vr, "2"], capture_output=True, text=True, check=False, timeout=600, env=env)
    assert done.returncode == 0, done.stderr[-2000:]
    rows = np.array([[float(x) for x in line.split()] for line in done.stdout.split("\n") if line.strip()])
    assert rows.shape == (2000, 2)
    for run in (rows[:1000], rows[1000:]):
        assert deviation(run[:, 0], run[:, 1], result) < TOL


def test_fmpy_compiles_the_source_fmu_and_runs_it(fmus, reference, tmp_path):
    fmpy = pytest.importorskip("fmpy")
    if shutil.which("cmake") is None:
        pytest.skip("no cmake")
    from fmpy.build import build_platform_binary

    scenario, result = reference
    for version in (2, 3):
        folder = unpack(fmus[version], tmp_path / f"source{version}")
        shutil.rmtree(folder / "binaries")  # what is left is a source FMU
        (tmp_path / f"build{version}").mkdir()
        build_platform_binary(folder, build_dir=tmp_path / f"build{version}")
        assert binary(folder, version).is_file()
        out = fmpy.simulate_fmu(str(folder), output=["tip_deflection"])
        assert deviation(out["time"], out["tip_deflection"], result) < TOL


# -- misuse is refused, never fatal -------------------------------------------------------------
MISUSE = r'''
import ctypes as C, sys, math
lib = C.CDLL(sys.argv[1])
LOG = C.CFUNCTYPE(None, C.c_void_p, C.c_char_p, C.c_int, C.c_char_p, C.c_char_p)
said = []
@LOG
def logger(env, name, status, category, message):
    said.append((status, message.decode()))
class Callbacks(C.Structure):
    _fields_ = [("logger", LOG), ("allocate", C.c_void_p), ("free", C.c_void_p), ("finished", C.c_void_p),
                ("env", C.c_void_p)]
cb = Callbacks(logger, None, None, None, None)
lib.fmi2Instantiate.restype = C.c_void_p
lib.fmi2Instantiate.argtypes = [C.c_char_p, C.c_int, C.c_char_p, C.c_char_p, C.POINTER(Callbacks), C.c_int, C.c_int]
for name in ("fmi2DoStep",):
    getattr(lib, name).argtypes = [C.c_void_p, C.c_double, C.c_double, C.c_int]
for name in ("fmi2SetReal", "fmi2GetReal"):
    getattr(lib, name).argtypes = [C.c_void_p, C.POINTER(C.c_uint), C.c_size_t, C.POINTER(C.c_double)]
for name in ("fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate", "fmi2Reset"):
    getattr(lib, name).argtypes = [C.c_void_p]
lib.fmi2SetupExperiment.argtypes = [C.c_void_p, C.c_int, C.c_double, C.c_double, C.c_int, C.c_double]
lib.fmi2FreeInstance.argtypes = [C.c_void_p]
for name in ("fmi2GetFMUstate", "fmi2FreeFMUstate"):
    getattr(lib, name).argtypes = [C.c_void_p, C.c_void_p]
lib.fmi2SetFMUstate.argtypes = [C.c_void_p, C.c_void_p]
lib.fmi2DeSerializeFMUstate.argtypes = [C.c_void_p, C.c_char_p, C.c_size_t, C.c_void_p]
uri, guid, vr = sys.argv[2].encode(), sys.argv[3].encode(), {k: int(v) for k, v in (a.split("=") for a in sys.argv[4:])}
def vrs(*names): return (C.c_uint * len(names))(*[vr[n] for n in names])
def reals(*xs): return (C.c_double * len(xs))(*xs)
results = {}
assert lib.fmi2Instantiate(b"x", 0, guid, uri, C.byref(cb), 0, 0) is None  # model exchange: refused
assert lib.fmi2Instantiate(b"x", 1, b"{not-this-fmu}", uri, C.byref(cb), 0, 0) is None
assert lib.fmi2Instantiate(b"x", 1, guid, b"file:///no/such/folder", C.byref(cb), 0, 0) is None
c = lib.fmi2Instantiate(b"x", 1, guid, uri, C.byref(cb), 0, 0)
assert c
results["step before init"] = lib.fmi2DoStep(c, 0.0, 0.01, 1)
results["K_f changed"] = lib.fmi2SetReal(c, vrs("K_f"), 1, reals(4.0))
results["K_f negative"] = lib.fmi2SetReal(c, vrs("K_f"), 1, reals(-1.0))
results["E nan"] = lib.fmi2SetReal(c, vrs("E"), 1, reals(math.nan))
results["K_f back"] = lib.fmi2SetReal(c, vrs("K_f"), 1, reals(3.0))
results["output set"] = lib.fmi2SetReal(c, vrs("tip_deflection"), 1, reals(1.0))
results["init with an issue"] = lib.fmi2ExitInitializationMode(c)
lib.fmi2Reset(c)
# a value each check passes but the engine's rebuild refuses (L_p must exceed L_v)
results["L_p short"] = lib.fmi2SetReal(c, vrs("L_p"), 1, reals(1e-6))
lib.fmi2EnterInitializationMode(c)
results["init refused by the engine"] = lib.fmi2ExitInitializationMode(c)
results["step after a refused init"] = lib.fmi2DoStep(c, 0.0, 0.01, 1)
lib.fmi2Reset(c)
lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 1, 1.0)
lib.fmi2EnterInitializationMode(c)
results["init"] = lib.fmi2ExitInitializationMode(c)
results["step inf"] = lib.fmi2DoStep(c, 0.0, math.inf, 1)
results["step nan"] = lib.fmi2DoStep(c, 0.0, math.nan, 1)
results["step negative"] = lib.fmi2DoStep(c, 0.0, -0.01, 1)
results["wrong time"] = lib.fmi2DoStep(c, 0.5, 0.01, 1)
results["nan input"] = lib.fmi2SetReal(c, vrs("u_H"), 1, reals(math.nan))
results["step with nan input"] = lib.fmi2DoStep(c, 0.0, 0.01, 1)
results["finite input"] = lib.fmi2SetReal(c, vrs("u_H"), 1, reals(500.0))
results["step"] = lib.fmi2DoStep(c, 0.0, 0.01, 1)
results["fixed after init"] = lib.fmi2SetReal(c, vrs("E"), 1, reals(3e7))
results["step after a fixed parameter"] = lib.fmi2DoStep(c, 0.01, 0.01, 1)
results["unknown vr"] = lib.fmi2GetReal(c, (C.c_uint * 1)(99999), 1, reals(0.0))
results["null arrays"] = lib.fmi2GetReal(c, None, 3, None)
bogus = C.c_void_p(12345)
results["set a foreign state"] = lib.fmi2SetFMUstate(c, bogus)
results["deserialize garbage"] = lib.fmi2DeSerializeFMUstate(c, b"garbage" * 10, 70, C.byref(C.c_void_p()))
state = C.c_void_p()
results["get state"] = lib.fmi2GetFMUstate(c, C.byref(state))
results["free state by value"] = lib.fmi2FreeFMUstate(c, state)
state2 = C.c_void_p()
lib.fmi2GetFMUstate(c, C.byref(state2))
results["free state by pointer"] = lib.fmi2FreeFMUstate(c, C.byref(state2))
results["pointer cleared"] = state2.value is None
results["set a freed state"] = lib.fmi2SetFMUstate(c, state)
lib.fmi2FreeInstance(c)
results["after free"] = lib.fmi2DoStep(c, 0.0, 0.01, 1)
lib.fmi2FreeInstance(c)
lib.fmi2FreeInstance(None)
results["null instance"] = lib.fmi2DoStep(None, 0.0, 0.01, 1)
print(repr(results))
print(repr(said))
'''


def test_misuse_is_refused_with_a_status_and_a_message_and_never_crashes(fmus, tmp_path):
    folder = unpack(fmus[2], tmp_path / "x")
    root = description(folder)
    vrs = {v.get("name"): v.get("valueReference") for v in root.find("ModelVariables")}
    script = tmp_path / "misuse.py"
    script.write_text(MISUSE)
    args = [f"{name}={vrs[name]}" for name in ("K_f", "E", "L_p", "u_H", "tip_deflection")]
    done = subprocess.run([sys.executable, str(script), str(binary(folder, 2)), (folder / "resources").as_uri(),
                           token(root), *args], capture_output=True, text=True, check=False, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    results, said = (eval(line) for line in done.stdout.strip().splitlines()[-2:])  # noqa: S307 (our own repr)
    OK, DISCARD, ERROR = 0, 2, 3
    assert results["step before init"] == DISCARD
    assert results["K_f changed"] == OK and results["K_f negative"] == ERROR and results["K_f back"] == OK
    assert results["E nan"] == ERROR
    assert results["L_p short"] == OK and results["init refused by the engine"] == ERROR
    assert results["step after a refused init"] == DISCARD
    assert results["output set"] == ERROR and results["init with an issue"] == ERROR
    assert results["init"] == OK
    for key in ("step inf", "step nan", "step negative", "wrong time", "step with nan input",
                "step after a fixed parameter"):
        assert results[key] == DISCARD, key
    assert results["nan input"] == ERROR and results["finite input"] == OK and results["step"] == OK
    assert results["fixed after init"] == ERROR
    assert results["unknown vr"] == ERROR and results["null arrays"] == ERROR
    assert results["set a foreign state"] == ERROR and results["deserialize garbage"] == ERROR
    assert results["get state"] == OK and results["free state by value"] == OK
    assert results["free state by pointer"] == OK and results["pointer cleared"]
    assert results["set a freed state"] == ERROR
    assert results["after free"] == ERROR and results["null instance"] == ERROR
    text = " | ".join(message for _, message in said)
    for words in ("co-simulation only", "is not this FMU's", "cannot read", "E = nan is not finite",
                  "K_f = -1 must be positive", "the engine refuses the parameters' values", "must exceed L_v", "tip_deflection is an output", "not finite", "is a fixed parameter",
                  "but the FMU is at t", "no FMU state of this instance", "must not be negative"):
        assert words in text, words
    assert all(status >= 2 for status, _ in said)  # refusals are errors, logged with logging off


def test_a_model_with_a_python_block_gets_the_python_hosted_fmu_said_in_one_line(tmp_path):
    pytest.importorskip("pythonfmu")
    scenario = tmp_path / "python-block.yaml"
    base = Path(PAPER).read_text()
    scenario.write_text(base + '\nblocks:\n  spring: {class: "oscillator_block:PythonSpring", k: 1.0e-3}\n'
                        'connections:\n  - [spring.psi, "beam.psi[4]"]\n')
    (tmp_path / "oscillator_block.py").write_text(PYTHON_BLOCK)
    env = dict(os.environ, PYTHONPATH=str(tmp_path))
    insist = subprocess.run([sys.executable, "-m", "phs_blocks.cli", "fmu", "build", str(scenario), "--standalone",
                             "-o", str(tmp_path / "s.fmu")], capture_output=True, text=True, check=False, env=env,
                            cwd=tmp_path)
    assert insist.returncode == 2 and "PythonSpring" in insist.stderr and not (tmp_path / "s.fmu").exists()
    auto = subprocess.run([sys.executable, "-m", "phs_blocks.cli", "fmu", "build", str(scenario), "-o",
                           str(tmp_path / "a.fmu")], capture_output=True, text=True, check=False, env=env,
                          cwd=tmp_path)
    assert auto.returncode == 0, auto.stderr
    said = [line for line in auto.stderr.splitlines() if "Python-hosted" in line]
    assert len(said) == 1 and "PythonSpring" in said[0] and "Python-hosted" in auto.stdout


PYTHON_BLOCK = '''
from dataclasses import dataclass
import phs_blocks as pb


@dataclass(frozen=True)
class PythonSpring(pb.Block):
    """A hardening torsional spring whose energy k psi^4 / 4 is written in Python (no C kernel)."""
    k: float = 1e-3
    nonlinear_energy = True

    def states(self):
        return ()

    def references(self):
        return (pb.Reference("psi", "rad"),)

    @classmethod
    def energy_terms(cls, p, w, hessian):
        psi = w[..., 0]
        hess = (3 * p.k * psi ** 2)[..., None, None] if hessian else None
        return p.k * psi ** 4 / 4, (p.k * psi ** 3)[..., None], hess
'''
