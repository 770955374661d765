"""A damped mass-spring oscillator written as a user block, and its closed-form step response:
the test suite's smallest model with an exact solution (engine, integrators, pb.simulate)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import phs_blocks as pb


@dataclass(frozen=True)
class Oscillator(pb.Block):
    """A mass m on a spring k with a damper c; a force port on the mass."""

    m: float
    k: float
    c: float

    def states(self):
        return (pb.State("p", "kg m/s", kinetic=True, rate_of="q"), pb.State("q", "m"))

    def ports(self):
        return (pb.Port("force", ("force", "N"), ("velocity", "m/s"), "effort"),)

    def mass_matrix(self):
        return [[self.m]]

    def stiffness(self):
        return np.diag([0.0, self.k])

    def structure(self):
        return np.array([[0.0, -1.0], [1.0, 0.0]]), np.diag([self.c, 0.0])

    def port_vector(self, port):
        return np.array([1.0, 0.0])


def oscillator_model(m: float = 2.0, k: float = 50.0, c: float = 0.4) -> pb.Interconnection:
    """The oscillator with its force port exposed as input ``F``."""
    model = pb.Interconnection()
    model.add("osc", Oscillator(m, k, c))
    model.expose("osc.force", "F")
    return model


def step_response(t, m, k, c, F):
    """Underdamped m q'' + c q' + k q = F from rest: q(t) and q'(t) (t a number or an array)."""
    w0 = math.sqrt(k / m)
    z = c / (2 * math.sqrt(k * m))
    wd = w0 * math.sqrt(1 - z * z)
    decay = np.exp(-z * w0 * t)
    q = F / k * (1 - decay * (np.cos(wd * t) + z / math.sqrt(1 - z * z) * np.sin(wd * t)))
    v = F / k * decay * (w0 / math.sqrt(1 - z * z)) * np.sin(wd * t)
    return q, v
