"""Sweeps on a Dask LocalCluster started here (two single-threaded worker processes, one for
the module): the table equals serial runs exactly and in order, seeded draws repeat, a bad
variant stays in its row, the command line writes its files, identification's simulations go
to the cluster. Runs are 0.6 s of the paper scenario."""

from __future__ import annotations

import csv
import dataclasses
import itertools
import json

import numpy as np
import pytest

import phs_blocks as pb
from conftest import PAPER_SCENARIO
from phs_blocks.cli import main
from phs_blocks.scenario import SimulationSpec, dump_yaml
from phs_blocks.sweeps import SweepError, cluster as cluster_module
from phs_blocks.sweeps.cluster import connect

pytestmark = pytest.mark.cluster

distributed = pytest.importorskip("distributed")

T_END = 0.6  # past the pulse's rising edge at 0.5 s


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as lc:
        with distributed.Client(lc) as c:
            yield c


@pytest.fixture(scope="module")
def short() -> pb.Scenario:
    base = pb.load_scenario(PAPER_SCENARIO)
    return base.replace(simulation=SimulationSpec(t_end=T_END, output_interval=0.005))


def serial_metrics(scenario: pb.Scenario) -> dict[str, float]:
    """The metrics of one run, written out here from the result's columns."""
    r = scenario.simulate()
    tip = r["tip_deflection"]
    i = int(np.argmax(np.abs(tip)))
    residual = r["H"] - r["H"][0] - (r["E_supplied"] - r["E_dissipated"])
    settled = 0.0
    for k in range(tip.size):  # the last sample outside 2 % of the largest excursion
        if abs(tip[k] - tip[-1]) > 0.02 * np.max(np.abs(tip - tip[0])):
            settled = r.time[k + 1]
    return {"settling_time": settled if settled <= 0.9 * r.time[-1] else np.nan,
            "peak_tip_deflection": tip[i], "peak_time": r.time[i], "final_tip_deflection": tip[-1],
            "tip_x_at_peak": scenario.beam.length, "tip_y_at_peak": tip[i], "E_supplied": r["E_supplied"][-1],
            "E_dissipated": r["E_dissipated"][-1], "energy_residual": np.max(np.abs(residual)),
            "tip_work": 0.0, "steps": float(r.info["steps"])}


def with_values(scenario: pb.Scenario, K_f: float, amplitude: float) -> pb.Scenario:
    chambers = tuple(dataclasses.replace(c, K_f=K_f) for c in scenario.chambers)
    inputs = dict(scenario.inputs)
    inputs["u_H"] = dataclasses.replace(inputs["u_H"], amplitude=amplitude)
    return scenario.replace(chambers=chambers, inputs=tuple(inputs.items()))


def test_grid_equals_serial_runs_exactly_in_order(client, short):
    K_f, amplitude = [2.0, 3.0, 4.0], [500.0, 1000.0]
    result = pb.sweep(short, {"K_f": K_f, "inputs.u_H.amplitude": amplitude}, client=client)
    table = result.table
    assert len(table) == 6 and table.columns[:2] == ["K_f", "inputs.u_H.amplitude"]
    assert table.columns[-1] == "error" and not any(table["error"])
    for row, (k, a) in zip(table, itertools.product(K_f, amplitude)):
        assert (row["K_f"], row["inputs.u_H.amplitude"]) == (k, a)
        expected = serial_metrics(with_values(short, k, a))
        np.testing.assert_equal({name: row[name] for name in expected}, expected)
        assert row["wall_time"] > 0
    # a stiffer fluid bends less; twice the voltage bends about four times as much (u^2 coupling)
    peaks = table["peak_tip_deflection"].reshape(3, 2)
    assert np.all(np.diff(peaks, axis=0) < 0)
    np.testing.assert_allclose(peaks[:, 1] / peaks[:, 0], 4.0, rtol=0.1)


def test_seeded_monte_carlo_repeats(client, short):
    vary = {"K_f": "normal(3, 0.3)", "alpha_2": "uniform(25, 35)"}
    first = pb.sweep(short, vary, samples=3, seed=11, client=client)
    again = pb.sweep(short, vary, samples=3, seed=11, client=client)
    rng = np.random.default_rng(11)
    np.testing.assert_array_equal(first.table["K_f"], rng.normal(3, 0.3, 3))
    np.testing.assert_array_equal(first.table["alpha_2"], rng.uniform(25, 35, 3))
    for a, b in zip(first.table, again.table):
        a.pop("wall_time"), b.pop("wall_time")
        np.testing.assert_equal(a, b)
    assert first.provenance()["seed"] == 11 and first.provenance()["samples"] == 3


def test_a_bad_variant_is_reported_in_its_row_and_the_others_run(client, short):
    def fails_above_3(scenario, result):  # a metric that breaks for one variant, on its worker
        if scenario.chambers[0].K_f > 3.5:
            raise ZeroDivisionError("division by zero")
        return float(result["tip_deflection"][-1])

    result = pb.sweep(short, {"K_f": [2.0, -1.0, 3.0, 4.0]}, metrics=["peak_tip_deflection", fails_above_3],
                      client=client)
    table = result.table
    assert table["error"][1] == "chambers[0].K_f: must be positive, got -1 (set by K_f)"
    assert table["error"][3] == "ZeroDivisionError: division by zero"
    assert result.failed == [1, 3]
    assert np.isnan(table["peak_tip_deflection"][1])
    for i, k in ((0, 2.0), (2, 3.0)):
        assert table["error"][i] == ""
        assert table["peak_tip_deflection"][i] == serial_metrics(with_values(short, k, 1000.0))["peak_tip_deflection"]
    counts = result.provenance()["counts"]
    assert counts == {"variants": 4, "ran": 2, "invalid": 1, "failed": 1}


def test_cli_sweep_on_a_scheduler_writes_table_provenance_plots_and_runs(client, short, tmp_path, capsys):
    path = tmp_path / "short.yaml"
    path.write_text(dump_yaml(short.to_dict()))
    out = tmp_path / "out"
    code = main(["sweep", str(path), "--vary", "K_f_3=2,4", "--vary", "inputs.u_H.amplitude=500:1000:2",
                 "--scheduler", client.scheduler.address, "--save-runs", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    with open(out / "sweep.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0])[:3] == ["K_f_3", "inputs.u_H.amplitude", "peak_tip_deflection"]
    assert [(r["K_f_3"], r["inputs.u_H.amplitude"]) for r in rows] == [
        ("2.0", "500.0"), ("2.0", "1000.0"), ("4.0", "500.0"), ("4.0", "1000.0")]
    scenario = pb.load_scenario(path)
    chambers = list(scenario.chambers)
    chambers[2] = dataclasses.replace(chambers[2], K_f=4.0)
    variant = scenario.replace(chambers=tuple(chambers))  # K_f_3 = 4, amplitude 1000 (the file's)
    reference = variant.simulate()
    assert float(rows[3]["peak_tip_deflection"]) == serial_metrics(variant)["peak_tip_deflection"]
    reference.to_csv(tmp_path / "reference.csv")
    assert (out / "runs" / "variant-00003.csv").read_text() == (tmp_path / "reference.csv").read_text()
    info = json.loads((out / "sweep.json").read_text())
    assert info["phs_blocks_version"] == pb.__version__
    assert info["scenario"]["hash"] == scenario.digest()
    assert pb.Scenario.from_dict(info["scenario"]["definition"]) == scenario.replace(source=None)
    assert info["sets"]["K_f_3"] == ["chambers[2].K_f"]
    assert [v["values"] for v in info["variants"]][3] == {"K_f_3": 4.0, "inputs.u_H.amplitude": 1000.0}
    assert info["variants"][3]["hash"] == variant.replace(source=None).digest()
    assert info["cluster"]["scheduler"] == client.scheduler.address and len(info["cluster"]["workers"]) == 2
    assert "--scheduler" in info["command"]
    for name in ("sweep_K_f_3.png", "sweep_inputs.u_H.amplitude.png", "heatmap.png"):
        assert (out / name).stat().st_size > 0
    assert "4 of 4 variants ran" in capsys.readouterr().out


def test_workers_must_run_this_phs_blocks(client, monkeypatch):
    monkeypatch.setattr(cluster_module, "__version__", "0.0.0-other")
    with pytest.raises(SweepError, match="runs phs_blocks 0.1.0, this machine 0.0.0-other"):
        connect(client)


def test_an_unreachable_scheduler_exits_2(tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cluster_module, "CONNECT_TIMEOUT", 0.5)
    out = tmp_path / "out"
    assert main(["sweep", str(PAPER_SCENARIO), "--vary", "K_f=2,3", "--scheduler", "tcp://127.0.0.1:9",
                 "--out", str(out)]) == 2
    assert capsys.readouterr().err.startswith("error: tcp://127.0.0.1:9: cannot reach a Dask scheduler")
    assert not out.exists()


def test_identification_simulations_on_the_cluster_equal_local_ones(client, short):
    from phs_blocks.identify import experiment, parse_parameters
    from phs_blocks.identify.simulation_pool import Evaluator, SimulationPool
    from phs_blocks.identify.data import MeasuredData

    run = short.simulate()
    data = MeasuredData(source="run", time=run.time, inputs=(("u_H", run["u_H"]),), tip=run["tip_deflection"])
    exp = experiment(short, data, 2e-3)
    parameters = parse_parameters("K_f,alpha", short)
    values = [np.array([3.0, 30.5]), np.array([2.5, 29.0]), np.array([3.5, 31.0])]
    with SimulationPool(exp, parameters, scheduler=client.scheduler.address) as pool:
        assert pool.jobs == 2
        tips = pool.map(values)
    local = Evaluator(exp, parameters)
    for v, tip in zip(values, tips):
        np.testing.assert_array_equal(tip, local.tip(v))


def test_cli_identify_on_a_scheduler_matches_a_local_identification(client, short, tmp_path, capsys):
    from phs_blocks.identify import identify

    path, data, out = tmp_path / "short.yaml", tmp_path / "measured.csv", tmp_path / "out"
    path.write_text(dump_yaml(short.to_dict()))
    short.replace(beam=dataclasses.replace(short.beam, a_K=0.03)).simulate().to_csv(data)
    code = main(["identify", str(path), "--data", str(data), "--params", "a_K", "--scheduler",
                 client.scheduler.address, "--max-iterations", "4", "--no-plots", "--quiet", "--out", str(out)])
    assert code == 0, capsys.readouterr().err
    assert f"on the Dask scheduler {client.scheduler.address}" in capsys.readouterr().out
    report = json.loads((out / "report.json").read_text())
    local = identify(pb.load_scenario(path), data, "a_K", jobs=1, max_iterations=4)
    assert report["params"]["a_K"] == local.params["a_K"]
    assert local.fit > local.fit_start and report["params"]["a_K"] != short.beam.a_K


def test_cli_static_sweep_is_the_tip_voltage_curve_of_equilibria(client, tmp_path, capsys):
    """--static: one equilibrium per amplitude with the pulse held at its level; the curve rises
    monotonically and, while the beam is straight, as the square of the voltage (the chambers'
    electrostatic force goes as V^2)."""
    out = tmp_path / "static"
    amplitudes = [100.0, 200.0, 1000.0, 3000.0, 6000.0]
    code = main(["sweep", str(PAPER_SCENARIO), "--vary", "inputs.u_H.amplitude=" + ",".join(map(str, amplitudes)),
                 "--static", "--scheduler", client.scheduler.address, "--out", str(out), "--quiet"])
    assert code == 0, capsys.readouterr().err
    with open(out / "sweep.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0])[:3] == ["inputs.u_H.amplitude", "tip_deflection", "peak_tip_deflection"]
    scenario = pb.load_scenario(PAPER_SCENARIO)
    tips = []
    for row, amplitude in zip(rows, amplitudes):
        reference = scenario.equilibrium({"u_H": amplitude})
        for name in ("tip_deflection", "tip_rotation", "tip_x", "tip_y", "H"):
            assert float(row[name]) == reference[name][0], name
        tips.append(float(row["tip_deflection"]))
    assert np.all(np.diff(tips) > 0)
    assert tips[1] / tips[0] == pytest.approx(4.0, rel=1e-3)
    info = json.loads((out / "sweep.json").read_text())
    assert info["mode"] == {"static": True, "hold": "peak"}
    assert info["metrics"]["tip_rotation"]["unit"] == "rad"
    assert "--static" in info["command"]
    assert (out / "sweep_inputs.u_H.amplitude.png").stat().st_size > 0
    assert "largest static tip deflection" in capsys.readouterr().out


def test_static_sweep_held_at_t_end_and_own_metrics(client, short):
    """hold='end' is equilibrium() itself: the pulse is off at t_end, so the beam rests straight;
    a user metric sees the one-row equilibrium."""
    def curvature(scenario, result):
        return float(result["tip_rotation"][0] / scenario.beam.length)

    late = short.replace(simulation=SimulationSpec(t_end=7.0, output_interval=0.1))
    result = pb.sweep(late, {"inputs.u_H.amplitude": [500.0, 1000.0]}, metrics=["tip_deflection", curvature],
                      client=client, static=True, hold="end")
    assert np.all(result.table["tip_deflection"] == 0.0)
    held = pb.sweep(late, {"inputs.u_H.amplitude": [500.0, 1000.0]}, metrics=["tip_rotation", curvature],
                    client=client, static=True)
    for row, amplitude in zip(held.table, (500.0, 1000.0)):
        rotation = late.equilibrium({"u_H": amplitude})["tip_rotation"][0]
        assert row["curvature"] == rotation / late.beam.length and row["tip_rotation"] == rotation
