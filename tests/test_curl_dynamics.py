"""Curling dynamics without wasted steps: the geometrically exact strip under a tip-force step
and a tip-moment step (issue 20), counted from the runs' stats and checked against the same runs
at rtol 1e-8, the elastica, the cantilever's frequencies and the elements' rotation-mode
frequency sqrt(12 E / rho) / h (all independent of the engine's earlier outputs).

Before this work (commit 1abfd3d), the tip-force step (P L^2/EI = 2, 0.5 s, rtol 1e-6) took
62 accepted / 82 rejected steps on the paper's mesh and 133 / 203 on 24 elements; the tip-moment
step with a_K = 0 took 19,887 / 2,414 (tools/curl_dynamics.py prints both)."""

import warnings

import numpy as np
import pytest
import scipy.linalg as sla

import phs_blocks as pb
from phs_blocks.blocks.geometric_beam import DampingWarning
from phs_blocks.simulate import Constant, SolverSettings, simulate_system
from reference_hasel import PAPER_BEAM, PAPER_NODES

L = PAPER_NODES[-1]
E, I, RHO, A = (PAPER_BEAM[k] for k in ("E", "I", "rho", "A"))
EI = E * I
MESHES = {"paper": tuple(PAPER_NODES), "24 elements": tuple(np.linspace(0.0, L, 25))}
#: The elastica's tip under a dead tip load P L^2/EI = 2 (x/L, y/L; docs/model.md, section 5a).
ELASTICA_2 = (0.83936, 0.49346)
#: Cantilever eigenvalues beta_n L.
BETA_L = np.array([1.8751040687, 4.6940911330, 7.8547574382, 10.9955407349])


def strip(nodes, **damping):
    beam = pb.GeometricallyExactBeam(nodes=nodes, **{**PAPER_BEAM, **damping})
    model = pb.Interconnection()
    model.add("beam", beam)
    model.expose(f"beam.{beam.tip_port}", "tip_force")
    model.expose(f"beam.{beam.tip_torque_port}", "tip_moment")
    return beam, model.assemble()


def run(beam, system, force, moment, rtol, t_end=0.5):
    """The run's stats and the tip (x, y) / L at 501 instants."""
    traj = simulate_system(system, [Constant(force), Constant(moment)], t_end, t_end / 500,
                           SolverSettings(rtol=rtol))
    return traj.stats, beam.centreline(traj.x[:, beam.n_dofs:])[:, -1] / L


def largest_distance(a, b):
    return float(np.max(np.linalg.norm(a - b, axis=1)))


@pytest.mark.parametrize("mesh", MESHES)
def test_a_tip_force_step_wastes_no_steps_and_matches_a_tight_run(mesh):
    """P L^2/EI = 2 from rest, the paper's damping, 0.5 s at rtol 1e-6: at most a quarter of the
    steps rejected (was 82 of 62 and 203 of 133), within 1e-3 L of the rtol 1e-8 run."""
    beam, system = strip(MESHES[mesh])
    P = 2 * EI / L ** 2
    stats, tip = run(beam, system, P, 0.0, 1e-6)
    tight, reference = run(beam, system, P, 0.0, 1e-8)
    assert 4 * stats["rejected"] <= stats["steps"], stats
    assert stats["steps"] <= 50 and stats["factorisations"] <= 200, stats  # were 62-133 and 729-1785
    assert 4 * tight["rejected"] <= tight["steps"], tight
    assert largest_distance(tip, reference) <= 1e-3
    assert tip[-1, 1] > 0.2  # it did lift (the elastica's 0.49 L is seconds away: the strip rings)


@pytest.mark.long
@pytest.mark.parametrize("mesh", MESHES)
def test_a_tip_moment_step_without_stiffness_damping_takes_hundreds_of_steps_not_twenty_thousand(mesh):
    """M L/EI = pi (half a turn at rest) from rest with a_K = 0, 0.5 s at rtol 1e-6: the elements'
    rotation modes are damped (with a warning), so the run takes at most 3,000 steps in all (was
    22,301 on the paper's mesh), within 1e-3 L of the rtol 1e-8 run."""
    with pytest.warns(DampingWarning, match="rotation modes"):
        beam, system = strip(MESHES[mesh], a_K=0.0)
    M = np.pi * EI / L
    stats, tip = run(beam, system, 0.0, M, 1e-6)
    tight, reference = run(beam, system, 0.0, M, 1e-8)
    assert stats["steps"] + stats["rejected"] <= 3000, stats
    assert 4 * stats["rejected"] <= stats["steps"], stats
    assert largest_distance(tip, reference) <= 1e-3
    assert np.linalg.norm(tip[-1] - (0.0, 2 / np.pi)) < 0.6  # curling towards the half-turn arc


@pytest.mark.parametrize("mesh", MESHES)
def test_a_damped_tip_force_run_comes_to_rest_at_the_elastica_without_wasted_steps(mesh):
    """The same step with a_M = 5 1/s (overdamped), 20 s: the strip settles on the elastica
    (P L^2/EI = 2) within 1e-3 L, with long steps and at most a quarter of them rejected."""
    beam, system = strip(MESHES[mesh], a_M=5.0)
    stats, tip = run(beam, system, 2 * EI / L ** 2, 0.0, 1e-6, t_end=20.0)
    assert np.allclose(tip[-1], ELASTICA_2, atol=1e-3)
    assert 4 * stats["rejected"] <= stats["steps"] <= 150, stats


def test_the_rotation_modes_are_damped_and_the_strip_is_not():
    """With a_K = 0 each element's end rotations ring against its chord at sqrt(12 E / rho) / h
    (rotary inertia rho I on the bending stiffness); the strip damps those modes at a damping
    ratio of 0.1 and leaves its own bending modes (the cantilever's frequencies) undamped."""
    n = 24
    h = L / n
    with pytest.warns(DampingWarning, match="12.7 kHz"):
        beam, system = strip(tuple(np.linspace(0.0, L, n + 1)), a_M=0.0, a_K=0.0)
    ev = system.evaluate(system.to_descriptor(system.x0), np.zeros(2), jacobian=True)
    df = ev.df if isinstance(ev.df, np.ndarray) else ev.df.toarray()
    Em = system.E.toarray()
    w, V = sla.eig(df, Em)
    nd = beam.n_dofs
    M = Em[:nd, :nd]
    kinetic = np.abs(np.conj(V[:nd]) * (M @ V[:nd])).real  # each mode's kinetic energy per velocity
    share = np.stack([kinetic[k::3].sum(axis=0) for k in range(3)]) / kinetic.sum(axis=0)  # u, v, psi
    zeta = -w.real / np.abs(w)
    rotation = share[2] > 0.5
    assert rotation.sum() == 2 * n  # one mode (a pair) per rotation
    assert np.allclose(np.abs(w[rotation]), np.sqrt(12 * E / RHO) / h, rtol=0.03)
    assert np.allclose(zeta[rotation], 0.1, atol=0.01)
    bending = (share[1] > 0.5) & (w.imag > 0)
    order = np.argsort(np.abs(w[bending]))[:4]
    exact = BETA_L ** 2 * np.sqrt(EI / (RHO * A * L ** 4))
    assert np.allclose(np.abs(w[bending][order]), exact, rtol=0.02)  # 24 elements: the O(h^2) mass
    assert np.all(zeta[bending][order] < 1e-4)


def test_the_warning_comes_once_and_only_when_a_K_is_below_the_floor():
    nodes = MESHES["24 elements"]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        damped = pb.GeometricallyExactBeam(nodes=nodes, **PAPER_BEAM)
    assert not [c for c in caught if issubclass(c.category, DampingWarning)]
    assert all(part.a_K == PAPER_BEAM["a_K"] for part, _, _ in damped.dissipation_parts())
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        bare = pb.GeometricallyExactBeam(nodes=nodes, E=E, I=I, rho=RHO, A=A)
    said = [str(c.message) for c in caught if issubclass(c.category, DampingWarning)]
    assert len(said) == 1 and "a_K" in said[0] and "kHz" in said[0]
    floor = 0.2 / (np.sqrt(12 * E / RHO) / (L / 24))
    assert all(part.a_K == pytest.approx(floor) for part, _, _ in bare.dissipation_parts())
