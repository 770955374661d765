"""Build once, run many: a scenario's system is reused for the same model and recomputed in C
for other values on the same structure; every run equals the run of a system assembled from
scratch, to the bit."""

import dataclasses

import numpy as np
import pytest

import phs_blocks as pb
from conftest import PAPER_SCENARIO
from phs_blocks.core.block_checks import check_block, shipped
from phs_blocks.scenario import SimulationSpec
from phs_blocks.scenario import cache
from phs_blocks.scenario.shipped import shipped_scenario, shipped_scenarios


@pytest.fixture(scope="module")
def short():
    sc = pb.load_scenario(PAPER_SCENARIO)
    return sc.replace(simulation=SimulationSpec(t_end=1.0, output_interval=0.05, rtol=1e-6))


def fresh(scenario):
    return scenario.simulate(system=scenario.build(reuse=False))


def identical(a, b):
    return a.names == b.names and all(np.array_equal(a[n], b[n], equal_nan=True) for n in a.names)


@pytest.mark.parametrize("values", [{"K_f": 2.5}, {"E": 3.1e7, "L_ind": 120.0},
                                    {"R": 12.0, "alpha": 29.0, "K_f_3": 2.2, "a_K": 0.03, "eta_2": 0.4}])
def test_a_values_variant_runs_as_a_scenario_assembled_from_scratch(short, values):
    short.build()  # the structure is known
    before = cache.counts()
    variant = short.with_values(values)
    reused = variant.simulate()
    after = cache.counts()
    assert after["variants"] == before["variants"] + 1 and after["assembled"] == before["assembled"]
    assert identical(reused, fresh(variant))


def test_the_same_model_is_the_same_system(short):
    system = short.build()
    louder = short.replace(inputs=tuple((n, pb.Pulse(1500.0, 0.1, 0.6) if n == "u_H" else s) for n, s in short.inputs))
    assert louder.build() is system and pb.load_scenario(PAPER_SCENARIO).build() is pb.load_scenario(
        PAPER_SCENARIO).build()
    assert identical(louder.simulate(), fresh(louder))


def test_structure_and_zeros_are_assembled(short):
    short.build()
    moved = short.replace(beam=dataclasses.replace(short.beam, nodes=None, max_element_length=0.004))  # a mesh
    before = cache.counts()
    moved.build()
    assert cache.counts()["assembled"] == before["assembled"] + 1
    undamped = short.with_values(a_K=0.0)  # 0 removes the entries of a_K K from R's pattern
    before = cache.counts()
    system = undamped.build()
    assert cache.counts()["assembled"] == before["assembled"] + 1
    assert system.plan.R.nnz == undamped.build(reuse=False).plan.R.nnz


def test_a_refused_value_is_the_assembly_s_error(short):
    short.build()
    with pytest.raises(pb.PhsBlocksError, match="must be positive"):
        short.with_values(K_f=-1.0).build()


@pytest.mark.parametrize("name", shipped_scenarios())
def test_shipped_blocks_keep_the_block_protocol(name):
    """The graph does not check blocks of the package's own classes again for every instance:
    here every block of every shipped scenario is."""
    model = pb.load_scenario(shipped_scenario(name)).interconnection()
    checked = 0
    for name, block in model.blocks():
        check_block(block, name)
        checked += shipped(type(block))
    assert checked > 0



def test_an_unchanged_file_loads_as_the_same_scenario_and_an_edited_one_is_read_again(tmp_path):
    path = tmp_path / "s.yaml"
    text = PAPER_SCENARIO.read_text()
    path.write_text(text)
    first = pb.load_scenario(path)
    assert pb.load_scenario(path) is first
    path.write_text(text.replace("t_end: 10.0", "t_end: 2.0"))
    edited = pb.load_scenario(path)
    assert edited.simulation.t_end == 2.0 and first.simulation.t_end == 10.0
    path.write_text(text.replace("t_end: 10.0", "t_end: -1.0"))
    with pytest.raises(pb.ScenarioError, match="t_end"):
        pb.load_scenario(path)
