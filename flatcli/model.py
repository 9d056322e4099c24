"""Frozen description of a control system as read from a model file.

No I/O here: :mod:`flatcli.loader` builds these objects from YAML, the checks
consume them.  Expressions are sympy objects built by the whitelist parser
(never by ``sympify`` on user text).

Jet notation for implicit models: the k-th time derivative of a variable ``x``
is the plain sympy ``Symbol("x" + "'" * k)`` (see :func:`jet_symbol`), so
``x''`` in a model file and in a report mean the same thing.
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Mapping, Optional, Tuple

import sympy

VERDICTS = ("flat", "not_flat", "inconclusive", "not_applicable", "timeout", "error")
TEST_NAMES = ("derived", "reduction", "ruled", "smith")


def jet_symbol(base: sympy.Symbol, order: int) -> sympy.Symbol:
    """The symbol standing for the ``order``-th derivative of ``base`` (``x'``, ``x''``)."""
    if order == 0:
        return base
    return sympy.Symbol(base.name + "'" * order, **base.assumptions0)


def split_jet(sym: sympy.Symbol) -> Tuple[str, int]:
    """Inverse of :func:`jet_symbol`: ``"x''"`` -> ``("x", 2)``."""
    name = sym.name
    base = name.rstrip("'")
    return base, len(name) - len(base)


@dataclass(frozen=True)
class Location:
    """Where something came from in a model file (1-based line and column)."""
    path: str
    line: int
    col: int

    def __str__(self) -> str:
        return f"{self.path}:{self.line}:{self.col}"


@dataclass(frozen=True)
class Parameter:
    """A model parameter: a value, or None when it stays symbolic (generic), and its assumptions."""
    name: str
    symbol: sympy.Symbol
    value: Optional[sympy.Rational] = None       # None: stays symbolic (generic)
    assume: Tuple[str, ...] = ()                 # subset of positive, nonzero, real


@dataclass(frozen=True)
class Candidate:
    """A family of p-1 candidate flat outputs with unknown constants (reduction test)."""
    name: str
    outputs: Tuple[sympy.Expr, ...]
    unknowns: Tuple[sympy.Symbol, ...] = ()
    prolong: int = 0


@dataclass(frozen=True)
class Expect:
    """The expected results of a model (``expect:``): flat or not, a flat output, the tests' verdicts,
    and the parameter values they hold at (``when``).
    """
    flat: Optional[bool] = None                  # None: unknown
    flat_output: Optional[Tuple[sympy.Expr, ...]] = None
    tests: Mapping[str, Tuple[str, ...]] = field(default_factory=dict)
    when: Mapping[str, sympy.Rational] = field(default_factory=dict)


@dataclass(frozen=True)
class Model:
    """A control system, explicit (x' = f(x, u)) or implicit (F(q, q', ...) = 0).

    Explicit: ``states``, ``inputs`` and ``equations`` (one right-hand side per
    state, same order).  Implicit: ``variables`` and ``implicit`` (expressions
    equal to zero, derivatives as jet symbols).  ``definitions`` are already
    substituted into every expression.
    """
    name: str
    path: str
    sha256: str
    kind: str                                     # "explicit" | "implicit"
    description: str = ""
    source: str = ""
    states: Tuple[sympy.Symbol, ...] = ()
    inputs: Tuple[sympy.Symbol, ...] = ()
    equations: Tuple[sympy.Expr, ...] = ()
    variables: Tuple[sympy.Symbol, ...] = ()
    implicit: Tuple[sympy.Expr, ...] = ()
    parameters: Tuple[Parameter, ...] = ()
    candidates: Tuple[Candidate, ...] = ()
    sweep: Tuple[Tuple[str, Tuple[sympy.Rational, ...]], ...] = ()
    expect: Expect = field(default_factory=Expect)
    #: the form the equations were derived in ("" for written equations; see flatcli.mechanics)
    form: str = ""
    #: the same system in a second form that some tests decide better (the momenta reduction of
    #: a mechanics model, Rouchon 1992 §3.3), or None
    reduced: Optional["Model"] = None

    @property
    def is_explicit(self) -> bool:
        """Whether the model is explicit (x' = f(x, u))."""
        return self.kind == "explicit"

    def parameter(self, name: str) -> Parameter:
        """The parameter ``name`` (KeyError if undeclared)."""
        for p in self.parameters:
            if p.name == name:
                return p
        raise KeyError(name)

    def default_point(self) -> Mapping[str, sympy.Rational]:
        """Parameter values given in the file (parameters without value stay symbolic)."""
        return {p.name: p.value for p in self.parameters if p.value is not None}

    def substitute(self, point: Mapping[str, sympy.Rational]) -> "Model":
        """The same model with the parameters of ``point`` replaced by their values."""
        subs = {self.parameter(k).symbol: sympy.Rational(v) for k, v in point.items()}
        if not subs:
            return self

        def s(exprs):
            return tuple(sympy.sympify(e).xreplace(subs) for e in exprs)

        params = tuple(
            Parameter(p.name, p.symbol, sympy.Rational(point[p.name]), p.assume)
            if p.name in point else p
            for p in self.parameters
        )
        cands = tuple(Candidate(c.name, s(c.outputs), c.unknowns, c.prolong) for c in self.candidates)
        reduced = self.reduced.substitute(point) if self.reduced is not None else None
        return replace(self, equations=s(self.equations), implicit=s(self.implicit),
                       parameters=params, candidates=cands, reduced=reduced)

    def equation_lines(self) -> Tuple[str, ...]:
        """The equations as text: ``x' = f`` for an explicit model, ``F = 0`` for an implicit one."""
        if self.is_explicit:
            return tuple(f"{s}' = {sympy.sstr(e)}" for s, e in zip(self.states, self.equations))
        return tuple(f"{sympy.sstr(e)} = 0" for e in self.implicit)

    def symbolic_parameters(self) -> Tuple[sympy.Symbol, ...]:
        """The symbols of the parameters without a value (symbolic), in declaration order."""
        return tuple(p.symbol for p in self.parameters if p.value is None)


def one_line(text: str) -> str:
    """``text`` with its control characters written as escapes (a name taken from a model file may hold a
    newline: an error message quoting it must stay one line)."""
    return "".join(c if c.isprintable() or c == " " else c.encode("unicode_escape").decode("ascii") for c in text)


class ModelError(Exception):
    """A model file that cannot be used; ``str()`` is ``path:line:col: message``, always one line (the
    message's control characters, e.g. in a quoted key, are escaped)."""

    def __init__(self, message: str, location: Optional[Location] = None):
        message = one_line(message)
        super().__init__(message)
        self.message = message
        self.location = location

    def __str__(self) -> str:
        if self.location is None:
            return self.message
        return one_line(f"{self.location}: {self.message}")
