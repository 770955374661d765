"""The C engine against references written apart from it: the tests' numpy evaluation of the same
plan with the blocks' Python hooks (plan_reference.py), the paper's equations integrated by scipy
(reference_hasel.py), and the signals' own formulas; Python-only blocks called back from C."""

import warnings
from dataclasses import dataclass

import numpy as np
import pytest
from scipy.integrate import solve_ivp

import phs_blocks as pb
import plan_reference
from conftest import IRREGULAR_NODES, irregular_chamber_dicts, random_state
from phs_blocks.core.engine_model import PythonBlocksWarning, entries, python_groups
from phs_blocks.simulate import Constant, Pulse, Ramp, SolverSettings, Step, Stepper, segments, simulate_system
from phs_blocks.simulate.methods import pieces
from reference_hasel import PAPER_BEAM, MonolithicDefinition1


@pytest.fixture(params=["paper", "irregular"])
def system(request, paper_system, irregular_system):
    return paper_system if request.param == "paper" else irregular_system


def test_the_engines_evaluation_equals_the_numpy_reference(system):
    """f, H, the efforts, both powers and the whole Jacobian program, at random states."""
    m = len(system.input_names)
    for seed in range(3):
        xt = system.to_descriptor(random_state(system, seed))
        u = np.linspace(300.0, 1200.0, m) * (seed + 1)
        ev = system.evaluate(xt, u, jacobian=True)
        ref = plan_reference.evaluate(system.plan, xt, u, jacobian=True)
        scale = np.abs(ref.f).max()
        assert np.allclose(ev.f, ref.f, rtol=1e-12, atol=1e-13 * scale)
        assert np.allclose(ev.e, ref.e, rtol=1e-12, atol=1e-14 * np.abs(ref.e).max())
        assert ev.H == pytest.approx(ref.H, rel=1e-13)
        assert ev.p_supplied == pytest.approx(ref.p_supplied, rel=1e-12)
        assert ev.p_dissipated == pytest.approx(ref.p_dissipated, rel=1e-12)
        dense = lambda a: a if isinstance(a, np.ndarray) else a.toarray()  # noqa: E731
        assert np.allclose(dense(ev.df), dense(ref.df), rtol=1e-12, atol=1e-13 * np.abs(dense(ref.df)).max())
        assert np.allclose(ev.dp_supplied, ref.dp_supplied, rtol=1e-12, atol=1e-13 * np.abs(ref.dp_supplied).max())
        assert np.allclose(ev.dp_dissipated, ref.dp_dissipated, rtol=1e-12,
                           atol=1e-13 * np.abs(ref.dp_dissipated).max())
        e, H, y = system.observe(xt)
        assert np.array_equal(e, ev.e) and H == ev.H and np.array_equal(y, ev.y)


def test_input_pieces_equal_the_signals():
    signals = [Pulse(1000.0, 0.1, 0.4), Step(-3.0, 0.2, 1.0), pb.Ramp(2.0, 0.1, 0.3),
               pb.Sine(5.0, 3.0, 1.0, 0.2), pb.Table(((0.0, 1.0), (0.25, -2.0), (0.5, 4.0))),
               pb.Square(2.0, 0.15, 0.3, -1.0)]
    for a, b in segments(signals, 0.6):
        p = pieces(signals, a, b)
        for t in np.linspace(a, b, 7)[1:]:
            left = t == b
            value = p[:, 0] + p[:, 1] * (t - p[:, 2]) + p[:, 3] * np.sin(p[:, 4] * t + p[:, 5])
            exact = np.array([s.at(t, left) for s in signals])
            assert np.allclose(value, exact, rtol=1e-13, atol=1e-13), (a, b, t)


@pytest.mark.long
def test_the_engine_follows_the_papers_equations_integrated_by_scipy(irregular_system):
    """Three chambers, two voltages ramped up smoothly, 0.2 s: the engine at rtol 1e-10 against
    scipy's Radau on the monolithic Definition 1 (dense, its own Jacobian by differences) at rtol
    1e-10: tip and energy within 1e-7 of their peaks."""
    system = irregular_system
    reference = MonolithicDefinition1(IRREGULAR_NODES, PAPER_BEAM, irregular_chamber_dicts())
    perm = [system.index(name) for name in reference.names()]
    signals = [Ramp(5000.0, 0.0, 0.1), Ramp(-3000.0, 0.02, 0.12), Constant(0.0)]
    t_end = 0.2
    traj = simulate_system(system, signals, t_end, 0.01, SolverSettings(rtol=1e-10))
    u = lambda t: np.array([s.at(t) for s in signals])  # noqa: E731
    x0 = system.x0[perm]
    sol = solve_ivp(lambda t, x: reference.rhs(t, x, u(t)), (0.0, t_end), x0, method="Radau", rtol=1e-10,
                    atol=1e-13 * np.maximum(np.abs(x0), 1e-3), t_eval=traj.time, dense_output=False)
    assert sol.success
    x = system.from_descriptor(traj.x)[:, perm]
    tip = reference.names().index(f"beam.v[{len(IRREGULAR_NODES) - 1}]")
    peak = np.max(np.abs(sol.y[tip]))
    assert peak > 1e-4
    assert np.max(np.abs(x[:, tip] - sol.y[tip])) <= 1e-7 * peak
    H_ref = np.array([reference.H(sol.y[:, k]) for k in range(sol.t.size)])
    assert np.max(np.abs(traj.H - H_ref)) <= 1e-7 * np.max(np.abs(H_ref))


@dataclass(frozen=True)
class CubicTipSpring(pb.Block):
    """A hardening spring from the tip to the frame, energy k x^4 / 4, written only in Python."""

    k: float
    nonlinear_energy = True

    def states(self):
        return ()

    def references(self):
        return (pb.Reference("x", "m"),)

    @classmethod
    def energy_terms(cls, p, w, hessian):
        x = w[..., 0]
        grad = (p.k * x ** 3)[..., None]
        hess = (3 * p.k * x ** 2)[..., None, None] if hessian else None
        return p.k * x ** 4 / 4, grad, hess


@pytest.fixture
def cubic(paper_beam):
    model = pb.Interconnection()
    model.add("beam", paper_beam)
    model.add("spring", CubicTipSpring(k=1e6))
    model.connect("spring.x", f"beam.v[{paper_beam.n_free_nodes}]")
    model.expose(f"beam.{paper_beam.tip_port}", "tip_force")
    return model.assemble()


@pytest.mark.long
def test_python_only_blocks_are_called_back_from_the_engine_and_say_so_once(cubic):
    """The same C integrator, the block's energy_terms called back; the run equals scipy's on
    the tests' numpy evaluation of the same plan, and the cost is said once."""
    system = cubic
    assert python_groups(system.plan) == ["CubicTipSpring"]
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        traj = simulate_system(system, [Step(1e-3, 0.0)], 0.2, 0.05, SolverSettings(rtol=1e-9))
        simulate_system(system, [Step(1e-3, 0.0)], 0.2, 0.05)
    said = [w for w in caught if issubclass(w.category, PythonBlocksWarning)]
    assert len(said) == 1 and "CubicTipSpring" in str(said[0].message)
    assert traj.stats["python_blocks"] == ["CubicTipSpring"]
    E = system.E.toarray()
    Einv = np.linalg.inv(E)
    f = lambda t, x: Einv @ plan_reference.evaluate(system.plan, x, np.array([1e-3])).f  # noqa: E731
    jac = lambda t, x: Einv @ np.asarray(plan_reference.evaluate(  # noqa: E731
        system.plan, x, np.array([1e-3]), jacobian=True).df)
    sol = solve_ivp(f, (0.0, 0.2), system.to_descriptor(system.x0), method="Radau", jac=jac, rtol=1e-10,
                    atol=1e-14, t_eval=traj.time)
    tip = system.index("beam.v[12]")
    assert np.max(np.abs(traj.x[:, tip] - sol.y[tip])) <= 1e-6 * np.max(np.abs(sol.y[tip]))


def test_an_exception_in_a_python_block_stops_the_run_and_is_raised_unchanged(paper_beam):
    @dataclass(frozen=True)
    class Broken(CubicTipSpring):
        @classmethod
        def energy_terms(cls, p, w, hessian):
            if np.any(np.abs(w) > 1e-5):  # fine near rest (assembly's check, the tolerances' probe)
                raise KeyError("a bug in the user's block")
            return super().energy_terms(p, w, hessian)

    model = pb.Interconnection()
    model.add("beam", paper_beam)
    model.add("spring", Broken(k=1.0))
    model.connect("spring.x", f"beam.v[{paper_beam.n_free_nodes}]")
    model.expose(f"beam.{paper_beam.tip_port}", "tip_force")
    system = model.assemble()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PythonBlocksWarning)
        with pytest.raises(KeyError, match="a bug in the user's block"):
            simulate_system(system, [Step(1e-3, 0.0)], 0.2, 0.05)
        stepper = Stepper(system)
        stepper.set_inputs([1e-3])
        with pytest.raises(KeyError, match="a bug in the user's block"):
            stepper.advance(0.2)


def test_blocks_with_constant_matrices_need_no_kernel(paper_beam):
    """A linear user block (a tip mass-spring) is data: it runs without a callback."""
    from test_user_blocks import TipAbsorber

    model = pb.Interconnection()
    model.add("beam", paper_beam)
    model.add("absorber", TipAbsorber(m=2e-4, k=0.3, c=1e-3))
    model.connect("absorber.attach", f"beam.{paper_beam.tip_port}")
    system = model.assemble()
    assert python_groups(system.plan) == []
    traj = simulate_system(system, [], 0.1, 0.05, x0=system.x0 + 1e-4 * (np.arange(system.n_states) == 0))
    assert traj.stats["engine"] == "compiled" and "python_blocks" not in traj.stats


def test_a_state_outside_the_chamber_geometry_is_rejected_not_accepted(paper_system):
    """The kernels report l_p <= L_v cos(theta/2) as a failed evaluation: the integrator rejects
    such trial states."""
    xt = paper_system.to_descriptor(paper_system.x0)
    xt[paper_system.index("chamber1.hydraulics.l_p")] = 0.005  # shorter than the base (L_v = 0.01)
    with pytest.raises(FloatingPointError):
        paper_system.evaluate(xt, np.zeros(2))


def _actuator(n_chambers: int, beam_class) -> pb.PortHamiltonianSystem:
    """``n`` chambers at a 0.02 m pitch, two elements per chamber (the paper's mesh rule)."""
    nodes = [0.0]
    for k in range(n_chambers):
        nodes += [0.02 * k + 0.015, 0.02 * k + 0.021 if k < n_chambers - 1 else 0.02 * n_chambers]
    beam = beam_class(nodes=tuple(nodes), E=2.66e7, I=5.0e-14, rho=2000.0, A=1.5e-5, a_M=5e-6, a_K=2.28e-2)
    return pb.curling_actuator(beam, [pb.Chamber(start=0.02 * k) for k in range(n_chambers)]).assemble()


@pytest.mark.parametrize("beam_class", [pb.EulerBernoulliBeam, pb.GeometricallyExactBeam])
def test_band_ordering_keeps_the_band_of_a_strip_whatever_its_length(beam_class):
    """A strip is a chain: a good ordering gives a band that does not grow with the number of
    chambers (started from the middle of the chain, every level holds both halves). The
    ordering is a permutation, and the band holds every entry of the Jacobian and mass."""
    from phs_blocks.core.engine_model import engine_model

    bands = []
    for n in (6, 60):
        system = _actuator(n, beam_class)
        order = entries(system.plan)["order"]
        assert sorted(order) == list(range(system.n_states))
        position = np.empty(system.n_states, dtype=int)
        position[order] = np.arange(system.n_states)
        df = system.plan.jacobian.df
        E = system.plan.E.tocoo()
        d = np.r_[position[df.rows] - position[df.cols], position[E.row] - position[E.col]]
        bands.append((d.max(), -d.min()))
        assert engine_model(system.plan).band == (d.max(), -d.min())  # the engine's layout is this band
    assert bands[0] == bands[1]
    assert max(bands[1]) <= (10 if beam_class is pb.EulerBernoulliBeam else 14)
