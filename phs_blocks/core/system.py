"""The assembled port-Hamiltonian system: the public face of an evaluation plan.

Two coordinate systems are offered:

* the **momentum form** ``x = [p; ...]`` of (1), used by the public API
  (:meth:`PortHamiltonianSystem.H`, ``grad_H``, ``J``, ``R``, ``G``, ``rhs``, ``jacobian``):
  ``x' = (J(x) - R) grad_H(x) + G(x) u``;
* the **descriptor form** ``xt = [v; ...]`` with velocities ``v = M^-1 p`` in place of the
  momenta, ``E xt' = (J - R) e(xt) + G u``, ``E = blockdiag(M, I)``. Everything in it is sparse
  (the momentum form's ``M^-1`` is dense), so the simulator works there
  (:meth:`PortHamiltonianSystem.evaluate`).

Both share ``J``, ``R``, ``G`` and the effort ``e = grad_H``; ``rhs(x) = f(xt(x))``. The data
live in :attr:`PortHamiltonianSystem.plan` (:mod:`phs_blocks.core.plan`); evaluation is done by
the functions of :mod:`phs_blocks.core.evaluate` (the C engine).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import evaluate as _ev
from .block import Block
from .errors import ShapeError
from .evaluate import Evaluation
from .plan import EvaluationPlan


@dataclass(frozen=True)
class ScaleSource:
    """What a block needs to report its natural scales (for tolerances)."""

    block: Block
    states: slice
    port_inputs: dict[str, str]  # local port name -> system input name


@dataclass(frozen=True)
class BlockLayout:
    """Where one block sits in the assembled system (what the C engine needs to recompute the
    plan's values from the block's parameters, :mod:`phs_blocks.core.values`).

    ``local_index``: the global indices of its local variables (own states, then references);
    ``energy`` / ``dissipation``: per energy (dissipation) part, in the order of its parts (the
    block itself for a nonlinear block without parts), ``(group, row)`` in the plan's groups;
    ``ports``: ``(group, row)`` of its state-dependent ports, or None.
    """

    name: str
    block: Block
    local_index: np.ndarray
    n_own: int
    energy: tuple[tuple[int, int], ...] = ()
    dissipation: tuple[tuple[int, int], ...] = ()
    ports: tuple[int, int] | None = None


class PortHamiltonianSystem:
    """An assembled port-Hamiltonian system ``x' = (J(x) - R) grad_H(x) + G(x) u``.

    Built by :meth:`phs_blocks.Interconnection.assemble`; not meant to be constructed by hand.

    Attributes
    ----------
    n_states : int
    x0 : ndarray
        The rest state (momentum form).
    state_names, state_units, state_descriptions : list of str
        Global names ``"block.state"``.
    input_names, input_units : list of str
        Inputs ``u`` in the column order of ``G``.
    output_units : list of str
        Units of the conjugate outputs ``y`` (``input unit * output unit = W``).
    plan : EvaluationPlan
        The system as data (matrices, kernel groups, Jacobian program).
    scale_sources, rate_pairs :
        What the tolerance heuristic of :func:`phs_blocks.simulate.state_scales` reads.
    """

    def __init__(
        self,
        *,
        plan: EvaluationPlan,
        state_names: Sequence[str],
        state_units: Sequence[str],
        state_descriptions: Sequence[str],
        input_names: Sequence[str],
        input_units: Sequence[str],
        scale_sources: Sequence[ScaleSource],
        rate_pairs: np.ndarray,
        blocks: Mapping[str, slice],
        output_units: Sequence[str] | None = None,
        layout: Sequence[BlockLayout] = (),
        resistive_ports: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    ) -> None:
        self.plan = plan
        self.state_names = list(state_names)
        self.state_units = list(state_units)
        self.state_descriptions = list(state_descriptions)
        self.n_states = len(self.state_names)
        self.input_names = list(input_names)
        self.input_units = list(input_units)
        self.output_units = list(output_units) if output_units is not None else [""] * len(self.input_names)
        self.blocks = dict(blocks)
        self.scale_sources = list(scale_sources)
        self.rate_pairs = np.asarray(rate_pairs, int).reshape(-1, 2)
        self.layout = tuple(layout)
        #: ``(rows, cols, values)`` that resistive ports add to R after the blocks' own
        self.resistive_ports = resistive_ports
        self._index = {name: i for i, name in enumerate(self.state_names)}
        self._mass_lu = None

    # -- pickling: the sparse LU factor and the plan's caches are rebuilt lazily -------------
    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state["_mass_lu"] = None
        return state

    @property
    def dense(self) -> bool:
        """Small systems are evaluated with dense arrays (their Jacobian is then dense)."""
        return self.plan.dense

    @property
    def E(self) -> sp.csr_matrix:
        """The descriptor matrix ``blockdiag(M, I)``."""
        return self.plan.E

    # -- coordinates -----------------------------------------------------------------------
    @property
    def x0(self) -> np.ndarray:
        """The rest state (momentum form; momenta are zero at rest)."""
        return self.plan.x_rest.copy()

    def index(self, name: str) -> int:
        """Position of the state called ``name`` (``"beam.v[12]"``)."""
        try:
            return self._index[name]
        except KeyError:
            raise KeyError(f"no state named {name!r}") from None

    def state_vector(self, x: np.ndarray, what: str = "x") -> np.ndarray:
        """``x`` as floats, refused (:class:`ShapeError` naming ``what``) unless its last axis
        has one entry per state."""
        return _checked(x, self.n_states, what, "states", self.state_names)

    def _inputs(self, u: np.ndarray) -> np.ndarray:
        return _checked(u, len(self.input_names), "u", "inputs", self.input_names)

    def _solve_mass(self, p: np.ndarray) -> np.ndarray:
        if self._mass_lu is None:
            self._mass_lu = spla.splu(sp.csc_matrix(self.plan.mass))
        return self._mass_lu.solve(p)

    def to_descriptor(self, x: np.ndarray) -> np.ndarray:
        """Momentum-form state -> descriptor state (momenta replaced by velocities)."""
        xt = np.array(self.state_vector(x), dtype=float)
        k = self.plan.kinetic
        if k.size:
            xt[k] = self._solve_mass(xt[k])
        return xt

    def from_descriptor(self, xt: np.ndarray) -> np.ndarray:
        """Descriptor state -> momentum-form state."""
        x = np.array(self.state_vector(xt, "xt"), dtype=float)
        k = self.plan.kinetic
        if k.size:
            x[..., k] = xt[..., k] @ self.plan.mass.T
        return x

    # -- the public (momentum-form) API ---------------------------------------------------
    def H(self, x: np.ndarray) -> float:
        """Total Hamiltonian in J."""
        return self.effort_and_energy(self.to_descriptor(x))[1]

    def grad_H(self, x: np.ndarray) -> np.ndarray:
        """Gradient of the Hamiltonian (the efforts)."""
        return self.effort(self.to_descriptor(x))

    def J(self, x: np.ndarray) -> sp.csr_matrix:
        """Skew-symmetric interconnection matrix at ``x`` (sparse)."""
        ports = _ev.port_matrix(self.plan, self.to_descriptor(x))
        return (self.plan.J + ports @ self.plan.connection @ ports.T).tocsr()

    def R(self, x: np.ndarray | None = None) -> sp.csr_matrix:
        """Symmetric positive semidefinite dissipation matrix at ``x`` (sparse; constant unless a
        block has state-dependent dissipation, which then needs ``x``)."""
        if not self.plan.dissipation_groups:
            return self.plan.R.copy()
        if x is None:
            raise ValueError("this system's R depends on the state: give x")
        return _ev.dissipation_matrix(self.plan, self.to_descriptor(x))

    def G(self, x: np.ndarray) -> np.ndarray:
        """Input matrix ``(n, m)``, columns ordered as :attr:`input_names`."""
        return (_ev.port_matrix(self.plan, self.to_descriptor(x)) @ self.plan.input_map).toarray()

    def output(self, x: np.ndarray) -> np.ndarray:
        """Outputs ``y = G^T grad_H`` conjugate to the inputs."""
        return self.G(x).T @ self.grad_H(x)

    def rhs(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``(J - R) grad_H + G u`` in the momentum form."""
        return self.evaluate(self.to_descriptor(x), self._inputs(u)).f

    def jacobian(self, x: np.ndarray, u: np.ndarray) -> sp.csr_matrix:
        """Analytic ``d rhs / d x`` in the momentum form (sparse; dense in the momentum columns)."""
        df = sp.csc_matrix(self.evaluate(self.to_descriptor(x), self._inputs(u), jacobian=True).df)
        k = self.plan.kinetic
        if not k.size:
            return df.tocsr()
        cols = df[:, k] @ sp.csc_matrix(self._solve_mass(np.eye(k.size)))
        out = df.tolil()
        out[:, k] = cols
        return out.tocsr()

    # -- the descriptor form ---------------------------------------------------------------
    def effort(self, xt: np.ndarray) -> np.ndarray:
        """Efforts ``e`` at a descriptor state."""
        return self.effort_and_energy(xt)[0]

    def effort_and_energy(self, xt: np.ndarray) -> tuple[np.ndarray, float]:
        """Efforts and the Hamiltonian (J) at a descriptor state."""
        e, energy = _ev.efforts(self.plan, self.state_vector(xt, "xt")[None])
        return e[0], float(energy[0])

    def observe(self, xt: np.ndarray) -> tuple[np.ndarray, float | np.ndarray, np.ndarray]:
        """Efforts ``e``, energy ``H`` and conjugate outputs ``y`` at a descriptor state (n,), or
        at ``k`` of them (k, n) in one vectorised pass.

        What an observer (an FMU's outputs, a run's output grid) needs, without the rates and
        the dissipation: cheaper than :meth:`evaluate`. ``y = G(x)^T e`` does not depend on the
        inputs.
        """
        return _ev.observe(self.plan, self.state_vector(xt, "xt"))

    def evaluate(self, xt: np.ndarray, u: np.ndarray, jacobian: bool = False) -> Evaluation:
        """Evaluate the descriptor form ``E xt' = f(xt, u)``.

        Parameters
        ----------
        xt : ndarray (n,) or (k, n)
            Descriptor state(s) (velocities in place of momenta); ``k`` states are evaluated in
            one vectorised pass (the stages of an implicit step).
        u : ndarray (m,) or (k, m)
            Inputs, ordered as :attr:`input_names`.
        jacobian : bool
            Also return ``d f / d xt`` (dense for small systems, else sparse) and the gradients
            of the two powers. Only for a single state.
        """
        return _ev.evaluate(self.plan, self.state_vector(xt, "xt"), self._inputs(u), jacobian)

    def __repr__(self) -> str:
        return (
            f"<PortHamiltonianSystem: {self.n_states} states, {len(self.blocks)} blocks, "
            f"inputs {self.input_names}>"
        )


def _checked(value, n: int, what: str, kind: str, names: Sequence[str]) -> np.ndarray:
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError(f"expected an array of {n} numbers (one per {kind[:-1]}), got {type(value).__name__}",
                         what) from None
    if a.ndim == 0 or a.shape[-1] != n:
        got = "a scalar" if a.ndim == 0 else f"{a.shape[-1]} entries" + (f" (shape {a.shape})" if a.ndim > 1 else "")
        shown = ", ".join(names[:4]) + (", ..." if len(names) > 4 else "")
        raise ShapeError(f"got {got}; the system has {n} {kind} ({shown or 'none'})", what)
    return a


def describe_layout(system: PortHamiltonianSystem) -> str:
    """The state layout as text: index, name, unit, description."""
    width = max(len(n) for n in system.state_names)
    lines = [f"{'#':>4}  {'state':<{width}}  {'unit':<8}  description"]
    for i, (name, unit, text) in enumerate(
        zip(system.state_names, system.state_units, system.state_descriptions)
    ):
        lines.append(f"{i:>4}  {name:<{width}}  {unit:<8}  {text}")
    return "\n".join(lines)
