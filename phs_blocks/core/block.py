"""The block protocol: states, references, power ports, energy and structure.

A block is a small frozen dataclass of parameters that describes one port-Hamiltonian
subsystem

    x_b' = (J_b - R_b) e_b + sum_k g_k u_k,      y_k = g_k^T e_b,

where ``e_b`` is the block's effort (the gradient of the total energy with respect to its
states). A block talks to the rest of a model in two ways:

* **power ports** (:class:`Port`): an input ``u`` and its power-conjugate output ``y`` with
  ``u * y`` the power flowing into the block. Two ports are connected by power-conserving
  feedback; a port left open becomes an input of the assembled system.
* **references** (:class:`Reference`): states owned by another block that this block's energy
  or port maps read. The referenced state is *shared*, not duplicated: its effort is the sum of
  the partial derivatives of every block's energy that depends on it (the HASEL chamber's
  ``theta`` is the beam's rotation at the coupling node in this way).

Local variables of a block are ``w = [own states..., references...]``, in the order
:meth:`Block.states` and :meth:`Block.references` list them; every matrix a block returns is
over them in that order. The energy is split in

* a quadratic part ``1/2 (w - w_rest)^T K (w - w_rest)`` (:meth:`Block.stiffness`, over all
  local variables) plus, for momentum states, the kinetic energy ``1/2 v^T M v`` in the
  velocities ``v`` (:meth:`Block.mass_matrix`, over the kinetic local variables);
* an optional nonlinear part (:meth:`Block.energy_terms`).

Ports have constant maps ``g`` (:meth:`Block.port_vector`) or state-dependent ones
(:meth:`Block.port_terms`). ``J_b`` and ``R_b`` are constant (:meth:`Block.structure`);
state-dependent interconnection arises from modulated port maps.

A *kinetic* reference (``Reference(..., kinetic=True)``) shares another block's momentum: the
block may add mass to it (a point mass on a beam node) or damp it (``R`` over the local
variables: a damper to the frame), without a power port, so several such blocks can act on one
node while its ports stay free. Kinetic local variables appear only in ``mass_matrix`` and
``structure``, never in the stiffness or the nonlinear energy.

Every block is checked against this protocol when it is added to an
:class:`~phs_blocks.interconnect.Interconnection` (:mod:`phs_blocks.core.block_checks`), and its
nonlinear hooks once at the assembled rest state.

The nonlinear hooks are evaluated *batched*: the assembler stacks the parameters of all blocks
of one class (:meth:`Block.stack`, arrays of shape ``(n_blocks,)``) and calls the hook once with
local variables ``w`` of shape ``(..., n_blocks, n_local)``, so a model with sixty chambers costs
one vectorised call per block class (the leading axes batch several states, e.g. the stages of
an implicit Runge-Kutta step). Index the last axis: ``w[..., 0]``.
"""

from __future__ import annotations

import math
import numbers
import sys
from dataclasses import dataclass, fields
from types import SimpleNamespace
from typing import Any, ClassVar, Literal, Mapping, Sequence, cast

import numpy as np
import scipy.sparse as sp

from .errors import ParameterError

ArrayLike = Any


@dataclass(frozen=True)
class State:
    """One state variable of a block.

    Parameters
    ----------
    name : str
        Local name, unique within the block (``"Q"``, ``"psi[3]"``).
    unit : str
        SI unit of the state.
    rest : float
        Value at rest (where the energy is minimal).
    kinetic : bool
        A momentum whose energy is ``1/2 p^T M^-1 p`` with the block's constant mass matrix.
        The simulator integrates the velocity ``M^-1 p`` instead (descriptor form).
    rate_of : str
        For a kinetic state: the block's displacement state whose rate is this velocity. Its
        natural scale is then derived as that displacement's scale times the local frequency
        ``sqrt(K_qq / M_pp)`` of the assembled model.
    description : str
        Physical meaning, for printed layouts and FMU model descriptions.
    """

    name: str
    unit: str
    rest: float = 0.0
    kinetic: bool = False
    rate_of: str = ""
    description: str = ""


@dataclass(frozen=True)
class Reference:
    """A state of another block that this block reads (shared, not duplicated).

    Parameters
    ----------
    name, unit, description : str
        As for :class:`State`.
    kinetic : bool
        Binds a momentum state (else a displacement or any non-kinetic state). The block then
        sees its velocity and may only add mass (:meth:`Block.mass_matrix`) or structure
        (:meth:`Block.structure` over the local variables) to it.
    """

    name: str
    unit: str
    description: str = ""
    kinetic: bool = False


@dataclass(frozen=True)
class Port:
    """A power port: an effort/flow pair of which one is the block's input.

    Parameters
    ----------
    name : str
        Local name, unique within the block (``"voltage"``, ``"torque[3]"``).
    effort, flow : tuple of (quantity, unit)
        The physical meaning of the pair, e.g. ``("torque", "N m")`` and
        ``("angular velocity", "rad/s")``. Their product is a power in W.
    input : {"effort", "flow"}
        Which of the pair the block takes as input ``u``; the other is its output ``y``.
    required : bool
        The port must be connected to another port or exposed as a system input.
    resistance : float
        Static dissipation at the port: the output gets ``+ resistance * u`` (a damper on a
        velocity port). Such a port must be connected to a port with a constant map.
    description : str
        Physical meaning.
    """

    name: str
    effort: tuple[str, str]
    flow: tuple[str, str]
    input: Literal["effort", "flow"]
    required: bool = False
    resistance: float = 0.0
    description: str = ""

    @property
    def input_quantity(self) -> tuple[str, str]:
        """(quantity, unit) of the input ``u``."""
        return self.effort if self.input == "effort" else self.flow

    @property
    def output_quantity(self) -> tuple[str, str]:
        """(quantity, unit) of the output ``y``."""
        return self.flow if self.input == "effort" else self.effort


class Block:
    """Base class of port-Hamiltonian blocks (subclasses are frozen dataclasses).

    Override :meth:`states` and whichever of the other methods the block needs; the defaults
    describe a block without energy, structure or ports.
    """

    #: True when the class implements :meth:`energy_terms`.
    nonlinear_energy: ClassVar[bool] = False

    # -- interface -------------------------------------------------------------------------
    def states(self) -> tuple[State, ...]:
        """The block's own states, in order."""
        raise NotImplementedError

    def references(self) -> tuple[Reference, ...]:
        """States of other blocks that this block's energy or port maps read."""
        return ()

    def ports(self) -> tuple[Port, ...]:
        """The block's power ports."""
        return ()

    # -- linear part ---------------------------------------------------------------------
    def mass_matrix(self) -> ArrayLike | None:
        """Mass matrix ``M`` over the kinetic local variables (own kinetic states, then kinetic
        references, in local order), or None. Symmetric, positive definite on the own ones."""
        return None

    def stiffness(self) -> ArrayLike | None:
        """Matrix ``K`` of the quadratic energy over the local variables ``[own states...,
        references...]``, or None. Symmetric; zero in the kinetic rows and columns."""
        return None

    def structure(self) -> tuple[ArrayLike | None, ArrayLike | None]:
        """Constant ``(J_b, R_b)`` (None for zero): skew ``J_b``, symmetric positive
        semidefinite ``R_b``, either over the own states or over all local variables (to act
        on shared states too, e.g. a damper on a referenced momentum)."""
        return None, None

    def port_vector(self, port: str) -> np.ndarray | None:
        """Constant map ``g`` (over own states) of a port, or None when it is state-dependent
        and given by :meth:`port_terms`. The default is a zero map: a purely resistive port of a
        block without states (a block with states that keeps it is refused when added)."""
        return np.zeros(len(self.states()))

    def natural_scales(self, input_magnitudes: Mapping[str, float]) -> np.ndarray:
        """Magnitude of each own state in a typical run, for absolute tolerances.

        Kinetic states are integrated as velocities, so their scale is a velocity.
        ``input_magnitudes`` maps port names to the largest magnitude their input reaches.
        """
        return np.ones(len(self.states()))

    # -- nonlinear part (batched) ---------------------------------------------------------
    @classmethod
    def stack(cls, blocks: Sequence["Block"]) -> SimpleNamespace:
        """Parameters of several blocks of this class as arrays along a leading axis."""
        return SimpleNamespace(
            **{f.name: np.array([getattr(b, f.name) for b in blocks]) for f in fields(cast(Any, cls))}
        )

    @classmethod
    def energy_terms(
        cls, params: SimpleNamespace, w: np.ndarray, hessian: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """Nonlinear energy of a batch: ``H (...,)``, ``dH/dw (..., n_local)`` and, with ``hessian``,
        ``d2H/dw2 (..., n_local, n_local)`` (else None)."""
        raise NotImplementedError

    @classmethod
    def port_terms(
        cls, params: SimpleNamespace, w: np.ndarray, derivatives: bool
    ) -> dict[str, tuple[np.ndarray, np.ndarray | None]]:
        """State-dependent port maps of a batch: ``{port: (g (..., n_own), dg/dw (..., n_own, n_local))}``.

        ``dg`` may be None when ``derivatives`` is False.
        """
        return {}

    @classmethod
    def dissipation_terms(
        cls, params: SimpleNamespace, w: np.ndarray, derivatives: bool
    ) -> tuple[np.ndarray, np.ndarray | None]:
        """State-dependent dissipation of a batch of parts (see :meth:`dissipation_parts`):
        ``R (..., n_acted, n_acted)`` (symmetric, positive semidefinite) and, with ``derivatives``,
        ``dR/dw (..., n_acted, n_acted, n_local)``."""
        raise NotImplementedError

    @classmethod
    def compiled_kernel(cls):
        """The compiled versions of :meth:`energy_terms` / :meth:`port_terms` /
        :meth:`dissipation_terms` (a :class:`~phs_blocks.core.plan.CompiledKernel`), or None: a
        class with nonlinear hooks and no compiled kernel runs on the numpy path. Blocks with
        constant matrices only need none."""
        return None

    # -- large blocks: nonlinear parts over subsets of the variables ----------------------------
    def energy_parts(self) -> Sequence[tuple["Block", Sequence[int]]] | None:
        """The nonlinear energy as a sum of parts, each over a few of this block's local
        variables: ``[(part, local indices), ...]``, ``part`` a block-like dataclass whose class
        implements :meth:`energy_terms` over those variables (in that order). All parts of a
        class are evaluated in one batched call (a beam's elements). None (the default): the
        block's own :meth:`energy_terms` over all its local variables, if ``nonlinear_energy``."""
        return None

    def dissipation_parts(self) -> Sequence[tuple["Block", Sequence[int], Sequence[int]]]:
        """State-dependent dissipation ``R(w)`` acting on a few of this block's kinetic states:
        ``[(part, acted own-state indices, local indices), ...]``; the part's class implements
        :meth:`dissipation_terms`. The power ``v^T R(w) v`` is dissipated (a strain-rate damper
        of a geometrically exact beam). Default: none."""
        return ()


#: The largest finite double (an integer beyond it cannot be a parameter).
_LARGEST_FLOAT = sys.float_info.max

#: Annotations of a field that holds one number.
_NUMBER_TYPES = {"float", "int", "float | None", "int | None", "Optional[float]", "Optional[int]"}


def _is_scalar_number_field(f: Any) -> bool:
    """A dataclass field declared as one number (``float``, ``int``, ``float | None``)."""
    annotation = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
    return annotation.replace("typing.", "") in _NUMBER_TYPES


#: Per dataclass: its fields as (name, declared as one number, may be None), kept per class
#: (``fields`` and the annotation's parsing are slow for what they return).
_FIELDS: dict[type, tuple[tuple[str, bool, bool], ...]] = {}


def _field_info(cls: type) -> tuple[tuple[str, bool, bool], ...]:
    info = _FIELDS.get(cls)
    if info is None:
        info = _FIELDS[cls] = tuple((f.name, _is_scalar_number_field(f), "None" in str(f.type)) for f in fields(cls))
    return info


def _kind(value: Any) -> str:
    if isinstance(value, (bool, np.bool_)):
        return f"a boolean ({value})"
    if isinstance(value, str):
        return f"a string ({value!r}; give the number itself)"
    if value is None:
        return "nothing (None)"
    return f"{type(value).__name__} ({value!r})"[:80]


def check_parameters(block: Any, *, positive: Sequence[str] = (), nonnegative: Sequence[str] = (),
                     label: str | None = None) -> None:
    """Refuse parameters out of their physical range, naming the class, the field and the reason.

    A field declared as a number (``float``, ``int``) must hold one: a string (``"3"``), a
    boolean or an integer beyond the range of a double is refused. Every numeric field (a
    number or a sequence of numbers) must be finite; those in
    ``positive`` must be > 0, those in ``nonnegative`` >= 0. ``label`` replaces the class name
    in the message path (``"Chamber.R"``).

    Raises
    ------
    ParameterError
    """
    owner = label or type(block).__name__
    for name, number_field, optional in _field_info(type(block)):
        value = getattr(block, name)
        where = f"{owner}.{name}"
        if type(value) is float:  # the common case, without numpy's overhead
            if not math.isfinite(value):
                raise ParameterError(f"must be finite, got {value!r}", where)
            if name in positive and not value > 0:
                raise ParameterError(f"must be positive, got {value!r}", where)
            if name in nonnegative and not value >= 0:
                raise ParameterError(f"must not be negative, got {value!r}", where)
            continue
        if number_field:
            if value is None and optional:
                continue
            if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real):
                raise ParameterError(f"expected a number, got {_kind(value)}", where)
            if isinstance(value, numbers.Integral) and abs(int(value)) > _LARGEST_FLOAT:
                raise ParameterError(f"a {len(str(abs(int(value))))}-digit integer is beyond the range of a "
                                     "double (about 1.8e308)", where)
        if isinstance(value, (bool, np.bool_, str)) or value is None:
            continue
        try:
            array = np.asarray(value, dtype=float)
        except OverflowError:
            raise ParameterError("holds an integer beyond the range of a double (about 1.8e308)", where) from None
        except (TypeError, ValueError):
            continue
        if not np.all(np.isfinite(array)):
            raise ParameterError(f"must be finite, got {value!r}", where)
        if name in positive and not np.all(array > 0):
            raise ParameterError(f"must be positive, got {value!r}", where)
        if name in nonnegative and not np.all(array >= 0):
            raise ParameterError(f"must not be negative, got {value!r}", where)


def entries(matrix: ArrayLike | None, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(rows, cols, values)`` of a block's matrix (dense, sparse or None) of the given shape."""
    if matrix is None:
        empty = np.zeros(0, np.int64)
        return empty, empty, np.zeros(0)
    if sp.issparse(matrix):
        if matrix.shape != shape:
            raise ValueError(f"matrix of shape {matrix.shape}, expected {shape}")
        coo = matrix.tocoo()
        keep = coo.data != 0
        return coo.row[keep].astype(np.int64), coo.col[keep].astype(np.int64), coo.data[keep].astype(float)
    a = np.asarray(matrix, float)
    if a.shape != shape:
        raise ValueError(f"matrix of shape {a.shape}, expected {shape}")
    r, c = np.nonzero(a)
    return r.astype(np.int64), c.astype(np.int64), a[r, c]
