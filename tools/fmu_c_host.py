"""Run an actuator FMU from a C program (a host that is not Python) and compare with in-process.

    python tools/fmu_c_host.py FILE.fmu [--t-end 1.5] [--json OUT.json]

Compiles ``fmus/c_host/fmu_host.c`` with the system C compiler (``cc``), then runs it with
pythonfmu's requirement for such hosts met: libpython preloaded (``LD_PRELOAD``) and the
site-packages of this interpreter on ``PYTHONPATH`` (where numpy, scipy, ... are installed).
The C program steps the FMU with u_H = 1 kV from 0.5 s on; its tip deflection is compared with
the in-process simulation of the same input.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import sysconfig
import tempfile
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
STEP, T_ON, VALUE = 0.01, 0.5, 1000.0


def libpython() -> str:
    """The shared libpython of this interpreter: what a non-Python host must preload."""
    return os.path.join(sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LDLIBRARY"))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("fmu")
    parser.add_argument("--t-end", type=float, default=1.5)
    parser.add_argument("--json", help="also write the comparison here")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from fmpy import extract, read_model_description

    import phs_blocks as pb
    from phs_blocks.scenario.yaml_io import load_yaml_text
    from phs_blocks.simulate import Pulse

    md = read_model_description(args.fmu)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    with tempfile.TemporaryDirectory() as tmp:
        host = Path(tmp) / "fmu_host"
        subprocess.run(["cc", "-O2", "-o", str(host), str(ROOT / "fmus" / "c_host" / "fmu_host.c"), "-ldl"],
                       check=True)
        unzipdir = Path(extract(args.fmu, unzipdir=Path(tmp) / "fmu"))
        binary = unzipdir / "binaries" / "linux64" / f"{md.coSimulation.modelIdentifier}.so"
        paths = sysconfig.get_paths()
        env = dict(os.environ, LD_PRELOAD=libpython(),
                   PYTHONPATH=os.pathsep.join(dict.fromkeys([paths["purelib"], paths["platlib"]])))
        done = subprocess.run([str(host), str(binary), (unzipdir / "resources").as_uri(), md.guid,
                               str(vr["u_H"]), str(vr["tip_deflection"]), str(VALUE), str(T_ON),
                               str(args.t_end), str(STEP)], capture_output=True, text=True, env=env, timeout=600,
                              check=False)
        if done.returncode != 0:
            print(done.stderr, file=sys.stderr)
            return done.returncode
        rows = np.array([[float(v) for v in line.split()] for line in done.stdout.splitlines()])
        scenario = pb.Scenario.from_dict(load_yaml_text((unzipdir / "resources" / "scenario.yaml").read_text()))
    scenario = scenario.replace(inputs=(("u_H", Pulse(VALUE, T_ON, 1e9)),),
                                simulation=replace(scenario.simulation, t_end=args.t_end, output_interval=STEP))
    ref = scenario.simulate()["tip_deflection"][1:]
    diff = float(np.max(np.abs(rows[:, 1] - ref)))
    peak = float(np.max(np.abs(ref)))
    print(f"C host (LD_PRELOAD={libpython()}): {len(rows)} steps; tip deflection vs in-process: "
          f"max |diff| {diff:.3e} m, peak {peak * 1e3:.4f} mm ({diff / peak:.2e} of it)")
    if args.json:
        Path(args.json).write_text(json.dumps({"steps": len(rows), "max_abs_difference": diff, "peak": peak,
                                               "libpython": libpython()}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
