"""Input signals: values, left limits at jumps, breakpoints and magnitudes."""

import math

import numpy as np
import pytest

from phs_blocks.simulate import Constant, Pulse, Ramp, Sine, Square, Step, Table, output_times, segments


def test_pulse_is_right_continuous_with_left_limits():
    p = Pulse(5.0, 1.0, 2.0)
    assert [p(0.5), p(1.0), p(1.5), p(2.0)] == [0.0, 5.0, 5.0, 0.0]
    assert p.at(1.0, left=True) == 0.0 and p.at(2.0, left=True) == 5.0
    assert p.breakpoints(10.0) == [1.0, 2.0] and p.breakpoints(1.5) == [1.0]
    assert p.magnitude(10.0) == 5.0


def test_square_edges_and_limits():
    s = Square(2.0, period=1.0, duty=0.25, offset=-1.0)
    assert s(0.0) == 1.0 and s(0.1) == 1.0 and s(0.25) == -1.0 and s(0.99) == -1.0 and s(1.0) == 1.0
    assert s.at(1.0, left=True) == -1.0 and s.at(0.25, left=True) == 1.0
    assert s.breakpoints(2.1) == [0.25, 1.0, 1.25, 2.0]
    assert s.magnitude(3.0) == 1.0


def test_ramp_step_sine_table():
    r = Ramp(10.0, t_on=1.0, t_off=3.0)
    assert [r(0.0), r(2.0), r(5.0)] == [0.0, 10.0, 20.0] and r.breakpoints(10) == [1.0, 3.0]
    st = Step(3.0, t_on=0.5, initial=1.0)
    assert st(0.4) == 1.0 and st(0.5) == 4.0 and st.at(0.5, left=True) == 1.0
    sn = Sine(2.0, frequency=0.5, offset=1.0, phase=math.pi / 2)
    assert sn(0.0) == pytest.approx(3.0) and sn(1.0) == pytest.approx(-1.0) and sn.magnitude(9) == 3.0
    tb = Table(((0.0, 0.0), (1.0, 10.0), (3.0, -10.0)))
    assert tb(0.5) == 5.0 and tb(2.0) == 0.0 and tb(9.0) == -10.0 and tb.breakpoints(5.0) == [1.0, 3.0]
    assert tb.magnitude(5.0) == 10.0 and Constant(4.0)(7.0) == 4.0
    with pytest.raises(ValueError):
        Table(((0.0, 1.0), (0.0, 2.0)))


def test_segments_and_output_times():
    assert segments([Pulse(1, 0.5, 6.0), Constant(0)], 10.0) == [(0.0, 0.5), (0.5, 6.0), (6.0, 10.0)]
    assert segments([Pulse(1, 0.5, 6.0)], 3.0) == [(0.0, 0.5), (0.5, 3.0)]
    t = output_times(10.0, 0.01)
    assert t.size == 1001 and t[-1] == 10.0 and np.allclose(np.diff(t), 0.01)
    t = output_times(1.0, 0.3)
    assert np.allclose(t, [0, 0.3, 0.6, 0.9, 1.0])


@pytest.mark.long
def test_peak_is_the_signed_value_of_largest_magnitude():
    """Against a dense sample of each signal (and the exact crest of a sine)."""
    t_end = 3.0
    signals = [Pulse(1000.0, 0.5, 2.0), Step(-300.0, 1.0, initial=50.0), Ramp(-2.0, 0.5, 2.5),
               Sine(2.0, 0.7, offset=-0.5, phase=0.3), Square(3.0, 0.8, duty=0.3, offset=-4.0),
               Table(((0.0, 0.0), (1.0, 5.0), (2.0, -7.0), (4.0, 10.0)))]
    dense = np.linspace(0.0, t_end, 300001)
    for s in signals:
        values = s.sample(dense)
        expected = values[np.argmax(np.abs(values))]
        assert s.peak(t_end) == pytest.approx(expected, abs=1e-9), s
    assert Sine(2.0, 0.7, offset=-0.5).peak(t_end) == -2.5  # the trough, exactly
    assert Sine(2.0, 1.0).peak(0.1) == pytest.approx(2.0 * np.sin(0.2 * np.pi))  # before the first crest
    assert Step(5.0, t_on=1.0).peak(0.5) == 0.0  # not on yet
    assert Pulse(-1.0, 0.2, 0.4).peak(1.0) == -1.0 and Constant(-3.0).peak(1.0) == -3.0
