"""Invalid interconnections are refused with clear errors; the graph prints and checks."""

import numpy as np
import pytest

import phs_blocks as pb
from reference_hasel import PAPER_BEAM, PAPER_NODES


@pytest.fixture
def beam():
    return pb.EulerBernoulliBeam(nodes=tuple(PAPER_NODES), **PAPER_BEAM)


def hasel_parts(model, name, chamber=pb.Chamber()):
    model.add(f"{name}.hydraulics", chamber.hydraulics())
    model.add(f"{name}.electrics", chamber.electrics())


def test_port_connected_twice(beam):
    model = pb.Interconnection()
    model.add("beam", beam)
    hasel_parts(model, "a")
    hasel_parts(model, "b")
    model.connect("a.hydraulics.rotation", "beam.torque[3]")
    with pytest.raises(pb.InterconnectionError, match="already connected to a.hydraulics.rotation") as err:
        model.connect("b.hydraulics.rotation", "beam.torque[3]")
    assert err.value.path == "beam.torque[3]"


def test_required_port_left_dangling(beam):
    model = pb.Interconnection()
    model.add("beam", beam)
    hasel_parts(model, "a")
    model.connect("a.hydraulics.theta", "beam.psi[3]")
    model.connect("a.electrics.theta", "beam.psi[3]")
    model.connect("a.electrics.l_p", "a.hydraulics.l_p")
    model.expose("a.electrics.voltage", "u_H")
    with pytest.raises(pb.InterconnectionError, match="required port is not connected") as err:
        model.assemble()
    assert err.value.path == "a.hydraulics.rotation"


def test_reference_left_unbound(beam):
    model = pb.Interconnection()
    model.add("beam", beam)
    hasel_parts(model, "a")
    model.connect("a.hydraulics.rotation", "beam.torque[3]")
    model.connect("a.hydraulics.theta", "beam.psi[3]")
    model.connect("a.electrics.theta", "beam.psi[3]")
    model.expose("a.electrics.voltage", "u_H")
    with pytest.raises(pb.InterconnectionError, match="reference is not bound") as err:
        model.check()
    assert err.value.path == "a.electrics.l_p"


def test_units_causality_and_names_are_checked(beam):
    model = pb.Interconnection()
    model.add("beam", beam)
    hasel_parts(model, "a")
    with pytest.raises(pb.InterconnectionError, match="units differ"):
        model.connect("a.hydraulics.rotation", "beam.force[2]")
    with pytest.raises(pb.InterconnectionError, match="causality conflict"):
        model.connect("beam.torque[2]", "beam.torque[4]")
    with pytest.raises(pb.InterconnectionError, match="units differ"):
        model.connect("a.electrics.l_p", "beam.psi[2]")
    with pytest.raises(pb.InterconnectionError, match="momentum states cannot be shared"):
        model.connect("a.electrics.theta", "beam.p_psi[2]")
    with pytest.raises(pb.InterconnectionError, match="no such port, state or reference; beam has"):
        model.connect("a.hydraulics.rotation", "beam.torque[99]")
    with pytest.raises(pb.InterconnectionError, match="already in the graph"):
        model.add("beam", beam)
    with pytest.raises(pb.InterconnectionError, match="cannot connect a port to a state"):
        model.connect("a.hydraulics.rotation", "beam.psi[2]")


def test_chamber_overlapping_another(beam):
    chambers = [pb.Chamber(start=0.0), pb.Chamber(start=0.015)]
    with pytest.raises(pb.LayoutError, match=r"overlaps chambers\[0\]") as err:
        pb.curling_actuator(beam, chambers)
    assert err.value.path == "chambers[1].start"


def test_chamber_sticking_out_of_the_beam(beam):
    with pytest.raises(pb.LayoutError, match="outside the beam") as err:
        pb.curling_actuator(beam, [pb.Chamber(start=0.105)])
    assert err.value.path == "chambers[0].start"


def test_coupling_point_without_mesh_node():
    beam = pb.EulerBernoulliBeam(nodes=(0.0, 0.01, 0.02, 0.12), **PAPER_BEAM)
    with pytest.raises(pb.LayoutError, match="no mesh node at the coupling point 0.015") as err:
        pb.curling_actuator(beam, [pb.Chamber(start=0.0)])
    assert err.value.path == "chambers[0]"


def test_touching_chambers_and_a_chamber_ending_at_the_tip_are_fine(beam):
    chambers = [pb.Chamber(start=0.08), pb.Chamber(start=0.10)]  # 0.10 + 0.02 == 0.12 (rounding)
    pb.curling_actuator(beam, chambers).check()


def test_generated_mesh_has_every_chamber_point_and_short_elements():
    chambers = [pb.Chamber(start=0.013), pb.Chamber(start=0.071), pb.Chamber(start=0.152)]
    nodes = pb.mesh_nodes(0.2, chambers, 0.004)
    for c in chambers:
        for z in (c.start, c.coupling_point, c.end):
            assert np.min(np.abs(np.array(nodes) - z)) < 1e-15
    assert nodes[0] == 0.0 and nodes[-1] == 0.2
    assert np.max(np.diff(nodes)) <= 0.004 * (1 + 1e-12)


def test_graph_describes_connections(paper_beam):
    chambers = [pb.Chamber(start=0.02 * i) for i in range(6)]
    model = pb.curling_actuator(paper_beam, chambers)
    text = model.describe()
    assert "13 blocks, 66 states" in text
    assert "beam.torque[1] <-> chamber1.hydraulics.rotation" in text or \
        "chamber1.hydraulics.rotation <-> beam.torque[1]" in text
    assert "chamber6.electrics.theta == beam.psi[11]" in text
    assert "tip_force [N] -> beam.force[12]" in text
    assert model.graph.number_of_nodes() > 100  # blocks, ports, states, references, inputs


def test_replace_swaps_parameters_and_keeps_connections(paper_beam):
    chambers = [pb.Chamber(start=0.02 * i) for i in range(6)]
    model = pb.curling_actuator(paper_beam, chambers)
    before = model.assemble()
    model.replace("chamber2.electrics", pb.Chamber(start=0.02, L_ind=70.0).electrics())
    after = model.assemble()
    x = before.x0.copy()
    i = before.index("chamber2.electrics.phi")
    x[i] = 10.0
    assert after.H(x) == pytest.approx(2 * before.H(x), rel=1e-12)  # phi^2 / (2 L): L halved
    with pytest.raises(pb.InterconnectionError, match="same class"):
        model.replace("chamber2.electrics", pb.Chamber().hydraulics())


def test_a_dissipation_part_on_a_displacement_is_refused_naming_the_block():
    """State-dependent dissipation acts on velocities; a part acting on a displacement is an
    error naming the block (it was a NameError in the error path)."""
    from dataclasses import dataclass

    from oscillator import Oscillator

    @dataclass(frozen=True)
    class DampedDisplacement(Oscillator):
        def dissipation_parts(self):
            return [(self, [1], [1])]  # own state 1 is q

    model = pb.Interconnection()
    model.add("osc", DampedDisplacement(2.0, 50.0, 0.4))
    model.expose("osc.force", "F")
    with pytest.raises(pb.InterconnectionError, match="osc: a dissipation part must act on kinetic states"):
        model.assemble()
