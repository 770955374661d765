"""Synthetic "measured" data for identification: a scenario with chosen parameters, driven by a
chosen input, sampled, with Gaussian noise on the tip (and optionally the input).

``phs-blocks synthesize SCENARIO -o measured.csv [--set L_ind=100,K_f=2.5] [--input ...]
[--t-end S] [--interval S] [--noise F] [--input-noise F] [--seed N]``

The model is driven by the piecewise-linear interpolant of the written (noise-free) input
samples, which is how ``identify`` reads a data file, so noise-free data are reproduced exactly
by the true parameters.
"""

from __future__ import annotations

import argparse
import textwrap
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from ..core.errors import PhsBlocksError
from ..core.paths import as_path
from ..scenario import Scenario, SimulationSpec, load_scenario
from ..scenario.sections import TIP_FORCE
from ..scenario.yaml_io import load_yaml_text
from ..simulate import Signal, output_times
from ..simulate.result import write_atomic
from .data import piecewise_linear
from ..core.errors import IdentifiedParameterError, ScenarioError
from .parameters import apply_parameters, parse_parameters


@dataclass(frozen=True)
class SyntheticData:
    """Samples of one synthetic experiment (SI units).

    ``inputs`` and ``tip`` carry the noise; ``clean_inputs`` and ``clean_tip`` are the model's;
    ``scenario`` is the scenario that produced them (true parameters, tabulated inputs).
    """

    time: np.ndarray
    inputs: dict[str, np.ndarray]
    tip: np.ndarray
    clean_inputs: dict[str, np.ndarray]
    clean_tip: np.ndarray
    scenario: Scenario

    def columns(self) -> dict[str, np.ndarray]:
        """``time``, the inputs and ``tip_deflection``, in the order of a data file."""
        return {"time": self.time, **self.inputs, "tip_deflection": self.tip}


def synthetic_data(
    scenario: Scenario,
    values: Mapping[str, float] | None = None,
    inputs: Mapping[str, Signal] | None = None,
    t_end: float | None = None,
    interval: float | None = None,
    noise: float = 0.0,
    input_noise: float = 0.0,
    seed: int = 0,
) -> SyntheticData:
    """Simulate ``scenario`` and sample it as a measurement.

    Parameters
    ----------
    values : mapping, optional
        True parameter values under identify's names (``{"K_f": 2.5, "chambers[2].alpha": 28}``).
    inputs : mapping, optional
        Input signals replacing the scenario's (by input name).
    t_end, interval : float, optional
        Duration and sampling interval in s (default: the scenario's).
    noise : float
        Tip noise standard deviation as a fraction of the peak ``|tip deflection|``.
    input_noise : float
        Input noise standard deviation as a fraction of each input's peak ``|value|``.
    seed : int
        Seed of the noise generator.
    """
    values = dict(values or {})
    if values:
        try:
            params = parse_parameters(list(values), scenario)
        except IdentifiedParameterError as err:
            raise PhsBlocksError(err.message, "--set") from None
        scenario = apply_parameters(scenario, params, [values[p.name] for p in params])
    t_end = scenario.simulation.t_end if t_end is None else float(t_end)
    interval = scenario.simulation.output_interval if interval is None else float(interval)
    signals = dict(scenario.inputs)
    for name, signal in (inputs or {}).items():
        if name not in signals:
            raise PhsBlocksError(f"the scenario has no input {name!r} (inputs: {', '.join(signals)})", "--input")
        signals[name] = signal
    _check_span(scenario, t_end, interval)
    time = output_times(t_end, interval)
    measured = [name for name in signals if name != TIP_FORCE]
    clean_inputs = {name: signals[name].sample(time) for name in measured}
    tables = {name: piecewise_linear(name, time, u, relative_tolerance=0.0).table for name, u in clean_inputs.items()}
    model = scenario.replace(
        inputs=tuple((name, tables.get(name, s)) for name, s in signals.items()),
        simulation=SimulationSpec(t_end=t_end, output_interval=interval, rtol=scenario.simulation.rtol,
                                  stages=scenario.simulation.stages, max_step=scenario.simulation.max_step),
    )
    result = model.simulate()
    clean_tip = np.interp(time, result.time, result["tip_deflection"])
    rng = np.random.default_rng(seed)
    tip = clean_tip + rng.normal(0.0, noise * np.max(np.abs(clean_tip)), time.size) if noise else clean_tip.copy()
    noisy_inputs = {}
    for name, u in clean_inputs.items():
        sigma = input_noise * np.max(np.abs(u))
        noisy_inputs[name] = u + rng.normal(0.0, sigma, time.size) if sigma > 0 else u.copy()
    return SyntheticData(time, noisy_inputs, tip, clean_inputs, clean_tip, model)


def _check_span(scenario: Scenario, t_end: float, interval: float) -> None:
    """The sampled experiment is itself a scenario: validate its span as one (bounds on samples
    and steps), naming the options."""

    data = scenario.to_dict()
    data["simulation"].update(t_end=t_end, output_interval=interval)
    try:
        Scenario.from_dict(data)
    except ScenarioError as err:
        option = {"simulation.t_end": "--t-end", "simulation.output_interval": "--interval"}.get(err.path)
        if option is None:
            raise
        raise PhsBlocksError(err.message.replace("output_interval", "--interval").replace("t_end", "--t-end"),
                             option) from None


def write_csv(path: str | Path, data: SyntheticData) -> None:
    """``time``, the inputs and ``tip_deflection``, shortest round-trip decimals."""
    columns = data.columns()
    rows = np.column_stack(list(columns.values())) + 0.0
    lines = [",".join(columns)] + [",".join(map(repr, row)) for row in rows.tolist()]
    write_atomic(path, "\n".join(lines) + "\n")


def parse_values(text: str | None) -> dict[str, float]:
    """``"L_ind=100,K_f=2.5"`` -> ``{"L_ind": 100.0, "K_f": 2.5}``
    (:func:`phs_blocks.core.options.parse_assignments`: a name given twice is refused)."""
    from ..core.options import parse_assignments

    return parse_assignments(text, "--set")


def parse_inputs(scenario: Scenario, items: list[str]) -> dict[str, Signal]:
    """``NAME={kind: ..., ...}`` (scenario YAML) -> signals, validated as the scenario would be."""
    if not items:
        return {}
    data = scenario.to_dict()
    for item in items:
        name, sep, text = item.partition("=")
        if not sep:
            raise PhsBlocksError(f"expected NAME={{kind: ..., ...}}, got {item!r}", "--input")
        data["inputs"][name.strip()] = load_yaml_text(text, "--input")
    checked = Scenario.from_dict(data)
    names = {item.partition("=")[0].strip() for item in items}
    return {name: s for name, s in checked.inputs if name in names}


EXAMPLES = """\
examples:
  phs-blocks synthesize paper-6-chambers-pulse -o measured.csv --set L_ind=100,K_f=2.5 --noise 0.01
  phs-blocks synthesize paper-6-chambers-negative -o other.csv --set L_ind=100,K_f=2.5 --noise 0.01 --seed 2
  phs-blocks synthesize my.yaml -o step.csv --input 'u_H={kind: step, amplitude: 800, t_on: 0.5}' \\
      --t-end 4 --interval 0.02
"""


def register(subparsers) -> None:
    """Add the ``synthesize`` subcommand."""
    p = subparsers.add_parser(
        "synthesize", help="simulate synthetic measurements (a data CSV for identify)",
        formatter_class=argparse.RawDescriptionHelpFormatter, epilog=EXAMPLES,
        description=textwrap.fill("Simulate a scenario with chosen true parameters and write a data CSV (time, the "
                                  "inputs, tip_deflection) with Gaussian noise, as `phs-blocks identify --data` "
                                  "reads it.", 88))
    p.add_argument("scenario", help="scenario YAML or shipped name")
    p.add_argument("-o", "--out", required=True, metavar="FILE.csv", help="data CSV to write")
    p.add_argument("--set", metavar="NAME=VALUE,...",
                   help="true parameter values, e.g. L_ind=100,K_f=2.5,chambers[2].alpha=28 (identify's names)")
    p.add_argument("--input", action="append", default=[], metavar="NAME={...}",
                   help="an input signal in scenario YAML, NAME={kind: pulse, amplitude: 1000, t_on: 0.5, t_off: 2.5}")
    p.add_argument("--t-end", type=float, help="duration, s (default: the scenario's)")
    p.add_argument("--interval", type=float, help="sampling interval, s (default: the scenario's)")
    p.add_argument("--noise", type=float, default=0.0, help="tip noise std / peak |tip| (default 0)")
    p.add_argument("--input-noise", type=float, default=0.0, help="input noise std / peak |input| (default 0)")
    p.add_argument("--seed", type=int, default=0, help="seed of the noise (default 0)")
    p.set_defaults(func=cmd_synthesize)


def cmd_synthesize(args: argparse.Namespace) -> int:
    """Check the output file, simulate, write, and say what was written."""
    out = as_path(args.out, "--out")
    if out.is_dir():
        raise PhsBlocksError("is a folder; give a file name", str(out))
    if out.exists() and not out.is_file():
        raise PhsBlocksError("exists and is not a regular file", str(out))
    from ..run_files import check_output_folder

    try:
        check_output_folder(out.parent)
    except PhsBlocksError as err:
        raise PhsBlocksError(f"cannot write there: {err}", str(out)) from None
    for option, value in (("--noise", args.noise), ("--input-noise", args.input_noise)):
        if not (np.isfinite(value) and value >= 0):
            raise PhsBlocksError(f"must be a finite fraction >= 0, got {value:g}", option)
    scenario = load_scenario(args.scenario)
    data = synthetic_data(scenario, parse_values(args.set), parse_inputs(scenario, args.input), args.t_end,
                          args.interval, args.noise, args.input_noise, args.seed)
    existed = out.exists()
    out.parent.mkdir(parents=True, exist_ok=True)
    write_csv(out, data)
    peak = np.max(np.abs(data.clean_tip))
    print(f"{'replaced' if existed else 'wrote'} {out}: {data.time.size} samples over {data.time[-1]:g} s, "
          f"peak tip {peak * 1e3:.4g} mm, tip noise {args.noise * peak * 1e6:.3g} um")
    return 0
