"""Sweeps in threads of this process: rows equal to runs of systems assembled from scratch, in
variant order; a journal that keeps what an interrupted sweep finished, and resumes it."""

import json

import numpy as np
import pytest

import phs_blocks as pb
from conftest import PAPER_SCENARIO
from phs_blocks.cli import main
from phs_blocks.scenario import SimulationSpec
from phs_blocks.sweeps import SweepError, execute, plan

T_END = 0.6  # past the pulse's rising edge at 0.5 s


@pytest.fixture(scope="module")
def short() -> pb.Scenario:
    base = pb.load_scenario(PAPER_SCENARIO)
    return base.replace(simulation=SimulationSpec(t_end=T_END, output_interval=0.01))


def peak(scenario, result):
    return float(np.max(np.abs(result["tip_deflection"])))


def test_threads_equal_runs_assembled_from_scratch_in_order(short):
    vary = {"K_f": [2.0, 3.5], "E": [2.5e7, 3e7], "inputs.u_H.amplitude": [800.0, 1200.0]}
    result = pb.sweep(short, vary, metrics=["peak_tip_deflection", "E_supplied", "steps"], workers=2)
    assert result.cluster["scheduler"] == "threads" and result.cluster["threads"] == 2 and not result.failed
    for row, variant in zip(result.table, result.plan.variants):
        r = variant.simulate(system=variant.build(reuse=False))
        tip = r["tip_deflection"]
        assert row["peak_tip_deflection"] == tip[int(np.argmax(np.abs(tip)))]
        assert row["E_supplied"] == r["E_supplied"][-1] and row["steps"] == r.info["steps"]
        assert row["K_f"] == variant.chambers[0].K_f and row["E"] == variant.beam.E


def test_a_failed_variant_is_its_row_in_threads(short):
    def picky(scenario, result):
        if scenario.chambers[0].K_f > 3:
            raise ValueError("too stiff")
        return peak(scenario, result)

    result = pb.sweep(short, {"K_f": [2.0, 4.0, 2.5]}, metrics=[picky], workers=2)
    assert result.failed == [1] and result.table[1]["error"] == "ValueError: too stiff"
    assert np.isfinite(result.table[0]["picky"]) and np.isfinite(result.table[2]["picky"])


class Interrupt(BaseException):
    """Stands for Ctrl-C in the middle of a sweep."""


def test_an_interrupted_sweep_keeps_its_rows_and_resumes_to_the_same_table(short, tmp_path):
    journal = tmp_path / "sweep.partial.jsonl"
    vary = {"K_f": "uniform(2, 4)"}
    calls = []
    interrupt = [True]

    def tip(scenario, result):  # the sixth run is interrupted
        calls.append(1)
        if interrupt[0] and len(calls) == 6:
            raise Interrupt()
        return peak(scenario, result)

    the_plan = plan(short, vary, samples=10, metrics=[tip], seed=5)
    with pytest.raises(Interrupt):
        execute(the_plan, workers=1, journal=journal)
    kept = journal.read_text().splitlines()
    assert json.loads(kept[0])["seed"] == 5 and len(kept) == 1 + 5  # five rows finished
    calls.clear()
    interrupt[0] = False
    resumed = execute(the_plan, workers=2, journal=journal, resume=True)
    assert resumed.cluster["resumed"] == 5 and len(calls) == 5  # only the other five ran
    whole = execute(plan(short, vary, samples=10, metrics=[peak], seed=5), workers=2)
    assert np.array_equal(resumed.table["tip"], whole.table["peak"]) and not resumed.failed
    other = plan(short, vary, samples=10, metrics=[tip], seed=6)
    with pytest.raises(SweepError, match="another sweep"):
        execute(other, workers=1, journal=journal, resume=True)


def test_cli_resume_takes_the_journal_s_seed(short, tmp_path, capsys):
    path = tmp_path / "short.yaml"
    path.write_text(pb.scenario.dump_yaml(short.to_dict()))
    out = tmp_path / "out"
    args = ["sweep", str(path), "--vary", "K_f=uniform(2,4)", "--samples", "3", "--metrics",
            "peak_tip_deflection", "--no-plots", "--quiet", "--out", str(out)]
    assert main(args + ["--seed", "9"]) == 0
    first = (out / "sweep.csv").read_text()
    assert not (out / "sweep.partial.jsonl").exists()
    assert "variants/s" in capsys.readouterr().out
    assert main(args + ["--resume"]) == 0  # no journal: a fresh sweep, with a fresh seed
    assert main(args + ["--seed", "9", "--resume"]) == 0
    assert (out / "sweep.csv").read_text() == first
