"""Build recipe of the FMUs: the actuator of a scenario and the tip-position controller.

    python fmus/build_fmus.py [--scenario SCENARIO] [--out DIR] [--ida-pbc SCENARIO]

writes ``DIR/actuator.fmu`` (``phs-blocks fmu build``; default scenario: the shipped paper one),
``DIR/ida_pbc_controller.fmu`` with ``--ida-pbc SCENARIO`` (the IDA-PBC law of that scenario's
``controller`` section, ``fmus/ida_pbc_controller.py``) and ``DIR/tip_controller.fmu`` (``fmus/tip_controller.py`` through pythonfmu, with units and
the ModelStructure completed so that validators accept it). Built FMUs are build outputs: do
not commit them. Load them in another process than the one that built them.
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))  # run from a checkout without installing


class Parser(argparse.ArgumentParser):
    """Bad arguments: one line on stderr, exit status 2."""

    def error(self, message: str) -> None:
        self.exit(2, f"{self.prog}: {message}\n")


def build_controller(output: Path, binary: str = "auto") -> Path:
    """Build ``fmus/tip_controller.py`` into the FMU ``output`` (with phs_blocks' binary when
    a C compiler is found, as ``phs-blocks fmu build`` does)."""
    from pythonfmu import FmuBuilder

    from phs_blocks.fmu.build import finish_fmu, native_binary

    sys.path.insert(0, str(HERE))
    try:
        from tip_controller import UNITS
    finally:
        sys.path.remove(str(HERE))
    with tempfile.TemporaryDirectory() as tmp:
        built = FmuBuilder.build_FMU(HERE / "tip_controller.py", dest=Path(tmp) / "tip_controller.fmu")
        native = native_binary(Path(tmp), binary)
        annotations = {"source": "fmus/tip_controller.py", "binary": native.description if native else "pythonfmu"}
        finish_fmu(Path(built), output, "TipController", UNITS, annotations, {}, native=native)
    return output


def build_ida_pbc(scenario: Path, output: Path, binary: str = "auto") -> Path:
    """Build ``fmus/ida_pbc_controller.py`` with the law of ``scenario``'s ``controller`` section
    (``resources/law.json``) into the FMU ``output``. The FMU carries the parts of phs_blocks
    the law uses, under a private name (as the actuator FMU does), so the host's Python needs
    only what ``resources/requirements.txt`` lists."""
    import json
    import shutil

    from pythonfmu import FmuBuilder

    import phs_blocks as pb
    from phs_blocks.fmu.build import (REQUIREMENTS_FILE, code_digest, finish_fmu, native_binary, package_files,
                                      package_name, requirements)
    from phs_blocks.scenario.controller import law_data

    sys.path.insert(0, str(HERE))
    try:
        from ida_pbc_controller import LAW_FILE, LAW_MODULE, units
    finally:
        sys.path.remove(str(HERE))
    law = law_data(pb.load_scenario(scenario))
    root = Path(pb.__file__).resolve().parent
    files = package_files(root, LAW_MODULE)
    law["package"] = package = package_name(code_digest(root, files))
    with tempfile.TemporaryDirectory() as tmp:
        stage = Path(tmp) / "stage"
        for f in files:
            (stage / package / f).parent.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(root / f, stage / package / f)
        law_file = stage / LAW_FILE
        law_file.write_text(json.dumps(law))
        reqs = requirements(root, files)
        (stage / REQUIREMENTS_FILE).write_text(
            "# Python packages the host's interpreter needs for this FMU (phs_blocks is inside it)\n"
            + "".join(f"{r}\n" for r in reqs), encoding="utf-8")
        built = FmuBuilder.build_FMU(HERE / "ida_pbc_controller.py", dest=Path(tmp) / "ida_pbc_controller.fmu",
                                     project_files=[law_file, stage / package, stage / REQUIREMENTS_FILE])
        native = native_binary(Path(tmp), binary)
        annotations = {"source": "fmus/ida_pbc_controller.py", "scenario": str(scenario),
                       "binary": native.description if native else "pythonfmu", "requirements": " ".join(reqs)}
        finish_fmu(Path(built), output, "IdaPbcTipController", units(law), annotations, {}, native=native)
    return output


def main(argv: list[str] | None = None) -> int:
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--scenario", help="scenario of the actuator (default: the shipped paper scenario)")
    parser.add_argument("--out", default="build/fmus", help="output folder (default: build/fmus)")
    parser.add_argument("--controller-only", action="store_true", help="build only tip_controller.fmu")
    parser.add_argument("--ida-pbc", metavar="SCENARIO",
                        help="also build ida_pbc_controller.fmu from this scenario's controller section")
    parser.add_argument("--kind", choices=("auto", "standalone", "python"), default="auto",
                        help="the actuator FMU: standalone (C, no Python on the host) when it qualifies (auto), or "
                             "insist on either kind")
    parser.add_argument("--binary", choices=("auto", "phs_blocks", "pythonfmu"), default="auto",
                        help="the FMUs' binary (see phs-blocks fmu build --help)")
    args = parser.parse_args(argv)
    if args.scenario and not Path(args.scenario).is_file():
        parser.error(f"--scenario {args.scenario}: no such file")
    if args.ida_pbc and not Path(args.ida_pbc).is_file():
        parser.error(f"--ida-pbc {args.ida_pbc}: no such file")
    if Path(args.out).exists() and not Path(args.out).is_dir():
        parser.error(f"--out {args.out}: not a folder")
    import phs_blocks as pb
    from phs_blocks.cli import shipped_scenario
    from phs_blocks.fmu import build_fmu

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    written = [build_controller(out / "tip_controller.fmu", args.binary)]
    if args.ida_pbc:
        written.append(build_ida_pbc(Path(args.ida_pbc), out / "ida_pbc_controller.fmu", args.binary))
    if not args.controller_only:
        written.insert(0, build_fmu(pb.load_scenario(args.scenario or shipped_scenario()), out / "actuator.fmu",
                                    binary=args.binary, kind=args.kind))
    print("wrote " + " and ".join(str(p) for p in written))
    return 0


if __name__ == "__main__":
    sys.exit(main())
