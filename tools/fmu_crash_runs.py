"""Crash count: run the actuator FMU many times in several hosts, each run its own process.

    python tools/fmu_crash_runs.py [--runs 50] [--fmus DIR] [--binary phs_blocks pythonfmu]
                                   [--fmusim PATH] [--json OUT.json]

For each FMU binary asked for (phs_blocks' own, and pythonfmu's / pythonfmu3's to compare),
builds ``actuator.fmu`` and ``tip_controller.fmu`` (``fmus/build_fmus.py``) and the FMI 3.0
``actuator3.fmu`` (or takes them from ``--fmus DIR/<binary>/``) and runs, ``--runs`` times
each, one process per run:

* ``c_host`` (``c_host3``): ``fmus/c_host/fmu_host.c`` (``fmu_host3.c``), a C program, two
  instantiations one after the other, then it unloads the binary and returns from main;
* ``fmpy`` (``fmpy3``): ``fmpy simulate`` of the FMU as it comes (its scenario's inputs), 1 s;
* ``closed_loop``: ``tools/fmu_closed_loop.py --t-end 1`` (actuator + controller in libcosim);
* ``fmusim``: the Reference-FMUs' ``fmusim`` at PATH, when given (FMI 2.0 and 3.0).

A run counts as a crash when its process ends by a signal or with an abort (status 134), or
fails in any other way (listed). Prints a table of crashes per host and binary.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BINARIES = ("phs_blocks", "pythonfmu")


class Parser(argparse.ArgumentParser):
    """Bad arguments: one line on stderr, exit status 2."""

    def error(self, message: str) -> None:
        self.exit(2, f"{self.prog}: {message}\n")


def build(folder: Path, binary: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for command in ([str(ROOT / "fmus" / "build_fmus.py"), "--out", str(folder), "--binary", binary, "--kind",
                     "python"],
                    ["-m", "phs_blocks.cli", "fmu", "build", "--python", "--fmi-version", "3", "--binary", binary, "-o",
                     str(folder / "actuator3.fmu")]):
        done = subprocess.run([sys.executable, *command], capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise RuntimeError(f"building the {binary} FMUs failed: {done.stderr.strip()[-400:]}")
    return folder


def outcome(code: int) -> str:
    """'ok', 'crash' (a signal, or abort()'s 134) or 'failed'."""
    if code == 0:
        return "ok"
    return "crash" if code < 0 or code in (134, 139) else "failed"


def hosts(fmus: Path, binary: str, work: Path, fmusim: str | None) -> dict[str, callable]:
    """Host name -> a function running one run and returning (returncode, stderr tail)."""
    import os

    from fmpy import extract

    from phs_blocks.fmu.hosts import compile_c_host, libpython, run_c_host

    import sysconfig

    paths = sysconfig.get_paths()  # a C host's Python finds the requirements here
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(dict.fromkeys([paths["purelib"], paths["platlib"]])))
    if binary == "pythonfmu":  # its binary needs libpython preloaded in a C host
        env["LD_PRELOAD"] = libpython()

    runs = {}
    for version, name in ((2, "actuator.fmu"), (3, "actuator3.fmu")):
        actuator = fmus / name
        suffix = "" if version == 2 else "3"
        host = compile_c_host(ROOT / "fmus" / "c_host" / f"fmu_host{suffix}.c", work / f"fmu_host{suffix}")
        unzipdir = Path(extract(str(actuator), unzipdir=work / f"actuator{suffix}_{binary}"))

        def c_host(host=host, unzipdir=unzipdir):
            done = run_c_host(host, unzipdir, t_end=0.6, runs=2, preload=binary == "pythonfmu", timeout=300)
            return done.returncode, done.stderr

        def fmpy(actuator=actuator):
            script = "import sys; from fmpy.cli import main; sys.argv[0] = 'fmpy'; main()"
            done = subprocess.run([sys.executable, "-c", script, "simulate", str(actuator), "--stop-time", "1",
                                   "--output-file", str(work / "fmpy.csv")], capture_output=True, text=True,
                                  timeout=300, check=False)
            return done.returncode, done.stderr

        runs[f"c_host{suffix}"], runs[f"fmpy{suffix}"] = c_host, fmpy

    def closed_loop():
        done = subprocess.run([sys.executable, str(ROOT / "tools" / "fmu_closed_loop.py"), "--fmus", str(fmus),
                               "--out", str(work / "closed_loop"), "--t-end", "1", "--no-plot"],
                              capture_output=True, text=True, timeout=300, check=False)
        return done.returncode, done.stderr

    runs["closed_loop"] = closed_loop
    if fmusim:
        for name in ("actuator.fmu", "actuator3.fmu"):
            def fmusim_run(actuator=fmus / name):
                done = subprocess.run([fmusim, "--interface-type", "cs", "--stop-time", "1", "--output-file",
                                       str(work / "fmusim.csv"), str(actuator)], capture_output=True, text=True,
                                      env=env, timeout=300, check=False)
                return done.returncode, done.stderr

            runs["fmusim" if name == "actuator.fmu" else "fmusim3"] = fmusim_run
    return runs


def main(argv: list[str] | None = None) -> int:
    parser = Parser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--runs", type=int, default=50, help="runs per host and binary (default 50)")
    parser.add_argument("--binary", nargs="+", choices=BINARIES, default=list(BINARIES),
                        help="FMU binaries to try (default: both)")
    parser.add_argument("--fmus", help="folder with <binary>/actuator.fmu and <binary>/tip_controller.fmu")
    parser.add_argument("--fmusim", help="the Reference-FMUs' fmusim program, to run it as a host too")
    parser.add_argument("--hosts", nargs="+", help="run only these hosts (default: all)")
    parser.add_argument("--json", help="also write the counts here")
    args = parser.parse_args(argv)
    if args.runs < 1:
        parser.error(f"--runs {args.runs}: give at least 1")
    if args.fmusim and not Path(args.fmusim).is_file():
        parser.error(f"--fmusim {args.fmusim}: no such program")
    if args.fmus and not Path(args.fmus).is_dir():
        parser.error(f"--fmus {args.fmus}: no such folder")
    sys.path.insert(0, str(ROOT))
    counts: dict[str, dict[str, dict]] = {}
    with tempfile.TemporaryDirectory(prefix="fmu_crash_runs_") as tmp:
        for binary in args.binary:
            fmus = Path(args.fmus) / binary if args.fmus else build(Path(tmp) / binary, binary)
            work = Path(tmp) / f"work_{binary}"
            work.mkdir()
            for name, run in hosts(fmus, binary, work, args.fmusim).items():
                if args.hosts and name not in args.hosts:
                    continue
                tally = {"ok": 0, "crash": 0, "failed": 0, "seconds": 0.0, "examples": []}
                start = time.perf_counter()
                for _ in range(args.runs):
                    code, stderr = run()
                    kind = outcome(code)
                    tally[kind] += 1
                    if kind != "ok" and len(tally["examples"]) < 3:
                        tally["examples"].append(f"status {code}: {stderr.strip()[-200:]}")
                tally["seconds"] = time.perf_counter() - start
                counts.setdefault(binary, {})[name] = tally
                print(f"{binary:<11} {name:<12} {args.runs} runs: {tally['crash']} crashed, {tally['failed']} "
                      f"failed otherwise, {tally['ok']} ok ({tally['seconds']:.0f} s)", flush=True)
                for example in tally["examples"]:
                    print(f"{'':<25}{example.splitlines()[-1] if example else example}")
    if args.json:
        Path(args.json).write_text(json.dumps({"runs": args.runs, "counts": counts}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
