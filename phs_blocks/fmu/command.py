"""``phs-blocks fmu build [SCENARIO] [-o FILE.fmu] [--standalone | --python] [--controller [pi|ida_pbc] | --actuator]``."""

from __future__ import annotations

import argparse
import zipfile


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the ``fmu`` command to the ``phs-blocks`` parser."""
    fmu = subparsers.add_parser("fmu", help="export scenarios as FMI 2.0 or 3.0 co-simulation FMUs")
    sub = fmu.add_subparsers(dest="fmu_command", required=True)
    p = sub.add_parser(
        "build", help="build the FMU of a scenario (standalone: C, no Python on the host, whenever the model "
                      "qualifies, else Python-hosted), or of its controller",
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="examples:\n  phs-blocks fmu build -o actuator.fmu\n"
               "  phs-blocks fmu build paper-6-chambers-tip-control --controller -o ida_pbc_controller.fmu\n"
               "  phs-blocks fmu build --controller pi -o tip_controller.fmu")
    p.add_argument("scenario", nargs="?", help="scenario YAML (default: the shipped paper scenario)")
    p.add_argument("-o", "--output", help="FMU file to write (default: ./<scenario name>.fmu)")
    p.add_argument("--controller", nargs="?", const="section", choices=("section", "pi", "ida_pbc"), metavar="KIND",
                   help="build the scenario's controller instead of its actuator: the kind of its controller "
                        "section, or pi / ida_pbc (pi without a section: the default gains)")
    p.add_argument("--actuator", action="store_true",
                   help="build the actuator of a scenario with a controller section, without its controller "
                        "(build the controller with --controller; connect both in the co-simulation)")
    p.add_argument("--binary", choices=("auto", "phs_blocks", "pythonfmu"), default="auto",
                   help="the FMU's binary: phs_blocks' own, compiled now (auto: when a C compiler is found), "
                        "or pythonfmu's prebuilt one")
    p.add_argument("--fmi-version", type=int, choices=(2, 3), default=2,
                   help="FMI 2.0 (default) or 3.0")
    kind = p.add_mutually_exclusive_group()
    kind.add_argument("--standalone", dest="kind", action="store_const", const="standalone",
                      help="insist on a standalone FMU (the C engine inside, no Python on the host); fails with "
                           "the reason when the model does not qualify")
    kind.add_argument("--python", dest="kind", action="store_const", const="python",
                      help="a Python-hosted FMU (pythonfmu or pythonfmu3; the host needs Python)")
    p.set_defaults(kind="auto")
    p.set_defaults(func=cmd_build)


def cmd_build(args: argparse.Namespace) -> int:
    """Build the FMU and print what it holds."""
    from ..core.errors import PhsBlocksError
    from ..scenario import load_scenario, shipped_scenario
    from .build import build_fmu
    from .interface import fmu_interface

    scenario = load_scenario(args.scenario if args.scenario else shipped_scenario())
    if args.actuator and args.controller:
        raise PhsBlocksError("give --actuator or --controller: each builds one FMU of the pair", "--actuator")
    if args.actuator:
        if scenario.controller is None:
            raise PhsBlocksError("the scenario has no controller section: build it without --actuator",
                                 "--actuator")
    if args.controller:
        from .controller_build import build_controller_fmu

        if args.fmi_version != 2:
            raise PhsBlocksError("controller FMUs are FMI 2.0", "--fmi-version")
        kind = None if args.controller == "section" else args.controller
        path = build_controller_fmu(scenario, args.output or f"{kind or 'controller'}.fmu", kind=kind,
                                    binary=args.binary)
        print(f"wrote {path}: the {kind or scenario.controller.kind} controller of scenario {scenario.name}")
        return 0
    path = build_fmu(scenario, args.output, binary=args.binary, fmi_version=args.fmi_version, kind=args.kind,
                     actuator=args.actuator)
    interface = fmu_interface(scenario, scenario.build())
    with zipfile.ZipFile(path) as z:
        standalone = "resources/phs_model.bin" in z.namelist()
        platforms = sorted({n.split("/")[1] for n in z.namelist() if n.startswith("binaries/") and n.count("/") == 2})
    kind = "standalone (no Python on the host)" if standalone else "Python-hosted"
    print(f"wrote {path}, {kind}, binaries {', '.join(platforms)}: scenario {scenario.name} "
          f"(sha256 {scenario.digest()[:12]}), "
          f"{len(interface.inputs)} inputs ({', '.join(v.name for v in interface.inputs)}), "
          f"{len(interface.outputs)} outputs, {len(interface.parameters)} parameters"
          + (f"; carries your modules {', '.join(sorted(scenario.user_modules()))}" if scenario.user_modules() else ""))
    return 0
