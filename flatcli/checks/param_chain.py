"""The chain of placeholders of the flag-order parameterization (:mod:`flatcli.checks.parameterization`).

Fliess, Lévine, Martin, Rouchon 1995 §3: a flat output's flag is solved triangularly, each level a
function of the previous ones.  Instead of substituting every solution into the next equations
(the satellite's Euler angle θ = atan2(N, D) made sin θ = N/√(N² + D²) in every later equation, and
their derivatives 870 KB of text), every solved quantity stays a named placeholder P with its
value, and d/dt acts by the chain rule: d/dt sin P = cos P·Ṗ, with Ṗ the placeholder of d/dt of
P's value (:class:`FlagJets`).  The chain is checked numerically through the placeholders
(:func:`check_chain`) and shown as the report's ``where`` list (:func:`shown_chain`).
"""
from __future__ import annotations

from collections import Counter
from typing import Dict, List, Optional

import mpmath
import sympy

from ..kernel.generic import NUMERIC_DIGITS, GenericOracle, SingularPoint
from ..kernel.jets import ExplicitSystem
from ..kernel.ore_diff import diff
from ..kernel.numeric import WORKING_FACTOR, Unsupported, numeric_value
from ..model import jet_symbol, split_jet
from ..kernel.dag_walk import dag_free_symbols, dag_xreplace
from .param_solvers import circle_reduced, tree_size

INLINE_MAX_OPS = 12      # placeholders this small are written out where they are used


class FlagJets:
    """d/dt on the flat jets and on placeholders of known functions of them.

    A placeholder P stands for a function of the flat jets (its value may hold other placeholders);
    d/dt P is the placeholder of d/dt (value of P), made on first use.  Derivatives of long chains
    (the angles of a car with n trailers) thus stay small expressions of placeholders; they are
    expanded once, at the end (:meth:`expand`)."""

    def __init__(self, Ys):
        self.names = {Y.name: Y for Y in Ys}
        self.values: Dict[sympy.Symbol, sympy.Expr] = {}
        self.dots: Dict[sympy.Symbol, sympy.Expr] = {}
        self.branches: List[str] = []

    def hold(self, value: sympy.Expr, name: str) -> sympy.Expr:
        """A placeholder standing for ``value`` (an atom stands for itself)."""
        if value.is_Atom:                      # a flat jet or a number stands for itself
            return value
        value = circle_reduced(self._held_arguments(value, name))
        p = sympy.Dummy(name)
        self.values[p] = value
        return p

    def _held_arguments(self, e: sympy.Expr, name: str) -> sympy.Expr:
        """``e`` with the arguments of its inverse trigonometric functions and the radicands of its
        roots held as placeholders (outermost first): d/dt atan2(N, D) = (D·Ṅ − N·Ḋ)/(N² + D²) and
        d/dt √R = Ṙ/(2√R) then stay expressions of a few names, however large N, D, R are."""
        if e.is_Atom:
            return e
        if isinstance(e, (sympy.atan2, sympy.atan, sympy.asin, sympy.acos)):
            return e.func(*[self.hold(a, f"{name}_{i}") for i, a in enumerate(e.args)])
        if e.is_Pow and e.exp.is_Rational and not e.exp.is_Integer:
            return self.hold(e.base, name + "_r") ** e.exp
        args = [self._held_arguments(a, name) for a in e.args]
        return e.func(*args) if any(a is not b for a, b in zip(args, e.args)) else e

    def d(self, e: sympy.Expr) -> sympy.Expr:
        """d/dt of ``e`` along the flat jets: Y^(k) -> Y^(k+1), a placeholder -> its derivative's placeholder."""
        out = sympy.Integer(0)
        for s in sorted(e.free_symbols, key=lambda s: s.name):
            if s in self.values:
                if s not in self.dots:
                    self.dots[s] = self.hold(self.d(self.values[s]), s.name + "_dot")
                out += diff(e, s) * self.dots[s]
            else:
                b, k = split_jet(s)
                if b in self.names:
                    out += diff(e, s) * jet_symbol(self.names[b], k + 1)
        return out

    def used_by(self, exprs) -> set:
        """The placeholders ``exprs`` need, directly or through the values of others."""
        return used_placeholders(exprs, self.values)

    def expand_within(self, exprs, bound: int) -> Optional[List[sympy.Expr]]:
        """``exprs`` with every placeholder replaced by its value, or None as soon as one of them or a
        value they need exceeds ``bound`` tree nodes expanded (values in creation order: a value only
        holds placeholders made before it)."""
        used = self.used_by(exprs)
        full: Dict[sympy.Symbol, sympy.Expr] = {}
        for p, value in self.values.items():
            if p in used:
                full[p] = value.xreplace(full)
                if tree_size(full[p], bound) > bound:
                    return None
        out = [e.xreplace(full) for e in exprs]
        return None if any(tree_size(e, bound) > bound for e in out) else out


def hold_known(solved: Dict[sympy.Symbol, sympy.Expr], held: Dict[sympy.Symbol, sympy.Expr], flag: FlagJets,
                allowed: set) -> Dict[sympy.Symbol, sympy.Expr]:
    """Every solution in terms of the flat jets and placeholders (the ``final`` of the flag order).

    An unknown whose solution, with the unknowns already held replaced by their placeholders, holds
    only flat jets, parameters and placeholders becomes a placeholder itself (``held``, updated in
    place, in the order of solving): an angle θ = atan2(n, d) stays a name P, so that sin θ, cos θ
    are sin P, cos P in every later equation and d/dt sin P = cos P·Ṗ, with Ṗ its own placeholder
    (:meth:`FlagJets.d`, the chain rule), instead of sympy's n/√(n² + d²) differentiated as a whole
    (Fliess-Levine-Martin-Rouchon 1995 §3: the flag is solved triangularly, each level a function of
    the previous ones).  The other solutions are back-substituted (:func:`back_substitute`)."""
    known = allowed | set(flag.values)
    grown = True
    while grown:
        grown = False
        for u, sol in solved.items():
            if u not in held:
                value = sympy.sympify(sol).xreplace(held)
                if value.free_symbols <= known:
                    held[u] = flag.hold(value, "phi_" + u.name)
                    known.add(held[u])
                    grown = True
    final = back_substitute({u: sympy.sympify(sol).xreplace(held) for u, sol in solved.items() if u not in held})
    final.update(held)
    return final


def back_substitute(solved: Dict[sympy.Symbol, sympy.Expr]) -> Dict[sympy.Symbol, sympy.Expr]:
    """Every solution in terms of the flat output alone.

    A solution may contain unknowns solved later (it was substituted into the other equations)
    or known ones solved earlier (kept as symbols); the dependencies are acyclic, so
    substituting at most len(solved) times reaches the fixpoint.
    """
    final = dict(solved)
    keys = set(final)
    for _ in range(len(final) + 1):
        if not any(dag_free_symbols(e) & keys for e in final.values()):
            break
        memo: Dict = {}       # xreplace of each distinct subexpression once (the solutions share them)
        final = {u: dag_xreplace(sympy.sympify(e), final, memo) for u, e in final.items()}
    return final


class _ChainValues(dict):
    """The values of a point for :func:`flatcli.kernel.numeric.numeric_value`: the flat jets and
    parameters (the point's rationals, read when first needed) and the placeholders (set in order)."""

    def __init__(self, point):
        super().__init__()
        self.point = point

    def __missing__(self, s):
        q = self.point.value(s)
        v = self[s] = mpmath.mpf(q.numerator) / q.denominator
        return v


def _chain_value(e: sympy.Expr, values: _ChainValues, memo: Dict, complex_values: bool):
    """The value of ``e`` (mpf, or mpc with ``complex_values``): one evaluation per distinct
    subexpression, ``memo`` shared by every placeholder and side at the point
    (:func:`flatcli.kernel.numeric.numeric_value`, as :func:`flatcli.kernel.generic.evaluate_numeric`);
    a node kind it does not know is read by sympy's evalf.  SingularPoint at a pole, or for a value
    that is not a finite real number (not a finite number, with ``complex_values``)."""
    try:
        v = numeric_value(e, values, memo)
    except ZeroDivisionError as exc:
        raise SingularPoint(str(exc)) from exc
    except Unsupported:
        ev = e.xreplace({s: _as_sympy(values[s]) for s in e.free_symbols}).evalf(mpmath.mp.dps)
        if not ev.is_number or ev.has(sympy.zoo, sympy.nan, sympy.oo, -sympy.oo):
            raise SingularPoint("not a finite number at the point")
        re, im = ev.as_real_imag()
        v = mpmath.mpc(mpmath.mpf(str(re)), mpmath.mpf(str(im)))
    v = mpmath.mpc(v)
    if mpmath.isinf(v) or mpmath.isnan(v) or (abs(v.imag) > 1e-30 and not complex_values):
        raise SingularPoint("not a finite real number at the point")
    return v if complex_values else v.real


def _as_sympy(v) -> sympy.Expr:
    v = mpmath.mpc(v)
    return sympy.Float(v.real, mpmath.mp.dps) + sympy.I * sympy.Float(v.imag, mpmath.mp.dps)


def _chain_values(flag: "FlagJets", point, memo: Dict, complex_values: bool = False) -> _ChainValues:
    """Values of the flat jets and of every placeholder at ``point`` (creation order is an order of
    dependence; :func:`_chain_value`: exact rational arithmetic on the satellite's placeholders took
    minutes, sympy's evalf walks every value as a tree); with ``complex_values``, a placeholder may
    be complex (a principal root of a negative radicand)."""
    values = _ChainValues(point)
    for p, e in flag.values.items():
        values[p] = _chain_value(e, values, memo, complex_values)
    return values


def check_chain(system: ExplicitSystem, outputs, Ys, phi: Dict[sympy.Symbol, sympy.Expr], flag: "FlagJets",
                 oracle: GenericOracle, complex_values: bool = False) -> Dict:
    """:func:`_check` for solutions in terms of placeholders (:class:`FlagJets`): at the oracle's points,
    each placeholder is evaluated from the ones before it (:func:`_chain_values`, WORKING_FACTOR times
    NUMERIC_DIGITS digits; the expanded formulas of a car with 3 trailers are 10^5 nodes) and both
    sides of every identity compared, relative tolerance 10^-(NUMERIC_DIGITS/2)."""
    pairs = [(flag.d(phi[x]), sympy.sympify(f).xreplace(phi)) for x, f in zip(system.states, system.f)]
    pairs += [(sympy.sympify(y).xreplace(phi), Y) for y, Y in zip(outputs, Ys)]
    tol = mpmath.mpf(10) ** (-(NUMERIC_DIGITS // 2))
    done, index = 0, 0
    while done < oracle.points and index < oracle.points + 20:
        point = oracle.point(index)
        index += 1
        memo: Dict = {}
        with mpmath.workdps(NUMERIC_DIGITS * WORKING_FACTOR):
            try:
                values = _chain_values(flag, point, memo, complex_values)
                sides = [(_chain_value(a, values, memo, complex_values),
                          _chain_value(sympy.sympify(b), values, memo, complex_values)) for a, b in pairs]
            except SingularPoint:
                continue
            if any(abs(a - b) > tol * (1 + abs(a) + abs(b)) for a, b in sides):
                return {"ok": False, "failed": "a residual is nonzero at a random jet"}
        done += 1
    if done < oracle.points:
        return {"ok": False, "failed": "no regular point"}
    return {"ok": True, "failed": ""}


def shown_chain(phi, flag: "FlagJets", system: ExplicitSystem, outputs, Ys, bound: int):
    """(φ, where): φ expanded when that stays within ``bound`` tree nodes (``where`` empty), else φ in
    terms of the placeholders it uses, renamed W1, W2, ... (creation order), and their definitions."""
    expanded = flag.expand_within(list(phi.values()), bound)
    if expanded is not None:
        return dict(zip(phi, expanded)), []
    inline: Dict[sympy.Symbol, sympy.Expr] = {}
    for p, e in flag.values.items():                 # creation order: earlier placeholders first
        e = e.xreplace(inline)
        if tree_size(e) <= INLINE_MAX_OPS:
            inline[p] = e
    phi = {u: e.xreplace(inline) for u, e in phi.items()}
    values = {p: e.xreplace(inline) for p, e in flag.values.items() if p not in inline}
    used = used_placeholders(phi.values(), values)
    refs = Counter(s for e in list(phi.values()) + [values[p] for p in used] for s in e.free_symbols)
    phi = {u: values[e] if e in values and refs[e] == 1 else e for u, e in phi.items()}   # its only use
    used = used_placeholders(phi.values(), values)
    ordered = [p for p in values if p in used]
    taken = {s.name for e in list(system.f) + list(outputs) for s in sympy.sympify(e).free_symbols}
    taken |= {s.name for s in list(system.states) + list(system.inputs)} | {Y.name for Y in Ys}
    prefix = next(p for p in ("W", "V", "Q", "where_") if not any(t.startswith(p) for t in taken))
    names = {p: sympy.Symbol(f"{prefix}{i + 1}") for i, p in enumerate(ordered)}
    where = [(names[p], values[p].xreplace(names)) for p in ordered]
    return {u: e.xreplace(names) for u, e in phi.items()}, where


def used_placeholders(exprs, values: Dict[sympy.Symbol, sympy.Expr]) -> set:
    """The placeholders (keys of ``values``) that ``exprs`` need, directly or through other values."""
    used: set = set()
    todo = [s for e in exprs for s in e.free_symbols if s in values]
    while todo:
        p = todo.pop()
        if p not in used:
            used.add(p)
            todo += [s for s in values[p].free_symbols if s in values]
    return used


def depends_numerically(e: sympy.Expr, u: sympy.Symbol, oracle: GenericOracle, digits: int = NUMERIC_DIGITS) -> bool:
    """Whether e(u) − e(u*) ≢ 0, u* a second value of u, decided numerically at the oracle's points
    (the rationals of the flat jets and placeholders, ``digits`` digits, relative tolerance
    10^-(digits/2)) when exact evaluation mod p cannot: a trigonometric function of a nonlinear
    argument, as in the equations of rewritten models; each distinct subexpression is evaluated once
    (:func:`flatcli.kernel.numeric.numeric_value`).  Only orders the solving: every solution is
    checked by substitution afterwards.  True when no point is regular (as a singular exact answer)."""
    other = sympy.Symbol(u.name + "_other_value", **u.assumptions0)
    symbols = sorted(e.free_symbols | {other}, key=lambda s: s.name)
    tol = mpmath.mpf(10) ** (-(digits // 2))
    regular = 0
    with mpmath.workdps(digits):
        for index in range(oracle.max_tries):
            point = oracle.point(index)
            values = {s: mpmath.mpf(point.value(s).numerator) / point.value(s).denominator for s in symbols}
            try:
                a = numeric_value(e, values, {})
                b = numeric_value(e, {**values, u: values[other]}, {})
            except (ZeroDivisionError, ValueError, Unsupported):
                continue
            if abs(a - b) > tol * (1 + abs(a) + abs(b)):
                return True
            regular += 1
            if regular >= oracle.points:
                return False
    return True


def verified(system: ExplicitSystem, outputs, Ys, phi, flag: Optional[FlagJets], oracle: GenericOracle):
    """(the substitution check of φ, whether it was numeric with complex roots): :func:`check_substituted`, or
    :func:`check_chain` through the placeholders of ``flag``."""
    check = check_substituted(system, outputs, Ys, phi, 0, oracle) if flag is None else \
        check_chain(system, outputs, Ys, phi, flag, oracle)
    if check["failed"] != "no regular point":
        return check, False
    # a radicand of phi negative at every exact point (the ball and beam's sqrt): the identities are
    # checked numerically at the same points with the principal complex roots; an identity of the
    # algebraic functions phi holds for every choice of the roots, a nonzero residual vanishes nowhere
    # generically
    return check_chain(system, outputs, Ys, phi, flag or FlagJets(Ys), oracle, complex_values=True), True


def flat_derivative(e: sympy.Expr, Ys) -> sympy.Expr:
    """d/dt on functions of the flat jets: Σ Y_{i,k+1} ∂/∂Y_{i,k}."""
    out = sympy.Integer(0)
    names = {Y.name: Y for Y in Ys}
    for s in sorted(e.free_symbols, key=lambda s: s.name):
        b, k = split_jet(s)
        if b in names:
            out += diff(e, s) * jet_symbol(names[b], k + 1)
    return out


def check_substituted(system: ExplicitSystem, outputs, Ys, phi: Dict[sympy.Symbol, sympy.Expr], order: int,
           oracle: GenericOracle) -> Dict:
    """x' = f(x, u) and y(x, u) = Y under x = φ(Y), u = ψ(Y), at random jets of Y."""
    def dY(e: sympy.Expr) -> sympy.Expr:
        out = sympy.Integer(0)
        for s in e.free_symbols:
            b, k = split_jet(s)
            for Y in Ys:
                if b == Y.name:
                    out += diff(e, s) * jet_symbol(Y, k + 1)
        return out

    residuals = [dY(phi[x]) - sympy.sympify(f).xreplace(phi) for x, f in zip(system.states, system.f)]
    residuals += [sympy.sympify(y).xreplace(phi) - Y for y, Y in zip(outputs, Ys)]
    try:
        ok = oracle.all_zero(residuals)
    except SingularPoint:
        return {"ok": False, "failed": "no regular point"}
    return {"ok": ok, "failed": "" if ok else "a residual is nonzero at a random jet"}
