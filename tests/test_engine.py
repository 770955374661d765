"""The compiled engine against the numpy path on the same systems, and the choice between them."""

import warnings
from dataclasses import dataclass

import numpy as np
import pytest

import phs_blocks as pb
from conftest import random_state
from phs_blocks.simulate import Constant, Pulse, SolverSettings, Step, compiled, segments, simulate_system
from phs_blocks.simulate.integrator import EngineWarning


@pytest.fixture(params=["paper", "irregular"])
def system(request, paper_system, irregular_system):
    return paper_system if request.param == "paper" else irregular_system


def test_compiled_evaluation_equals_the_numpy_evaluation(system):
    """f, H, the efforts, both powers and the whole Jacobian program, at random states."""
    problem = compiled.plan_problem(system.plan)
    m = len(system.input_names)
    for seed in range(3):
        xt = system.to_descriptor(random_state(system, seed))
        u = np.linspace(300.0, 1200.0, m) * (seed + 1)
        problem.set_pieces(np.column_stack([u, np.zeros((m, 5))]))
        f, H, p_sup, p_diss, e, df, dp_sup, dp_diss = problem.evaluate(0.3, xt, jacobian=True)
        ev = system.evaluate(xt, u, jacobian=True)
        scale = np.abs(ev.f).max()
        assert np.allclose(f, ev.f, rtol=1e-12, atol=1e-13 * scale)
        assert np.allclose(e, ev.e, rtol=1e-12, atol=1e-14 * np.abs(ev.e).max())
        assert H == pytest.approx(ev.H, rel=1e-13)
        assert p_sup == pytest.approx(ev.p_supplied, rel=1e-12)
        assert p_diss == pytest.approx(ev.p_dissipated, rel=1e-12)
        dense = ev.df if isinstance(ev.df, np.ndarray) else ev.df.toarray()
        compiled_df = system.plan.jacobian.df.to_matrix(df, dense=True)
        assert np.allclose(compiled_df, dense, rtol=1e-12, atol=1e-13 * np.abs(dense).max())
        assert np.allclose(dp_sup, ev.dp_supplied, rtol=1e-12, atol=1e-13 * np.abs(ev.dp_supplied).max())
        assert np.allclose(dp_diss, ev.dp_dissipated, rtol=1e-12, atol=1e-13 * np.abs(ev.dp_dissipated).max())


def test_input_pieces_equal_the_signals():
    signals = [Pulse(1000.0, 0.1, 0.4), Step(-3.0, 0.2, 1.0), pb.Ramp(2.0, 0.1, 0.3),
               pb.Sine(5.0, 3.0, 1.0, 0.2), pb.Table(((0.0, 1.0), (0.25, -2.0), (0.5, 4.0))),
               pb.Square(2.0, 0.15, 0.3, -1.0)]
    for a, b in segments(signals, 0.6):
        p = compiled.pieces(signals, a, b)
        for t in np.linspace(a, b, 7)[1:]:
            left = t == b
            value = p[:, 0] + p[:, 1] * (t - p[:, 2]) + p[:, 3] * np.sin(p[:, 4] * t + p[:, 5])
            exact = np.array([s.at(t, left) for s in signals])
            assert np.allclose(value, exact, rtol=1e-13, atol=1e-13), (a, b, t)


@pytest.mark.long
@pytest.mark.parametrize("which", ["paper", "irregular"])
def test_both_engines_give_the_same_trajectory(which, paper_system, irregular_system):
    """At rtol 1e-10 both are within 1e-10 of the exact trajectory, so they must agree to that.
    (At looser tolerances they agree to the tolerance only: rounding in differently ordered LU
    factorisations changes the Newton iterates within it, and then the step sequence.)"""
    system = paper_system if which == "paper" else irregular_system
    m = len(system.input_names)
    signals = [Pulse(1000.0 * (k + 1), 0.05, 0.6) for k in range(m - 1)] + [Constant(2e-4)]
    runs = {}
    for engine in ("compiled", "numpy"):
        runs[engine] = simulate_system(system, signals, 1.0, 0.01, SolverSettings(rtol=1e-10, engine=engine))
        assert runs[engine].stats["engine"] == engine
    tip = system.index([n for n in system.state_names if n.startswith("beam.v[")][-1])
    a, b = runs["compiled"].x[:, tip], runs["numpy"].x[:, tip]
    assert np.max(np.abs(a - b)) <= 1e-10 * np.max(np.abs(b))
    H_a, H_b = runs["compiled"].H, runs["numpy"].H
    assert np.max(np.abs(H_a - H_b)) <= 1e-10 * np.max(np.abs(H_b))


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


def test_python_only_blocks_run_on_the_numpy_path_and_say_so(paper_beam):
    model = pb.Interconnection()
    model.add("beam", paper_beam)
    model.add("spring", CubicTipSpring(k=1e3))
    model.connect("spring.x", f"beam.v[{paper_beam.n_free_nodes}]")
    model.expose(f"beam.{paper_beam.tip_port}", "tip_force")
    system = model.assemble()
    assert "CubicTipSpring" in compiled.why_not_compiled(system.plan)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        traj = simulate_system(system, [Step(1e-3, 0.0)], 0.2, 0.05)
        simulate_system(system, [Step(1e-3, 0.0)], 0.2, 0.05)
    engine_warnings = [w for w in caught if issubclass(w.category, EngineWarning)]
    assert len(engine_warnings) == 1 and "CubicTipSpring" in str(engine_warnings[0].message)
    assert traj.stats["engine"] == "numpy"
    with pytest.raises(ValueError, match="CubicTipSpring"):
        simulate_system(system, [Step(1e-3, 0.0)], 0.2, 0.05, SolverSettings(engine="compiled"))


def test_blocks_with_constant_matrices_need_no_kernel(paper_beam):
    """A linear user block (a tip mass-spring) runs on the compiled path."""
    from test_user_blocks import TipAbsorber

    model = pb.Interconnection()
    model.add("beam", paper_beam)
    model.add("absorber", TipAbsorber(m=2e-4, k=0.3, c=1e-3))
    model.connect("absorber.attach", f"beam.{paper_beam.tip_port}")
    system = model.assemble()
    assert compiled.why_not_compiled(system.plan) is None
    traj = simulate_system(system, [], 0.1, 0.05, x0=system.x0 + 1e-4 * (np.arange(system.n_states) == 0))
    assert traj.stats["engine"] == "compiled"


def test_a_state_outside_the_chamber_geometry_is_rejected_not_accepted(paper_system):
    """The compiled kernels report l_p <= L_v cos(theta/2) as a failed evaluation, like the
    numpy kernels' FloatingPointError: the integrator rejects such trial states."""
    problem = compiled.plan_problem(paper_system.plan)
    xt = paper_system.to_descriptor(paper_system.x0)
    xt[paper_system.index("chamber1.hydraulics.l_p")] = 0.005  # shorter than the base (L_v = 0.01)
    with pytest.raises(FloatingPointError):
        problem.evaluate(0.0, xt)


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
    bands = []
    for n in (6, 60):
        system = _actuator(n, beam_class)
        arrays = compiled.plan_arrays(system.plan)
        order = arrays["order"]
        assert sorted(order) == list(range(system.n_states))
        position = np.empty(system.n_states, dtype=int)
        position[order] = np.arange(system.n_states)
        df = system.plan.jacobian.df
        mass = system.plan.mass.tocoo()
        d = np.r_[position[df.rows] - position[df.cols], position[mass.row] - position[mass.col]]
        bands.append((d.max(), -d.min()))
    assert bands[0] == bands[1]
    assert max(bands[1]) <= (10 if beam_class is pb.EulerBernoulliBeam else 14)
