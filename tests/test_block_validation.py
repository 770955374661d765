"""A block's mistakes are errors naming the block and the problem, not wrong physics.

Each block below is a correct user block (docs/python.md's) with one mistake a user makes; before
validation, each of them assembled and simulated silently with the wrong energy or dynamics.
"""

import dataclasses
from dataclasses import dataclass

import numpy as np
import pytest

import phs_blocks as pb
from phs_blocks.core.errors import BlockError, ParameterError, ShapeError
from reference_hasel import PAPER_BEAM, PAPER_NODES


def beam():
    return pb.EulerBernoulliBeam(nodes=tuple(PAPER_NODES), **PAPER_BEAM)


@dataclass(frozen=True)
class Absorber(pb.Block):
    """A mass m on a spring k hung from a node (the correct version)."""

    m: float = 2e-4
    k: float = 0.3

    def states(self):
        return (pb.State("p", "kg m/s", kinetic=True), pb.State("delta", "m"))

    def ports(self):
        return (pb.Port("attach", ("force", "N"), ("velocity", "m/s"), "flow", required=True),)

    def mass_matrix(self):
        return [[self.m]]

    def stiffness(self):
        return np.diag([0.0, self.k])

    def structure(self):
        return np.array([[0.0, 1.0], [-1.0, 0.0]]), None

    def port_vector(self, port):
        return np.array([0.0, 1.0])


@dataclass(frozen=True)
class Quartic(pb.Block):
    """A hardening spring to the frame, energy k x^4 / 4 (the correct version)."""

    k: float = 1e3
    nonlinear_energy = True

    def states(self):
        return ()

    def references(self):
        return (pb.Reference("x", "m"),)

    @classmethod
    def energy_terms(cls, p, w, hessian):
        x = w[..., 0]
        return p.k * x**4 / 4, (p.k * x**3)[..., None], (3 * p.k * x**2)[..., None, None] if hessian else None


def attach(block, port=True, name="extra"):
    model = pb.Interconnection()
    model.add("beam", beam())
    model.add(name, block)
    if port:
        model.connect(f"{name}.attach", "beam.force[12]")
    else:
        model.connect(f"{name}.x", "beam.v[12]")
    return model


def test_the_correct_blocks_assemble():
    attach(Absorber()).assemble()
    attach(Quartic(), port=False).assemble()


# -- the five silent mistakes of the issue -----------------------------------------------------
def test_a_misspelled_protocol_method():
    @dataclass(frozen=True)
    class Misspelled(pb.Block):
        k: float = 0.5

        def states(self):
            return ()

        def references(self):
            return (pb.Reference("psi", "rad"),)

        def stifness(self):  # never called: the spring would be missing
            return [[self.k]]

    with pytest.raises(BlockError, match=r"Misspelled: method 'stifness' looks like the protocol's 'stiffness'") as err:
        pb.Interconnection().add("spring", Misspelled())
    assert err.value.path == "spring"


def test_a_port_left_with_the_default_zero_map():
    @dataclass(frozen=True)
    class Forgotten(pb.Block):
        m: float = 2e-4
        k: float = 0.3

        def states(self):
            return (pb.State("p", "kg m/s", kinetic=True), pb.State("delta", "m"))

        def ports(self):
            return (pb.Port("attach", ("force", "N"), ("velocity", "m/s"), "flow", required=True),)

        def mass_matrix(self):
            return [[self.m]]

        def stiffness(self):
            return np.diag([0.0, self.k])

    with pytest.raises(BlockError, match="port 'attach' keeps the default zero map") as err:
        attach(Forgotten())
    assert err.value.path == "extra" and "Forgotten" in err.value.message


def test_a_forgotten_nonlinear_energy_flag():
    @dataclass(frozen=True)
    class NoFlag(Quartic):
        nonlinear_energy = False

    with pytest.raises(BlockError, match="implements energy_terms but nonlinear_energy is False"):
        attach(NoFlag(), port=False)


@pytest.mark.parametrize("wrong, expected", [
    (lambda k, x: k * x**3, r"dH/dw has shape \(1, 1\), expected \(1, 1, 1\)"),  # the local axis dropped
    (lambda k, x: np.stack([k * x**3, 0 * x], axis=-1), r"dH/dw has shape \(1, 1, 2\)"),
])
def test_an_energy_gradient_of_the_wrong_shape(wrong, expected):
    @dataclass(frozen=True)
    class BadGradient(Quartic):
        @classmethod
        def energy_terms(cls, p, w, hessian):
            x = w[..., 0]
            return p.k * x**4 / 4, wrong(p.k, x), (3 * p.k * x**2)[..., None, None] if hessian else None

    model = attach(BadGradient(), port=False)
    with pytest.raises(BlockError, match=expected) as err:
        model.assemble()
    assert err.value.path == "extra" and "BadGradient" in str(err.value)


def test_negative_resistances():
    with pytest.raises(ParameterError, match="Chamber.R: must be positive, got -10"):
        pb.Chamber(R=-10)

    @dataclass(frozen=True)
    class NegativeDamper(Absorber):
        def structure(self):
            return np.array([[0.0, 1.0], [-1.0, 0.0]]), np.diag([-1e-3, 0.0])

    with pytest.raises(BlockError, match="structure\\(\\) R has a negative eigenvalue"):
        attach(NegativeDamper())

    @dataclass(frozen=True)
    class NegativePort(pb.Block):
        def states(self):
            return ()

        def ports(self):
            return (pb.Port("node", ("torque", "N m"), ("angular velocity", "rad/s"), "flow", resistance=-1e-4),)

    with pytest.raises(BlockError, match="negative resistance -0.0001 would generate energy"):
        pb.Interconnection().add("damper", NegativePort())


# -- the chamber's parameters (the Chamber(R=-10), L_p=-1, R=0, NaN) --------------------
@pytest.mark.parametrize("change, message", [
    (dict(R=0.0), "Chamber.R: must be positive, got 0"),  # was a ZeroDivisionError
    (dict(L_p=-1.0), "Chamber.L_p: must be positive"),  # simulated
    (dict(K_f=float("nan")), "Chamber.K_f: must be finite, got nan"),
    (dict(L_ind=float("inf")), "Chamber.L_ind: must be finite"),
    (dict(L_p=0.009), "L_p \\(0.009 m\\) must exceed L_v \\(0.01 m\\)"),
    (dict(beta=-1.0), "Chamber.beta: must not be negative"),
])
def test_chamber_parameters_are_checked_at_construction_and_replace(change, message):
    with pytest.raises(ParameterError, match=message):
        dataclasses.replace(pb.Chamber(), **change)
    dataclasses.replace(pb.Chamber(), beta=0.0)  # beta may be zero


@pytest.mark.parametrize("make, path", [
    (lambda: pb.ChamberElectrics(**{**_electrics(), "R": 0.0}), "ChamberElectrics.R"),
    (lambda: pb.ChamberElectrics(**{**_electrics(), "eps_r": float("nan")}), "ChamberElectrics.eps_r"),
    (lambda: pb.HydraulicCoupling(L_p=0.015, L_v=0.01, K_l=-400.0, K_f=3.0), "HydraulicCoupling.K_l"),
    (lambda: pb.HydraulicCoupling(L_p=0.015, L_v=0.01, K_l=400.0, K_f=float("nan")), "HydraulicCoupling.K_f"),
    (lambda: pb.LumpedSheet(K_f=(3.0, float("inf")), M_H=1e-6, b=0.0), "LumpedSheet.K_f"),
    (lambda: pb.LumpedSheet(K_f=(3.0,), M_H=-1e-6, b=0.0), "LumpedSheet.M_H"),
    (lambda: pb.LumpedSheet(K_f=(3.0,), M_H=1e-6, b=-1.0), "LumpedSheet.b"),
    (lambda: pb.EulerBernoulliBeam(nodes=tuple(PAPER_NODES), **{**PAPER_BEAM, "E": 0.0}), "EulerBernoulliBeam.E"),
    (lambda: pb.EulerBernoulliBeam(nodes=tuple(PAPER_NODES), **{**PAPER_BEAM, "a_K": -1.0}), "EulerBernoulliBeam.a_K"),
    (lambda: pb.EulerBernoulliBeam(nodes=(0.0, float("nan")), **PAPER_BEAM), "EulerBernoulliBeam.nodes"),
    (lambda: pb.EulerBernoulliBeam(nodes=(0.0, 0.1, 0.05), **PAPER_BEAM), "EulerBernoulliBeam.nodes"),
    (lambda: pb.GeometricallyExactBeam(nodes=(0.0, 0.06, 0.12), **{**PAPER_BEAM, "rho": float("nan")}),
     "GeometricallyExactBeam.rho"),
    (lambda: pb.GeometricallyExactBeam(nodes=(0.0, 0.12, 0.06), **PAPER_BEAM), "GeometricallyExactBeam.nodes"),
    (lambda: pb.mesh_nodes(0.12, [pb.Chamber()], 0.0), "mesh_nodes.max_element_length"),
    (lambda: pb.mesh_nodes(float("nan"), [pb.Chamber()], 0.01), "mesh_nodes.length"),
])
def test_every_built_in_block_checks_its_parameters(make, path):
    with pytest.raises(ParameterError) as err:
        make()
    assert err.value.path == path


def _electrics():
    c = pb.Chamber()
    return {f.name: getattr(c, f.name) for f in dataclasses.fields(pb.ChamberElectrics)}


# -- what used to leak raw numpy errors ----------------------------------------------------------
def test_a_wrong_length_port_map():
    @dataclass(frozen=True)
    class Short(Absorber):
        def port_vector(self, port):
            return np.array([1.0])

    with pytest.raises(BlockError, match=r"port_vector\('attach'\) has shape \(1,\), expected \(2,\) over the own "
                                         r"states \[p, delta\]"):
        attach(Short())


def test_a_stiffness_of_the_wrong_size():
    @dataclass(frozen=True)
    class Big(Absorber):
        def stiffness(self):
            return np.eye(3)

    with pytest.raises(BlockError, match=r"stiffness\(\) is 3x3, expected 2x2 over the local variables \[p, delta\]"):
        attach(Big())


def test_wrong_state_and_input_lengths():
    model = attach(Absorber())
    model.expose("beam.force[6]", "push")
    s = model.assemble()
    with pytest.raises(ShapeError, match=r"x: got 3 entries; the system has 50 states \(beam.p_v\[1\]"):
        s.H(np.zeros(3))
    with pytest.raises(ShapeError, match=r"u: got 2 entries; the system has 1 inputs \(push\)"):
        s.rhs(0.0, s.x0, np.zeros(2))
    with pytest.raises(ShapeError, match="xt: got 49 entries"):
        s.evaluate(np.zeros(49), np.zeros(1))
    assert s.rhs(0.0, s.x0, np.zeros(1)).shape == (50,)


# -- other protocol mistakes -------------------------------------------------------------------
def test_not_a_frozen_dataclass():
    class Plain(Absorber):
        pass

    @dataclass
    class Mutable(pb.Block):
        k: float = 1.0

        def states(self):
            return ()

    pb.Interconnection().add("ok", Plain())  # inherits the frozen dataclass
    with pytest.raises(BlockError, match="must be a frozen dataclass"):
        pb.Interconnection().add("spring", Mutable())


def test_a_port_whose_effort_and_flow_make_no_power():
    @dataclass(frozen=True)
    class Mixed(Absorber):
        def ports(self):
            return (pb.Port("attach", ("force", "N"), ("angular velocity", "rad/s"), "flow"),)

    with pytest.raises(BlockError, match=r"effort \[N\] times flow \[rad/s\] is not a power"):
        pb.Interconnection().add("mixed", Mixed())


def test_a_prefixed_unit_and_a_momentum_of_the_wrong_unit():
    @dataclass(frozen=True)
    class Millimetres(Absorber):
        def states(self):
            return (pb.State("p", "kg m/s", kinetic=True), pb.State("delta", "mm"))

    with pytest.raises(BlockError, match="unit 'mm' is not an SI unit"):
        pb.Interconnection().add("a", Millimetres())

    @dataclass(frozen=True)
    class WrongMomentum(Absorber):
        def states(self):
            return (pb.State("p", "kg m^2/s", kinetic=True, rate_of="delta"), pb.State("delta", "m"))

    with pytest.raises(BlockError, match="is not a momentum of 'delta'"):
        pb.Interconnection().add("a", WrongMomentum())


def test_skew_and_mass_are_checked():
    @dataclass(frozen=True)
    class NotSkew(Absorber):
        def structure(self):
            return np.array([[0.0, 1.0], [1.0, 0.0]]), None

    with pytest.raises(BlockError, match="J is not skew-symmetric"):
        pb.Interconnection().add("a", NotSkew())

    @dataclass(frozen=True)
    class Massless(Absorber):
        def mass_matrix(self):
            return None

    with pytest.raises(BlockError, match=r"kinetic states \[p\] need mass_matrix"):
        pb.Interconnection().add("a", Massless())

    with pytest.raises(BlockError, match="mass_matrix\\(\\) has a negative eigenvalue"):
        pb.Interconnection().add("a", Absorber(m=-1.0))


def test_a_list_parameter_is_refused_because_blocks_are_compared():
    @dataclass(frozen=True)
    class Listed(Absorber):
        extra: list = dataclasses.field(default_factory=lambda: [1.0])

    with pytest.raises(BlockError, match="parameter 'extra' is not hashable"):
        pb.Interconnection().add("a", Listed())


def test_a_hessian_that_is_not_symmetric_and_a_failing_hook():
    @dataclass(frozen=True)
    class Pair(pb.Block):
        nonlinear_energy = True

        def states(self):
            return ()

        def references(self):
            return (pb.Reference("x", "m"), pb.Reference("y", "m"))

        @classmethod
        def energy_terms(cls, p, w, hessian):
            h = np.zeros(w.shape + (2,))
            h[..., 0, 1] = 1.0
            return w[..., 0] * w[..., 1], w[..., ::-1].copy(), h

    model = pb.Interconnection()
    model.add("beam", beam())
    model.add("pair", Pair())
    model.connect("pair.x", "beam.v[3]")
    model.connect("pair.y", "beam.v[4]")
    with pytest.raises(BlockError, match="d2H/dw2 is not symmetric"):
        model.assemble()

    @dataclass(frozen=True)
    class Broken(Quartic):
        @classmethod
        def energy_terms(cls, p, w, hessian):
            return p.missing * w

    with pytest.raises(BlockError, match="Broken.energy_terms failed at the rest state: AttributeError"):
        attach(Broken(), port=False).assemble()


def test_replace_checks_the_new_block():
    model = attach(Absorber())
    with pytest.raises(BlockError, match="mass_matrix"):
        model.replace("extra", Absorber(m=-2e-4))


def test_the_semidefiniteness_check_dense_and_banded():
    """The check behind R >= 0 and M > 0: a Cholesky factor of A + shift I, banded for large sparse
    matrices (after reordering), against eigenvalues computed here."""
    import scipy.sparse as sp

    from phs_blocks.core.block_checks import semidefinite

    n = 3000
    rng = np.random.default_rng(0)
    laplacian = sp.diags([-np.ones(n - 1), 2 * np.ones(n), -np.ones(n - 1)], [-1, 0, 1], format="csr")
    order = rng.permutation(n)  # a scattered numbering: only the reordering makes it banded
    scattered = laplacian[order][:, order]
    assert semidefinite(scattered, 1e-12 * 4) is True
    k = int(np.flatnonzero(order == n // 2)[0])
    dent = sp.csr_matrix(([-3.0], ([k], [k])), shape=(n, n))
    assert semidefinite(scattered + dent, 1e-12 * 4) is False  # one eigenvalue below zero
    small = laplacian[:50, :50].toarray()
    assert np.linalg.eigvalsh(small)[0] > 0 and semidefinite(small, 0.0) is True
    small[0, 0] = -0.5
    assert np.linalg.eigvalsh(small)[0] < 0 and semidefinite(small, 1e-12) is False
