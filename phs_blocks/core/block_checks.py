"""Checking a block against the block protocol, so that a mistake is an error, not wrong physics.

:func:`check_block` runs when a block is added to an interconnection: the class is a frozen
dataclass with hashable parameters and no misspelled protocol method (``stifness``); the
declared states, references and ports are well formed (SI units, a port's effort times flow is
a power, a momentum's unit is energy times time over its displacement's); the matrices and
constant port maps have the shapes the declarations give, ``K`` is symmetric and zero in the
kinetic variables, ``M`` symmetric and positive (semi)definite, ``J`` skew, ``R`` symmetric
positive semidefinite, no port keeps the default zero map by mistake, and ``nonlinear_energy``
matches whether ``energy_terms`` is implemented.

:func:`check_hooks` runs at assembly, when every reference is bound: the nonlinear hooks of a
block class are evaluated once at the rest state and their results must have exactly the
shapes the evaluator expects (numpy would otherwise broadcast a wrong shape silently).
"""

from __future__ import annotations

import dataclasses
import difflib
from functools import lru_cache
from typing import Any, Sequence

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
from scipy.sparse.csgraph import reverse_cuthill_mckee

from .block import Block, Port, Reference, State, entries
from .errors import BlockError
from .units import JOULE, KNOWN, SECOND, WATT, dimension, multiply

#: The methods and attributes of the block protocol.
PROTOCOL = ("states", "references", "ports", "mass_matrix", "stiffness", "structure", "port_vector",
            "natural_scales", "stack", "energy_terms", "port_terms", "compiled_kernel", "nonlinear_energy")

#: Other names people give protocol methods.
_ALIASES = {"stiffness_matrix": "stiffness", "K": "stiffness", "M": "mass_matrix", "J": "structure",
            "R": "structure", "dissipation": "structure", "interconnection": "structure",
            "port_map": "port_vector", "port_maps": "port_terms", "input_vector": "port_vector"}

#: Relative tolerance of the symmetry, skewness and definiteness checks.
TOLERANCE = 1e-12


def _user_classes(cls: type) -> list[type]:
    """The classes of ``cls``'s MRO that come before :class:`Block` (the user's own code)."""
    mro = cls.__mro__
    return [c for c in mro[: mro.index(Block)] if c is not object]


def overrides(cls: type, name: str) -> bool:
    """Whether ``cls`` implements protocol member ``name`` itself (not Block's default)."""
    return any(name in vars(c) for c in _user_classes(cls))


@lru_cache(maxsize=256)
def _lookalike(cls: type) -> tuple[str, str] | None:
    """A method whose name looks like a protocol method the class does not implement."""
    for c in _user_classes(cls):
        for attr, value in vars(c).items():
            if attr.startswith("_") or attr in PROTOCOL:
                continue
            if not (callable(value) or isinstance(value, (classmethod, staticmethod, property))):
                continue
            target = _ALIASES.get(attr)
            if target is None:
                same = [p for p in PROTOCOL if p.lower() == attr.lower()]
                close = same or difflib.get_close_matches(attr, PROTOCOL, n=1, cutoff=0.8)
                target = close[0] if close else None
            if target is not None and not overrides(cls, target):
                return attr, target
    return None


def _names(items: Sequence[Any], limit: int = 6) -> str:
    shown = ", ".join(i.name for i in items[:limit])
    return shown + (", ..." if len(items) > limit else "")


class _Checker:
    """Raises :class:`BlockError` at the block's name with the class in the message."""

    def __init__(self, block: Block, name: str) -> None:
        self.block = block
        self.cls = type(block)
        self.name = name

    def fail(self, message: str) -> None:
        raise BlockError(f"{self.cls.__name__}: {message}", self.name)

    def sequence(self, method: str, kind: type) -> tuple:
        try:
            items = tuple(getattr(self.block, method)())
        except TypeError:
            self.fail(f"{method}() must return a tuple of {kind.__name__}")
        for item in items:
            if not isinstance(item, kind):
                self.fail(f"{method}() must return {kind.__name__} objects, got {type(item).__name__}")
            if not isinstance(item.name, str) or not item.name or any(ch.isspace() or ch == "." for ch in item.name):
                self.fail(f"{kind.__name__} name {item.name!r} must be a non-empty string without spaces or dots")
        return items

    def unit(self, unit: Any, what: str):
        if not isinstance(unit, str):
            self.fail(f"{what}: the unit must be a string, got {unit!r}")
        try:
            return dimension(unit)
        except KeyError as err:
            self.fail(f"{what}: unit {unit!r} is not an SI unit this package reads (unknown symbol "
                      f"{err.args[0]!r}; known: {', '.join(KNOWN)}; no prefixes: m, not mm)")

    def matrix(self, value: Any, what: str, shape: tuple[int, int], over: str):
        try:
            r, c, v = entries(value, shape)
        except (ValueError, TypeError):
            got = getattr(value, "shape", None) or np.shape(np.asarray(value, dtype=object))
            self.fail(f"{what} is {_shape(got)}, expected {shape[0]}x{shape[1]} over {over}")
        if not np.all(np.isfinite(v)):
            self.fail(f"{what} has entries that are not finite")
        return r, c, v


def _shape(shape) -> str:
    return "x".join(str(s) for s in shape) if len(shape) else "a scalar"


#: Matrices up to this size are checked dense.
DENSE_CHECK = 300


def _dense(triplets, n: int) -> np.ndarray | sp.csr_matrix:
    r, c, v = triplets
    if n <= DENSE_CHECK:
        out = np.zeros((n, n))
        np.add.at(out, (r, c), v)
        return out
    return sp.csr_matrix((v, (r, c)), shape=(n, n))


def _max_abs(A) -> float:
    if sp.issparse(A):
        return float(abs(A).max()) if A.nnz else 0.0
    return float(np.abs(A).max()) if A.size else 0.0


def semidefinite(A, shift: float) -> bool | None:
    """Whether the symmetric ``A + shift I`` has a Cholesky factor (``A`` has no eigenvalue below
    ``-shift``): dense for small matrices, banded (after a reverse Cuthill-McKee ordering) for
    large sparse ones; None when neither is affordable."""
    if not sp.issparse(A):
        try:
            np.linalg.cholesky(A + shift * np.eye(A.shape[0]))
        except np.linalg.LinAlgError:
            return False
        return True
    A = sp.csr_matrix(A)
    order = reverse_cuthill_mckee(A, symmetric_mode=True)
    P = A[order][:, order].tocoo()
    band = int(np.abs(P.row - P.col).max()) if P.nnz else 0
    if band > 64:
        return semidefinite(A.toarray(), shift) if A.shape[0] <= 1500 else None
    lower = np.zeros((band + 1, A.shape[0]))
    keep = P.row >= P.col
    lower[(P.row - P.col)[keep], P.col[keep]] = P.data[keep]
    lower[0] += shift
    try:
        sla.cholesky_banded(lower, lower=True)
    except np.linalg.LinAlgError:
        return False
    return True


def _symmetric(c: _Checker, A, what: str) -> None:
    if _max_abs(A - A.T) > TOLERANCE * _max_abs(A):
        c.fail(f"{what} is not symmetric")


def _semidefinite(c: _Checker, A, what: str, why: str) -> None:
    scale = _max_abs(A)
    if scale and semidefinite(A, TOLERANCE * scale) is False:
        lowest = f" ({np.linalg.eigvalsh(A)[0]:.3g})" if not sp.issparse(A) else ""
        c.fail(f"{what} has a negative eigenvalue{lowest}: {why}")


def shipped(cls: type) -> bool:
    """A block class of the package with its values in C (it declares ``value_formulas``
    itself; a subclass does not inherit this): its protocol is checked by the test suite on
    every shipped scenario, and its parameters by the class at construction, so that
    :func:`check_block` need not check it again for every instance (a third of building the
    paper actuator's graph). A user's subclass is checked."""
    return cls.__module__.startswith("phs_blocks.") and "value_formulas" in vars(cls)


def check_block(block: Block, name: str, *, trust_shipped: bool = False) -> None:
    """Check ``block`` (to be called ``name``) against the block protocol.

    ``trust_shipped``: nothing to do for a block of a :func:`shipped` class.

    Raises
    ------
    BlockError
        Naming the block and what is wrong.
    """
    if trust_shipped and shipped(type(block)):
        return
    c = _Checker(block, name)
    cls = type(block)
    if not dataclasses.is_dataclass(block) or not cls.__dataclass_params__.frozen:
        c.fail("a block must be a frozen dataclass: decorate the class with @dataclass(frozen=True)")
    try:
        hash(block)
    except TypeError:
        bad = [f.name for f in dataclasses.fields(block) if not _hashable(getattr(block, f.name))]
        c.fail(f"parameter {bad[0] if bad else '?'!r} is not hashable: use numbers, strings or tuples "
               "(not lists or arrays) so that blocks can be compared and swapped")
    lookalike = _lookalike(cls)
    if lookalike is not None:
        attr, target = lookalike
        c.fail(f"method {attr!r} looks like the protocol's {target!r}, which the class does not implement: "
               f"rename it {target!r} (as it is, it is never called)")
    if not overrides(cls, "states"):
        c.fail("the class must implement states() (return () for a block without own states)")
    if overrides(cls, "energy_terms") and not cls.nonlinear_energy:
        c.fail("the class implements energy_terms but nonlinear_energy is False, so its energy would be "
               "ignored: set the class attribute nonlinear_energy = True")
    if cls.nonlinear_energy and not overrides(cls, "energy_terms"):
        c.fail("nonlinear_energy is True but the class does not implement energy_terms")

    states = c.sequence("states", State)
    refs = c.sequence("references", Reference)
    ports = c.sequence("ports", Port)
    n_own, n_local = len(states), len(states) + len(refs)
    local = list(states) + list(refs)
    over = f"the local variables [{_names(local) or 'none'}]"
    own_text = f"the own states [{_names(states) or 'none'}]"
    own_index = {s.name: i for i, s in enumerate(states)}
    for s in states:
        dim = c.unit(s.unit, f"state {s.name!r}")
        if not np.isfinite(s.rest):
            c.fail(f"state {s.name!r}: rest value {s.rest!r} is not finite")
        if s.rate_of:
            if not s.kinetic:
                c.fail(f"state {s.name!r}: rate_of is for kinetic (momentum) states")
            target = own_index.get(s.rate_of)
            if target is None or states[target].kinetic:
                c.fail(f"state {s.name!r}: rate_of names {s.rate_of!r}, which is not one of the block's "
                       "displacement states")
            q = c.unit(states[target].unit, f"state {s.rate_of!r}")
            if multiply(dim, q, SECOND, powers=(1, 1, -1)) != JOULE:
                c.fail(f"state {s.name!r} [{s.unit}] is not a momentum of {s.rate_of!r} [{states[target].unit}]: "
                       "momentum times velocity must be an energy (J)")
    for r in refs:
        c.unit(r.unit, f"reference {r.name!r}")
    powers: set = set()
    for p in ports:
        if not (isinstance(p.effort, tuple) and isinstance(p.flow, tuple) and len(p.effort) == 2 and len(p.flow) == 2):
            c.fail(f"port {p.name!r}: effort and flow are (quantity, unit) pairs, e.g. ('force', 'N')")
        if p.input not in ("effort", "flow"):
            c.fail(f"port {p.name!r}: input must be 'effort' or 'flow', got {p.input!r}")
        pair = (p.effort[1], p.flow[1])
        if pair not in powers:
            power = multiply(c.unit(pair[0], f"port {p.name!r} effort"), c.unit(pair[1], f"port {p.name!r} flow"))
            if power != WATT:
                c.fail(f"port {p.name!r}: effort [{p.effort[1]}] times flow [{p.flow[1]}] is not a power (W)")
            powers.add(pair)
        if not (isinstance(p.resistance, (int, float)) and np.isfinite(p.resistance)):
            c.fail(f"port {p.name!r}: resistance {p.resistance!r} is not a finite number")
        if p.resistance < 0:
            c.fail(f"port {p.name!r}: negative resistance {p.resistance:g} would generate energy")

    kinetic = np.array([s.kinetic for s in states] + [r.kinetic for r in refs], dtype=bool)
    K = c.matrix(block.stiffness(), "stiffness()", (n_local, n_local), over)
    if K[2].size:
        if np.any(kinetic[K[0]]) or np.any(kinetic[K[1]]):
            c.fail("stiffness() has entries in kinetic variables: their energy is the mass matrix's")
        _symmetric(c, _dense(K, n_local), "stiffness()")
    n_kin = int(kinetic.sum())
    n_kin_own = int(sum(s.kinetic for s in states))
    M = block.mass_matrix()
    if n_kin_own and M is None:
        c.fail(f"kinetic states [{_names([s for s in states if s.kinetic])}] need mass_matrix()")
    if M is not None:
        if not n_kin:
            c.fail("mass_matrix() is given but the block has no kinetic states or references")
        kin_names = [v for v, k in zip(local, kinetic) if k]
        M = _dense(c.matrix(M, "mass_matrix()", (n_kin, n_kin), f"the kinetic variables [{_names(kin_names)}]"), n_kin)
        _symmetric(c, M, "mass_matrix()")
        _semidefinite(c, M, "mass_matrix()", "a negative mass")
        if n_kin_own:
            own = M[:n_kin_own, :n_kin_own]
            if semidefinite(own, -TOLERANCE * _max_abs(own)) is False:
                c.fail("mass_matrix() is not positive definite on the own kinetic states")

    J, R = _pair(c, block.structure())
    for what, value, skew in (("structure() J", J, True), ("structure() R", R, False)):
        if value is None:
            continue
        n = _square(value)
        if n not in (n_own, n_local):
            c.fail(f"{what} is {_shape(np.shape(value) if not sp.issparse(value) else value.shape)}, expected "
                   f"{n_own}x{n_own} over {own_text}" + (f" or {n_local}x{n_local} over {over}" if n_local != n_own else ""))
        A = _dense(c.matrix(value, what, (n, n), over), n)
        if skew:
            if _max_abs(A + A.T) > TOLERANCE * _max_abs(A):
                c.fail("structure() J is not skew-symmetric (J = -J^T)")
        else:
            _symmetric(c, A, what)
            _semidefinite(c, A, what, "R must be positive semidefinite, a negative resistance generates energy")

    dynamic_ports = False
    default_map = not overrides(cls, "port_vector")
    for p in ports:
        g = block.port_vector(p.name)
        if g is None:
            dynamic_ports = True
            if not overrides(cls, "port_terms"):
                c.fail(f"port_vector({p.name!r}) is None (a state-dependent map) but the class does not implement "
                       "port_terms")
            continue
        g = np.asarray(g, dtype=float) if not sp.issparse(g) else g.toarray().ravel()
        if g.shape != (n_own,):
            c.fail(f"port_vector({p.name!r}) has shape {g.shape}, expected ({n_own},) over {own_text}")
        if not np.all(np.isfinite(g)):
            c.fail(f"port_vector({p.name!r}) has entries that are not finite")
        if n_own and not np.any(g) and p.resistance == 0:
            if default_map:
                c.fail(f"port {p.name!r} keeps the default zero map, so it carries no power: implement "
                       f"port_vector(port) returning its map over {own_text} (or None and port_terms for a "
                       "state-dependent one)")
            c.fail(f"port_vector({p.name!r}) is zero and the port has no resistance: it carries no power")
    if overrides(cls, "port_terms") and not dynamic_ports:
        c.fail("the class implements port_terms but no port_vector returns None, so port_terms is never called")

    try:
        scales = np.asarray(block.natural_scales({}), dtype=float)
    except Exception as err:  # a user's hook: report what broke
        raise BlockError(f"{cls.__name__}: natural_scales({{}}) failed: {type(err).__name__}: {err}", name) from err
    if scales.shape != (n_own,) or not np.all(np.isfinite(scales)) or not np.all(scales > 0):
        c.fail(f"natural_scales() must return {n_own} positive finite numbers (one per own state), got "
               f"{np.array2string(scales, threshold=6)}")


def _hashable(value: Any) -> bool:
    try:
        hash(value)
    except TypeError:
        return False
    return True


def _pair(c: _Checker, value: Any):
    if not (isinstance(value, tuple) and len(value) == 2):
        c.fail("structure() must return a pair (J, R), None for a zero matrix")
    return value


def _square(value: Any) -> int:
    shape = value.shape if sp.issparse(value) else np.shape(np.asarray(value, dtype=object))
    return int(shape[0]) if len(shape) == 2 and shape[0] == shape[1] else -1


def check_hooks(cls: type[Block], params: Any, names: Sequence[str], w: np.ndarray, n_own: int,
                kinetic: np.ndarray, *, energy: bool, dynamic_ports: Sequence[str]) -> None:
    """Evaluate the nonlinear hooks of a block class once at the rest state and check shapes.

    Parameters
    ----------
    params : the class's :meth:`~Block.stack` of its blocks.
    names : the blocks' names (for messages).
    w : (n_blocks, n_local) local variables at rest.
    kinetic : (n_local,) which local variables are kinetic.
    energy : check ``energy_terms``.
    dynamic_ports : the ports whose map is state-dependent (checked with ``port_terms``).
    """
    where = names[0] if len(names) == 1 else f"{names[0]} (and {len(names) - 1} more {cls.__name__} blocks)"
    nb, n_local = w.shape
    W = w[None]

    def fail(message: str) -> None:
        raise BlockError(f"{cls.__name__}: {message}", where)

    def call(hook: str, *args):
        try:
            return getattr(cls, hook)(params, W, *args)
        except BlockError:
            raise
        except Exception as err:  # a user's hook: report what broke, keep the traceback
            raise BlockError(f"{cls.__name__}.{hook} failed at the rest state: {type(err).__name__}: {err}",
                             where) from err

    def shaped(value, shape, what):
        a = np.asarray(value, dtype=float) if value is not None else None
        if a is None or a.shape != shape:
            got = "None" if a is None else str(a.shape)
            fail(f"{what} has shape {got}, expected {shape} for w of shape {W.shape} "
                 "(index the last axis: w[..., i]; keep the leading batch axes)")
        if not np.all(np.isfinite(a)):
            fail(f"{what} is not finite at the rest state")
        return a

    if energy:
        out = call("energy_terms", True)
        if not (isinstance(out, tuple) and len(out) == 3):
            fail("energy_terms must return (H, dH/dw, d2H/dw2)")
        shaped(out[0], (1, nb), "energy_terms H")
        grad = shaped(out[1], (1, nb, n_local), "energy_terms dH/dw")
        hess = shaped(out[2], (1, nb, n_local, n_local), "energy_terms d2H/dw2")
        if np.abs(hess - np.swapaxes(hess, -1, -2)).max() > TOLERANCE * max(np.abs(hess).max(), 1e-300):
            fail("energy_terms d2H/dw2 is not symmetric")
        if np.any(grad[..., kinetic]) or np.any(hess[..., kinetic, :]):
            fail("energy_terms depends on a kinetic variable (their energy is the mass matrix's)")
        plain = call("energy_terms", False)
        shaped(plain[1], (1, nb, n_local), "energy_terms dH/dw (hessian=False)")
    if dynamic_ports:
        for derivatives in (True, False):
            terms = call("port_terms", derivatives)
            if not isinstance(terms, dict):
                fail("port_terms must return a dict {port: (g, dg)}")
            for port in dynamic_ports:
                if port not in terms:
                    fail(f"port_terms has no entry for port {port!r} (its port_vector is None)")
                g, dg = terms[port]
                shaped(g, (1, nb, n_own), f"port_terms[{port!r}] g")
                if derivatives:
                    shaped(dg, (1, nb, n_own, n_local), f"port_terms[{port!r}] dg/dw")
