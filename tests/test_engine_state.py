"""The engine's integrators captured and restored: bit for bit, for every method and stage count,
into the same integrator or a fresh one (what an FMU's saved state in a new process needs);
signals of a class of one's own called back from the same engine; the build's demands."""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
from dataclasses import dataclass

import numpy as np
import pytest

import phs_blocks as pb
from conftest import PAPER_SCENARIO, ROOT
from phs_blocks.core.engine_model import engine_model
from phs_blocks.engine import Integrator, Settings
from phs_blocks.simulate import Pulse, Signal, SolverSettings, Stepper, simulate_system
from phs_blocks.simulate.methods import pieces
from phs_blocks.simulate.tolerances import tolerances

METHODS = [("radau", 3), ("radau", 5), ("radau", 7), ("discrete_gradient", 7)]


@pytest.fixture(scope="module")
def paper():
    sc = pb.load_scenario(PAPER_SCENARIO)
    return sc, sc.build()


def _integrator(system, method, stages, signals):
    settings = SolverSettings(rtol=1e-6, stages=stages, method=method)
    atol = tolerances(system, signals, 1.0, settings)
    y0 = np.concatenate([system.to_descriptor(system.x0), [0.0, 0.0]])
    return Integrator(engine_model(system.plan), Settings(method=method, stages=stages, rtol=1e-6), atol, 0.0,
                      y0, pieces(signals, 0.0, np.inf))


@pytest.mark.parametrize("method,stages", METHODS)
def test_a_restored_integrator_continues_bit_for_bit(paper, method, stages):
    _, system = paper
    signals = [pb.Constant(1000.0), pb.Constant(1e-4)]
    it = _integrator(system, method, stages, signals)
    for _ in range(15):
        it.step(1.0)
    saved = it.get_state()
    assert saved.t == it.t and np.array_equal(saved.y, it.y)
    ahead = []
    for _ in range(10):
        it.step(1.0)
        ahead.append((it.t, it.y, it.dense([0.5 * (it.t + it.last_step()[0])])))
    for target in (it, _integrator(system, method, stages, signals)):  # the same one, and a fresh one
        target.set_state(pickle.loads(pickle.dumps(saved)))
        assert target.t == saved.t and np.array_equal(target.y, saved.y)
        for t, y, mid in ahead:
            target.step(1.0)
            assert target.t == t and np.array_equal(target.y, y)
            assert np.array_equal(target.dense([0.5 * (target.t + target.last_step()[0])]), mid)


def test_a_state_of_another_integrator_is_refused(paper):
    _, system = paper
    signals = [pb.Constant(1000.0), pb.Constant(0.0)]
    radau, dg = _integrator(system, "radau", 7, signals), _integrator(system, "discrete_gradient", 7, signals)
    radau.step(1.0)
    with pytest.raises(pb.PhsBlocksError):
        dg.set_state(radau.get_state())
    with pytest.raises(pb.PhsBlocksError):
        _integrator(system, "radau", 5, signals).set_state(radau.get_state())


@pytest.mark.parametrize("method", ["radau", "discrete_gradient"])
def test_the_stepper_rolls_back_bit_for_bit_through_pickle(paper, method):
    sc, system = paper
    stepper = Stepper(system, SolverSettings(rtol=1e-6, method=method), {"u_H": 1000.0, "tip_force": 0.0})
    stepper.set_inputs([1000.0, 0.0])
    for k in range(1, 11):
        stepper.advance(0.01 * k)
    saved = pickle.loads(pickle.dumps(stepper.get_state()))
    states = []
    for k in range(11, 21):
        stepper.set_inputs([1000.0 if k < 15 else 0.0, 0.0])
        stepper.advance(0.01 * k)
        states.append(stepper.state.copy())
    fresh = Stepper(system, SolverSettings(rtol=1e-6, method=method), {"u_H": 1000.0, "tip_force": 0.0})
    for target in (stepper, fresh):
        target.set_state(saved)
        for k, expected in zip(range(11, 21), states):
            target.set_inputs([1000.0 if k < 15 else 0.0, 0.0])
            target.advance(0.01 * k)
            assert np.array_equal(target.state, expected)


@dataclass(frozen=True)
class MyPulse(Signal):
    """A pulse written by a user: the engine calls its ``at`` back."""

    amplitude: float
    t_on: float
    t_off: float

    def at(self, t, left=False):
        inside = (t > self.t_on if left else t >= self.t_on) and not (t > self.t_off if left else t >= self.t_off)
        return self.amplitude if inside else 0.0

    def breakpoints(self, t_end):
        return [t for t in (self.t_on, self.t_off) if 0 < t < t_end]


def test_a_signal_of_ones_own_runs_on_the_same_engine_as_the_shipped_kind(paper):
    _, system = paper
    mine = simulate_system(system, [MyPulse(1000.0, 0.1, 0.4), pb.Constant(0.0)], 0.6, 0.01)
    shipped = simulate_system(system, [Pulse(1000.0, 0.1, 0.4), pb.Constant(0.0)], 0.6, 0.01)
    assert np.array_equal(mine.x, shipped.x) and np.array_equal(mine.u, shipped.u)
    assert mine.stats["steps"] == shipped.stats["steps"]


def test_an_exception_in_a_signal_of_ones_own_stops_the_run_and_is_raised(paper):
    _, system = paper

    @dataclass(frozen=True)
    class Failing(MyPulse):
        def at(self, t, left=False):
            if t > 0.2:
                raise ZeroDivisionError("the user's signal")
            return super().at(t, left)

    with pytest.raises(ZeroDivisionError, match="the user's signal"):
        simulate_system(system, [Failing(1000.0, 0.1, 0.4), pb.Constant(0.0)], 0.6, 0.01)


@pytest.mark.fresh_venv
def test_installing_without_a_c_compiler_fails_with_one_message_saying_what_to_install(tmp_path):
    """No slower fallback: the build of the engine is required, and its failure says what to do."""
    env = dict(os.environ, CC=str(tmp_path / "no-such-compiler"), PIP_DISABLE_PIP_VERSION_CHECK="1")
    done = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-w",
                           str(tmp_path / "wheels"), str(ROOT)], capture_output=True, text=True, env=env,
                          timeout=600)
    assert done.returncode != 0
    assert "needs a C compiler" in done.stdout + done.stderr
    assert "apt install gcc" in done.stdout + done.stderr
    assert not list((tmp_path / "wheels").glob("*.whl")) if (tmp_path / "wheels").exists() else True
