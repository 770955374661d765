"""Crash count: run the actuator FMU many times in several hosts, each run its own process.

    python tools/fmu_crash_runs.py [--runs 50] [--fmus DIR] [--binary phs_blocks pythonfmu]
                                   [--fmusim PATH] [--json OUT.json]

For each FMU binary asked for (phs_blocks' own, and pythonfmu's / pythonfmu3's to compare),
builds ``actuator.fmu`` and ``tip_controller.fmu`` (``phs-blocks fmu build [--controller pi]``) and the FMI 3.0
``actuator3.fmu`` (or takes them from ``--fmus DIR/<binary>/``) and runs, ``--runs`` times
each, one process per run:

* ``c_host`` (``c_host3``): ``tests/fmu_harness/c_host/fmu_host.c`` (``fmu_host3.c``), a C program, two
  instantiations one after the other, then it unloads the binary and returns from main;
* ``fmpy`` (``fmpy3``): ``fmpy simulate`` of the FMU as it comes (its scenario's inputs), 1 s;
* ``closed_loop``: ``tests/fmu_harness/pi_loop.py --t-end 1`` (actuator + controller in libcosim);
* ``fmusim``: the Reference-FMUs' ``fmusim`` at PATH, when given (FMI 2.0 and 3.0).

The ``standalone`` binary (the C engine inside, no Python; ``phs-blocks fmu build --standalone``,
FMI 2.0 and 3.0) runs in C hosts only, one process per run: ``c_host`` / ``c_host3``
(``tests/c/fmu_host.c``: two instantiations, each 10 s at 10 ms on the scenario's inputs, a call
on the freed handle, then unloading), ``wine_c_host`` / ``wine_c_host3`` (the same host and the
FMU's win64 binary, built with mingw-w64 and run under wine, when both are installed), and with
``--fmusim`` ``fmusim`` / ``fmusim3`` (10 s) and ``fmusim_state`` / ``fmusim3_state``: to 5 s
saving the state (``--final-fmu-state-file``), then a new process restoring it
(``--initial-fmu-state-file``) to 10 s; a run whose tip deflection differs from the
uninterrupted run's by more than 1e-9 of the peak counts as failed.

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
#: The FMU hosts and harness scripts of the test suite, which this script runs too.
HARNESS = ROOT / "tests" / "fmu_harness"
BINARIES = ("standalone", "phs_blocks", "pythonfmu")


class Parser(argparse.ArgumentParser):
    """Bad arguments: one line on stderr, exit status 2."""

    def error(self, message: str) -> None:
        self.exit(2, f"{self.prog}: {message}\n")


def build(folder: Path, binary: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    if binary == "standalone":
        for version, name in ((2, "actuator.fmu"), (3, "actuator3.fmu")):
            done = subprocess.run([sys.executable, "-m", "phs_blocks.cli", "fmu", "build", "--standalone",
                                   "--fmi-version", str(version), "-o", str(folder / name)], capture_output=True,
                                  text=True, check=False)
            if done.returncode != 0:
                raise RuntimeError(f"building the standalone FMUs failed: {done.stderr.strip()[-400:]}")
        return folder
    cli = ["-m", "phs_blocks.cli", "fmu", "build", "--binary", binary]
    for command in (cli + ["--python", "-o", str(folder / "actuator.fmu")],
                    cli + ["--controller", "pi", "-o", str(folder / "tip_controller.fmu")],
                    cli + ["--python", "--fmi-version", "3", "-o", str(folder / "actuator3.fmu")]):
        done = subprocess.run([sys.executable, *command], capture_output=True, text=True, check=False)
        if done.returncode != 0:
            raise RuntimeError(f"building the {binary} FMUs failed: {done.stderr.strip()[-400:]}")
    return folder


def outcome(code: int) -> str:
    """'ok', 'crash' (a signal, or abort()'s 134) or 'failed'."""
    if code == 0:
        return "ok"
    return "crash" if code < 0 or code in (134, 139) else "failed"


def standalone_hosts(fmus: Path, work: Path, fmusim: str | None) -> dict[str, callable]:
    """The C hosts of the standalone FMU: host name -> one run -> (returncode, stderr tail)."""
    import os
    import shutil
    import xml.etree.ElementTree as ET
    import zipfile

    import numpy as np

    source = ROOT / "tests" / "c" / "fmu_host.c"
    programs = {"": [str(work / "fmu_host")]}
    subprocess.run(["cc", "-std=c99", "-O2", "-o", programs[""][0], str(source), "-ldl"], check=True)
    mingw = shutil.which("x86_64-w64-mingw32-gcc")
    if mingw and shutil.which("wine"):
        subprocess.run([mingw, "-std=c99", "-O2", "-o", str(work / "fmu_host.exe"), str(source)], check=True)
        programs["wine_"] = ["wine", str(work / "fmu_host.exe")]
    env = dict(os.environ, WINEDEBUG="-all")
    runs = {}
    for version, name in ((2, "actuator.fmu"), (3, "actuator3.fmu")):
        suffix = "" if version == 2 else "3"
        folder = work / f"standalone{suffix}"
        with zipfile.ZipFile(fmus / name) as z:
            z.extractall(folder)
        root = ET.parse(folder / "modelDescription.xml").getroot()
        token = root.get("guid") or root.get("instantiationToken")
        tip = next(v.get("valueReference") for v in root.find("ModelVariables") if v.get("name") == "tip_deflection")
        for prefix, program in programs.items():
            windows = prefix == "wine_"
            sub = ("win64" if version == 2 else "x86_64-windows") if windows else \
                ("linux64" if version == 2 else "x86_64-linux")
            library = next((folder / "binaries" / sub).iterdir())
            resources = (folder / "resources").as_posix()
            if windows:
                location = f"file:///Z:{resources}" if version == 2 else f"Z:{resources}/"
            else:
                location = f"file://{resources}" if version == 2 else f"{resources}/"

            def c_host(program=program, library=library, location=location, token=token, tip=tip, version=version):
                done = subprocess.run([*program, str(version), str(library), location, token, "10", "0.01", tip, "2"],
                                      capture_output=True, text=True, timeout=600, check=False, env=env)
                return done.returncode, done.stderr

            runs[f"{prefix}c_host{suffix}"] = c_host
        if fmusim:
            def fmusim_run(actuator=fmus / name):
                done = subprocess.run(["env", "-i", fmusim, "--interface-type", "cs", "--stop-time", "10",
                                       "--output-file", str(work / "fmusim.csv"), str(actuator)],
                                      capture_output=True, text=True, timeout=300, check=False)
                return done.returncode, done.stderr

            def fmusim_state(actuator=fmus / name, suffix=suffix):
                base = ["env", "-i", fmusim, "--interface-type", "cs", "--output-interval", "0.01",
                        "--output-variable", "tip_deflection"]
                files = {k: work / f"{k}{suffix}.csv" for k in ("whole", "first", "second")}
                state = work / f"state{suffix}.bin"
                for args, out in ((["--stop-time", "10"], "whole"),
                                  (["--stop-time", "5", "--final-fmu-state-file", str(state)], "first"),
                                  (["--start-time", "5", "--stop-time", "10", "--initial-fmu-state-file", str(state)],
                                   "second")):
                    done = subprocess.run([*base, *args, "--output-file", str(files[out]), str(actuator)],
                                          capture_output=True, text=True, timeout=300, check=False)
                    if done.returncode != 0:
                        return done.returncode, done.stderr
                whole = np.genfromtxt(files["whole"], delimiter=",", names=True)
                second = np.genfromtxt(files["second"], delimiter=",", names=True)
                index = np.searchsorted(whole["time"], second["time"] - 1e-9)
                gap = np.max(np.abs(whole["tip_deflection"][index] - second["tip_deflection"]))
                peak = np.max(np.abs(whole["tip_deflection"]))
                if not (second["time"][0] == 5.0 and gap <= 1e-9 * peak):
                    return 1, f"restored run differs: {gap / peak:.3g} of the peak"
                return 0, ""

            runs[f"fmusim{suffix}"], runs[f"fmusim{suffix}_state"] = fmusim_run, fmusim_state
    return runs


def hosts(fmus: Path, binary: str, work: Path, fmusim: str | None) -> dict[str, callable]:
    """Host name -> a function running one run and returning (returncode, stderr tail)."""
    import os

    if binary == "standalone":
        return standalone_hosts(fmus, work, fmusim)

    from fmpy import extract

    from hosts import compile_c_host, libpython, run_c_host  # the test harness's hosts (HARNESS)

    import sysconfig

    paths = sysconfig.get_paths()  # a C host's Python finds the requirements here
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(dict.fromkeys([paths["purelib"], paths["platlib"]])))
    if binary == "pythonfmu":  # its binary needs libpython preloaded in a C host
        env["LD_PRELOAD"] = libpython()

    runs = {}
    for version, name in ((2, "actuator.fmu"), (3, "actuator3.fmu")):
        actuator = fmus / name
        suffix = "" if version == 2 else "3"
        host = compile_c_host(HARNESS / "c_host" / f"fmu_host{suffix}.c", work / f"fmu_host{suffix}")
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
        done = subprocess.run([sys.executable, str(HARNESS / "pi_loop.py"), "--fmus", str(fmus),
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
    sys.path[:0] = [str(ROOT), str(HARNESS)]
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
