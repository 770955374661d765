"""The geometrically exact beam against the elastica, circular arcs, the linear FEM and its own
structure: independent references written here."""

import numpy as np
import scipy.sparse as sp
import pytest
import scipy.linalg as sla
from scipy.integrate import solve_bvp

import phs_blocks as pb
from phs_blocks.core.engine_model import python_groups
from phs_blocks.simulate import Constant, SolverSettings, simulate_system
import plan_reference
from phs_blocks.simulate.equilibrium import solve_equilibrium

L, E, I, RHO, A = 0.12, 2.66e7, 5e-14, 2000.0, 1.5e-5
EI = E * I
#: Cantilever eigenvalues beta_n L.
BETA_L = np.array([1.8751040687, 4.6940911330, 7.8547574382, 10.9955407349])


def strip(elements: int, a_M: float = 5e-6, a_K: float = 2.28e-2):
    beam = pb.GeometricallyExactBeam(nodes=tuple(np.linspace(0, L, elements + 1)), E=E, I=I, rho=RHO, A=A,
                                     a_M=a_M, a_K=a_K)
    model = pb.Interconnection()
    model.add("beam", beam)
    model.expose(f"beam.{beam.tip_port}", "tip_force")
    model.expose(f"beam.{beam.tip_torque_port}", "tip_moment")
    return beam, model.assemble()


@pytest.fixture(scope="module")
def fine():
    return strip(48)


def tip(beam, xt):
    return beam.centreline(xt[beam.n_dofs:])[-1]


def elastica(load: float) -> tuple[float, float]:
    """Tip (x/L, y/L) of a cantilever under a dead tip load, P L^2/EI = ``load``:
    theta'' = -load cos(theta), theta(0) = 0, theta'(1) = 0 on the normalised arc length."""

    def rhs(s, z):
        theta, kappa, x, y = z
        return np.vstack([kappa, -load * np.cos(theta), np.cos(theta), np.sin(theta)])

    def bc(a, b):
        return np.array([a[0], a[2], a[3], b[1]])

    s = np.linspace(0, 1, 201)
    guess = np.vstack([0.5 * s, 0.5 * np.ones_like(s), s, 0.25 * s ** 2])
    sol = solve_bvp(rhs, bc, s, guess, tol=1e-10, max_nodes=100000)
    assert sol.success
    return float(sol.y[2, -1]), float(sol.y[3, -1])


@pytest.mark.parametrize("load,classical", [(1.0, (0.94357, 0.30172)), (2.0, (0.83936, 0.49346)),
                                            (5.0, (0.61237, 0.71379))])
def test_dead_tip_load_equals_the_elastica(fine, load, classical):
    beam, system = fine
    reference = elastica(load)
    assert np.allclose(reference, classical, atol=1e-5)  # the BVP here reproduces the classical values
    eq = solve_equilibrium(system, [load * EI / L ** 2, 0.0])
    assert np.allclose(tip(beam, eq.xt) / L, reference, atol=1e-3)


@pytest.mark.long
def test_damped_run_comes_to_rest_at_the_elastica():
    beam, system = strip(24, a_M=5.0)
    traj = simulate_system(system, [Constant(2 * EI / L ** 2), Constant(0.0)], 20.0, 1.0)
    assert np.allclose(tip(beam, traj.x[-1]) / L, elastica(2.0), atol=1e-3)
    assert np.max(np.abs(traj.x[-1, :beam.n_dofs])) < 1e-6  # at rest


@pytest.mark.parametrize("turns,expected", [(0.5, (0.0, 2 / np.pi)), (1.0, (0.0, 0.0))])
def test_pure_tip_moment_bends_a_circular_arc(fine, turns, expected):
    """M L/EI = 2 pi turns: an arc of curvature M/EI; half a turn puts the tip at (0, 2L/pi), a
    whole turn brings it back to the clamp."""
    beam, system = fine
    M = 2 * np.pi * turns * EI / L
    eq = solve_equilibrium(system, [0.0, M])
    assert np.allclose(tip(beam, eq.xt) / L, expected, atol=1e-3)
    psi = eq.xt[beam.n_dofs + 2::3]
    assert np.allclose(psi, M / EI * np.asarray(beam.nodes[1:]), rtol=1e-8)  # curvature M/EI throughout


@pytest.mark.long
def test_natural_frequencies_converge_to_the_cantilevers():
    exact = BETA_L ** 2 * np.sqrt(EI / (RHO * A * L ** 4))
    errors = []
    for elements in (48, 96):
        beam, system = strip(elements, a_M=0.0, a_K=0.0)
        ev = system.evaluate(system.x0, np.zeros(2), jacobian=True)
        df = ev.df if isinstance(ev.df, np.ndarray) else ev.df.toarray()
        w = sla.eigvals(df, system.E.toarray())
        omega = np.sort(np.abs(w.imag[w.imag > 1e-6]))
        bending = omega[:4]
        errors.append(np.abs(bending / exact - 1))
    assert np.all(errors[1] < 2e-3)
    assert np.all(errors[0] / errors[1] > 3.0)  # second order in h


def test_compiled_evaluation_and_jacobian_at_a_deformed_state(fine):
    beam, system = fine
    assert python_groups(system.plan) == []  # the co-rotational kernels are the engine's
    rng = np.random.default_rng(1)
    n = beam.n_dofs
    xt = system.to_descriptor(system.x0)
    xt[n:] = 1e-3 * rng.normal(size=n)
    xt[n + 2::3] = np.linspace(0.1, 3.0, beam.n_free_nodes)  # curled past 180 degrees
    xt[:n] = 0.1 * rng.normal(size=n)
    u = np.array([1e-4, 3e-5])
    ev = plan_reference.evaluate(system.plan, xt, u, jacobian=True)  # the blocks' Python hooks
    engine = system.evaluate(xt, u, jacobian=True)
    f, H, p_diss, dp_diss = engine.f, engine.H, engine.p_dissipated, engine.dp_dissipated
    df = system.plan.jacobian.df.values_of(sp.csr_matrix(engine.df)) if not isinstance(engine.df, np.ndarray) \
        else engine.df
    dense = ev.df if isinstance(ev.df, np.ndarray) else ev.df.toarray()
    assert np.allclose(f, ev.f, rtol=1e-12, atol=1e-13 * np.abs(ev.f).max())
    assert H == pytest.approx(ev.H, rel=1e-12) and p_diss == pytest.approx(ev.p_dissipated, rel=1e-12)
    df = df if isinstance(df, np.ndarray) and df.ndim == 2 else system.plan.jacobian.df.to_matrix(df, True)
    assert np.allclose(df, dense, rtol=1e-12, atol=1e-13 * np.abs(dense).max())
    assert np.allclose(dp_diss, ev.dp_dissipated, rtol=1e-11, atol=1e-13 * np.abs(dp_diss).max())
    # the Jacobian against central differences of f
    for j in rng.choice(system.n_states, 12, replace=False):
        step = 1e-6 * max(1.0, abs(xt[j]))
        d = np.zeros(system.n_states)
        d[j] = step
        fd = (system.evaluate(xt + d, u).f - system.evaluate(xt - d, u).f) / (2 * step)
        assert np.allclose(fd, dense[:, j], rtol=1e-5, atol=1e-6 * np.abs(dense).max())


def test_structure_at_deformed_states(fine):
    """J skew and R = R^T >= 0 also where the strip is curled; R does not damp rigid rotations."""
    beam, system = fine
    n = beam.n_dofs
    for curl in (0.0, 1.5, 6.0):
        xt = system.to_descriptor(system.x0)
        psi = np.linspace(0, curl, beam.n_free_nodes + 1)[1:]
        xt[n + 2::3] = psi
        x = system.from_descriptor(xt)
        J = system.J(x).toarray()
        R = system.R(x).toarray()
        assert np.abs(J + J.T).max() == 0.0
        assert np.abs(R - R.T).max() <= 1e-12 * np.abs(R).max()
        assert np.linalg.eigvalsh(R).min() >= -1e-10 * np.abs(R).max()
    # a rigid motion of an element (any translation and rotation rate, at any angle) strains
    # nothing, so it dissipates nothing: the damping is objective
    rng = np.random.default_rng(2)
    from phs_blocks.blocks.geometric_beam import CorotationalDamper

    h = 0.005
    part = CorotationalDamper(h=h, EA=E * A, EI=E * I, a_K=0.02, c_axial=0.5)
    params = CorotationalDamper.stack([part])
    for alpha in (0.3, 2.0, -4.0):
        # element rotated rigidly by alpha about node a, which sits at (zeta_a + u_a, v_a)
        ua, va = rng.normal(size=2) * 1e-3
        w = np.array([ua, va, alpha, ua + h * (np.cos(alpha) - 1), va + h * np.sin(alpha), alpha])
        omega, translation = rng.normal(), rng.normal(size=2)
        chord = np.array([h * np.cos(alpha), h * np.sin(alpha)])
        velocity = np.concatenate([translation, [omega], translation + omega * np.array([-chord[1], chord[0]]),
                                   [omega]])
        R, _ = CorotationalDamper.dissipation_terms(params, w[None, None], False)
        assert abs(velocity @ R[0, 0] @ velocity) <= 1e-12 * np.abs(R).max() * velocity @ velocity
        # stretching along the chord at unit speed: l' = 1, power c_axial l'^2
        stretch = np.array([0.0, 0.0, 0.0, np.cos(alpha), np.sin(alpha), 0.0])
        assert stretch @ R[0, 0] @ stretch == pytest.approx(0.5, rel=1e-12)
        # turning node b at unit rate: theta_b' = 1, power a_K (4 EI/h) theta_b'^2
        turn = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
        assert turn @ R[0, 0] @ turn == pytest.approx(0.02 * 4 * E * I / h, rel=1e-12)


def test_energy_balance_of_a_curling_run():
    """A large tip moment, switched on: the audit closes while the strip swings through a curl."""
    beam, system = strip(24)
    traj = simulate_system(system, [Constant(0.0), Constant(1.5 * np.pi * EI / L)], 0.5, 0.05,
                           SolverSettings(rtol=1e-8))
    assert tip(beam, traj.x[-1])[0] < 0.8 * L  # it curled
    assert np.max(np.abs(traj.energy_residual)) <= 1e-6 * np.max(np.abs(traj.E_supplied))


@pytest.mark.long
def test_small_motion_equals_the_linear_beam():
    """The paper pulse scaled to 100 V: the geometrically exact strip (on a mesh of 2.5 mm
    elements: its mass is the chord-interpolated one, second order) gives the linear strip's
    tip trajectory on the paper mesh within 1e-3 of its peak."""
    from reference_hasel import PAPER_BEAM, PAPER_ETA, PAPER_NODES, TABLE1

    chambers = [pb.Chamber(**dict(TABLE1, start=0.02 * k, eta=PAPER_ETA[k])) for k in range(6)]
    signals = [pb.Pulse(100.0, 0.5, 6.0), Constant(0.0)]
    tips = []
    for cls, nodes in ((pb.EulerBernoulliBeam, PAPER_NODES), (pb.GeometricallyExactBeam,
                                                               pb.mesh_nodes(0.12, chambers, 0.0025))):
        beam = cls(nodes=tuple(nodes), **PAPER_BEAM)
        system = pb.curling_actuator(beam, chambers).assemble()
        traj = simulate_system(system, signals, 10.0, 0.01)
        tips.append(traj.x[:, system.index(f"beam.v[{len(nodes) - 1}]")])
    linear, exact = tips
    assert np.max(np.abs(exact - linear)) <= 1e-3 * np.max(np.abs(linear))
