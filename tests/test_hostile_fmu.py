"""FMUs under hostile calls and constant-step masters (issue 24), both kinds (Python-hosted and
standalone), FMI 2.0 and 3.0, each driven through fmpy's low-level API in a process of its own.

* A master that advances time by adding a constant step (600 x 0.01 = 5.9999999999999165)
  gets a scenario's jump on the step that starts within the time tolerance of it: 1 ms and
  10 ms loops against ``phs-blocks simulate`` of the same scenario, to 1e-6 of the peak.
* Misuse answers with a status and a logged message and the host lives: a NaN step size is
  "not finite" (not "negative"), an unknown value reference is named, FMI 3.0 messages name
  FMI 3.0 calls.
* A strip without chambers has an FMU; a scenario with a controller refuses one (the message
  says how to build the pair) and nothing is written.
"""

from __future__ import annotations

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import phs_blocks as pb
from phs_blocks.cli import main
from phs_blocks.core.errors import PhsBlocksError
from phs_blocks.scenario import dump_yaml

pytest.importorskip("fmpy")

ROOT = Path(__file__).resolve().parents[1]
HARNESS = ROOT / "tests" / "fmu_harness"
ENV = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), str(HARNESS), os.environ.get("PYTHONPATH")])))

pytestmark = [pytest.mark.slow, pytest.mark.fmu, pytest.mark.xdist_group("fmu_and_bare_venv")]

#: The pulse ends at 2.1 s: 2100 x 0.001 and 210 x 0.01, added up, both fall short of it
#: (2.0999999999998797, 2.099999999999999), inside the time tolerance.
T_OFF, T_END = 2.1, 2.16

#: Two chambers on a 5 cm strip: small enough for 2160 Python-hosted steps in a few seconds.
JUMP = {
    "name": "jump", "beam": {"length": 0.05, "width": 0.075, "thickness": 0.2e-3, "density": 2000,
                             "youngs_modulus": 2.66e7, "rayleigh": {"a_M": 5e-6, "a_K": 2.28e-2},
                             "max_element_length": 0.005},
    "chambers": [{"start": 0.0, "eta": 0.5}, {"start": 0.025, "eta": 1.0}],
    "inputs": {"u_H": {"kind": "pulse", "amplitude": 1000.0, "t_on": 0.05, "t_off": T_OFF}},
    "simulation": {"t_end": T_END, "output_interval": 0.001},
}

LOOP = r'''
import json, math, sys
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
path, out, t_off, t_end, what = sys.argv[1], sys.argv[2], float(sys.argv[3]), float(sys.argv[4]), sys.argv[5]
md = read_model_description(path)
version = int(md.fmiVersion[0])
where = extract(path)
vr = {v.name: v.valueReference for v in md.modelVariables}
said = []

def make(name):
    if version == 2:
        from hosts import fmpy_instance
        return fmpy_instance(where, md, name, lambda who, status, text: said.append((status, text)))
    from fmpy.fmi3 import FMU3Slave
    def log(env, status, category, message):
        said.append((int(status), message.decode(errors="replace") if isinstance(message, bytes) else str(message)))
    fmu = FMU3Slave(guid=md.instantiationToken, unzipDirectory=where, modelIdentifier=md.coSimulation.modelIdentifier,
                    instanceName=name)
    fmu.instantiate(loggingOn=True, logMessage=log)
    return fmu

def start(fmu):
    if version == 2:
        fmu.setupExperiment(startTime=0.0, stopTime=t_end)
        fmu.enterInitializationMode()
    else:
        fmu.enterInitializationMode(startTime=0.0, stopTime=t_end)
    fmu.exitInitializationMode()

def status(call):
    try:
        call()
        return 0
    except FMICallException as err:
        return int(err.status)

results = {"loops": {}}
for step in (0.001, 0.01) if what == "loops" else ():
    fmu = make(f"loop{step}")
    start(fmu)
    get = fmu.getReal if version == 2 else fmu.getFloat64
    t, times, tips, u = 0.0, [], [], []
    for _ in range(int(round(t_end / step))):
        fmu.doStep(t, step)
        t += step
        tip, u_H = get([vr["tip_deflection"], vr["u_H"]])
        times.append(t); tips.append(tip); u.append(u_H)
    fmu.terminate(); fmu.freeInstance()
    results["loops"][str(step)] = {"time": times, "tip": tips, "u": u}

fmu = make("misuse")
start(fmu)
get = fmu.getReal if version == 2 else fmu.getFloat64
put = fmu.setReal if version == 2 else fmu.setFloat64
def messages_of(call):
    before = len(said)
    code = status(call)
    return code, [text for _, text in said[before:]]
results["nan step"] = messages_of(lambda: fmu.doStep(0.0, math.nan))
results["negative step"] = messages_of(lambda: fmu.doStep(0.0, -0.01))
results["wrong time"] = messages_of(lambda: fmu.doStep(0.5, 0.01))
results["get unknown"] = messages_of(lambda: get([99999]))
results["set unknown"] = messages_of(lambda: put([99999], [1.0]))
results["step after"] = messages_of(lambda: fmu.doStep(0.0, 0.01))
results["tip after"] = get([vr["tip_deflection"]])[0]
fmu.terminate(); fmu.freeInstance()
json.dump(results, open(out, "w"))
'''


@pytest.fixture(scope="module")
def jump(tmp_path_factory):
    """The scenario file and its ``phs-blocks simulate`` results (time, tip_deflection)."""
    folder = tmp_path_factory.mktemp("jump")
    path = folder / "jump.yaml"
    path.write_text(dump_yaml(JUMP))
    assert main(["simulate", str(path), "--out", str(folder / "ref"), "--no-plots", "--quiet"]) == 0
    with (folder / "ref" / "results.csv").open() as f:
        rows = list(csv.DictReader(f))
    time = np.array([float(r["time"]) for r in rows])
    tip = np.array([float(r["tip_deflection"]) for r in rows])
    return path, time, tip


def build(scenario: Path, out: Path, kind: str, version: int = 2) -> Path:
    """The standalone FMU built here, for Linux only (the win64 cross-build is test_fmu_standalone's);
    the Python-hosted one by the CLI in a fresh interpreter (as its users build it)."""
    if kind == "standalone":
        from phs_blocks.fmu import standalone

        with pytest.MonkeyPatch.context() as patch:
            linux = [t for t in standalone.toolchains() if t.folder2 == "linux64"]
            if not linux:
                pytest.skip("no C compiler for the standalone FMU")
            patch.setattr(standalone, "toolchains", lambda: linux)
            return pb.build_fmu(pb.load_scenario(scenario), out, kind="standalone", fmi_version=version)
    done = subprocess.run([sys.executable, "-m", "phs_blocks.cli", "fmu", "build", str(scenario), "--python",
                           "--fmi-version", str(version), "-o", str(out)], capture_output=True, text=True, env=ENV,
                          timeout=600, check=False)
    assert done.returncode == 0, done.stderr
    return out


#: The FMUs driven: (kind, FMI version, constant-step loops too). The loops run on FMI 2.0 (FMI
#: 3.0's standalone loops are test_fmu_standalone's); the misuse on every one.
KINDS = [("python", 2, True), ("python", 3, False), ("standalone", 2, True), ("standalone", 3, False)]


@pytest.fixture(scope="module", params=KINDS, ids=[f"{k}-fmi{v}" for k, v, _ in KINDS])
def driven(request, jump, tmp_path_factory):
    kind, version, loops = request.param
    if kind == "python":
        pytest.importorskip("pythonfmu" if version == 2 else "pythonfmu3")
    folder = tmp_path_factory.mktemp(f"{kind}{version}")
    fmu = build(jump[0], folder / "jump.fmu", kind, version)
    script = folder / "loop.py"
    script.write_text(LOOP)
    done = subprocess.run([sys.executable, str(script), str(fmu), str(folder / "r.json"), str(T_OFF), str(T_END),
                           "loops" if loops else "misuse"], capture_output=True, text=True, env=ENV, timeout=600,
                          check=False)
    assert done.returncode == 0, done.stderr[-3000:]  # the host lives through the misuse
    return kind, version, json.loads((folder / "r.json").read_text())


LOOPED = [k for k in KINDS if k[2]]


@pytest.mark.parametrize("driven", LOOPED, ids=[f"{k}-fmi{v}" for k, v, _ in LOOPED], indirect=True)
@pytest.mark.parametrize("step", ["0.001", "0.01"])
def test_a_constant_step_master_gets_the_jump_on_the_step_that_starts_at_it(driven, jump, step):
    _, _, results = driven
    _, ref_t, ref_tip = jump
    loop = results["loops"][step]
    time, tip, u = np.array(loop["time"]), np.array(loop["tip"]), np.array(loop["u"])
    k = int(round(T_OFF / float(step))) - 1  # the step that ends "at" the pulse's end
    assert time[k] < T_OFF and T_OFF - time[k] < 1e-9  # the master's sum falls short of it
    assert u[k] == 0.0 and u[k - 1] == 1000.0  # off from the step that starts there, not one later
    index = np.searchsorted(ref_t, time - 1e-9)
    assert np.all(np.abs(ref_t[index] - time) < 1e-9)
    peak = np.max(np.abs(ref_tip))
    assert peak > 1e-4  # the pulse bends the strip
    after = (time >= T_OFF - 1e-9) & (time <= T_OFF + 0.02 + 1e-9)
    assert abs(ref_tip[index[after]][-1] - ref_tip[index[after]][0]) > 1e-3 * peak  # the tip moves there
    assert np.max(np.abs(tip - ref_tip[index])) < 1e-6 * peak


def test_misuse_gets_a_status_and_a_message_and_the_host_lives(driven):
    kind, version, r = driven
    DISCARD, ERROR = 2, 3
    code, said = r["nan step"]
    assert code == DISCARD and any("not finite" in m for m in said) and not any("negative" in m for m in said)
    code, said = r["negative step"]
    assert code == DISCARD and any("must not be negative" in m for m in said)
    code, said = r["wrong time"]
    assert code == DISCARD and any(f"fmi{version}DoStep at t = 0.5" in m for m in said), said
    assert not any(f"fmi{5 - version}" in m for m in said)  # FMI 3.0 says fmi3, FMI 2.0 fmi2
    for key in ("get unknown", "set unknown"):
        code, said = r[key]
        assert code == ERROR and any("99999" in m and "IndexError" not in m for m in said), (key, said)
        if kind == "python":
            assert any("not a variable of this FMU" in m for m in said), said
    assert r["step after"][0] == 0 and r["tip after"] == 0.0  # a valid step runs on (no voltage yet)


# -- builds ----------------------------------------------------------------------------------------
def test_a_strip_without_chambers_has_an_fmu_that_runs_as_in_process(tmp_path):
    """A tip force of 1e-4 N on a bare 0.1 m strip: the standalone FMU in fmpy against the
    in-process run, and the model's rest state against the static deflection F L^3 / 3 EI."""
    fmpy = pytest.importorskip("fmpy")
    data = {"name": "bare", "beam": {"length": 0.1, "width": 0.075, "thickness": 0.2e-3, "density": 2000,
                                      "youngs_modulus": 2.66e7, "rayleigh": {"a_M": 5.0, "a_K": 2.28e-2},
                                      "max_element_length": 0.02},
            "chambers": [], "inputs": {"tip_force": {"kind": "step", "amplitude": 1e-4, "t_on": 0.0}},
            "simulation": {"t_end": 0.5, "output_interval": 0.01}}
    path = tmp_path / "bare.yaml"
    path.write_text(dump_yaml(data))
    fmu = build(path, tmp_path / "bare.fmu", "standalone")
    out = fmpy.simulate_fmu(str(fmu), output=["tip_deflection"])
    ref = pb.load_scenario(path).simulate()
    n = min(len(out), ref.time.size)
    peak = np.max(np.abs(ref["tip_deflection"]))
    assert np.max(np.abs(out["tip_deflection"][:n] - ref["tip_deflection"][:n])) < 1e-6 * peak
    EI = 2.66e7 * 0.075 * 0.2e-3**3 / 12
    rest = pb.load_scenario(path).equilibrium()["tip_deflection"][0]
    assert rest == pytest.approx(1e-4 * 0.1**3 / (3 * EI), rel=1e-9)  # cubic elements: exact at the nodes
    assert 0.01 * rest < ref["tip_deflection"][-1] < rest  # on its way there


def test_a_scenario_with_a_controller_refuses_its_fmu_in_the_api(tmp_path):
    sc = pb.load_scenario("paper-6-chambers-tip-control")
    with pytest.raises(PhsBlocksError, match="actuator=True") as err:
        pb.build_fmu(sc, tmp_path / "a.fmu")
    assert err.value.path == "controller" and "build_controller_fmu" in str(err.value)
    assert not (tmp_path / "a.fmu").exists()
