"""The energy audit at every tolerance and for every kind of drive, the run judging its own audit,
and non-finite runs ending with the package's error (issue 11)."""

from __future__ import annotations

import dataclasses
import time

import numpy as np
import pytest
from conftest import PAPER_SCENARIO

import phs_blocks as pb
from phs_blocks.cli import main
from phs_blocks.scenario import dump_yaml
from phs_blocks.simulate import SolverError, Stepper
from phs_blocks.simulate.tolerances import input_energy


def tip_force_only(rtol: float, method: str = "radau") -> pb.Scenario:
    """The paper actuator with u_H = 0 and only a 2 mN tip-force pulse from 0.1 s to 1 s."""
    data = pb.load_scenario(PAPER_SCENARIO).to_dict()
    data["inputs"] = {"u_H": {"kind": "constant", "value": 0.0},
                      "tip_force": {"kind": "pulse", "amplitude": 0.002, "t_on": 0.1, "t_off": 1.0}}
    data["simulation"] = {"t_end": 2.0, "output_interval": 0.01, "rtol": rtol, "method": method}
    return pb.Scenario.from_dict(data)


def audit(result: pb.Result) -> float:
    """max |H - H(0) - (E_supplied - E_dissipated)| / max(|E_supplied|, |H|), from the columns."""
    H, S, D = result["H"], result["E_supplied"], result["E_dissipated"]
    return float(np.max(np.abs(H - H[0] - (S - D))) / max(np.max(np.abs(S)), np.max(np.abs(H))))


@pytest.fixture(scope="module")
def reference():
    return tip_force_only(1e-10).simulate()


@pytest.mark.parametrize("rtol", [1e-3, 1e-4, 1e-6])
def test_a_mechanical_drive_closes_the_audit_within_100_rtol_with_radau(rtol, reference):
    result = tip_force_only(rtol).simulate()
    assert audit(result) <= 100 * rtol  # was 4.48 at 1e-3, 2.36 at 1e-4, 2.5e-3 at 1e-6
    assert result.relative_energy_residual == pytest.approx(audit(result), rel=1e-12)
    assert result.energy_audit_ok and result.info["energy_audit_ok"]
    # the energies themselves, not only their balance (E_dissipated was 7.7x too large at 1e-3)
    for name in ("E_supplied", "E_dissipated"):
        assert abs(result[name][-1] - reference[name][-1]) <= 100 * rtol * reference["E_supplied"].max()


@pytest.mark.parametrize("rtol", [1e-3, 1e-4, 1e-6])
def test_the_discrete_gradient_closes_the_audit_to_rounding_at_every_rtol(rtol, reference):
    result = tip_force_only(rtol, "discrete_gradient").simulate()
    assert result.info["method"] == "discrete_gradient"
    assert audit(result) <= 1e-10
    tip, ref = result["tip_deflection"], reference["tip_deflection"]
    assert np.max(np.abs(tip - ref)) <= 10 * max(rtol, 1e-4) * np.max(np.abs(ref))


def test_the_energy_scale_is_the_energy_the_inputs_put_in(reference):
    # the tip force's static work F^2 / (2 k_tip) against the run's peak energy (the pulse is held
    # long enough for the strip to settle at its static deflection)
    sc = tip_force_only(1e-6)
    system = sc.build()
    scale = input_energy(system, sc.input_signals(system), 2.0)
    deflection = reference["tip_deflection"][np.searchsorted(reference.time, 0.95)]
    static = 0.5 * 0.002 * deflection
    assert static / 2 < scale < 2 * static
    assert 0.5 < reference["H"].max() / scale < 3


def test_the_summary_and_the_cli_judge_the_audit(capsys):
    from phs_blocks.cli import _warn_energy_balance

    t = np.linspace(0.0, 1.0, 11)
    S, D = 10.0 * t, 2.0 * t
    good = pb.Result(t, {"H": S - D + 1e-6 * t, "E_supplied": S, "E_dissipated": D}, info={"rtol": 1e-6})
    bad = pb.Result(t, {"H": S - D + 1e-2 * t, "E_supplied": S, "E_dissipated": D}, info={"rtol": 1e-6})
    assert good.relative_energy_residual == pytest.approx(1e-7) and good.energy_audit_ok
    assert bad.relative_energy_residual == pytest.approx(1e-3) and bad.energy_audit_ok is False
    assert "(1.00e-03 of max(|E_supplied|, H))" in bad.summary()
    _warn_energy_balance(good)
    assert capsys.readouterr().err == ""
    _warn_energy_balance(bad)
    err = capsys.readouterr().err
    assert "warning: the energy balance is off by 0.001 " in err and "tolerance is too loose" in err
    # a run that held its energy from the start: judged by H, not by E_supplied = 0
    free = pb.Result(t, {"H": 5.0 - 1e-3 * t, "E_supplied": 0 * t, "E_dissipated": 0 * t}, info={"rtol": 1e-6})
    assert free.relative_energy_residual == pytest.approx(1e-3 / 5.0)


def test_cli_prints_the_residual_relative_to_the_run(tmp_path, capsys):
    path = tmp_path / "tip.yaml"
    path.write_text(dump_yaml(tip_force_only(1e-3).to_dict()))
    assert main(["simulate", str(path), "--out", str(tmp_path / "out"), "--no-plots", "--quiet"]) == 0
    out, err = capsys.readouterr()
    assert "of max(|E_supplied|, H))" in out and "warning" not in err


# -- non-finite runs -----------------------------------------------------------------------------
def test_a_nan_parameter_through_the_python_api_raises_the_packages_error():
    sc = pb.load_scenario(PAPER_SCENARIO)
    start = time.perf_counter()
    with pytest.raises(pb.PhsBlocksError, match="K_f"):
        chamber = dataclasses.replace(sc.chambers[0], K_f=float("nan"))
        pb.simulate(sc.replace(chambers=(chamber, *sc.chambers[1:])), t_end=0.1)
    assert time.perf_counter() - start < 5


@pytest.mark.parametrize("method", ["radau", "discrete_gradient"])
def test_a_nan_state_ends_the_run_with_a_solver_error(method):
    system = pb.load_scenario(PAPER_SCENARIO).build()
    x0 = np.zeros(system.n_states)
    x0[system.index("beam.v[3]")] = np.nan
    with pytest.raises(SolverError, match="not finite"):
        pb.simulate(system, {"u_H": 1000.0}, 0.1, x0=x0, method=method)


def test_a_stepper_refuses_a_non_finite_time():
    stepper = Stepper(pb.load_scenario(PAPER_SCENARIO).build())
    with pytest.raises(SolverError, match="not finite"):
        stepper.advance(float("inf"))
    stepper.advance(1e-3)  # and goes on
    assert stepper.t == 1e-3


def test_cli_answers_an_absurd_stiffness_in_one_line(tmp_path, capsys):
    data = pb.load_scenario(PAPER_SCENARIO).to_dict()
    data["beam"]["youngs_modulus"] = 1e300
    path = tmp_path / "absurd.yaml"
    path.write_text(dump_yaml(data))
    assert main(["simulate", str(path), "--out", str(tmp_path / "out"), "--no-plots", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "youngs_modulus" in err
    assert not (tmp_path / "out").exists()
    data["beam"]["youngs_modulus"] = 1e99  # accepted by the format; the integrator cannot follow it
    path.write_text(dump_yaml(data))
    assert main(["simulate", str(path), "--out", str(tmp_path / "out"), "--no-plots", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("error: ")
    assert not (tmp_path / "out" / "results.csv").exists()
