"""The Radau IIA integrator on its own, both implementations (numpy and compiled): problems with
closed-form solutions and published reference values, not the actuator."""

import numpy as np
import pytest
import scipy.integrate._ivp.radau as scipy_radau
from scipy.linalg import expm

from phs_blocks.simulate import compiled
from phs_blocks.simulate.radau import Radau, radau_tableau


IMPLEMENTATIONS = ["numpy", "compiled"]


def test_the_compiled_engine_is_built():
    assert compiled.available(), compiled.build_error()


def make(kind, fun, jac, y0, rtol, atol, stages, mass=None, **kwargs):
    n = len(y0)
    mass = np.eye(n) if mass is None else mass
    atol = np.broadcast_to(np.asarray(atol, float), (n,)).copy()
    y0 = np.array(y0, float)
    if kind == "numpy":
        return Radau(fun, jac, mass, 0.0, y0, rtol, atol, stages=stages, **kwargs)
    return compiled.CompiledRadau(compiled.py_problem(fun, jac, mass), 0.0, y0, rtol, atol, stages=stages, **kwargs)


def integrate(solver, t_end):
    state = (lambda: solver.state) if isinstance(solver, Radau) else (lambda: solver)
    while state().t < t_end:
        solver.step(t_end)
    steps = solver.nstep if isinstance(solver, Radau) else solver.stats()["steps"]
    return state().y, steps


# -- constants ------------------------------------------------------------------------------
def test_three_stage_constants_equal_scipys():
    tab = radau_tableau(3)
    assert np.allclose(tab.c, scipy_radau.C, rtol=0, atol=1e-15)
    assert tab.gamma == pytest.approx(scipy_radau.MU_REAL, rel=1e-14)
    assert tab.mu[0] == pytest.approx(scipy_radau.MU_COMPLEX, rel=1e-14)
    assert np.allclose(tab.error, scipy_radau.E, rtol=1e-13, atol=0)
    assert np.allclose(tab.dense, scipy_radau.P, rtol=1e-13, atol=0)
    # T may scale its columns differently from scipy's, but it must bring A^-1 to the same
    # real block form [[gamma, 0, 0], [0, a, -b], [0, b, a]] that both solvers rely on
    A_inv = np.linalg.inv(np.linalg.solve(np.vander(tab.c, 3, increasing=True).T,
                                          np.array([tab.c ** k / k for k in (1, 2, 3)])).T)
    ours = tab.TI @ A_inv @ tab.T
    theirs = scipy_radau.TI @ A_inv @ scipy_radau.T
    assert np.allclose(ours, theirs, rtol=0, atol=1e-12)


@pytest.mark.parametrize("stages", [3, 5, 7])
def test_collocation_conditions_hold(stages):
    tab = radau_tableau(stages)
    assert tab.c[-1] == 1.0 and np.all(np.diff(tab.c) > 0)
    # A from T and the block form: the quadrature of degree s - 1 is exact (sum_j a_ij c_j^k = c_i^(k+1)/(k+1))
    A = np.linalg.inv(tab.T @ _block(tab) @ tab.TI)
    for k in range(stages):
        assert np.allclose(A @ tab.c ** k, tab.c ** (k + 1) / (k + 1), rtol=1e-11, atol=1e-13)


# -- order of convergence --------------------------------------------------------------------
LINEAR = np.array([[-0.5, 2.0, 0.0], [-2.0, -0.5, 0.3], [0.0, 0.0, -1.5]])


@pytest.mark.parametrize("kind", IMPLEMENTATIONS)
@pytest.mark.parametrize("stages,T,steps", [(3, 2.0, (4, 8, 16)), (5, 2.0, (4, 8)), (7, 6.0, (4, 8))])
def test_fixed_step_order_is_2s_minus_1(kind, stages, T, steps):
    """y' = A y with the exact flow expm(A t): constant steps h = T/N, global error ~ h^(2s - 1).

    On a linear problem the simplified Newton iteration with the exact Jacobian is exact, and
    the loose tolerance keeps the controller from changing h (max_step caps it)."""
    y0 = np.array([1.0, -0.5, 2.0])
    exact = expm(LINEAR * T) @ y0
    fun = lambda t, Y: Y @ LINEAR.T  # noqa: E731
    jac = lambda t, y: LINEAR  # noqa: E731
    errors = []
    for N in steps:
        h = T / N
        solver = make(kind, fun, jac, y0, 0.9, 1e3, stages, first_step=h, max_step=h)
        y, taken = integrate(solver, T)
        assert taken == N
        errors.append(np.max(np.abs(y - exact)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all(np.abs(orders - (2 * stages - 1)) < 0.6), orders


# -- stiff reference problems (Hairer & Wanner; the Bari test set for IVP solvers) -----------
def vdp_fun(t, Y):
    y1, y2 = Y[:, 0], Y[:, 1]
    return np.column_stack([y2, 1e6 * ((1 - y1 ** 2) * y2 - y1)])


def vdp_jac(t, y):
    return np.array([[0.0, 1.0], [1e6 * (-2 * y[0] * y[1] - 1), 1e6 * (1 - y[0] ** 2)]])


#: Van der Pol, mu = 1e6 (eps = 1e-6 in Hairer & Wanner's scaling), y(0) = (2, 0), at t = 2:
#: the test set's VDPOL reference (1.706167732170469, -0.8928097010248125e-3 for mu = 1000 on
#: [0, 2000]) in these scaled variables.
VDP_REFERENCE = np.array([1.706167732170469, -0.8928097010248125])


def rober_fun(t, Y):
    a, b, c = Y.T
    return np.column_stack([-0.04 * a + 1e4 * b * c, 0.04 * a - 1e4 * b * c - 3e7 * b * b, 3e7 * b * b])


def rober_jac(t, y):
    a, b, c = y
    return np.array([[-0.04, 1e4 * c, 1e4 * b], [0.04, -1e4 * c - 6e7 * b, -1e4 * b], [0.0, 6e7 * b, 0.0]])


#: Robertson's chemical kinetics at t = 1e11 (test set ROBER, RADAU in extended precision).
ROBER_REFERENCE = np.array([0.2083340149701255e-07, 0.8333360770334713e-13, 0.9999999791665050])


@pytest.mark.long
@pytest.mark.parametrize("kind", IMPLEMENTATIONS)
@pytest.mark.parametrize("stages", [3, 5, 7])
def test_van_der_pol_mu_1e6(kind, stages):
    for rtol in (1e-4, 1e-7):
        y, _ = integrate(make(kind, vdp_fun, vdp_jac, [2.0, 0.0], rtol, rtol, stages), 2.0)
        assert np.all(np.abs(y - VDP_REFERENCE) <= 0.1 * (rtol + rtol * np.abs(VDP_REFERENCE))), (rtol, y)


@pytest.mark.parametrize("kind", IMPLEMENTATIONS)
@pytest.mark.parametrize("stages", [3, 5, 7])
def test_robertson_to_1e11_within_half_the_tolerance(kind, stages):
    """Relative error control (atol far below every component): the global error of y1 and y2
    stays under half of rtol. A step-size controller 20 times looser breaks this bound."""
    rtol = 1e-6
    atol = rtol * np.array([1e-6, 1e-10, 1e-6])
    y, _ = integrate(make(kind, rober_fun, rober_jac, [1.0, 0.0, 0.0], rtol, atol, stages), 1e11)
    relative = np.abs(y - ROBER_REFERENCE) / ROBER_REFERENCE
    assert np.all(relative <= 0.5 * rtol), relative
    assert abs(y.sum() - 1.0) <= 1e-13  # the linear invariant y1 + y2 + y3 = 1


# -- the mass matrix and the dense output ---------------------------------------------------
@pytest.mark.parametrize("kind", IMPLEMENTATIONS)
def test_mass_matrix_and_dense_output(kind):
    """E y' = f with a non-diagonal E: y' = E^-1 A y has the flow expm(E^-1 A t); the dense
    output inside a step is accurate to the tolerance."""
    E = np.array([[2.0, 0.5, 0.0], [0.5, 1.0, 0.0], [0.0, 0.0, 1.0]])
    A = E @ LINEAR
    y0 = np.array([1.0, -0.5, 2.0])
    solver = make(kind, lambda t, Y: Y @ A.T, lambda t, y: A, y0, 1e-9, 1e-12, 7, mass=E)
    y, _ = integrate(solver, 1.0)
    assert np.allclose(y, expm(LINEAR) @ y0, rtol=1e-8, atol=1e-11)
    state = solver.state if isinstance(solver, Radau) else solver.get_state()
    t_old = state.t_old if isinstance(solver, Radau) else state.data["t_old"]
    inside = np.linspace(t_old, 1.0, 5)
    dense = solver.dense(inside)
    exact = np.column_stack([expm(LINEAR * t) @ y0 for t in inside])
    assert np.allclose(dense, exact, rtol=1e-7, atol=1e-9)


# -- the error control itself --------------------------------------------------------------
@pytest.mark.parametrize("kind", IMPLEMENTATIONS)
@pytest.mark.parametrize("stages", [3, 5, 7])
def test_every_accepted_step_meets_the_error_criterion(kind, stages):
    """On y' = A y the collocation stages solve a linear system, so the embedded error estimate
    of each accepted step, (gamma/h I - A)^-1 (f(y0) + sum_i e_i Z_i / h), can be recomputed
    here; its rms over atol + max(|y0|, |y1|) rtol must not exceed 1 (steps after a rejection
    use a refined estimate and are left out). A controller that accepts larger errors fails."""
    A = np.array([[-0.02, 1.0], [-1.0, -0.02]])
    tab = radau_tableau(stages)
    n, s, rtol, atol = 2, stages, 1e-6, 1e-6
    coll = np.linalg.inv(tab.T @ _block(tab) @ tab.TI)  # the collocation matrix A_ij
    solver = make(kind, lambda t, Y: Y @ A.T, lambda t, y: A, [1.0, 0.0], rtol, atol, stages)
    checked = 0
    first = True
    while _t(solver) < 20.0:
        rejected = _stats(solver)["rejected"]
        solver.step(20.0)
        t0, y0, t1, y1 = _last_step(solver)
        if first or _stats(solver)["rejected"] != rejected:
            first = False
            continue
        h = t1 - t0
        big = np.eye(s * n) - h * np.kron(coll, A)
        Z = np.linalg.solve(big, h * np.kron(coll, A) @ np.tile(y0, s)).reshape(s, n)
        assert np.allclose(y0 + Z[-1], y1, rtol=1e-8, atol=1e-10)  # the solver's step is this collocation step
        err = np.linalg.solve(tab.gamma / h * np.eye(n) - A, A @ y0 + Z.T @ tab.error / h)
        scale = atol + np.maximum(np.abs(y0), np.abs(y1)) * rtol
        assert np.sqrt(np.mean((err / scale) ** 2)) <= 1.0
        checked += 1
    assert checked >= 5


def _block(tab):
    s = tab.s
    lam = np.zeros((s, s))
    lam[0, 0] = tab.gamma
    for j, mu in enumerate(tab.mu):
        a, b = 1 + 2 * j, 2 + 2 * j
        lam[a, a] = lam[b, b] = mu.real
        lam[a, b], lam[b, a] = -mu.imag, mu.imag
    return lam


def _t(solver):
    return solver.state.t if isinstance(solver, Radau) else solver.t


def _stats(solver):
    if isinstance(solver, Radau):
        return dict(rejected=solver.nreject)
    return solver.stats()


def _last_step(solver):
    if isinstance(solver, Radau):
        s = solver.state
        return s.t_old, s.y_old, s.t, s.y
    d = solver.get_state().data
    return d["t_old"], d["y_old"], d["t"], d["y"]
