"""Sweep definitions without a cluster: names, values, combinations, variants, metrics, and the
command line's exit-2 errors (every one found before a cluster starts)."""

from __future__ import annotations

import dataclasses
import itertools
import re

import numpy as np
import pytest

import phs_blocks as pb
from conftest import PAPER_SCENARIO, ROOT
from phs_blocks.cli import main
from phs_blocks.scenario import dump_yaml
from phs_blocks.simulate import Result
from phs_blocks.sweeps import SweepError, plan
from phs_blocks.sweeps.keys import resolve
from phs_blocks.sweeps.metrics import METRICS, settling_time, tip_work
from phs_blocks.sweeps.values import combine, parse_values


@pytest.fixture(scope="module")
def paper() -> pb.Scenario:
    return pb.load_scenario(PAPER_SCENARIO)


# -- names --------------------------------------------------------------------------------
def test_one_naming_rule_suffix_and_index_name_the_same_chamber(paper):
    base = paper
    assert resolve("K_f_3", base).paths == resolve("chambers[2].K_f", base).paths == (("chambers", 2, "K_f"),)
    assert resolve("eta_1", base).paths == (("chambers", 0, "eta"),)
    every = tuple(("chambers", i, "eta") for i in range(6))
    assert resolve("chambers[*].eta", base).paths == resolve("eta", base).paths == every
    assert resolve("E", base).paths == (("beam", "youngs_modulus"),)
    assert resolve("a_K", base).paths == (("beam", "rayleigh", "a_K"),)
    assert resolve("input_2", base).text


def test_named_values_land_where_the_names_say(paper):
    p = plan(paper, {"K_f_3": [2.5], "chambers[0].eta": [0.2], "E": [3e7], "inputs.u_H.amplitude": [700.0],
                     "beam.thickness": [0.3e-3], "simulation.t_end": [4.0]})
    (variant,) = p.variants
    chambers = list(paper.chambers)
    chambers[2] = dataclasses.replace(chambers[2], K_f=2.5)
    chambers[0] = dataclasses.replace(chambers[0], eta=0.2)
    width = paper.beam.width
    beam = dataclasses.replace(paper.beam, E=3e7, thickness=0.3e-3, A=width * 0.3e-3, I=width * 0.3e-3 ** 3 / 12)
    inputs = dict(paper.inputs)
    inputs["u_H"] = dataclasses.replace(inputs["u_H"], amplitude=700.0)
    expected = paper.replace(chambers=tuple(chambers), beam=beam, inputs=tuple(inputs.items()), source=None,
                             simulation=dataclasses.replace(paper.simulation, t_end=4.0))
    assert variant == expected


@pytest.mark.parametrize("key, reason", [
    ("Kf", "did you mean 'K_f'"),
    ("K_f_7", "run from 1 to 6"),
    ("K_f_0", "run from 1 to 6"),
    ("chambers[6].K_f", "has 6 chambers (chambers[0] .. chambers[5])"),
    ("inputs.u_H.amplitud", "did you mean 'amplitude'"),
    ("inputs.u_X.amplitude", "no inputs.u_X"),
    ("beam.nodes", "is a list"),
    ("beam.rayleigh", "is a section"),
    ("chamber_defaults.K_f", "chambers[*].K_f sets every chamber"),
    ("theta_3", "unknown parameter"),
])
def test_a_name_that_sets_nothing_is_an_error_naming_it(paper, key, reason):
    with pytest.raises(SweepError, match=re.escape(reason)) as err:
        resolve(key, paper)
    assert err.value.path == key


def test_a_default_key_the_scenario_accepts_is_a_name(paper):
    assert resolve("simulation.max_step", paper).paths == (("simulation", "max_step"),)
    (variant,) = plan(paper, {"beam.area": [2e-5]}).variants
    assert variant.beam.A == 2e-5 and variant.beam.I == paper.beam.I


def test_two_names_of_one_value_are_refused(paper):
    with pytest.raises(SweepError, match=re.escape("'K_f' and 'K_f_3' both set chambers[2].K_f")):
        plan(paper, {"K_f": [2, 3], "K_f_3": [1, 2]})


def test_beam_names_on_the_low_scale_model():
    sc = pb.load_scenario(ROOT / "scenarios" / "low-scale-4-chambers.yaml")
    with pytest.raises(SweepError, match="no beam"):
        resolve("E", sc)
    assert resolve("sheet.inertia[1]", sc).paths == (("sheet", "inertia", 1),)


# -- values and combinations --------------------------------------------------------------
def test_value_grammar():
    assert parse_values("k", "1,2.5,-3").values == (1.0, 2.5, -3.0)
    assert parse_values("k", "2:4:5").values == (2.0, 2.5, 3.0, 3.5, 4.0)
    assert parse_values("k", "7:7:1").values == (7.0,)
    logs = parse_values("k", "log:1e-3:1e1:5").values
    np.testing.assert_allclose(logs, [1e-3, 1e-2, 1e-1, 1.0, 10.0], rtol=1e-14)
    assert (logs[0], logs[-1]) == (1e-3, 10.0)
    assert parse_values("k", [1, 2]).values == (1.0, 2.0)
    normal = parse_values("k", " normal( 3, 0.3 ) ")
    assert (normal.kind, normal.a, normal.b) == ("normal", 3.0, 0.3)
    assert parse_values("k", "u_A,u_B", text=True).values == ("u_A", "u_B")


@pytest.mark.parametrize("spec, reason", [
    ("abc", "expected a number, got 'abc'"), ("1,,2", "empty value"), ("", "no values"),
    ("1:2", "a range is start:stop:num"), ("1:2:0", "whole number >= 1"), ("1:2:2.5", "whole number >= 1"),
    ("log:0:1:3", "positive start and stop"), ("normal(1)", "two numbers"), ("normal(1,0)", "sd must be positive"),
    ("uniform(2,1)", "hi must exceed lo"), ("gauss(1,2)", "unknown distribution"), ("1,nan", "finite"),
    ([], "non-empty list"),
])
def test_bad_values_name_their_key(spec, reason):
    with pytest.raises(SweepError, match=re.escape(reason)) as err:
        parse_values("K_f", spec)
    assert err.value.path == "K_f"


def test_grid_is_a_full_factorial_first_name_slowest():
    a, b = parse_values("a", [1, 2, 3]), parse_values("b", [10, 20])
    values, seed, samples = combine([a, b], None, None, zipped=False)
    assert values == list(itertools.product([1.0, 2.0, 3.0], [10.0, 20.0]))
    assert (seed, samples) == (None, None)
    assert combine([a, parse_values("b", [4, 5, 6])], None, None, zipped=True)[0] == [(1, 4), (2, 5), (3, 6)]
    with pytest.raises(SweepError, match="equal lengths: a \\(3\\), b \\(2\\)"):
        combine([a, b], None, None, zipped=True)


def test_draws_are_the_seeded_generators_and_shared_by_grid_points():
    a, d = parse_values("a", [1, 2]), parse_values("d", "normal(3,0.3)")
    u = parse_values("u", "uniform(-1,1)")
    values, seed, samples = combine([a, d, u], 4, 7, zipped=False)
    rng = np.random.default_rng(7)
    normal, uniform = rng.normal(3, 0.3, 4), rng.uniform(-1, 1, 4)
    assert (seed, samples) == (7, 4)
    assert values == [(x, n, v) for x in (1.0, 2.0) for n, v in zip(normal, uniform)]
    fresh, fresh_seed, _ = combine([d], 3, None, zipped=False)
    assert fresh == combine([d], 3, fresh_seed, zipped=False)[0]


@pytest.mark.parametrize("axes, samples, reason, path", [
    (["1,2"], 3, "drawn from distributions", "samples"),
    (["normal(1,2)"], None, "give the number of samples", "d0"),
    (["normal(1,2)"], 0, "whole number >= 1", "samples"),
])
def test_samples_and_distributions_go_together(axes, samples, reason, path):
    parsed = [parse_values(f"d{i}", s) for i, s in enumerate(axes)]
    with pytest.raises(SweepError, match=re.escape(reason)) as err:
        combine(parsed, samples, 1, zipped=False)
    assert err.value.path == path


def test_an_invalid_variant_is_recorded_not_raised(paper):
    p = plan(paper, {"K_f": [2.0, -1.0, 3.0]})
    assert p.variants[0] is not None and p.variants[2] is not None and p.variants[1] is None
    assert p.errors[1] == "chambers[0].K_f: must be positive, got -1 (set by K_f)"
    with pytest.raises(SweepError, match="every variant is invalid; variant 0: chambers\\[0\\].K_f"):
        plan(paper, {"K_f": [-1.0, 0.0]})


# -- metrics ------------------------------------------------------------------------------
def test_settling_time_of_an_exponential_approach():
    t = np.linspace(0, 10, 10001)
    tau = 0.8
    y = 1 - np.exp(-t / tau)
    final = y[-1]
    # |y - y(T)| = exp(-t/tau) - exp(-T/tau) <= 0.02 (y(T) - y(0)) from t_s on:
    t_s = -tau * np.log(0.02 * final + np.exp(-10 / tau))
    assert abs(settling_time(t, y) - t_s) <= t[1]
    assert settling_time(t, np.zeros_like(t)) == 0.0
    assert np.isnan(settling_time(t, t))  # still moving at t_end


def test_peak_tip_and_tip_work_metrics(paper):
    t = np.linspace(0, 2, 201)
    tip = 1e-3 * (1 - np.exp(-2 * t)) * (1 + 0.3 * np.sin(5 * t))
    force = np.where(t < 1, 0.0, -5e-4)
    r = Result(t, {"tip_deflection": tip, "tip_force": force})
    i = int(np.argmax(np.abs(tip)))
    assert METRICS["peak_tip_deflection"][0](paper, r) == tip[i]
    assert METRICS["peak_time"][0](paper, r) == t[i]
    assert METRICS["tip_x_at_peak"][0](paper, r) == paper.beam.length
    assert METRICS["tip_y_at_peak"][0](paper, r) == tip[i]
    # a dead load F lifted from y(0) to y(T): the tip does -F (y(T) - y(0)) on it, exactly
    load = Result(t, {"tip_deflection": tip, "tip_force": np.full(t.shape, -5e-4)})
    np.testing.assert_allclose(tip_work(paper, load), 5e-4 * (tip[-1] - tip[0]), rtol=1e-12)
    # a load applied at t = 1: the work from then on, within the force times one sample's rise
    k = int(np.searchsorted(t, 1.0))
    assert abs(tip_work(paper, r) - 5e-4 * (tip[-1] - tip[k])) <= 5e-4 * abs(tip[k] - tip[k - 1])
    column = Result(t, {"tip_deflection": tip, "tip_x": 0.1 + tip, "tip_y": 2 * tip, "tip_force": force})
    assert METRICS["tip_x_at_peak"][0](paper, column) == 0.1 + tip[i]
    assert METRICS["tip_y_at_peak"][0](paper, column) == 2 * tip[i]


def test_unknown_and_tipless_metrics_are_refused(paper):
    with pytest.raises(SweepError, match="unknown metric 'peek'"):
        plan(paper, {"K_f": [2.0]}, metrics=["peek"])
    low = pb.load_scenario(ROOT / "scenarios" / "low-scale-4-chambers.yaml")
    with pytest.raises(SweepError, match="needs a tip"):
        plan(low, {"K_f": [2.0]}, metrics=["peak_tip_deflection"])
    assert "peak_tip_deflection" not in plan(low, {"K_f": [2.0]}).metrics


# -- command line -------------------------------------------------------------------------
@pytest.mark.parametrize("args, named, reason", [
    (["--vary", "Kf=2,3"], "Kf", "did you mean 'K_f'"),
    (["--vary", "K_f=abc"], "K_f", "expected a number"),
    (["--vary", "K_f=1:2"], "K_f", "a range is start:stop:num"),
    (["--vary", "inputs.u_H.amplitude=normal(1)"], "inputs.u_H.amplitude", "two numbers"),
    (["--vary", "K_f"], "--vary", "expected KEY=VALUES"),
    (["--vary", "K_f=1,2", "--vary", "K_f=3"], "--vary K_f", "given twice"),
    (["--vary", "K_f=1,2", "--samples", "3"], "samples", "drawn from distributions"),
    (["--vary", "K_f=-1,0"], "vary", "every variant is invalid"),
    (["--vary", "K_f=2", "--workers", "0"], "--workers", "at least 1"),
])
def test_cli_bad_vary_exits_2_naming_the_key_and_writes_nothing(tmp_path, capsys, args, named, reason):
    out = tmp_path / "out"
    assert main(["sweep", str(PAPER_SCENARIO), *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"error: {named}: ") and reason in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_cli_bad_scenario_exits_2(tmp_path, capsys):
    data = pb.load_scenario(PAPER_SCENARIO).to_dict()
    data["chambers"][1]["K_f"] = -3.0
    path = tmp_path / "bad.yaml"
    path.write_text(dump_yaml(data))
    assert main(["sweep", str(path), "--vary", "K_f_1=2,3", "--out", str(tmp_path / "out")]) == 2
    assert "chambers[1].K_f: must be positive" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_static_mode_metrics_and_holds_are_checked(paper):
    assert plan(paper, {"K_f": [2.0]}, static=True).metrics[:2] == ("tip_deflection", "peak_tip_deflection")
    with pytest.raises(SweepError, match="unknown metric 'settling_time' \\(static metrics"):
        plan(paper, {"K_f": [2.0]}, metrics=["settling_time"], static=True)
    with pytest.raises(SweepError, match="expected 'peak'"):
        plan(paper, {"K_f": [2.0]}, static=True, hold="start")
    low = pb.load_scenario(ROOT / "scenarios" / "low-scale-4-chambers.yaml")
    with pytest.raises(SweepError, match="no beam"):
        plan(low, {"K_f": [2.0]}, static=True)


def test_cli_hold_needs_static(tmp_path, capsys):
    assert main(["sweep", "--vary", "K_f=2", "--hold", "end", "--out", str(tmp_path / "s")]) == 2
    assert "--hold" in capsys.readouterr().err and not (tmp_path / "s").exists()
