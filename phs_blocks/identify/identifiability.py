"""Which parameters, or combinations of them, the data determine: from the scaled Jacobian.

The residual is normalised, ``r = (y_model - y) / ||y - mean(y)||`` (so the fit is
``100 (1 - ||r||)``), and differentiated with respect to the logarithms of the parameters, so
every column of ``J = dr/dlog(p)`` is the change of the normalised residual per relative change
of a parameter. With ``J = U S V^T``, moving the log-parameters by ``delta`` along the right
singular vector ``v_i`` changes the residual by ``s_i delta``. The uncertainty of that direction
(log units, i.e. relative) is the larger of

* the statistical standard error ``nu / s_i``, with ``nu = ||r|| / sqrt(m - p)`` the noise per
  sample estimated from the residual (Fisher information ``J^T J / nu^2``), and
* ``epsilon / s_i``, the most that an error of relative size ``epsilon`` (default 1e-4, 0.01 fit
  points) in the model output could move the estimate along ``v_i``: the resolution below which
  changes of the simulated output are not trusted (the simulation's tolerance and the
  finite-difference Jacobian are an order of magnitude finer).

A direction is unidentifiable when its uncertainty exceeds ``max_uncertainty`` (default 0.1: not
determined to 10 %). Unidentifiable directions are named: a sparse basis of their span is made
by pivoting (so a parameter that does nothing comes out alone), and a direction along two
parameters ``(v_a, v_b)`` names the combination the data do fix, ``p_a^(v_b) / p_b^(v_a)``
(for K_f and alpha with slow inputs: ``alpha^2/K_f``).
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from fractions import Fraction
from typing import Sequence

import numpy as np
import scipy.linalg

#: Relative model-output resolution epsilon (see the module docstring).
RESOLUTION = 1e-4
#: Largest uncertainty (log units) of an identifiable direction.
MAX_UNCERTAINTY = 0.1
#: Prior standard deviation (log units) that keeps unidentifiable directions finite in the
#: correlation matrix (a parameter known beforehand to within a factor e).
PRIOR = 1.0
#: A parameter takes part in a direction when its component is at least this fraction of the
#: largest.
INVOLVED = 0.1


@dataclass(frozen=True)
class Ridge:
    """One unidentifiable direction, named.

    Attributes
    ----------
    parameters : tuple of str
        The parameters it moves.
    direction : dict
        Its components over the log-parameters (largest magnitude 1).
    held : str
        The monomial along it (held at its start value), e.g. ``"K_f^2*alpha"``.
    determined : str or None
        For two parameters, the combination the data fix, e.g. ``"alpha^2/K_f"``.
    sensitivity : float
        Fit points that a 10 % change along it (the other parameters compensating as far as
        they can) moves the fit by, at most.
    label : str
        The entry of the report's ``unidentifiable`` list.
    vector : ndarray
        The held direction over the log-parameters (unit length): the monomial ``held``.
    """

    parameters: tuple[str, ...]
    direction: dict[str, float]
    held: str
    determined: str | None
    sensitivity: float
    label: str
    vector: np.ndarray

    def describe(self) -> str:
        """One sentence: what is not determined, how little the data see it, what is held."""
        change = f"moves the fit by {self.sensitivity:.2g} points at most"
        if len(self.parameters) == 1:
            return (f"{self.parameters[0]}: not determined by the data (a 10 % change {change}, the other "
                    "parameters compensating); kept at its start value")
        names = ", ".join(self.parameters)
        fixed = f"the data fix {self.determined}, but " if self.determined else ""
        return (f"{names}: {fixed}not {names} apart (a 10 % change of {self.held} {change}); "
                f"{self.held} is kept at its start value")


@dataclass(frozen=True)
class Identifiability:
    """The identifiability analysis at one parameter point.

    Attributes
    ----------
    names : tuple of str
    singular_values : ndarray
        Of the scaled Jacobian, descending.
    vectors : ndarray
        Right singular vectors (columns), over the log-parameters.
    uncertainty : ndarray
        Of each direction, log units.
    identifiable : ndarray of bool
        Per direction.
    ridges : tuple of Ridge
        The unidentifiable directions, named.
    noise : float
        Estimated noise per sample of the normalised residual (``nu``).
    covariance : ndarray
        Of the estimated log-parameters: ``nu^2 F (F^T J^T J F)^-1 F^T``, with ``F`` the free
        directions (:attr:`free_basis`; the held ones do not vary).
    correlation : ndarray
        From the Fisher information with the effective noise ``max(nu, epsilon)`` and a weak
        prior (:data:`PRIOR`) that keeps unidentifiable directions finite: entries near +-1 mark
        parameters the data do not tell apart.
    """

    names: tuple[str, ...]
    singular_values: np.ndarray
    vectors: np.ndarray
    uncertainty: np.ndarray
    identifiable: np.ndarray
    ridges: tuple[Ridge, ...]
    noise: float
    resolution: float
    max_uncertainty: float
    covariance: np.ndarray
    correlation: np.ndarray

    @property
    def fixed_basis(self) -> np.ndarray:
        """Orthonormal basis (columns) of the held directions: those of the named ridges."""
        if not self.ridges:
            return np.zeros((len(self.names), 0))
        q, _ = np.linalg.qr(np.column_stack([r.vector for r in self.ridges]))
        return q

    @property
    def free_basis(self) -> np.ndarray:
        """Orthonormal basis (columns) of the directions the fit may move along: the
        complement of :attr:`fixed_basis`."""
        if not self.ridges:
            return np.eye(len(self.names))
        return scipy.linalg.null_space(self.fixed_basis.T)

    @property
    def undetermined(self) -> tuple[str, ...]:
        """Parameters that take part in an unidentifiable direction."""
        return tuple(n for n in self.names if any(n in r.parameters for r in self.ridges))

    @property
    def unidentifiable(self) -> list[str]:
        """The labels of the ridges (the report's ``unidentifiable`` list)."""
        return [r.label for r in self.ridges]

    def std_errors(self, values: np.ndarray) -> dict[str, float | None]:
        """Standard errors in the parameters' units (delta method from the log-parameters);
        None for parameters the data do not determine."""
        se = np.sqrt(np.clip(np.diag(self.covariance), 0, None)) * np.asarray(values)
        undetermined = set(self.undetermined)
        return {n: (None if n in undetermined else float(s)) for n, s in zip(self.names, se)}


def analyse(
    jacobian: np.ndarray,
    residual: np.ndarray,
    names: Sequence[str],
    resolution: float = RESOLUTION,
    max_uncertainty: float = MAX_UNCERTAINTY,
    noise: float | None = None,
) -> Identifiability:
    """Identifiability from the scaled Jacobian ``d r / d log p`` (m x p) and the residual ``r``.

    See the module docstring for the criterion. ``noise`` (per sample, normalised) defaults to
    the estimate ``||r|| / sqrt(m - p)``, which is right at a least-squares fit; before the fit
    the residual is mostly model error, so the start is analysed with ``noise=0`` (the
    resolution alone).
    """
    J = np.asarray(jacobian, float)
    m, p = J.shape
    _, s, Vt = np.linalg.svd(J, full_matrices=False)
    V = Vt.T
    if noise is None:
        noise = float(np.linalg.norm(residual) / np.sqrt(max(m - p, 1)))
    effective = max(noise, resolution)
    with np.errstate(divide="ignore"):
        uncertainty = np.where(s > 0, effective / np.where(s > 0, s, 1.0), np.inf)
    identifiable = uncertainty <= max_uncertainty
    posterior = (V / (s**2 / effective**2 + 1 / PRIOR**2)) @ V.T
    d = np.sqrt(np.diag(posterior))
    correlation = np.clip(posterior / np.outer(d, d), -1.0, 1.0)
    ridges = _ridges(V[:, ~identifiable], J, tuple(names), effective, max_uncertainty)
    out = Identifiability(tuple(names), s, V, uncertainty, identifiable, ridges, noise, resolution,
                          max_uncertainty, np.zeros((p, p)), correlation)
    free = out.free_basis  # the estimator moves in this subspace: its covariance lives there
    JF = J @ free
    covariance = noise**2 * free @ np.linalg.pinv(JF.T @ JF) @ free.T
    return replace(out, covariance=covariance)


def _ridges(fixed: np.ndarray, J: np.ndarray, names: tuple[str, ...], effective: float,
            max_uncertainty: float) -> tuple[Ridge, ...]:
    """Name the unidentifiable directions through a sparse basis of their span; each becomes
    the direction of its named monomial, which is what the fit holds.

    A parameter takes part in a direction when its component is at least :data:`INVOLVED` of
    the largest and the direction's uncertainty, carried over to it, exceeds
    ``max_uncertainty`` (so a direction that is mostly beta with a tenth of L_ind, uncertain to
    30 %, is beta's alone: it moves L_ind by 3 % at most). Exponents are snapped to small
    fractions.
    """
    d = fixed.shape[1]
    if d == 0:
        return ()
    _, _, pivots = scipy.linalg.qr(fixed.T, pivoting=True)
    basis = fixed @ np.linalg.inv(fixed[pivots[:d], :])  # 1 at its pivot, 0 at the others'
    out = []
    for k in range(d):
        u = basis[:, k] / np.linalg.norm(basis[:, k])
        strength = np.linalg.norm(J @ u)
        spread = effective / strength * np.abs(u) if strength > 0 else np.full(len(names), np.inf)
        b = u / np.max(np.abs(u))
        involved = [j for j in range(len(names))
                    if abs(b[j]) >= INVOLVED and spread[j] > max_uncertainty or j == int(np.argmax(np.abs(b)))]
        if b[involved[0]] < 0:
            b = -b
        smallest = min(abs(b[j]) for j in involved)
        vector = np.zeros(len(names))
        for j in involved:
            vector[j] = _nice(b[j] / smallest)[0]
        vector /= np.linalg.norm(vector)
        scaled = vector / np.max(np.abs(vector))
        direction = {names[j]: float(scaled[j]) for j in involved}
        sensitivity = float(100 * 0.1 * strength)
        params = tuple(names[j] for j in involved)
        held = monomial({names[j]: vector[j] for j in involved})
        determined = None
        if len(involved) == 1:
            label = params[0]
        elif len(involved) == 2:
            a, c = involved
            determined = monomial({names[a]: vector[c], names[c]: -vector[a]})
            label = f"{params[0]}, {params[1]} (only {determined} is determined)"
        else:
            label = f"{', '.join(params)} (not determined apart)"
        out.append(Ridge(params, direction, held, determined, sensitivity, label, vector))
    return tuple(out)


def _nice(e: float) -> tuple[float, str]:
    """``e`` as a small fraction (denominator <= 4) when within 2 %, else itself: value and text."""
    f = Fraction(abs(e)).limit_denominator(4)
    if f != 0 and abs(float(f) - abs(e)) <= 0.02 * abs(e):
        return float(np.copysign(float(f), e)), str(f)
    return float(e), f"{abs(e):.2f}"


def monomial(exponents: dict[str, float]) -> str:
    """``{"alpha": 2, "K_f": -1}`` -> ``"alpha^2/K_f"``: exponents scaled so the smallest is 1 in
    magnitude and the largest positive, shown as small fractions where they are close to one."""
    exps = {k: float(v) for k, v in exponents.items() if v != 0}
    smallest = min(abs(v) for v in exps.values())
    exps = {k: v / smallest for k, v in exps.items()}
    if exps[max(exps, key=lambda k: abs(exps[k]))] < 0:
        exps = {k: -v for k, v in exps.items()}

    def power(name: str, e: float) -> str:
        text = _nice(e)[1]
        return name if text == "1" else f"{name}^({text})" if "/" in text else f"{name}^{text}"

    ordered = sorted(exps, key=lambda k: -abs(exps[k]))
    top = [power(k, exps[k]) for k in ordered if exps[k] > 0]
    bottom = [power(k, exps[k]) for k in ordered if exps[k] < 0]
    num = "*".join(top) if top else "1"
    if not bottom:
        return num
    den = bottom[0] if len(bottom) == 1 else f"({'*'.join(bottom)})"
    return f"{num}/{den}"
