"""Identification inputs without simulating: parameter names, data files (bad data exits 2 and
writes nothing), measured-input reduction, and the identifiability criterion on known Jacobians."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from conftest import ROOT

import phs_blocks as pb
from phs_blocks.cli import main as cli
from phs_blocks.identify import (DataError, ParameterError, analyse, experiment, parse_parameters,
                                 piecewise_linear, read_data)
from phs_blocks.identify.identifiability import monomial
from phs_blocks.identify.parameters import apply_parameters
from phs_blocks.simulate import Table

PAPER = ROOT / "scenarios" / "paper-6-chambers-pulse.yaml"


@pytest.fixture(scope="module")
def scenario() -> pb.Scenario:
    return pb.load_scenario(PAPER)


# -- parameters ------------------------------------------------------------------------------
def test_parameter_names_shared_and_per_chamber(scenario):
    params = parse_parameters("L_ind, a_K,chambers[3].K_f,E", scenario)
    assert [p.name for p in params] == ["L_ind", "a_K", "chambers[3].K_f", "E"]
    assert params[0].chambers == tuple(range(6)) and params[0].start == 140.0
    assert params[1].on_beam and params[1].start == 2.28e-2
    assert params[2].chambers == (3,) and params[2].unit == "N m/rad"
    changed = apply_parameters(scenario, params, [90.0, 0.01, 4.0, 3e7])
    assert [c.L_ind for c in changed.chambers] == [90.0] * 6
    assert [c.K_f for c in changed.chambers] == [3.0, 3.0, 3.0, 4.0, 3.0, 3.0]
    assert changed.beam.a_K == 0.01 and changed.beam.E == 3e7 and scenario.beam.E == 2.66e7


@pytest.mark.parametrize("text, message", [
    ("K_F", "did you mean 'K_f'"),
    ("L_i", "did you mean 'L_ind'"),
    ("chambers[2].alfa", "did you mean 'chambers[2].alpha'"),
    ("chambers[6].K_f", "has 6 chambers (chambers[0] .. chambers[5])"),
    ("K_f,chambers[1].K_f", "overlaps 'K_f'"),
    ("alpha,alpha", "is given twice"),
    ("L_e", "moves the coupling point"),
    ("eta", "differs between chambers (0.1, 0.28"),
    ("L_ind,", "comma-separated list"),
])
def test_bad_parameter_names(scenario, text, message):
    with pytest.raises(ParameterError) as err:
        parse_parameters(text, scenario)
    assert message in str(err.value)


def test_zero_start_value_is_refused(scenario):
    no_damping = scenario.replace(beam=replace(scenario.beam, a_M=0.0))
    with pytest.raises(ParameterError, match="starts at 0 in beam.rayleigh.a_M.*positive starting value"):
        parse_parameters("a_M", no_damping)


# -- data files ------------------------------------------------------------------------------
def _csv(path, header, rows):
    path.write_text(header + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return path


GOOD = [(0.0, 0.0, 0.0), (0.1, 500.0, 1e-4), (0.2, 1000.0, 3e-4), (0.3, 1000.0, 4e-4)]


def test_read_data_good_file_ignores_result_columns(scenario, tmp_path):
    rows = [(t, u, 0.0, y, 1.0) for t, u, y in GOOD]
    data = read_data(_csv(tmp_path / "d.csv", "time,u_H,tip_force,tip_deflection,theta_1", rows), scenario)
    assert data.time.tolist() == [0.0, 0.1, 0.2, 0.3]
    assert [name for name, _ in data.inputs] == ["u_H", "tip_force"]
    assert data.tip[-1] == 4e-4


def test_the_simulation_starts_at_the_first_sample(scenario, tmp_path):
    rows = [(0.0, 0.0, 0.0), (0.1, 0.0, 0.0), (0.2, 1000.0, 3e-4), (0.3, 1000.0, 4e-4), (0.45, 0.0, 1e-4)]
    plain = experiment(scenario, read_data(_csv(tmp_path / "a.csv", "time,u_H,tip_deflection", rows), scenario))
    late = [(t + 12.3, u, y) for t, u, y in rows]
    shifted = experiment(scenario, read_data(_csv(tmp_path / "b.csv", "time,u_H,tip_deflection", late), scenario))
    assert shifted.data.time[0] == 12.3 and shifted.time[0] == 0.0
    assert shifted.scenario.simulation.t_end == pytest.approx(0.45, abs=1e-12)
    assert np.allclose(shifted.scenario.signals["u_H"].points, plain.scenario.signals["u_H"].points, atol=1e-12)
    # uneven samples: the model is read 4 times finer than the median step
    assert plain.scenario.simulation.output_interval == pytest.approx(0.1 / 4)


@pytest.mark.parametrize("header, rows, where, message", [
    ("time,tip_deflection", [(t, y) for t, _, y in GOOD], ":1", "missing column 'u_H'"),
    ("time,u_H", [(t, u) for t, u, _ in GOOD], ":1", "missing column 'tip_deflection'"),
    ("time,u_H,tip_deflection", [GOOD[0], GOOD[2], GOOD[1], GOOD[3]], ":4", "time is not strictly increasing"),
    ("time,u_H,tip_deflection", [GOOD[0], (0.1, "nan", 1e-4), GOOD[2], GOOD[3]], ":3", "column 'u_H' is nan"),
    ("time,u_H,tip_deflection", [GOOD[0], GOOD[1], (0.2, 1000.0, "x"), GOOD[3]], ":4",
     "column 'tip_deflection' is not a number"),
    ("time,u_H,u_B,tip_deflection", [(t, u, u, y) for t, u, y in GOOD], ":1",
     "column 'u_B' is not an input of the scenario (its inputs: u_H, tip_force)"),
    ("time,u_H,tip_deflection", [(t, u, 0.0) for t, u, _ in GOOD], "", "tip_deflection is constant"),
])
def test_bad_data_exits_2_with_the_place_named(scenario, tmp_path, capsys, header, rows, where, message):
    path = _csv(tmp_path / "bad.csv", header, rows)
    with pytest.raises(DataError) as err:
        read_data(path, scenario)
    assert message in str(err.value)
    assert str(err.value).startswith(f"{path}{where}: ")
    out = tmp_path / "out"
    code = cli(["identify", str(PAPER), "--data", str(path), "--params", "L_ind", "--out", str(out)])
    assert code == 2
    err_lines = capsys.readouterr().err.strip().splitlines()
    assert len(err_lines) == 1 and message in err_lines[0]
    assert not out.exists()


def test_cli_user_errors_exit_2_before_any_work(tmp_path, capsys):
    good = _csv(tmp_path / "good.csv", "time,u_H,tip_deflection", GOOD)
    out = tmp_path / "out"
    cases = [
        (["--data", str(tmp_path / "missing.csv"), "--params", "L_ind"], "missing.csv: file not found"),
        (["--data", str(good), "--params", "K_F"], "did you mean 'K_f'"),
        (["--data", str(good), "--params", "L_ind", "--validate", str(tmp_path / "nope.csv")],
         "nope.csv: file not found"),
        (["--data", str(good), "--params", "L_ind", "--jobs", "0"], "--jobs: must be at least 1"),
    ]
    for extra, message in cases:
        assert cli(["identify", str(PAPER), *extra, "--out", str(out)]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and message in err[0], err
    assert not out.exists()


# -- measured inputs -------------------------------------------------------------------------
TRAPEZOID = Table(((0.0, 0.0), (0.5, 0.0), (0.52, 1000.0), (2.5, 1000.0), (2.52, 0.0), (4.0, 0.0)))


def test_clean_piecewise_linear_input_keeps_exactly_its_breakpoints():
    t = np.arange(0, 4.0 + 1e-9, 0.002)
    c = piecewise_linear("u_H", t, TRAPEZOID.sample(t))
    kept = np.array(c.table.points)
    assert np.allclose(kept[:, 0], [p[0] for p in TRAPEZOID.points], atol=1e-12)
    assert np.allclose(kept[:, 1], [p[1] for p in TRAPEZOID.points], atol=1e-9)
    assert c.noise_std == 0.0 and c.max_deviation < 1e-9


def test_noisy_input_is_reduced_to_few_breakpoints_and_denoised():
    rng = np.random.default_rng(5)
    t = np.arange(0, 4.0 + 1e-9, 0.002)
    clean = TRAPEZOID.sample(t)
    c = piecewise_linear("u_H", t, clean + rng.normal(0, 10.0, t.size))
    assert c.noise_std == pytest.approx(10.0, rel=0.15)
    assert 6 <= c.breakpoints <= 12  # from 2001 samples
    model = c.table.sample(t)
    assert c.rms_deviation == pytest.approx(10.0, rel=0.1)  # what is left is the noise ...
    plateau = (t > 0.6) & (t < 2.4)
    assert np.max(np.abs(model[plateau] - 1000.0)) < 3.0  # ... averaged out of the knot values


def test_curved_input_within_tolerance():
    t = np.arange(0, 4.0 + 1e-9, 0.01)
    u = 500 + 500 * np.sin(2 * np.pi * 0.5 * t - np.pi / 2)
    c = piecewise_linear("u_H", t, u, relative_tolerance=2e-3)
    assert c.max_deviation <= 2 * c.tolerance and c.tolerance == pytest.approx(2.0)
    assert c.breakpoints < t.size / 4
    exact = piecewise_linear("u_H", t, u, relative_tolerance=0.0)
    assert exact.breakpoints > 0.98 * t.size and exact.max_deviation < 1e-9  # drops only collinear samples


# -- identifiability criterion ---------------------------------------------------------------
def test_ridge_and_dead_parameter_are_named_from_the_jacobian():
    rng = np.random.default_rng(0)
    m = 200
    g, h = rng.normal(size=m), rng.normal(size=m)
    # r depends on 2 log(a) - log(b) through g and on log(c) through h; d does nothing.
    J = np.column_stack([2 * g, -g, h, np.zeros(m)]) / np.sqrt(m)
    a = analyse(J, np.zeros(m), ["a", "b", "c", "d"])
    assert a.identifiable.sum() == 2
    labels = a.unidentifiable
    assert "d" in labels
    assert "a, b (only a^2/b is determined)" in labels
    ridge = next(r for r in a.ridges if r.parameters == ("a", "b"))
    assert ridge.held == "b^2*a"  # the direction (1, 2) along which the output does not change
    assert abs(a.correlation[0, 1]) > 0.99 and abs(a.correlation[0, 2]) < 0.1
    assert a.std_errors(np.ones(4)) == {"a": None, "b": None, "c": 0.0, "d": None}


def test_statistical_part_of_the_criterion():
    m = 400
    rng = np.random.default_rng(1)
    J = np.column_stack([rng.normal(size=m), 0.05 * rng.normal(size=m)]) / np.sqrt(m)  # s ~ 1 and 0.05
    quiet = analyse(J, 1e-5 * rng.normal(size=m), ["p", "q"])
    assert quiet.identifiable.all()
    noisy = analyse(J, 0.01 * rng.normal(size=m), ["p", "q"])  # nu = 0.01 per sample: q known to ~20 %
    assert noisy.identifiable.tolist() == [True, False] and noisy.unidentifiable == ["q"]
    se = quiet.std_errors(np.array([2.0, 3.0]))
    nu = quiet.noise
    cov = nu**2 * np.linalg.inv(J.T @ J)
    assert se["p"] == pytest.approx(2.0 * math.sqrt(cov[0, 0]), rel=1e-9)
    assert se["q"] == pytest.approx(3.0 * math.sqrt(cov[1, 1]), rel=1e-9)


@pytest.mark.parametrize("exps, text", [
    ({"alpha": 2.0, "K_f": -1.0}, "alpha^2/K_f"),
    ({"K_f": 0.5, "alpha": -1.0}, "alpha^2/K_f"),
    ({"x": 1.0, "y": 1.0}, "x*y"),
    ({"x": 1.0, "y": -1.5, "z": -1.0}, "y^(3/2)*z/x"),
    ({"x": 1.0, "y": 2.6}, "y^2.60*x"),
    ({"x": 0.4469, "y": 0.8946}, "y^2*x"),
])
def test_monomial(exps, text):
    assert monomial(exps) == text
