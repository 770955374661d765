"""FMUs of scenarios, built with ``phs-blocks fmu build`` and run in fmpy and OSP libcosim.

Every FMU is built once per session, in a subprocess, and loaded only in fresh subprocesses
(the harness scripts in tests/fmu_harness/): building imports the FMU's modules, and a pythonfmu FMU loaded in the
interpreter that built it would run those.
"""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys
import xml.etree.ElementTree as ET
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from conftest import PAPER_SCENARIO, ROOT, fmutool_check

import phs_blocks as pb
from phs_blocks.scenario import dump_yaml
from phs_blocks.scenario.yaml_io import load_yaml_text

pytest.importorskip("pythonfmu")
pytest.importorskip("fmpy")

pytestmark = [pytest.mark.fmu, pytest.mark.xdist_group("fmu_and_bare_venv")]  # conftest.FMU_GROUP

HARNESS = ROOT / "tests" / "fmu_harness"
ENV = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), str(HARNESS), os.environ.get("PYTHONPATH")])))


def run(*args: str, cwd: Path | None = None, timeout: float = 300) -> subprocess.CompletedProcess:
    done = subprocess.run([sys.executable, *map(str, args)], capture_output=True, text=True, env=ENV, cwd=cwd,
                          timeout=timeout)
    assert done.returncode == 0, f"{args}: {done.stdout}\n{done.stderr}"
    return done


def irregular_scenario_yaml(folder: Path) -> Path:
    """Three chambers at irregular places on a 0.2 m beam, driven by two voltages."""
    from conftest import IRREGULAR_NODES, irregular_chamber_dicts

    data = pb.load_scenario(PAPER_SCENARIO).to_dict()
    data["name"] = "irregular-three-chambers"
    data["beam"] = dict(data["beam"], length=0.2, nodes=list(IRREGULAR_NODES))
    data["chambers"] = irregular_chamber_dicts()
    data["inputs"] = {"u_A": {"kind": "step", "amplitude": 800.0, "t_on": 0.2},
                      "u_B": {"kind": "pulse", "amplitude": 600.0, "t_on": 0.1, "t_off": 0.6}}
    data["simulation"] = dict(data["simulation"], t_end=1.0)
    path = folder / "irregular.yaml"
    path.write_text(dump_yaml(data))
    return path


@pytest.fixture(scope="session")
def fmus(tmp_path_factory) -> dict[str, Path]:
    """The paper scenario's FMU (the CLI's default scenario), an irregular two-voltage scenario's
    and the tip controller's."""
    folder = tmp_path_factory.mktemp("fmus")
    run("-m", "phs_blocks.cli", "fmu", "build", "--python", "-o", folder / "actuator.fmu")
    irregular = irregular_scenario_yaml(folder)
    run("-m", "phs_blocks.cli", "fmu", "build", "--python", irregular, "-o", folder / "irregular.fmu")
    run("-m", "phs_blocks.cli", "fmu", "build", "--controller", "pi", "-o", folder / "tip_controller.fmu")
    if importlib.util.find_spec("pythonfmu3") is not None:
        run("-m", "phs_blocks.cli", "fmu", "build", "--python", "--fmi-version", "3", "-o", folder / "actuator3.fmu")
    return {"paper": folder / "actuator.fmu", "irregular": folder / "irregular.fmu", "fmi3": folder / "actuator3.fmu",
            "controller": folder / "tip_controller.fmu", "irregular_yaml": irregular, "folder": folder}


def model_description(fmu: Path) -> ET.Element:
    with zipfile.ZipFile(fmu) as z:
        return ET.fromstring(z.read("modelDescription.xml"))


# -- build and model description -------------------------------------------------------------
@pytest.mark.parametrize("name", ["paper", "irregular", "controller"])
def test_validators_report_no_problem(fmus, name):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmus[name])) == []
    returncode, text = fmutool_check(fmus[name])
    assert returncode == 0, text
    assert "This FMU seems to be compliant with FMI-2.0" in text
    assert "No semantic error against the FMI-2 standard" in text
    assert "ERROR" not in text


def test_model_description_carries_interface_units_and_provenance(fmus):
    sc = pb.load_scenario(PAPER_SCENARIO)
    root = model_description(fmus["paper"])
    cs = root.find("CoSimulation").attrib
    assert cs["canGetAndSetFMUstate"] == cs["canSerializeFMUstate"] == "true"
    assert cs["canHandleVariableCommunicationStepSize"] == "true"
    variables = {sv.get("name"): sv for sv in root.find("ModelVariables")}
    assert [n for n, sv in variables.items() if sv.get("causality") == "input"] == ["u_H", "tip_force"]
    assert variables["u_H"][0].get("unit") == "V" and variables["tip_force"][0].get("unit") == "N"
    assert variables["tip_deflection"][0].get("unit") == "m" and variables["y_u_H"][0].get("unit") == "A"
    assert variables["K_f"].get("causality") == "parameter" and variables["K_f"].get("variability") == "fixed"
    assert float(variables["E"][0].get("start")) == 2.66e7 and variables["E"][0].get("unit") == "Pa"
    assert all(sv.get("description") for sv in variables.values())
    declared = {u.get("name") for u in root.find("UnitDefinitions")}
    assert {sv[0].get("unit") for sv in variables.values()} - {None} <= declared
    experiment = root.find("DefaultExperiment").attrib
    assert (float(experiment["stopTime"]), float(experiment["stepSize"]), float(experiment["tolerance"])) == (
        10.0, 0.01, 1e-6)
    provenance = root.find("VendorAnnotations/Tool/Provenance").attrib
    assert provenance["scenario"] == sc.name and provenance["scenario_sha256"] == sc.digest()
    assert provenance["phs_blocks_version"] == pb.__version__
    with zipfile.ZipFile(fmus["paper"]) as z:
        names = z.namelist()
        shipped = pb.Scenario.from_dict(load_yaml_text(z.read("resources/scenario.yaml").decode()))
        requirements = z.read("resources/requirements.txt").decode()
        module = z.read("resources/slavemodule.txt").decode().strip()
    assert shipped.digest() == sc.digest()
    assert any(n.startswith("resources/phs_blocks_") and n.endswith("/fmu/slave.py") for n in names)
    assert not any(n.startswith("resources/phs_blocks/") for n in names)  # never the host's phs_blocks
    for package in ("numpy", "scipy", "networkx", "pyyaml"):
        assert package in requirements.lower()
    identifier = cs["modelIdentifier"]
    assert module == identifier and f"binaries/linux64/{identifier}.so" in names
    other = model_description(fmus["irregular"]).find("CoSimulation").get("modelIdentifier")
    assert other != identifier


def test_cli_reports_bad_input_in_one_line_and_writes_nothing(tmp_path):
    done = subprocess.run([sys.executable, "-m", "phs_blocks.cli", "fmu", "build", "--python", str(tmp_path / "missing.yaml"),
                           "-o", str(tmp_path / "x.fmu")], capture_output=True, text=True, env=ENV)
    assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1 and "missing.yaml" in done.stderr
    done = subprocess.run([sys.executable, "-m", "phs_blocks.cli", "fmu", "build", "--python", "-o",
                           str(tmp_path / "no" / "x.fmu")], capture_output=True, text=True, env=ENV)
    assert done.returncode == 2 and "no such folder" in done.stderr
    for args, expected in ((["--controller"], "has no controller section"),          # the paper scenario
                           (["paper-6-chambers-tip-control", "--controller", "pi"], "not 'pi'"),
                           (["--controller", "pi", "--fmi-version", "3"], "controller FMUs are FMI 2.0")):
        done = subprocess.run([sys.executable, "-m", "phs_blocks.cli", "fmu", "build", *args, "-o",
                               str(tmp_path / "c.fmu")], capture_output=True, text=True, env=ENV)
        assert done.returncode == 2 and len(done.stderr.strip().splitlines()) == 1, done.stderr
        assert expected in done.stderr
    assert list(tmp_path.iterdir()) == []


# -- running ---------------------------------------------------------------------------------
def test_fmpy_matches_the_in_process_simulation(fmus, tmp_path):
    """The paper's 10 s pulse in fmpy's simulate_fmu against Scenario.simulate."""
    run(HARNESS / "simulate_fmpy.py", "--fmu", fmus["paper"], "--out", tmp_path, "--no-plot",
        "--json", tmp_path / "r.json")
    r = json.loads((tmp_path / "r.json").read_text())
    d = r["differences"]
    assert r["samples"] >= 1001 and r["messages"] == []
    assert d["tip_deflection"]["peak"] > 9e-3  # the pulse did bend the strip
    assert d["tip_deflection"]["max_abs"] <= 1e-4 * d["tip_deflection"]["peak"]
    for name in ("tip_velocity", "theta_6", "Q_1", "V_6", "i_L_3", "H", "E_supplied", "E_dissipated"):
        assert d[name]["relative"] <= 1e-4, name


def test_state_rollback_instances_reset_and_errors(fmus, tmp_path):
    run(HARNESS / "state_check.py", fmus["paper"], "--json", tmp_path / "s.json")
    r = json.loads((tmp_path / "s.json").read_text())
    assert r["host_alive"]
    rb = r["rollback"]
    assert rb["identical"] and rb["max_abs_difference"] == 0.0
    assert rb["identical_serialised"] and rb["tip_deflection_at_2s"] > 1e-3
    s = r["side_by_side"]
    assert s["max_abs_difference_to_alone"] == 0.0  # instances do not share state
    assert s["max_abs_difference_to_in_process"] <= 1e-4 * s["peak_in_process"]
    assert abs(s["tip_changed"][-1] - s["tip_default"][-1]) > 1e-3  # K_f = 2 bends further than K_f = 3
    assert r["reset"]["identical"]
    e = r["errors"]
    assert e["invalid_parameter"]["step_status"] == 2 and e["invalid_parameter"]["kept_value"] == 3.0
    # phs_blocks' binary answers a refusal from the refused call itself (fmi2Error)
    assert e["invalid_parameter"]["set_status"] == 3 and e["corrected_parameter"]["set_zero_status"] == 3
    assert e["nan_input"]["set_status"] == 3 and e["parameter_while_stepping"]["set_status"] == 3
    refusals = e["refusals"]
    assert (refusals["nan_parameter_status"], refusals["bad_blob_status"], refusals["step_status"]) == (3, 3, 0)
    assert any("E = nan is not finite" in m for m in refusals["messages"])
    assert any("cannot read a serialised FMU state" in m for m in refusals["messages"])
    assert any("K_f = -1 must be positive" in m for m in e["invalid_parameter"]["messages"])
    assert e["corrected_parameter"]["step_status"] == 0
    assert (e["nan_input"]["step_status"], e["nan_input"]["retry_status"]) == (2, 0)
    assert any("u_H = nan is not finite" in m for m in e["nan_input"]["messages"])
    assert e["parameter_while_stepping"]["step_status"] == 2 and e["parameter_while_stepping"]["value"] == 2.66e7
    assert any("fixed parameter" in m for m in e["parameter_while_stepping"]["messages"])
    f = e["solver_failure"]
    assert (f["step_status"], f["next_step_status"], f["after_set_state_status"]) == (2, 2, 0)
    assert any("failed" in m for m in f["messages"])


SIDE_BY_SIDE = """
import json, sys
import numpy as np
from fmpy import extract, read_model_description
from hosts import fmpy_instance
paths, out = sys.argv[1:3], sys.argv[3]
fmus = []
for k, path in enumerate(paths):
    md = read_model_description(path)
    fmu = fmpy_instance(extract(path), md, f"fmu{k}")
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu.setupExperiment(startTime=0.0); fmu.enterInitializationMode(); fmu.exitInitializationMode()
    fmus.append((fmu, vr, []))
inputs = [lambda t: {"u_H": 1000.0 * (t >= 0.5 - 1e-9)},
          lambda t: {"u_A": 800.0 * (t >= 0.2 - 1e-9), "u_B": 600.0 * (0.1 - 1e-9 <= t < 0.6 - 1e-9)}]
for k in range(100):
    t = 0.01 * k
    for (fmu, vr, rows), u in zip(fmus, inputs):
        for name, value in u(t).items():
            fmu.setReal([vr[name]], [value])
        fmu.doStep(t, 0.01)
        rows.append(fmu.getReal([vr["tip_deflection"]])[0])
json.dump([rows for _, _, rows in fmus], open(out, "w"))
"""


def test_fmus_of_two_scenarios_run_side_by_side_in_one_process(fmus, tmp_path):
    run("-c", SIDE_BY_SIDE, fmus["paper"], fmus["irregular"], tmp_path / "out.json")
    paper_tip, irregular_tip = json.loads((tmp_path / "out.json").read_text())
    for tip, scenario in ((paper_tip, pb.load_scenario(PAPER_SCENARIO)), (irregular_tip,
                                                                          pb.load_scenario(fmus["irregular_yaml"]))):
        ref = scenario.replace(simulation=replace(scenario.simulation, t_end=1.0, output_interval=0.01)).simulate()
        expected = ref["tip_deflection"][1:]
        assert np.max(np.abs(expected)) > 1e-3
        assert np.max(np.abs(np.array(tip) - expected)) <= 1e-4 * np.max(np.abs(expected))


ONE_AND_ALL = """
import json, sys
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from hosts import fmpy_instance
md = read_model_description(sys.argv[1])
messages = []
fmu = fmpy_instance(extract(sys.argv[1]), md, "one", logger=lambda i, s, m: messages.append(m))
vr = {v.name: v.valueReference for v in md.modelVariables}
outputs = [v.name for v in md.modelVariables if v.causality == "output"]
fmu.setupExperiment(startTime=0.0); fmu.enterInitializationMode(); fmu.exitInitializationMode()
worst = 0.0
for k in range(80):
    fmu.doStep(0.01 * k, 0.01)
    alone = {name: fmu.getReal([vr[name]])[0] for name in ("tip_deflection", "theta_1", "E_supplied", "H")}
    together = dict(zip(outputs, fmu.getReal([vr[n] for n in outputs])))
    worst = max(worst, max(abs(alone[n] - together[n]) for n in alone))
try:
    fmu.getReal([10 ** 6])
    bad = "no error"
except FMICallException as err:
    bad = str(err)
fmu.doStep(0.8, 0.01)
json.dump({"worst": worst, "bad": bad, "after": fmu.getReal([vr["tip_deflection"]])[0], "tip": together["tip_deflection"],
           "messages": messages}, open(sys.argv[2], "w"))
"""


def test_one_output_read_alone_equals_the_same_read_with_all_of_them(fmus, tmp_path):
    """A master recording one output per step takes a shorter path through the FMU: its value is
    the one a read of every output gives, exactly; a read of an unknown variable is an error the
    instance survives."""
    run("-c", ONE_AND_ALL, fmus["paper"], tmp_path / "out.json")
    r = json.loads((tmp_path / "out.json").read_text())
    assert r["worst"] == 0.0 and abs(r["tip"]) > 1e-3
    assert r["bad"] != "no error"
    assert any("1000000" in m for m in r["messages"])
    assert abs(r["after"]) > 1e-3


def test_libcosim_matches_the_in_process_simulation(fmus, tmp_path):
    pytest.importorskip("libcosimpy")
    run(HARNESS / "libcosim.py", "--fmu", fmus["paper"], "--t-end", "2", "--json", tmp_path / "c.json")
    r = json.loads((tmp_path / "c.json").read_text())
    assert r["samples"] == 200 and abs(r["last_time"] - 2.0) < 1e-9
    d = r["differences"]
    assert d["tip_deflection"]["peak"] > 9e-3
    assert d["tip_deflection"]["max_abs"] <= 1e-4 * d["tip_deflection"]["peak"]
    for name in ("tip_velocity", "V_1", "H", "E_supplied"):
        assert d[name]["relative"] <= 1e-4, name


def test_closed_loop_in_libcosim_follows_the_reference(fmus, tmp_path):
    """Actuator + PI controller FMUs from an OspSystemStructure.xml: the tip follows the 4 mm
    step, the voltage stays in the amplifier's range, and anti-windup recovers from the
    unreachable 7 mm at once (without it the integral holds u at 1 kV long after)."""
    pytest.importorskip("libcosimpy")
    results = {}
    for case, flags in (("anti_windup", []), ("none", ["--no-anti-windup"])):
        out = tmp_path / case
        run(HARNESS / "pi_loop.py", "--fmus", fmus["folder"], "--out", out, "--t-end", "6.5",
            "--json", out / "m.json", *flags, *(["--no-plot"] if case == "none" else []))
        results[case] = json.loads((out / "m.json").read_text())
    m = results["anti_windup"]
    structure = ET.parse(tmp_path / "anti_windup" / "OspSystemStructure.xml").getroot()
    assert len(structure.findall(".//{*}VariableConnection")) == 2
    assert (tmp_path / "anti_windup" / "closed_loop.png").stat().st_size > 10_000
    assert m["samples"] == 650 and 0.0 <= m["u_min"] and m["u_max"] <= 1000.0
    first, high, low = m["plateaus"]
    assert first["relative_error_at_end"] < 0.025 and first["settling_time_2pct"] < 3.0
    assert high["u_min_on_plateau"] > 850 and high["u_max_on_plateau"] == 1000.0  # saturated, 7 mm unreachable
    assert high["tip_at_end"] < 6e-3
    assert low["relative_error_at_end"] < 0.02 and low["settling_time_2pct"] < 1.5
    windup = results["none"]["plateaus"][2]
    assert windup["relative_error_at_end"] > 0.1 and windup["u_min_on_plateau"] == 1000.0
    # the same system from the SSP 1.0 package: schema-valid, gains bound, the same run
    from fmpy.ssp.ssd import read_ssd

    out = tmp_path / "ssp"
    run(HARNESS / "pi_loop.py", "--fmus", fmus["folder"], "--out", out, "--t-end", "2", "--system", "ssp",
        "--no-plot")
    ssd = read_ssd(str(tmp_path / "anti_windup" / "closed_loop.ssp"), validate=True)
    controller = next(e for e in ssd.system.elements if e.name == "controller")
    bound = {p.name: float(p.value) for b in controller.parameterBindings for s in b.parameterValues
             for p in s.parameters}
    assert bound == {"Kp": 1.0e5, "Ki": 6.0e5, "Kt": 6.0, "u_min": 0.0, "u_max": 1000.0}
    osp_rows = (tmp_path / "anti_windup" / "closed_loop.csv").read_text().splitlines()
    ssp_rows = (out / "closed_loop.csv").read_text().splitlines()
    assert len(ssp_rows) == 201 and ssp_rows == osp_rows[:201]


def test_fmu_runs_in_a_python_without_phs_blocks(fmus, bare_python, tmp_path_factory):
    """A plain venv with only the FMU's requirements.txt (and fmpy, the host) installed."""
    from conftest import bare_environment

    folder = tmp_path_factory.mktemp("bare")
    python = bare_python
    with zipfile.ZipFile(fmus["paper"]) as z:
        (folder / "requirements.txt").write_bytes(z.read("resources/requirements.txt"))
    pip = [str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check"]
    clean = bare_environment()
    done = subprocess.run(pip + ["-r", str(folder / "requirements.txt")], capture_output=True, text=True, env=clean,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    script = (
        "import json, sys\n"
        "import numpy as np\n"
        "try:\n    import phs_blocks\n    sys.exit('phs_blocks is importable')\nexcept ImportError:\n    pass\n"
        "from fmpy import simulate_fmu\n"
        "u = np.array([(0.0, 0.0), (0.5, 0.0), (0.5, 1000.0), (1.5, 1000.0)], dtype=[('time', float), ('u_H', float)])\n"
        "r = simulate_fmu(sys.argv[1], stop_time=1.5, output_interval=0.01, input=u, output=['tip_deflection'])\n"
        "json.dump({'time': r['time'].tolist(), 'tip': r['tip_deflection'].tolist()}, open(sys.argv[2], 'w'))\n"
    )
    out = folder / "out.json"
    done = subprocess.run([str(python), "-c", script, str(fmus["paper"]), str(out)], capture_output=True, text=True,
                          env=clean, cwd=folder, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    r = json.loads(out.read_text())
    sc = pb.load_scenario(PAPER_SCENARIO)
    ref = sc.replace(simulation=replace(sc.simulation, t_end=1.5, output_interval=0.01)).simulate()
    index = np.searchsorted(r["time"], ref.time + 1e-12, side="right") - 1
    tip = np.array(r["tip"])[index]
    peak = np.max(np.abs(ref["tip_deflection"]))
    assert peak > 5e-3 and np.max(np.abs(tip - ref["tip_deflection"])) <= 1e-4 * peak


def test_fmu_runs_in_a_c_host_ten_times_without_crashing(fmus, tmp_path):
    """A host that is not a Python program: phs_blocks' binary opens libpython itself (no
    LD_PRELOAD); ten instantiations in one process, then the binary is unloaded and main
    returns: where pythonfmu's binary finalises Python and aborts the process."""
    import shutil
    import sysconfig

    library = Path(sysconfig.get_config_var("LIBDIR")) / sysconfig.get_config_var("LDLIBRARY")
    if shutil.which("cc") is None or library.suffix != ".so" or not library.exists():
        pytest.skip("needs a C compiler and a shared libpython")
    run(HARNESS / "c_host.py", fmus["paper"], "--runs", "10", "--json", tmp_path / "c.json")
    r = json.loads((tmp_path / "c.json").read_text())
    assert r["returncode"] == 0, r["stderr"]  # no crash at unload or re-instantiation (10 in one process)
    assert r["steps"] == 150 * 10 and r["peak"] > 5e-3
    assert all(d is not None and d <= 1e-4 * r["peak"] for d in r["max_abs_differences"])
    if fmus["fmi3"].exists():  # the FMI 3.0 FMU in the FMI 3.0 C host, as often
        run(HARNESS / "c_host.py", fmus["fmi3"], "--runs", "10", "--json", tmp_path / "c3.json")
        r3 = json.loads((tmp_path / "c3.json").read_text())
        assert r3["returncode"] == 0, r3["stderr"]
        assert r3["steps"] == 1500 and r3["max_abs_differences"] == r["max_abs_differences"]


FMPY_AS_IT_COMES = """
import json, sys
from fmpy import simulate_fmu
out = {}
for case, start in (("scenario", {}), ("zero", {"use_scenario_inputs": False})):
    r = simulate_fmu(sys.argv[1], start_values=start, output=["tip_deflection", "u_H", "Q_1", "E_supplied", "H"])
    out[case] = {name: r[name].tolist() for name in r.dtype.names}
json.dump(out, open(sys.argv[2], "w"))
"""


def test_fmpy_simulate_without_inputs_reproduces_the_scenario(fmus, tmp_path):
    """No input file, no start values: the FMU runs its scenario's own 1 kV pulse and matches
    the in-process simulation to 1e-6 of the peak; with use_scenario_inputs off nothing moves."""
    run("-c", FMPY_AS_IT_COMES, fmus["paper"], tmp_path / "out.json")
    out = json.loads((tmp_path / "out.json").read_text())
    sc = pb.load_scenario(PAPER_SCENARIO)
    reference = sc.simulate()
    fmu = out["scenario"]
    assert np.allclose(fmu["time"], reference.time, rtol=0, atol=1e-9)
    assert np.max(fmu["u_H"]) == 1000.0 and fmu["u_H"][0] == 0.0
    for name in ("tip_deflection", "Q_1", "E_supplied", "H"):
        ref = np.asarray(reference[name])
        peak = np.max(np.abs(ref))
        assert peak > 0 and np.max(np.abs(np.array(fmu[name]) - ref)) <= 1e-6 * peak, name
    assert np.max(np.abs(out["zero"]["tip_deflection"])) == 0.0 and np.max(out["zero"]["u_H"]) == 0.0


def test_fmu_documents_its_inputs_name_and_bounds(fmus):
    sc = pb.load_scenario(PAPER_SCENARIO)
    with zipfile.ZipFile(fmus["paper"]) as z:
        rows = [line.split(",") for line in z.read("documentation/inputs.csv").decode().splitlines()]
    assert rows[0] == ["time", "u_H", "tip_force"]
    u = [(float(t), float(v)) for t, v, _ in rows[1:]]
    assert u == [(0.0, 0.0), (0.5, 0.0), (0.5, 1000.0), (6.0, 1000.0), (6.0, 0.0), (10.0, 0.0)]  # the pulse
    root = model_description(fmus["paper"])
    assert root.get("modelName") == sc.name != root.find("CoSimulation").get("modelIdentifier")
    variables = {sv.get("name"): sv for sv in root.find("ModelVariables")}
    assert variables["K_f"][0].get("min") == "0" and float(variables["K_f"][0].get("nominal")) == 3.0
    assert variables["E_dissipated"][0].get("min") == "0.0"
    use = variables["use_scenario_inputs"]
    assert use.get("causality") == "parameter" and use[0].tag == "Boolean" and use[0].get("start") == "true"


def test_fmu_ships_only_what_the_slave_imports(fmus):
    with zipfile.ZipFile(fmus["paper"]) as z:
        names = [n for n in z.namelist() if n.startswith("resources/phs_blocks_")]
    modules = {n.split("/", 2)[2] for n in names}
    assert {"fmu/slave.py", "simulate/stepper.py", "scenario/parse.py", "core/system.py"} <= modules
    assert not {"cli.py", "run_figures.py", "run_files.py", "identify/__init__.py", "fmu/command.py",
                "fmu/controller_slave.py", "fmu/controller_build.py"} & modules
    import shutil

    if shutil.which("cc"):  # built here with phs_blocks' binary, its bridge beside the resources
        binary = model_description(fmus["paper"]).find("VendorAnnotations/Tool/Provenance").get("binary")
        assert binary.startswith("phs_blocks fmi2_python.c")
        with zipfile.ZipFile(fmus["paper"]) as z:
            assert {"resources/phs_fmi_bridge.py", "resources/libpython.txt"} <= set(z.namelist())


def test_a_missing_requirement_is_named_with_logging_off(fmus, tmp_path):
    """The C host instantiates with loggingOn = false: the FMU still says which package it lacks."""
    import shutil

    if shutil.which("cc") is None:
        pytest.skip("needs a C compiler")
    from fmpy import extract

    from fmu_harness.hosts import compile_c_host, run_c_host

    unzipdir = Path(extract(str(fmus["paper"]), unzipdir=tmp_path / "fmu"))
    slave = unzipdir / "resources" / ((unzipdir / "resources" / "slavemodule.txt").read_text().strip() + ".py")
    slave.write_text("import phs_no_such_package  # a requirement the host lacks\n" + slave.read_text())
    host = compile_c_host(HARNESS / "c_host" / "fmu_host.c", tmp_path / "fmu_host")
    done = run_c_host(host, unzipdir, t_end=0.1, runs=1, timeout=120)
    assert done.returncode == 1 and "fmi2Instantiate failed" in done.stderr
    assert "has no package 'phs_no_such_package'" in done.stderr and "requirements.txt" in done.stderr


FMI3_RUN = """
import json, sys
import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Slave
fmi2, fmi3, out = sys.argv[1:4]
names = ["tip_deflection", "Q_1", "V_6", "H", "E_supplied"]
a = simulate_fmu(fmi2, output=names)
b = simulate_fmu(fmi3, output=names)
result = {"relative": {n: float(np.max(np.abs(a[n] - b[n])) / np.max(np.abs(a[n]))) for n in names},
          "peak": float(np.max(b["tip_deflection"])), "rows": [len(a), len(b)]}
md = read_model_description(fmi3)
vr = {v.name: v.valueReference for v in md.modelVariables}
fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(fmi3), modelIdentifier=md.coSimulation.modelIdentifier,
                instanceName="state")
fmu.instantiate()
fmu.enterInitializationMode(startTime=0.0)
fmu.exitInitializationMode()
def run(t0, t1):
    rows = []
    for k in range(round((t1 - t0) / 0.01)):
        t = t0 + 0.01 * k
        fmu.setFloat64([vr["u_H"]], [1000.0 if t >= 0.1 - 1e-12 else 0.0])
        fmu.doStep(t, 0.01)
        rows.append(fmu.getFloat64([vr["tip_deflection"], vr["Q_1"]]))
    return np.array(rows)
run(0.0, 0.5)
state = fmu.getFMUState()
blob = fmu.serializeFMUState(state)
first = run(0.5, 1.0)
fmu.setFMUState(state)
again = run(0.5, 1.0)
fmu.setFMUState(fmu.deserializeFMUState(blob))
restored = run(0.5, 1.0)
result["rollback"] = [float(np.max(np.abs(first - again))), float(np.max(np.abs(first - restored)))]
result["tip_at_1s"] = float(first[-1, 0])
fmu.terminate()
fmu.freeInstance()
json.dump(result, open(out, "w"))
"""


def test_fmi3_fmu_is_valid_matches_fmi2_and_restores_its_state(fmus, tmp_path):
    pytest.importorskip("pythonfmu3")
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(fmus["fmi3"])) == []
    root = model_description(fmus["fmi3"])
    assert root.get("fmiVersion") == "3.0" and root.get("modelName") == "paper-6-chambers-pulse"
    variables = {v.get("name"): v for v in root.find("ModelVariables")}
    assert variables["tip_deflection"].tag == "Float64" and variables["tip_deflection"].get("unit") == "m"
    assert variables["u_H"].get("unit") == "V" and variables["time"].get("causality") == "independent"
    assert {u.get("name") for u in root.find("UnitDefinitions")} >= {"m", "V", "N", "J", "Pa"}
    cs = root.find("CoSimulation").attrib
    assert cs["canGetAndSetFMUState"] == cs["canSerializeFMUState"] == "true"
    run("-c", FMI3_RUN, fmus["paper"], fmus["fmi3"], tmp_path / "r.json")
    r = json.loads((tmp_path / "r.json").read_text())
    assert r["rows"] == [1001, 1001] and r["peak"] > 9e-3  # as it comes: the scenario's pulse
    assert all(d <= 1e-9 for d in r["relative"].values()), r["relative"]
    assert r["rollback"] == [0.0, 0.0] and r["tip_at_1s"] > 1e-3


@pytest.mark.parametrize("script, args, expected", [
    ("tests/fmu_harness/pi_loop.py", ["--t-end", "-1"], "--t-end -1"),
    ("tests/fmu_harness/pi_loop.py", ["--fmus", "/no/such/folder"], "no /no/such/folder/actuator.fmu"),
    ("tests/fmu_harness/ida_pbc_loop.py", ["--t-end", "-1"], "--t-end -1"),
    ("tests/fmu_harness/ida_pbc_loop.py", ["--scenario", "/no/such.yaml"], "--scenario /no/such.yaml"),
])
def test_fmu_harness_scripts_answer_bad_arguments_in_one_line(script, args, expected, tmp_path):
    done = subprocess.run([sys.executable, str(ROOT / script), *args], capture_output=True, text=True, env=ENV,
                          cwd=tmp_path, timeout=120)
    assert done.returncode == 2 and done.stdout == ""
    assert len(done.stderr.strip().splitlines()) == 1 and expected in done.stderr
    assert list(tmp_path.iterdir()) == []


def test_without_a_compiler_the_fmu_gets_pythonfmus_binary(tmp_path):
    """No C compiler on PATH: the build still works, says so in one line, and records which
    binary the FMU has; --binary phs_blocks then fails cleanly."""
    env = {k: v for k, v in ENV.items() if k != "CC"}
    env["PATH"] = str(tmp_path / "empty")
    done = subprocess.run([sys.executable, "-m", "phs_blocks.cli", "fmu", "build", "--python", "-o", str(tmp_path / "a.fmu")],
                          capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "no C compiler found" in done.stderr and len(done.stderr.strip().splitlines()) == 1
    provenance = model_description(tmp_path / "a.fmu").find("VendorAnnotations/Tool/Provenance").attrib
    assert provenance["binary"].startswith("pythonfmu ")
    with zipfile.ZipFile(tmp_path / "a.fmu") as z:
        assert "resources/phs_fmi_bridge.py" not in z.namelist()
    done = subprocess.run([sys.executable, "-m", "phs_blocks.cli", "fmu", "build", "--python", "--binary", "phs_blocks", "-o",
                           str(tmp_path / "b.fmu")], capture_output=True, text=True, env=env, timeout=300)
    assert done.returncode == 2 and "needs Linux x86-64 and a C compiler" in done.stderr
    assert not (tmp_path / "b.fmu").exists()


def test_the_fmu_carries_the_c_engine_and_says_so_when_it_is_missing(fmus, tmp_path):
    """The FMU ships the engine's one library (plain C, loaded through ctypes by any CPython) and
    declares it; where it is missing (here: removed from the FMU) the FMU does not fall back to
    anything slower: instantiating it fails, and the log names what is missing."""
    with zipfile.ZipFile(fmus["paper"]) as z:
        libraries = [n for n in z.namelist() if n.startswith("resources/phs_blocks_") and n.endswith(".so")]
    assert [n.split("/", 2)[2] for n in libraries] == ["engine/libphs_engine.so"]
    declared = model_description(fmus["paper"]).find("VendorAnnotations/Tool/Provenance").get("compiled_engine")
    assert "engine/libphs_engine.so" in declared and "any CPython 3" in declared
    stripped = tmp_path / "no_engine.fmu"
    with zipfile.ZipFile(fmus["paper"]) as zin, zipfile.ZipFile(stripped, "w", zipfile.ZIP_DEFLATED) as zout:
        for item in zin.infolist():
            if item.filename not in libraries:
                zout.writestr(item, zin.read(item))
    from fmpy import simulate_fmu

    messages = []
    with pytest.raises(Exception):
        simulate_fmu(str(stripped), stop_time=0.1, output_interval=0.01,
                     logger=lambda c, name, status, category, message: messages.append(message.decode()),
                     debug_logging=False)
    assert any("C engine is not built" in m for m in messages), messages


def test_fmu_of_a_geometrically_exact_scenario_outputs_the_tip_position(tmp_path):
    """The curl scenario (shortened) with a tip moment: tip_x, tip_y, the angles across the
    chambers and the tip moment's conjugate output equal the in-process run."""
    from phs_blocks.scenario import shipped_scenario

    data = load_yaml_text(shipped_scenario("paper-6-chambers-curl").read_text())
    data["simulation"] = dict(data["simulation"], t_end=0.6, output_interval=0.01)
    data["inputs"]["tip_moment"] = {"kind": "step", "amplitude": 2e-6, "t_on": 0.1}
    path = tmp_path / "curl.yaml"
    path.write_text(dump_yaml(data))
    run("-m", "phs_blocks.cli", "fmu", "build", "--python", path, "-o", tmp_path / "curl.fmu")
    interface_names = {v.get("name") for v in model_description(tmp_path / "curl.fmu").iter("ScalarVariable")}
    assert {"tip_x", "tip_y", "tip_moment", "tip_angular_velocity"} <= interface_names
    run(HARNESS / "simulate_fmpy.py", path, "--fmu", tmp_path / "curl.fmu", "--out", tmp_path, "--no-plot",
        "--json", tmp_path / "r.json")
    d = json.loads((tmp_path / "r.json").read_text())["differences"]
    for name in ("tip_x", "tip_y", "theta_3", "tip_angular_velocity"):
        assert d[name]["max_abs"] <= 1e-4 * d[name]["peak"], name
    assert d["tip_x"]["peak"] > 0.1  # the free end's position, from the clamp


INFINITE_STEP = """
import json, sys, time
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from hosts import fmpy_instance
path, out = sys.argv[1:3]
md = read_model_description(path)
messages = []
fmu = fmpy_instance(extract(path), md, "inf", lambda who, status, text: messages.append(text))
vr = {v.name: v.valueReference for v in md.modelVariables}
fmu.setupExperiment(startTime=0.0); fmu.enterInitializationMode(); fmu.exitInitializationMode()
def status(call):
    try:
        call()
        return 0
    except FMICallException as err:
        return int(err.status)
start = time.perf_counter()
infinite = status(lambda: fmu.doStep(0.0, float("inf")))
elapsed = time.perf_counter() - start
fmu.setReal([vr["u_H"]], [1000.0])
after = status(lambda: fmu.doStep(0.0, 0.01))
json.dump(dict(infinite=infinite, elapsed=elapsed, after=after, messages=messages,
               tip=fmu.getReal([vr["tip_deflection"]])[0]), open(out, "w"))
"""


def test_an_infinite_communication_step_is_discarded_at_once(fmus, tmp_path):
    script = tmp_path / "infinite.py"
    script.write_text(INFINITE_STEP)
    run(script, fmus["paper"], tmp_path / "inf.json")
    r = json.loads((tmp_path / "inf.json").read_text())
    assert r["infinite"] == 2 and r["elapsed"] < 1.0  # fmi2Discard, at once
    assert any("not finite" in m for m in r["messages"])
    assert r["after"] == 0 and r["tip"] > 0  # a finite step afterwards runs
