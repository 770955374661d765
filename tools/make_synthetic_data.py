#!/usr/bin/env python3
"""Synthetic "measured" data for ``phs-blocks identify``: a scenario with chosen parameters,
driven by a chosen input, sampled, with Gaussian noise on the tip (and optionally the input).

The model is driven by the piecewise-linear interpolant of the written (noise-free) input samples,
which is how ``identify`` reads a data file, so noise-free data are reproduced exactly by the
true parameters.

    python tools/make_synthetic_data.py scenarios/paper-6-chambers-pulse.yaml -o data.csv \\
        --set L_ind=100,a_K=0.03,K_f=2.5 --input 'u_H={kind: pulse, amplitude: 1000, t_on: 0.5, t_off: 2.5}' \\
        --t-end 4 --interval 0.02 --noise 0.01 --seed 1

``--noise`` is the tip noise's standard deviation as a fraction of the peak |tip deflection|,
``--input-noise`` the input noise's as a fraction of each input's peak |value|.
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from phs_blocks.core.errors import PhsBlocksError  # noqa: E402
from phs_blocks.identify.data import piecewise_linear  # noqa: E402
from phs_blocks.identify.parameters import ParameterError, apply_parameters, parse_parameters  # noqa: E402
from phs_blocks.scenario import Scenario, SimulationSpec, load_scenario  # noqa: E402
from phs_blocks.scenario.spec import TIP_FORCE  # noqa: E402
from phs_blocks.scenario.yaml_io import load_yaml_text  # noqa: E402
from phs_blocks.simulate import Signal, output_times  # noqa: E402
from phs_blocks.simulate.result import write_atomic  # noqa: E402


@dataclass(frozen=True)
class SyntheticData:
    """Samples of one synthetic experiment (SI units).

    ``inputs`` and ``tip`` carry the noise; ``clean_inputs`` and ``clean_tip`` are the model's.
    """

    time: np.ndarray
    inputs: dict[str, np.ndarray]
    tip: np.ndarray
    clean_inputs: dict[str, np.ndarray]
    clean_tip: np.ndarray
    scenario: Scenario

    def columns(self) -> dict[str, np.ndarray]:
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
    """Simulate ``scenario`` with parameters ``values`` (identify's names, e.g. ``{"K_f": 2.5,
    "chambers[2].alpha": 28}``) and input signals ``inputs`` (default: the scenario's), sampled
    every ``interval`` s up to ``t_end`` (defaults: the scenario's), then add noise."""
    values = dict(values or {})
    if values:
        try:
            params = parse_parameters(list(values), scenario)
        except ParameterError as err:
            raise PhsBlocksError(err.message, "--set") from None
        scenario = apply_parameters(scenario, params, [values[p.name] for p in params])
    t_end = scenario.simulation.t_end if t_end is None else float(t_end)
    interval = scenario.simulation.output_interval if interval is None else float(interval)
    time = output_times(t_end, interval)
    signals = dict(scenario.inputs)
    for name, signal in (inputs or {}).items():
        if name not in signals:
            raise PhsBlocksError(f"the scenario has no input {name!r} (inputs: {', '.join(signals)})", "--input")
        signals[name] = signal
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


def write_csv(path: str | Path, data: SyntheticData) -> None:
    """``time``, the inputs and ``tip_deflection``, shortest round-trip decimals."""
    columns = data.columns()
    rows = np.column_stack(list(columns.values())) + 0.0
    lines = [",".join(columns)] + [",".join(map(repr, row)) for row in rows.tolist()]
    write_atomic(path, "\n".join(lines) + "\n")


def _parse_values(text: str | None) -> dict[str, float]:
    out = {}
    for item in (text or "").split(","):
        if not item.strip():
            continue
        name, sep, value = item.partition("=")
        try:
            out[name.strip()] = float(value)
        except ValueError:
            raise PhsBlocksError(f"expected NAME=NUMBER, got {item!r}", "--set") from None
        if not sep:
            raise PhsBlocksError(f"expected NAME=NUMBER, got {item!r}", "--set")
    return out


def _parse_inputs(scenario: Scenario, items: list[str]) -> dict[str, Signal]:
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


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scenario", help="scenario YAML")
    parser.add_argument("-o", "--out", required=True, help="data CSV to write")
    parser.add_argument("--set", help="true parameter values, e.g. L_ind=100,K_f=2.5,chambers[2].alpha=28")
    parser.add_argument("--input", action="append", default=[],
                        help="an input signal, NAME={kind: pulse, amplitude: 1000, t_on: 0.5, t_off: 2.5}")
    parser.add_argument("--t-end", type=float, help="duration, s (default: the scenario's)")
    parser.add_argument("--interval", type=float, help="sampling interval, s (default: the scenario's)")
    parser.add_argument("--noise", type=float, default=0.0, help="tip noise std / peak |tip| (default 0)")
    parser.add_argument("--input-noise", type=float, default=0.0, help="input noise std / peak |input| (default 0)")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    try:
        scenario = load_scenario(args.scenario)
        data = synthetic_data(scenario, _parse_values(args.set), _parse_inputs(scenario, args.input), args.t_end,
                              args.interval, args.noise, args.input_noise, args.seed)
        write_csv(args.out, data)
    except PhsBlocksError as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    peak = np.max(np.abs(data.clean_tip))
    print(f"wrote {args.out}: {data.time.size} samples over {data.time[-1]:g} s, peak tip {peak * 1e3:.4g} mm, "
          f"tip noise {args.noise * peak * 1e6:.3g} um")
    return 0


if __name__ == "__main__":
    sys.exit(main())
