"""Identification end to end: synthetic data from known parameters, recovered through the CLI
and the Python API; identifiability of the K_f-alpha ridge; validation on another input.

Short experiments (3.6 s, 0.02 s samples) keep this module to a few tens of seconds.
"""

from __future__ import annotations

import contextlib
import io
import json
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from conftest import ROOT

import phs_blocks as pb
from phs_blocks.cli import main as cli
from phs_blocks.identify import experiment, fit_percent, identify, parse_parameters, read_data
from phs_blocks.scenario import cache
from phs_blocks.identify.simulation_pool import Evaluator, SimulationPool, single_threaded_blas
from phs_blocks.identify.parameters import apply_parameters
from phs_blocks.scenario import SimulationSpec, dump_yaml
from phs_blocks.simulate import Table

from phs_blocks.identify.synthetic import synthetic_data, write_csv


def make_data(argv: list[str]) -> int:
    return cli(["synthesize", *argv])


TRUTH = {"L_ind": 100.0, "a_K": 0.03, "K_f": 2.5, "alpha": 29.0}
#: Slow ramps up to 1 kV and back: the tip follows alpha^2/K_f quasi-statically.
SLOW = Table(((0.0, 0.0), (0.3, 0.0), (1.3, 1000.0), (2.3, 1000.0), (3.3, 0.0)))
#: Sharp edges: the damping a_K shows in the transients.
EDGES = Table(((0.0, 0.0), (0.3, 0.0), (0.34, 1000.0), (1.8, 1000.0), (1.84, 0.0)))
#: A different input for validation: two plateaus of different heights.
OTHER = Table(((0.0, 0.0), (0.4, 0.0), (0.6, 800.0), (1.6, 800.0), (1.9, 0.0), (2.3, 0.0), (2.5, 1200.0),
               (3.1, 1200.0), (3.3, 0.0)))


def ratio_error(value: float, true: float) -> float:
    return abs(value / true - 1)


@pytest.fixture(scope="module")
def scenario() -> pb.Scenario:
    base = pb.load_scenario(ROOT / "scenarios" / "paper-6-chambers-pulse.yaml")
    return base.replace(simulation=SimulationSpec(t_end=3.6, output_interval=0.02, rtol=1e-6))


@pytest.fixture(scope="module")
def noise_free_run(scenario, tmp_path_factory):
    """The CLI on noise-free slow-input data, identifying L_ind, a_M, a_K, K_f and alpha."""
    folder = tmp_path_factory.mktemp("noise_free")
    (folder / "scenario.yaml").write_text(dump_yaml(scenario.to_dict()))
    data = synthetic_data(scenario, TRUTH, {"u_H": SLOW})
    write_csv(folder / "data.csv", data)
    out = folder / "out"
    with contextlib.redirect_stdout(io.StringIO()) as printed:
        code = cli(["identify", str(folder / "scenario.yaml"), "--data", str(folder / "data.csv"),
                    "--params", "L_ind,a_M,a_K,K_f,alpha", "--out", str(out), "--jobs", "2"])
    assert code == 0
    return folder, out, json.loads((out / "report.json").read_text()), printed.getvalue()


@pytest.mark.long
def test_noise_free_recovers_L_ind_a_K_and_alpha2_over_K_f(noise_free_run):
    _, _, report, _ = noise_free_run
    p = report["params"]
    assert ratio_error(p["L_ind"], TRUTH["L_ind"]) < 0.01
    assert ratio_error(p["a_K"], TRUTH["a_K"]) < 0.01
    assert ratio_error(p["alpha"] ** 2 / p["K_f"], TRUTH["alpha"] ** 2 / TRUTH["K_f"]) < 0.01
    assert report["fit_identification"] > 99.9
    assert report["fit_start"] < 97  # the start values were visibly wrong
    assert np.isfinite(report["std_errors"]["L_ind"]) and report["std_errors"]["L_ind"] < 0.01 * p["L_ind"]


@pytest.mark.long  # the module's identification (noise_free_run)
def test_slow_input_reports_the_K_f_alpha_ridge_and_holds_it_at_the_start(noise_free_run, scenario):
    _, _, report, _ = noise_free_run
    assert abs(report["correlation"]["K_f"]["alpha"]) > 0.99
    ridge = [u for u in report["unidentifiable"] if "K_f" in u and "alpha" in u]
    assert ridge and "alpha^2/K_f" in ridge[0]
    assert report["std_errors"]["K_f"] is None and report["std_errors"]["alpha"] is None
    # Not an arbitrary point of the ridge: the undetermined combination keeps its start value
    # (alpha and K_f individually are far from the truth, which no data here can reveal).
    c = scenario.chambers[0]
    p = report["params"]
    assert ratio_error(p["K_f"] ** 2 * p["alpha"], c.K_f**2 * c.alpha) < 1e-9
    assert ratio_error(p["K_f"], TRUTH["K_f"]) > 0.1
    ridges = report["identifiability"]["ridges"]
    assert {"K_f", "alpha"} in [set(r["parameters"]) for r in ridges]
    # L_ind and a_K are not tangled with anything
    assert abs(report["correlation"]["L_ind"]["a_K"]) < 0.9


@pytest.mark.long  # the module's identification (noise_free_run)
def test_a_parameter_without_effect_is_named_alone_and_kept(noise_free_run, scenario):
    _, _, report, _ = noise_free_run
    assert "a_M" in report["unidentifiable"]
    assert ratio_error(report["params"]["a_M"], scenario.beam.a_M) < 1e-9
    assert report["std_errors"]["a_M"] is None
    assert abs(report["correlation"]["a_M"]["L_ind"]) < 0.5


@pytest.mark.long  # the module's identification (noise_free_run)
def test_identified_yaml_runs_and_reproduces_the_fit(noise_free_run):
    folder, out, report, _ = noise_free_run
    identified = pb.load_scenario(out / "identified.yaml")
    assert identified.chambers[2].L_ind == pytest.approx(report["params"]["L_ind"], rel=1e-15)
    assert identified.beam.a_K == pytest.approx(report["params"]["a_K"], rel=1e-15)
    data = read_data(folder / "data.csv", identified)
    with ProcessPoolExecutor(1, initializer=single_threaded_blas) as worker:  # as the identification ran it
        result = worker.submit(identified.simulate).result()
    tip = np.interp(data.time, result.time, result["tip_deflection"])
    assert fit_percent(data.tip, tip) == pytest.approx(report["fit_identification"], abs=1e-6)


@pytest.mark.long  # the module's identification (noise_free_run)
def test_progress_and_summary_are_printed(noise_free_run):
    *_, report, printed = noise_free_run
    lines = printed.splitlines()
    assert lines[0].startswith("identify L_ind, a_M, a_K, K_f, alpha of paper-6-chambers-pulse")
    iterations = [line for line in lines if line.startswith("iteration ")]
    assert len(iterations) == report["run"]["iterations"] >= 2
    assert any(line.startswith("unidentifiable: K_f, alpha: the data fix alpha^2/K_f") for line in lines)
    assert f"fit (identification): {report['fit_identification']:.2f} %" in printed
    assert lines[-1].startswith("wrote ") and "report.json" in lines[-1]


@pytest.mark.long  # the module's identification (noise_free_run)
def test_outputs(noise_free_run):
    _, out, report, _ = noise_free_run
    for key in ("params", "std_errors", "correlation", "unidentifiable", "fit_identification"):
        assert key in report
    assert "fit_validation" not in report
    assert report["data"]["inputs"]["u_H"]["breakpoints"] == len(SLOW.points) + 1  # + the end point
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        assert report["plots"] == []
    else:
        assert report["plots"] == ["identification.png"]
        assert (out / "identification.png").stat().st_size > 10_000


@pytest.mark.long
def test_noisy_data_validation_fit_matches_the_true_parameters(scenario, tmp_path):
    truth_names = list(TRUTH)
    ident = synthetic_data(scenario, TRUTH, {"u_H": EDGES}, noise=0.01, input_noise=0.002, seed=11)
    valid = synthetic_data(scenario, TRUTH, {"u_H": OTHER}, noise=0.01, input_noise=0.002, seed=12)
    write_csv(tmp_path / "ident.csv", ident)
    write_csv(tmp_path / "valid.csv", valid)
    result = identify(scenario, tmp_path / "ident.csv", "L_ind,a_K,K_f,alpha", validation=tmp_path / "valid.csv",
                      jobs=2)
    params = parse_parameters(truth_names, scenario)
    vexp = experiment(scenario, read_data(tmp_path / "valid.csv", scenario))
    with SimulationPool(vexp, params, jobs=1) as pool:
        true_tip = pool.map([np.array([TRUTH[n] for n in truth_names])])[0]
    true_fit = fit_percent(vexp.tip, true_tip)
    assert 90 < true_fit < 99  # the noise costs a few points
    assert abs(result.validation.fit - true_fit) < 0.5
    assert result.validation.fit == pytest.approx(fit_percent(vexp.tip, result.validation.model_tip), abs=1e-12)
    # the reported uncertainties are honest (40 seeds: empirical spread within 5 % of them): the
    # truth lies within 3 standard errors, and these data determine L_ind and a_K to a few %
    for name in ("L_ind", "a_K"):
        assert abs(result.params[name] - TRUTH[name]) < 3 * result.std_errors[name]
        assert result.std_errors[name] < 0.05 * TRUTH[name]
    # ... and the noise estimate matches the noise put in (1 % of the peak)
    assert result.noise_std == pytest.approx(0.01 * np.max(np.abs(ident.clean_tip)), rel=0.2)
    assert any("K_f" in u and "alpha" in u for u in result.analysis.unidentifiable)


@pytest.mark.long
def test_evaluations_are_values_variants_and_match_a_fresh_build(scenario, tmp_path):
    write_csv(tmp_path / "d.csv", synthetic_data(scenario, {}, {"u_H": SLOW}))
    exp = experiment(scenario, read_data(tmp_path / "d.csv", scenario))
    params = parse_parameters("L_ind,a_K,chambers[4].K_f,chambers[4].alpha", scenario)
    evaluator = Evaluator(exp, params)
    first = [120.0, 0.025, 2.0, 33.0]
    second = [80.0, 0.035, 3.5, 27.0]
    before = cache.counts()
    tips = [evaluator.tip(v) for v in (first, second)]
    after = cache.counts()
    assert after["assembled"] == before["assembled"] and after["variants"] == before["variants"] + 2
    for values, tip in zip((first, second), tips):
        variant = apply_parameters(exp.scenario, params, values)
        assert variant.chambers[4].K_f == values[2] and variant.chambers[3].K_f == scenario.chambers[3].K_f
        fresh = variant.simulate(system=variant.build(reuse=False))
        assert np.array_equal(tip, np.interp(exp.time, fresh.time, fresh["tip_deflection"]))
    assert np.max(np.abs(tips[0] - tips[1])) > 0.05 * np.max(np.abs(tips[0]))
    with SimulationPool(exp, params, jobs=2) as pool:  # threads: the same runs
        pooled = pool.map([np.array(first), np.array(second)])
    for a, b in zip(pooled, tips):
        assert np.array_equal(a, b)


def test_synthesize_command(scenario, tmp_path, capsys):
    (tmp_path / "s.yaml").write_text(dump_yaml(scenario.to_dict()))
    code = make_data([str(tmp_path / "s.yaml"), "-o", str(tmp_path / "d.csv"), "--set", "K_f=2.5,chambers[1].alpha=25",
                      "--input", "u_H={kind: pulse, amplitude: 900, t_on: 0.5, t_off: 2.0}", "--t-end", "3",
                      "--interval", "0.05", "--noise", "0.02", "--seed", "4"])
    assert code == 0
    data = read_data(tmp_path / "d.csv", scenario)
    assert data.time[-1] == 3.0 and data.time.size == 61
    u = dict(data.inputs)["u_H"]
    assert u[np.searchsorted(data.time, 1.0)] == 900.0 and u[0] == 0.0
    clean = synthetic_data(scenario, {"K_f": 2.5, "chambers[1].alpha": 25.0},
                           {"u_H": pb.Pulse(900.0, 0.5, 2.0)}, t_end=3, interval=0.05)
    residual = data.tip - clean.clean_tip
    assert np.std(residual) == pytest.approx(0.02 * np.max(np.abs(clean.clean_tip)), rel=0.3)
    assert make_data([str(tmp_path / "s.yaml"), "-o", str(tmp_path / "e.csv"), "--set", "K_F=2"]) == 2
    assert "--set: unknown parameter 'K_F'; did you mean 'K_f'" in capsys.readouterr().err
    assert not (tmp_path / "e.csv").exists()
