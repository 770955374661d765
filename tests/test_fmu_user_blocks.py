"""FMUs of models with the user's own blocks (issue 12, item 4): a YAML scenario with ``blocks:``
built by ``phs-blocks fmu build``, an Interconnection built by ``pb.build_fmu``; both built in a
subprocess and run in a fresh venv without phs_blocks or the user's module, against the
in-process simulation; the module's source carried with its imports rewritten; clean errors for
modules an FMU cannot carry."""

from __future__ import annotations

import json
import re
import subprocess
import sys
import textwrap
import zipfile
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from conftest import ROOT, bare_environment, fmutool_check
from reference_hasel import PAPER_BEAM

import phs_blocks as pb
from phs_blocks.core.errors import PhsBlocksError
from phs_blocks.fmu.user_code import collect, module_path, rewrite_imports

pytest.importorskip("pythonfmu")
pytest.importorskip("fmpy")

pytestmark = [pytest.mark.fmu, pytest.mark.xdist_group("fmu_and_bare_venv")]  # conftest.FMU_GROUP


MODULE = "issue12_fmu_springs"  # a single-file module next to the scenario
PACKAGE = "issue12_fmu_pkg"  # a package, for the Interconnection
ENV_ROOT = str(ROOT)
K, C, K_SET = 2e-4, 1e-6, 5e-4

SPRINGS = '''
"""docs/python.md's torsional spring-damper (energy k psi^2 / 2, damping c through its port)."""
from dataclasses import dataclass

import numpy as np
import phs_blocks as pb
from phs_blocks.core import Block


@dataclass(frozen=True)
class TorsionalSpringDamper(Block):
    k: float
    c: float

    def __post_init__(self):
        if not self.k > 0:
            raise ValueError("k must be positive")

    def states(self):
        return ()

    def references(self):
        return (pb.Reference("psi", "rad"),)

    def ports(self):
        return (pb.Port("node", ("torque", "N m"), ("angular velocity", "rad/s"), "flow",
                        required=True, resistance=self.c),)

    def stiffness(self):
        return np.array([[self.k]])
'''

PACKAGE_INIT = "from .springs import TorsionalSpringDamper\n"
PACKAGE_MATRICES = "import numpy as np\n\n\ndef one_by_one(k):\n    return np.array([[k]])\n"
PACKAGE_SPRINGS = SPRINGS.replace("import numpy as np\n", "from . import _matrices\n"
                                  f"from {PACKAGE}._matrices import one_by_one\n").replace(
    "np.array([[self.k]])", "one_by_one(self.k) + 0 * _matrices.one_by_one(self.k)")

NODES = [0.0, 0.01, 0.015, 0.02, 0.03, 0.04]
PULSE = {"kind": "pulse", "amplitude": 1000.0, "t_on": 0.05, "t_off": 0.3}


def scenario_text(blocks: bool) -> str:
    text = f'''
name: fmu-spring-on-a-short-strip
beam:
  length: 0.04
  area: {PAPER_BEAM["A"]}
  inertia: {PAPER_BEAM["I"]}
  density: {PAPER_BEAM["rho"]}
  youngs_modulus: {PAPER_BEAM["E"]}
  rayleigh: {{a_M: {PAPER_BEAM["a_M"]}, a_K: {PAPER_BEAM["a_K"]}}}
  nodes: {NODES}
chambers:
  - {{start: 0.0, eta: 0.8}}
inputs:
  u_H: {{kind: pulse, amplitude: 1000.0, t_on: 0.05, t_off: 0.3}}
simulation: {{t_end: 0.5, output_interval: 0.005, rtol: 1.0e-10}}
'''
    if blocks:
        text += f'''
blocks:
  spring: {{class: "{MODULE}:TorsionalSpringDamper", k: {K}, c: {C}}}
connections:
  - ["spring.node", "beam.torque[4]"]
  - ["spring.psi", "beam.psi[4]"]
'''
    return text


OUTPUTS = ["beam.v[5]", "beam.p_psi[4]", "y_u_H", "H", "E_supplied"]

BUILD_ASSEMBLY = f'''
import json, sys, time
import phs_blocks as pb
from {PACKAGE} import TorsionalSpringDamper

model = pb.load_scenario(sys.argv[1]).interconnection()
model.add("spring", TorsionalSpringDamper(k={K}, c={C}))
model.connect("spring.node", "beam.torque[4]")
model.connect("spring.psi", "beam.psi[4]")
t = time.perf_counter()
pb.build_fmu(model, sys.argv[2], inputs={{"u_H": {PULSE!r}}}, outputs={OUTPUTS!r}, t_end=0.5,
             output_interval=0.005, rtol=1e-10, kind="python")
print(json.dumps({{"seconds": time.perf_counter() - t}}))
'''

RUN_BARE = '''
import json, sys
for name in ("phs_blocks", sys.argv[3], sys.argv[4]):
    try:
        __import__(name)
        sys.exit(f"{name} is importable")
    except ImportError:
        pass
from fmpy import simulate_fmu
out = {}
for case, start in (("as built", {}), ("k set", json.loads(sys.argv[5]))):
    r = simulate_fmu(sys.argv[1], start_values=start, output=json.loads(sys.argv[6]))
    out[case] = {n: r[n].tolist() for n in r.dtype.names}
json.dump(out, open(sys.argv[2], "w"))
'''


def run(args, cwd: Path, pythonpath: list[Path]) -> subprocess.CompletedProcess:
    env = dict(bare_environment(), PYTHONPATH=":".join([ENV_ROOT, *map(str, pythonpath)]))
    return subprocess.run([sys.executable, *map(str, args)], capture_output=True, text=True, env=env, cwd=cwd,
                          timeout=300)


@pytest.fixture(scope="module")
def folder(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("fmu_user_blocks")
    (path / f"{MODULE}.py").write_text(SPRINGS)
    (path / "spring.yaml").write_text(scenario_text(True))
    (path / "plain.yaml").write_text(scenario_text(False))
    (path / "lib" / PACKAGE).mkdir(parents=True)
    (path / "lib" / PACKAGE / "__init__.py").write_text(PACKAGE_INIT)
    (path / "lib" / PACKAGE / "_matrices.py").write_text(PACKAGE_MATRICES)
    (path / "lib" / PACKAGE / "springs.py").write_text(PACKAGE_SPRINGS)
    return path


@pytest.fixture(scope="module")
def built(folder) -> dict[str, Path]:
    """Both FMUs, each built in a process of its own (the CLI; a script calling pb.build_fmu)."""
    done = run(["-m", "phs_blocks.cli", "fmu", "build", "--python", "spring.yaml", "-o", "spring.fmu"], folder, [])
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip().endswith(f"carries your modules {MODULE}")
    done = run(["-c", BUILD_ASSEMBLY, folder / "plain.yaml", folder / "assembly.fmu"], folder, [folder / "lib"])
    assert done.returncode == 0, done.stderr
    other = folder / "v2"  # the same module name, another source: its spring is twice as stiff
    other.mkdir()
    (other / f"{MODULE}.py").write_text(SPRINGS.replace("np.array([[self.k]])", "np.array([[2 * self.k]])"))
    (other / "spring.yaml").write_text(scenario_text(True))
    done = run(["-m", "phs_blocks.cli", "fmu", "build", "--python", "spring.yaml", "-o", "spring2.fmu"], other, [])
    assert done.returncode == 0, done.stderr
    return {"scenario": folder / "spring.fmu", "assembly": folder / "assembly.fmu", "v2": other / "spring2.fmu"}


def run_bare(python: Path, fmu: Path, tmp_path: Path, start: dict, outputs: list[str]) -> dict:
    with zipfile.ZipFile(fmu) as z:
        (tmp_path / "requirements.txt").write_bytes(z.read("resources/requirements.txt"))
    pip = [str(python), "-m", "pip", "install", "-q", "--disable-pip-version-check", "-r",
           str(tmp_path / "requirements.txt")]
    done = subprocess.run(pip, capture_output=True, text=True, env=bare_environment(), timeout=600)
    assert done.returncode == 0, done.stderr
    done = subprocess.run([str(python), "-c", RUN_BARE, str(fmu), str(tmp_path / "out.json"), MODULE, PACKAGE,
                           json.dumps(start), json.dumps(outputs)], capture_output=True, text=True,
                          env=bare_environment(), cwd=tmp_path, timeout=300)
    assert done.returncode == 0, done.stdout + done.stderr
    return json.loads((tmp_path / "out.json").read_text())


def relative_error(fmu: dict, reference, name: str) -> float:
    ref = np.asarray(reference[name])
    assert np.allclose(fmu["time"], reference.time, rtol=0, atol=1e-9)
    return float(np.max(np.abs(np.asarray(fmu[name]) - ref)) / np.max(np.abs(ref)))


def test_scenario_fmu_runs_without_phs_blocks_or_the_module_and_matches(built, folder, bare_python, tmp_path):
    """The YAML scenario's FMU, run in a bare venv, as built and with ``spring.k`` set, matches
    the in-process runs of the scenario and of ``with_values(spring.k=...)`` to 1e-6 of the peak;
    the spring matters (setting k moves the tip by far more than that)."""
    names = ["tip_deflection", "theta_1", "H", "E_supplied"]
    out = run_bare(bare_python, built["scenario"], tmp_path, {"spring.k": K_SET}, names)
    scenario = pb.load_scenario(folder / "spring.yaml")
    references = {"as built": scenario.simulate(), "k set": scenario.with_values({"spring.k": K_SET}).simulate()}
    for case, reference in references.items():
        for name in names:
            assert relative_error(out[case], reference, name) <= 1e-6, (case, name)
    tip = [np.asarray(r["tip_deflection"]) for r in references.values()]
    assert np.max(np.abs(tip[0] - tip[1])) > 0.05 * np.max(np.abs(tip[0]))


def test_interconnection_fmu_runs_without_phs_blocks_or_the_package_and_matches(built, folder, bare_python,
                                                                               tmp_path, monkeypatch):
    """``pb.build_fmu`` of an Interconnection with a block from the user's package: its inputs
    (tip_force left out: held at 0), the outputs asked for (a momentum as a momentum) and the
    block's parameters; matches ``pb.simulate`` of the same model to 1e-6 of the peak."""
    out = run_bare(bare_python, built["assembly"], tmp_path, {"spring.k": K_SET}, OUTPUTS)
    monkeypatch.syspath_prepend(str(folder / "lib"))
    from issue12_fmu_pkg import TorsionalSpringDamper

    def model(k):
        m = pb.load_scenario(folder / "plain.yaml").interconnection()
        m.add("spring", TorsionalSpringDamper(k=k, c=C))
        m.connect("spring.node", "beam.torque[4]")
        m.connect("spring.psi", "beam.psi[4]")
        return m

    for case, k in (("as built", K), ("k set", K_SET)):
        reference = pb.simulate(model(k), {"u_H": PULSE}, 0.5, output_interval=0.005, rtol=1e-10)
        for name in OUTPUTS:
            assert relative_error(out[case], reference, name) <= 1e-6, (case, name)
    root = ET.fromstring(zipfile.ZipFile(built["assembly"]).read("modelDescription.xml"))
    variables = {sv.get("name"): sv for sv in root.find("ModelVariables")}
    assert [n for n, sv in variables.items() if sv.get("causality") == "input"] == ["u_H"]
    assert [n for n, sv in variables.items() if sv.get("causality") == "output"] == OUTPUTS
    assert variables["beam.p_psi[4]"][0].get("unit") == "kg.m^2/s"  # a momentum: kg m^2/s
    assert {"spring.k", "spring.c", "beam.E"} <= set(variables)
    assert root.get("description").startswith("Port-Hamiltonian interconnection")


TWO_IN_ONE = """
import json, sys
from fmpy import simulate_fmu
first, second, k = sys.argv[1], sys.argv[2], float(sys.argv[4])
runs = [simulate_fmu(first, start_values={"spring.k": 2 * k}, output=["tip_deflection"]),
        simulate_fmu(second, start_values={"spring.k": k}, output=["tip_deflection"]),
        simulate_fmu(first, output=["tip_deflection"])]
json.dump([r["tip_deflection"].tolist() for r in runs], open(sys.argv[3], "w"))
"""


def test_two_fmus_with_different_versions_of_a_module_run_in_one_process(built, folder, tmp_path):
    """One host process (with the real phs_blocks importable) runs the FMU of my module and the FMU
    of a changed copy of it (same module name, stiffness 2 k): each runs its own code."""
    done = run(["-c", TWO_IN_ONE, built["scenario"], built["v2"], tmp_path / "out.json", K], tmp_path, [])
    assert done.returncode == 0, done.stderr
    doubled, changed_code, as_built = (np.array(r) for r in json.loads((tmp_path / "out.json").read_text()))
    scenario = pb.load_scenario(folder / "spring.yaml")
    for tip, reference in ((doubled, scenario.with_values({"spring.k": 2 * K})), (changed_code, scenario.with_values(
            {"spring.k": 2 * K})), (as_built, scenario)):
        ref = np.asarray(reference.simulate()["tip_deflection"])
        assert np.max(np.abs(tip - ref)) <= 1e-6 * np.max(np.abs(ref))
    assert np.max(np.abs(as_built - doubled)) > 0.05 * np.max(np.abs(as_built))


def test_the_fmu_carries_the_module_with_its_imports_pointed_at_its_own_copy(built):
    with zipfile.ZipFile(built["scenario"]) as z:
        names = z.namelist()
        carried = [n for n in names if n.startswith("resources/phs_user_")]
        assert len(carried) == 1 and carried[0].endswith(f"_{MODULE}.py")
        source = z.read(carried[0]).decode()
        package = next(n.split("/")[1] for n in names if n.startswith("resources/phs_blocks_"))
        scenario = z.read("resources/scenario.yaml").decode()
        root = ET.fromstring(z.read("modelDescription.xml"))
    assert f"import {package} as pb\n" in source and f"from {package}.core import Block\n" in source
    assert not re.search(r"\bphs_blocks\b(?!_)", source) and f"resources/{MODULE}.py" not in names
    private = carried[0].split("/")[1][:-3]
    assert f"class: '{private}:TorsionalSpringDamper'" in scenario
    variables = {sv.get("name"): sv for sv in root.find("ModelVariables")}
    k = variables["spring.k"]
    assert k.get("causality") == "parameter" and k.get("variability") == "fixed"
    assert float(k[0].get("start")) == K and k[0].get("min") is None and "TorsionalSpringDamper" in k.get("description")
    assert float(variables["spring.c"][0].get("start")) == C
    provenance = root.find("VendorAnnotations/Tool/Provenance")
    assert provenance.get("user_modules") == f"{MODULE}={private}"
    with zipfile.ZipFile(built["assembly"]) as z:
        files = sorted(n.split("/", 2)[2] for n in z.namelist() if n.startswith("resources/phs_user_"))
        source = z.read(next(n for n in z.namelist() if n.endswith("/springs.py"))).decode()
    assert files == ["__init__.py", "_matrices.py", "springs.py"]
    private = next(n for n in zipfile.ZipFile(built["assembly"]).namelist() if "phs_user_" in n).split("/")[1]
    assert f"from {private}._matrices import one_by_one\n" in source and "from . import _matrices\n" in source


def test_import_rewriting_changes_only_import_statements():
    source = textwrap.dedent('''\
        """import phs_blocks in a docstring stays."""
        import os, phs_blocks.core  # a comment: import phs_blocks
        import phs_blocks
        import phs_blocks as pb
        from phs_blocks.core import (Block,
                                     Port)
        from phs_blocks_extra import thing
        from my_helpers.sub import f


        def g():
            import my_helpers
            return "import phs_blocks", my_helpers
        ''')
    out = rewrite_imports(source, {"phs_blocks": "P", "my_helpers": "phs_user_0123456789_my_helpers"})
    assert out == textwrap.dedent('''\
        """import phs_blocks in a docstring stays."""
        import os, P.core, P as phs_blocks  # a comment: import phs_blocks
        import P as phs_blocks
        import P as pb
        from P.core import Block, Port
        from phs_blocks_extra import thing
        from phs_user_0123456789_my_helpers.sub import f


        def g():
            import phs_user_0123456789_my_helpers as my_helpers
            return "import phs_blocks", my_helpers
        ''')


def test_modules_an_fmu_cannot_carry_are_named(tmp_path):
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    (tmp_path / "a" / "blocks_x.py").write_text("import numpy\n\n\ndef f():\n    import issue12_no_such_package\n")
    with pytest.raises(PhsBlocksError) as err:
        collect({"blocks_x": tmp_path / "a" / "blocks_x.py"})
    assert err.value.path == f"{tmp_path / 'a' / 'blocks_x.py'}:5"
    assert "'issue12_no_such_package'" in err.value.message and "cannot find module" in err.value.message
    guarded = "try:\n    import issue12_no_such_package\nexcept ImportError:\n    pass\n"
    (tmp_path / "b" / "blocks_x.py").write_text(guarded)
    code = collect({"blocks_x": tmp_path / "b" / "blocks_x.py"})
    assert [m.name for m in code.modules] == ["blocks_x"] and code.requirements == ()
    (tmp_path / "a" / "blocks_x.py").write_text("import numpy\n")
    first, second = collect({"blocks_x": tmp_path / "a" / "blocks_x.py"}), code
    assert first.names["blocks_x"] != second.names["blocks_x"]  # same name, other source: other module
    with pytest.raises(PhsBlocksError, match="has no source file"):
        module_path("sys")
    compiled = next((n for n in ("_ctypes", "_decimal", "_csv", "_json", "array")
                     if (s := __import__("importlib.util").util.find_spec(n)) and s.origin
                     and s.origin.endswith(".so")), None)
    if compiled:
        with pytest.raises(PhsBlocksError, match="compiled module"):
            module_path(compiled)


def test_cli_refuses_a_module_it_cannot_carry_in_one_line(folder, tmp_path):
    (tmp_path / "bad_blocks_issue12.py").write_text(SPRINGS + "\n\ndef later():\n    import issue12_no_such_package\n")
    (tmp_path / "bad.yaml").write_text(scenario_text(True).replace(MODULE, "bad_blocks_issue12"))
    done = run(["-m", "phs_blocks.cli", "fmu", "build", "--python", "bad.yaml", "-o", "bad.fmu"], tmp_path, [])
    assert done.returncode == 2 and not (tmp_path / "bad.fmu").exists()
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "bad_blocks_issue12.py:" in lines[0] and "issue12_no_such_package" in lines[0]


def test_a_block_defined_in_the_script_is_refused(tmp_path):
    script = SPRINGS + textwrap.dedent(f'''
        model = pb.load_scenario({str(tmp_path / "plain.yaml")!r}).interconnection()
        model.add("spring", TorsionalSpringDamper(k=1e-4, c=1e-6))
        model.connect("spring.node", "beam.torque[4]")
        model.connect("spring.psi", "beam.psi[4]")
        try:
            pb.build_fmu(model, {str(tmp_path / "x.fmu")!r}, kind="python")
        except pb.PhsBlocksError as err:
            print(err)
        ''')
    (tmp_path / "plain.yaml").write_text(scenario_text(False))
    done = run(["-c", script], tmp_path, [])
    assert done.returncode == 0, done.stderr
    assert "__main__" in done.stdout and "module of their own" in done.stdout and not (tmp_path / "x.fmu").exists()


def test_build_fmu_names_unknown_inputs_and_outputs(folder, monkeypatch):
    model = pb.load_scenario(folder / "plain.yaml").interconnection()
    with pytest.raises(PhsBlocksError, match="no input 'u_h'; did you mean 'u_H'"):
        pb.build_fmu(model, folder / "x.fmu", inputs=["u_h"])
    with pytest.raises(PhsBlocksError, match="no output 'beam.v\\[99\\]'"):
        pb.build_fmu(model, folder / "x.fmu", outputs=["beam.v[99]"])
    with pytest.raises(PhsBlocksError, match="only for an Interconnection"):
        pb.build_fmu(pb.load_scenario(folder / "plain.yaml"), folder / "x.fmu", inputs=["u_H"])
    assert not (folder / "x.fmu").exists()


@pytest.mark.parametrize("name", ["scenario", "assembly"])
def test_validators_report_no_problem(built, name):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(built[name])) == []
    returncode, text = fmutool_check(built[name])
    assert returncode == 0 and "No semantic error against the FMI-2 standard" in text and "ERROR" not in text, text


def test_a_value_the_block_refuses_fails_initialisation_with_its_message(built, tmp_path):
    """spring.k = -1: refused by the user's block (its __post_init__) when the FMU initialises."""
    script = """
import sys
from fmpy import simulate_fmu
messages = []
try:
    simulate_fmu(sys.argv[1], start_values={"spring.k": -1.0}, debug_logging=True,
                 logger=lambda *args: messages.append(args[-1].decode() if isinstance(args[-1], bytes) else str(args[-1])))
except Exception as err:
    messages.append(f"raised {err}")
print("\\n".join(messages))
"""
    done = run(["-c", script, built["scenario"]], tmp_path, [])
    assert done.returncode == 0, done.stderr
    assert "k must be positive" in done.stdout and "blocks.spring" in done.stdout, done.stdout


BASE_SPRING = '''
from dataclasses import dataclass
import numpy as np
import phs_blocks as pb


@dataclass(frozen=True)
class BaseSpring(pb.Block):
    """A spring k from a beam node to a base whose velocity is an input: delta' = v_node - v_base."""
    k: float

    def states(self):
        return (pb.State("delta", "m", description="elongation"),)

    def ports(self):
        return (pb.Port("node", ("force", "N"), ("velocity", "m/s"), "flow", required=True),
                pb.Port("base", ("force", "N"), ("velocity", "m/s"), "flow"))

    def stiffness(self):
        return [[self.k]]

    def port_vector(self, port):
        return np.array([1.0 if port == "node" else -1.0])
'''

RUN_EXPOSED = """
import json, sys
from fmpy import read_model_description, simulate_fmu
names = ["tip_deflection", "spring.delta", "y_v_base", "E_supplied"]
r = simulate_fmu(sys.argv[1], output=names)
md = {v.name: [v.causality, v.unit, v.description] for v in read_model_description(sys.argv[1]).modelVariables}
json.dump({"run": {n: r[n].tolist() for n in ["time"] + names}, "variables": md}, open(sys.argv[2], "w"))
"""


def test_an_exposed_port_of_a_user_block_is_an_fmu_input(tmp_path):
    """``expose: {spring.base: v_base}``: the FMU input v_base (m/s) follows the scenario's pulse,
    its conjugate output y_v_base (N) and the block's state spring.delta (m) match in-process."""
    (tmp_path / "issue12_base_spring.py").write_text(BASE_SPRING)
    text = scenario_text(False).replace("inputs:\n", "inputs:\n  v_base: {kind: pulse, amplitude: 0.01, t_on: 0.1, "
                                        "t_off: 0.2}\n")
    text += '''
blocks:
  spring: {class: "issue12_base_spring:BaseSpring", k: 0.05}
connections:
  - ["spring.node", "beam.force[4]"]
expose: {spring.base: v_base}
'''
    (tmp_path / "base.yaml").write_text(text)
    done = run(["-m", "phs_blocks.cli", "fmu", "build", "--python", "base.yaml", "-o", "base.fmu"], tmp_path, [])
    assert done.returncode == 0, done.stderr
    done = run(["-c", RUN_EXPOSED, tmp_path / "base.fmu", tmp_path / "out.json"], tmp_path.parent, [])
    assert done.returncode == 0, done.stderr
    out = json.loads((tmp_path / "out.json").read_text())
    variables = out["variables"]
    assert variables["v_base"][:2] == ["input", "m/s"] and "spring.base" in variables["v_base"][2]
    assert variables["y_v_base"][:2] == ["output", "N"] and variables["spring.delta"][:2] == ["output", "m"]
    assert variables["v_base_nominal"][:2] == ["parameter", "m/s"] and variables["spring.k"][0] == "parameter"
    reference = pb.load_scenario(tmp_path / "base.yaml").simulate()
    for name in ("tip_deflection", "spring.delta", "y_v_base", "E_supplied"):
        assert relative_error(out["run"], reference, name) <= 1e-6, name


def test_the_fmus_scenario_names_every_module_class_by_the_fmus_own_copy(folder):
    from phs_blocks.fmu.build import fmu_scenario_dict, scenario_modules

    text = (folder / "spring.yaml").read_text().replace("connections:", "  tip: {class: \"phs_blocks:PointMass\", "
                                                        "m: 1.0e-4}\nconnections:")
    text += '  - [tip.p, "beam.p_v[tip]"]\n'
    (folder / "with_tip.yaml").write_text(text)
    scenario = pb.load_scenario(folder / "with_tip.yaml")
    modules = scenario_modules(scenario)
    assert modules == {MODULE: folder / f"{MODULE}.py"}
    code = collect(modules, "phs_blocks_0123456789")
    data = fmu_scenario_dict(scenario, code, "phs_blocks_0123456789")
    private = code.names[MODULE]
    assert private.startswith("phs_user_") and private.endswith(f"_{MODULE}") and private != collect(modules).names[MODULE]
    assert data["blocks"]["spring"]["class"] == f"{private}:TorsionalSpringDamper"
    assert data["blocks"]["tip"]["class"] == "phs_blocks_0123456789.blocks.attachments:PointMass"


def test_a_module_that_does_not_load_from_what_the_fmu_carries_is_refused(tmp_path):
    """A module reading a file next to it imports in the user's process, but not from the FMU."""
    reads = 'from pathlib import Path\nK0 = float((Path(__file__).parent / "issue12_k.txt").read_text())\n'
    (tmp_path / "issue12_reads_a_file.py").write_text(reads + SPRINGS)
    (tmp_path / "issue12_k.txt").write_text("2e-4")
    (tmp_path / "reads.yaml").write_text(scenario_text(True).replace(MODULE, "issue12_reads_a_file"))
    assert pb.load_scenario(tmp_path / "reads.yaml").blocks[0].block_class().__name__ == "TorsionalSpringDamper"
    done = run(["-m", "phs_blocks.cli", "fmu", "build", "--python", "reads.yaml", "-o", "reads.fmu"], tmp_path, [])
    assert done.returncode == 2 and not (tmp_path / "reads.fmu").exists()
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and "does not load from what the FMU carries" in lines[0] and "issue12_k.txt" in lines[0]


FMI2_AND_3 = """
import json, sys
from fmpy import simulate_fmu
runs = [simulate_fmu(path, start_values={"spring.k": float(sys.argv[4])}, output=["tip_deflection"])
        for path in sys.argv[1:3]]
json.dump([r["tip_deflection"].tolist() for r in runs], open(sys.argv[3], "w"))
"""


def test_fmi3_and_fmi2_fmus_of_one_scenario_run_side_by_side(built, folder, tmp_path):
    """Their copies of phs_blocks differ (slave vs slave3), so must their copies of the module:
    one process runs both, each with its own, and both match in-process."""
    pytest.importorskip("pythonfmu3")
    done = run(["-m", "phs_blocks.cli", "fmu", "build", "--python", "spring.yaml", "--fmi-version", "3", "-o", tmp_path / "s3.fmu"],
               folder, [])
    assert done.returncode == 0, done.stderr
    done = run(["-c", FMI2_AND_3, tmp_path / "s3.fmu", built["scenario"], tmp_path / "out.json", K_SET], tmp_path, [])
    assert done.returncode == 0, done.stderr
    reference = np.asarray(pb.load_scenario(folder / "spring.yaml").with_values({"spring.k": K_SET}).simulate()[
        "tip_deflection"])
    for tip in json.loads((tmp_path / "out.json").read_text()):
        assert np.max(np.abs(np.array(tip) - reference)) <= 1e-6 * np.max(np.abs(reference))
