"""Distributions (vector fields) on the manifold (t, x, u) of an explicit system.

The Pfaffian system of x' = f(t, x, u) is I = {dx_i - f_i dt}; it annihilates
D = span{X0, ∂u_1, ..., ∂u_m} with X0 = ∂t + Σ f_i ∂x_i.  By Cartan's formula
dω(X, Y) = -ω([X, Y]) for ω ∈ I, so the derived system is the annihilator of
D + [D, D]:  I^(k) = ann D^(k) with D^(k+1) = D^(k) + [D^(k), D^(k)]
(Rathinam-Sluis 1995, Def. 8).  {I^(k), dt} annihilates D^(k) ∩ ker dt, and is
integrable iff that distribution is involutive (Frobenius).

Working with vector fields needs only differentiation (no symbolic kernels):
brackets of generators are computed exactly, and which generators span is
decided by the generic oracle.  Generators are kept as an independent basis
(brackets of function multiples of basis fields lie in the span of the basis
and their brackets, so nothing is lost).

Free functions of time (the Y_j(t) of the reduction test) are supported: their
jets Y, Y', ... are not coordinates, ∂t acts on them as Σ Y^(k+1) ∂/∂Y^(k)
(DESIGN §2.2).

Fast path: when the system lies in the differential ring of
:mod:`flatcli.kernel.ring` (polynomial/rational in the coordinates, sin, cos
and exp of coordinates; no free functions of time), the fields are
:class:`~flatcli.kernel.ring_fields.RingField` objects: brackets are lazy, ranks are
read from their values at the oracle's points (JY·X − JX·Y needs only values
of first derivatives), and the Jacobians of iterated brackets ad_A^k B (the
kept fields of chained and Goursat flags) come from Taylor series along the
flow of A (:mod:`flatcli.kernel.ring_flows`), so deep brackets are never
multiplied out.  The decisions are the oracle's (same points, same values).
"""
from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass
from typing import List, Optional, Sequence, Tuple

import sympy
from sympy.polys.domains import QQ, ZZ

from ..model import jet_symbol, split_jet
from .generic import PRIME, GenericOracle, NotExact, PointMatrix, SingularPoint, nullspace_at, rank_at
from .modular import value_gradient_mod
from .jets import TIME, ExplicitSystem, solved_form_bound
from .sparse_series import SparseEchelon, sparse_nullspace_q, sparse_row
from .ring import NotInRing, gradient, try_ring
from .ring_implicit import LinearSlots
from .ring_fields import (ImplicitField, RingField, all_ring_fields, applied, applied_all_zero, apply_element,
                          coordinate_field, element_is_zero, fields_independent, fields_rank,
                          fields_sparse_values_q, fields_values_q, lazy_bracket, lazy_combination)

VectorField = Tuple[sympy.Expr, ...]   # components over Manifold.coords


@dataclass(frozen=True)
class Manifold:
    """Coordinates (t, x, u) and the free functions of time whose jets may occur."""
    coords: Tuple[sympy.Symbol, ...]
    time_functions: Tuple[str, ...] = ()

    def time_derivative(self, g: sympy.Expr) -> sympy.Expr:
        """∂g/∂t including the chain rule through the jets of the free functions."""
        out = sympy.diff(g, TIME)
        if self.time_functions:
            for s in g.free_symbols:
                base, k = split_jet(s)
                if base in self.time_functions:
                    out += sympy.diff(g, s) * jet_symbol(sympy.Symbol(base, **s.assumptions0), k + 1)
        return out

    def apply(self, X: VectorField, g: sympy.Expr) -> sympy.Expr:
        """The derivative X(g)."""
        if isinstance(X, RingField):
            try:
                return X.ring.to_expr(apply_element(X, X.ring.convert(g)))
            except NotInRing:
                pass
        out = sympy.Integer(0)
        for c, Xc in zip(self.coords, X):
            if Xc == 0:
                continue
            d = self.time_derivative(g) if c == TIME else sympy.diff(g, c)
            if d != 0:
                out += Xc * d
        return out

    def bracket(self, X: VectorField, Y: VectorField) -> VectorField:
        """Lie bracket [X, Y]^c = X(Y^c) - Y(X^c)."""
        if isinstance(X, RingField) and isinstance(Y, RingField) and X.ring is Y.ring:
            return lazy_bracket(X, Y)
        return tuple(self.apply(X, yc) - self.apply(Y, xc) for xc, yc in zip(X, Y))


def component_bracket(X: Sequence[sympy.Expr], Y: Sequence[sympy.Expr], coords: Sequence[sympy.Symbol]
                      ) -> List[sympy.Expr]:
    """[X, Y] = DY·X − DX·Y of two fields given by their components (sympy expressions, in the order of
    ``coords``), differentiated without simplification: for brackets whose values at points are all
    that is used."""
    X, Y = [sympy.sympify(e) for e in X], [sympy.sympify(e) for e in Y]
    out = []
    for i in range(len(coords)):
        e = sympy.Integer(0)
        for j, s in enumerate(coords):
            if X[j] != 0 and Y[i].has(s):
                e += sympy.diff(Y[i], s) * X[j]
            if Y[j] != 0 and X[i].has(s):
                e -= sympy.diff(X[i], s) * Y[j]
        out.append(e)
    return out


def system_manifold(system: ExplicitSystem, time_functions: Sequence[str] = ()) -> Manifold:
    """The manifold with coordinates (t, x, u) of ``system``, with the given time functions."""
    return Manifold((TIME,) + tuple(system.states) + tuple(system.inputs), tuple(time_functions))


def system_distribution(system: ExplicitSystem, manifold: Manifold) -> Tuple[VectorField, List[VectorField]]:
    """X0 = ∂t + f·∂x and the input fields ∂u_j (the distribution D annihilated by I); for an implicit
    model linear in its solved derivatives, X0 is read through its equations (:func:`implicit_fields`)."""
    n, m = system.n, system.m
    X0 = (sympy.Integer(1),) + tuple(system.f) + (sympy.Integer(0),) * m
    inputs = []
    for j in range(m):
        v = [sympy.Integer(0)] * (1 + n + m)
        v[1 + n + j] = sympy.Integer(1)
        inputs.append(tuple(v))
    implicit = system.implicit
    if implicit is not None and implicit.describes(system) and not manifold.time_functions:
        fields = implicit_fields(manifold, system, X0, inputs)
        if fields is not None:
            return fields[0], fields[1:]
    fields = vector_fields(manifold, [X0] + inputs)
    return fields[0], fields[1:]


def implicit_fields(manifold: Manifold, system: ExplicitSystem, X0, inputs) -> Optional[List[RingField]]:
    """X0 as an :class:`~flatcli.kernel.ring_fields.ImplicitField` and the input fields, in a ring
    built from the entries of A and r of the system's :class:`~flatcli.kernel.jets.LinearImplicit`
    (A h + r = 0) and its other components, not from the solved right-hand side; None when these
    are outside the ring."""
    imp = system.implicit
    index = {c: i for i, c in enumerate(manifold.coords)}
    where = [index[s] for s, _, _ in imp.slots]
    order = [j for _, j, _ in imp.slots]
    if sorted(order) != list(range(len(imp.rest))):
        return None
    slot_at = set(where)
    small = [e for c, e in enumerate(X0) if c not in slot_at] + [e for row in imp.matrix for e in row] + \
        list(imp.rest)
    R = try_ring(manifold.coords, [sympy.sympify(e) for e in small], (QQ,))
    if R is None:
        return None
    # row i of A h + r = 0 with h ordered as the slots: columns permuted to the slots' order
    matrix = [[R.convert(imp.matrix[i][j]) for j in order] for i in range(len(imp.rest))]
    slots = LinearSlots(R, matrix, [R.convert(e) for e in imp.rest], where)
    explicit = [None if c in slot_at else R.convert(e) for c, e in enumerate(X0)]
    drift = ImplicitField(R, explicit, slots, X0, solved_form_bound(system))
    return [drift] + [RingField(R, [R.convert(e) for e in comp]) for comp in inputs]


def vector_fields(manifold: Manifold, components: Sequence[Sequence[sympy.Expr]]) -> List[VectorField]:
    """The fields as RingFields of one ring when they lie in it (and there are no free functions of
    time), else as tuples of sympy expressions."""
    if not manifold.time_functions:
        exprs = [sympy.sympify(e) for comp in components for e in comp]
        key = frozenset(e for e in exprs if not (e.is_Symbol or e.is_Number))
        R = try_ring(manifold.coords, exprs, _RATIONAL_RINGS.get(key, (ZZ, QQ)))
        if R is not None:
            if R.domain == QQ:
                _remember_rational(key)
            return [RingField(R, [R.convert(e) for e in comp]) for comp in components]
    return [tuple(sympy.sympify(e) for e in comp) for comp in components]


#: the compound expressions whose ring needed rational coefficients: a Cartan prolongation adds only
#: coordinates (the inputs' jets), and a ring of the same expressions over more coordinates needs
#: them as well (its elements and partials include the smaller ring's), so ZZ is not tried again
_RATIONAL_RINGS: "OrderedDict[frozenset, tuple]" = OrderedDict()


def _remember_rational(key: frozenset) -> None:
    _RATIONAL_RINGS[key] = (QQ,)
    _RATIONAL_RINGS.move_to_end(key)
    while len(_RATIONAL_RINGS) > 64:
        _RATIONAL_RINGS.popitem(last=False)


def annihilated_by(manifold: Manifold, fields: Sequence[VectorField], g: sympy.Expr, oracle: GenericOracle) -> bool:
    """Y(g) = 0 for every field Y (decided by the oracle)."""
    if all_ring_fields(fields) is not None:
        try:
            return applied_all_zero(oracle, fields, g)
        except NotInRing:
            pass
    return oracle.all_zero([manifold.apply(Y, g) for Y in fields])


def kernel_of_differential(manifold: Manifold, fields: Sequence[VectorField], h: sympy.Expr,
                           oracle: GenericOracle) -> Optional[List[VectorField]]:
    """Generators of span(fields) ∩ ker dh: a_p Y_i − a_i Y_p with a_i = Y_i(h) and a_p ≢ 0 the
    first nonvanishing one; None when every a_i vanishes."""
    R = all_ring_fields(fields)
    if R is not None:
        try:
            grad = gradient(R, h)
        except NotInRing:
            grad = None
        if grad is not None:
            a = [applied(Y, grad) for Y in fields]
            piv = next((i for i, ai in enumerate(a) if not element_is_zero(oracle, R, ai)), None)
            if piv is None:
                return None
            return [lazy_combination([(a[piv], fields[i]), (-a[i], fields[piv])])
                    for i in range(len(fields)) if i != piv]
    a = [manifold.apply(Y, h) for Y in fields]
    piv = next((i for i, ai in enumerate(a) if not oracle.is_zero(ai)), None)
    if piv is None:
        return None
    return [tuple(a[piv] * yc - a[i] * pc for yc, pc in zip(fields[i], fields[piv]))
            for i in range(len(fields)) if i != piv]


def is_involutive(manifold: Manifold, fields: Sequence[VectorField], oracle: GenericOracle) -> bool:
    """Frobenius test: the brackets of the fields lie in their span (generic ranks).

    Fields of sympy expressions: the brackets' values come from the fields' values and first
    derivatives at the points (:func:`bracket_ranks_at_points`), not from symbolic brackets."""
    if all_ring_fields(fields) is None and not manifold.time_functions:
        ranks = bracket_ranks_at_points(manifold, fields, oracle)
        if ranks is not None:
            return ranks[1] == ranks[0]
    r = _rank(oracle, fields)
    brackets = [manifold.bracket(fields[i], fields[j]) for i in range(len(fields)) for j in range(i + 1, len(fields))]
    return not brackets or _rank(oracle, list(fields) + brackets) == r


def bracket_ranks_at_points(manifold: Manifold, fields: Sequence[VectorField], oracle: GenericOracle):
    """(generic rank of the fields, generic rank of the fields and all their pairwise brackets),
    or None when the components are outside the exact evaluator.

    At each of the oracle's regular points the values and Jacobians of the components are
    evaluated in GF(p) (:func:`~flatcli.kernel.modular.value_gradient_mod`) and
    [Y_i, Y_j](p) = JY_j(p)·Y_i(p) − JY_i(p)·Y_j(p); the ranks are the maxima over the points
    (the oracle's rule).  No symbolic bracket is built."""
    coords = list(manifold.coords)
    best_f = best_all = 0
    got = idx = 0
    while got < oracle.points and idx < oracle.max_tries:
        pt = oracle.point(idx)
        idx += 1
        memo: dict = {}
        try:
            vg = [[value_gradient_mod(c, pt, coords, memo) for c in Y] for Y in fields]
        except (SingularPoint, ZeroDivisionError):
            oracle.skipped += 1
            continue
        except NotExact:
            return None
        got += 1
        vals = [[v for v, _ in Y] for Y in vg]
        rows = list(vals)
        for i in range(len(fields)):
            for j in range(i + 1, len(fields)):
                rows.append([(sum(a * b for a, b in zip(vals[i], vg[j][c][1]))
                              - sum(a * b for a, b in zip(vals[j], vg[i][c][1]))) % PRIME
                             for c in range(len(coords))])
        best_f = max(best_f, rank_at(PointMatrix(vals, True, PRIME)))
        best_all = max(best_all, rank_at(PointMatrix(rows, True, PRIME)))
    if not got:
        raise SingularPoint("no regular point found: the expressions are singular everywhere sampled")
    return best_f, best_all


def fields_rank_generic(oracle: GenericOracle, fields: Sequence[VectorField], start: int = 0) -> int:
    """Generic rank of the fields (components from ``start`` on)."""
    return _rank(oracle, fields, start)


def _rank(oracle: GenericOracle, fields: Sequence[VectorField], start: int = 0) -> int:
    """Generic rank of the fields (components from ``start`` on)."""
    if all_ring_fields(fields) is not None:
        return fields_rank(oracle, fields, start)
    return oracle.rank([list(f)[start:] for f in fields])


def _independent(oracle: GenericOracle, fields: Sequence[VectorField], keep: Sequence[int] = (),
                 start: int = 0) -> List[int]:
    if all_ring_fields(fields) is not None:
        return fields_independent(oracle, fields, keep, start)
    return oracle.independent_rows([list(f)[start:] for f in fields], keep=keep)


@dataclass
class DerivedFlag:
    """The derived flag of D = span{X0} ⊕ V, V ⊂ ker dt.

    ``levels[k]`` is a basis of V^(k) = D^(k) ∩ ker dt (so dim D^(k) = 1 + len).
    ``involutive[k]`` tells whether V^(k) is involutive, i.e. {I^(k), dt} integrable.
    """
    manifold: Manifold
    X0: VectorField
    levels: List[List[VectorField]]
    involutive: List[bool]
    complete: bool = True

    def dims(self) -> List[int]:
        """dim I^(k) = dim M - dim D^(k)."""
        N = len(self.manifold.coords)
        return [N - 1 - len(v) for v in self.levels]


def _rows(fields: Sequence[VectorField]) -> List[List[sympy.Expr]]:
    return [list(f[1:]) for f in fields]   # t-components vanish on V


def distribution_flag(manifold: Manifold, fields: List[VectorField],
                      oracle: GenericOracle) -> List[List[VectorField]]:
    """Derived flag Δ^(k+1) = Δ^(k) + [Δ^(k), Δ^(k)] of a distribution (no drift, no t).

    Used for driftless systems on the state space (Goursat / Engel flags).
    Iterates until the flag stabilizes: every level that does not stop it is
    strictly larger, so this takes at most dim M steps (no step bound that
    could be mistaken for a stabilized flag).
    """
    levels = [[fields[i] for i in _independent(oracle, fields)]]
    while True:
        cur = levels[-1]
        if len(cur) == len(manifold.coords):
            break           # the whole tangent space: nothing to add (no brackets needed)
        cand = cur + [manifold.bracket(cur[i], cur[j]) for i in range(len(cur)) for j in range(i + 1, len(cur))]
        keep = _independent(oracle, cand, keep=range(len(cur)))
        if len(keep) == len(cur):
            break
        levels.append([cand[i] for i in sorted(keep)])
    return levels


def cauchy_characteristics(manifold: Manifold, fields: List[VectorField], within: List[VectorField],
                           oracle: GenericOracle) -> List[VectorField]:
    """Vector fields X in span(within) ⊂ span(fields) with [X, fields] ⊂ span(fields).

    Found as the kernel, at the generic points, of the linear map
    c ↦ ([Σ c_i W_i, F_j] mod span F)_j; returned only when the kernel is
    spanned by a subset of ``within`` read off exactly (else []).  Enough for
    the normal forms used here, where the characteristic is spanned by some of
    the generators.
    """
    base = list(fields)
    r = _rank(oracle, base)
    out = []
    for W in within:
        rows = base + [manifold.bracket(W, F) for F in fields]
        if _rank(oracle, rows) == r:
            out.append(W)
    return out


class _LevelSpans:
    """Echelon bases of a flag level's values (t-component dropped) at fixed regular points,
    for ring fields: the next level keeps the current one, so its ranks need only the new
    candidates reduced against these bases (:class:`SparseEchelon`), not an elimination of the
    whole level at every step (issue 18: flags of hundreds of states).

    The decisions are the oracle's rules: the rank is the maximum over the points, and the
    independent subset is read at the first point of maximal rank, the current level first
    (as :func:`~flatcli.kernel.ring_fields.fields_independent`).  A point where a new field cannot be
    evaluated ends this fast path (``None``): the caller then asks the oracle as before."""

    def __init__(self, oracle: GenericOracle, fields: Sequence[VectorField]):
        self.points, self.bases, self.flags = [], [], []
        idx = 0
        while len(self.points) < oracle.points and idx < oracle.max_tries:
            pt = oracle.point(idx)
            idx += 1
            try:
                rows = [self._row(f, pt) for f in fields]
            except (SingularPoint, ZeroDivisionError):
                continue
            ech = SparseEchelon()
            self.flags.append([ech.add(r) for r in rows])
            self.points.append(pt)
            self.bases.append(ech)
        if not self.points:
            raise SingularPoint("no regular point found: the expressions are singular everywhere sampled")

    @staticmethod
    def _row(f: VectorField, pt) -> dict:
        return sparse_row(f.values_mod(pt)[1:])

    def _extend(self, extra: Sequence[VectorField]):
        """Per point: (the basis with ``extra`` added, which of them were independent)."""
        out = []
        for pt, ech in zip(self.points, self.bases):
            e = ech.copy()
            out.append((e, [e.add(self._row(f, pt)) for f in extra]))
        return out

    def rank_with(self, extra: Sequence[VectorField]) -> int:
        """The generic rank of the current level together with the fields ``extra`` (maximum over the points)."""
        return max(e.rank for e, _ in self._extend(extra))

    def next_level(self, n_cur: int, extra: Sequence[VectorField]) -> Tuple[List[int], bool]:
        """The kept indices of cur + extra (cur first), and whether the bases now hold that next
        level (else the caller builds new spans on it)."""
        ext = self._extend(extra)
        best = max(range(len(ext)), key=lambda i: ext[i][0].rank)
        keep = [i for i in range(n_cur) if self.flags[best][i]] + \
            [n_cur + j for j, ok in enumerate(ext[best][1]) if ok]
        kept_extra = [j - n_cur for j in keep if j >= n_cur]
        if len(keep) - len(kept_extra) != n_cur:
            return keep, False                          # part of the level dropped (a degenerate point)
        for i, (pt, ech) in enumerate(zip(self.points, self.bases)):
            self.flags[i] = self.flags[i] + [ech.add(self._row(extra[j], pt)) for j in kept_extra]
        return keep, True


def derived_flag(manifold: Manifold, X0: VectorField, V: List[VectorField], oracle: GenericOracle,
                 check_involutive: bool = True,
                 stop_at_non_involutive: bool = False) -> DerivedFlag:
    """D^(k+1) = D^(k) + [D^(k), D^(k)] until it stabilizes (Rathinam-Sluis Def. 8, dual form).

    There is no step bound: a level that does not stabilize the flag is strictly
    larger than the one before, so the loop ends after at most dim M steps.  (A
    fixed bound once ended the flag of a 200-state chain at level 100 and the
    caller read the unfinished flag as "not controllable".)

    With ``stop_at_non_involutive`` the computation ends at the first level
    that is not involutive (``complete`` is then False): enough to know that
    the system is not static feedback linearizable.

    Levels that are coordinate distributions (chains, Brunovsky and strict-feedback forms) are
    computed by :func:`_coordinate_levels` without pair brackets and without multiplying out
    the brackets of earlier levels.
    """
    # Incremental: brackets among fields of earlier levels were computed there
    # ([X0, old] is already in the current level; [old, old] lies in it when the
    # earlier level was involutive, and otherwise the non-involutivity is known),
    # so each level brackets only its new fields.  Non-involutive earlier levels
    # keep their extra brackets through ``pending``.
    levels = [list(V)]
    invol: List[bool] = []
    new = list(range(len(V)))
    pending: List[VectorField] = []
    full = len(manifold.coords) - 1     # dim ker dt: a level of this size is everything (involutive)
    cols = _coordinate_columns(X0, V)
    if cols is not None:
        new = _coordinate_levels(manifold, X0, oracle, levels, invol, cols, check_involutive)
        if new is None:
            return DerivedFlag(manifold, X0, levels, invol)
    spans = _spans_or_none(oracle, [X0] + levels[-1], levels[-1])
    while True:
        cur = levels[-1]
        if len(cur) == full:
            if check_involutive:
                invol.append(True)
            break
        newf = set(new)
        pair_brackets = [manifold.bracket(cur[i], cur[j]) for i in range(len(cur)) for j in range(i + 1, len(cur))
                         if i in newf or j in newf]
        if check_involutive:
            rows = cur + pair_brackets + pending
            invol.append(_level_rank(oracle, spans, cur, pair_brackets + pending) == len(cur) if rows else True)
            if stop_at_non_involutive and not invol[-1]:
                return DerivedFlag(manifold, X0, levels, invol, complete=False)
        brackets = [manifold.bracket(X0, cur[i]) for i in new]
        cand = cur + pair_brackets + pending + brackets
        keep, spans = _level_keep(oracle, spans, cur, cand)
        if len(keep) == len(cur):
            break
        nxt = [cand[i] for i in keep]
        new = [k for k, i in enumerate(keep) if i >= len(cur)]
        # brackets of this level not kept are in span(nxt); those computed are not needed again
        pending = []
        levels.append(nxt)
    if check_involutive and len(invol) < len(levels):
        cur = levels[-1]
        newf = set(new)
        pair_brackets = [manifold.bracket(cur[i], cur[j]) for i in range(len(cur)) for j in range(i + 1, len(cur))
                         if i in newf or j in newf]
        rows = cur + pair_brackets
        invol.append(_level_rank(oracle, spans, cur, pair_brackets) == len(cur) if rows else True)
    return DerivedFlag(manifold, X0, levels, invol)


def _coordinate_columns(X0: VectorField, V: Sequence[VectorField]) -> Optional[List[int]]:
    """The coordinates j with span V = span{∂_j} when every field of V (ring fields, components at
    hand) has one nonzero component and these are at distinct coordinates, else None."""
    if all_ring_fields([X0] + list(V)) is None or not all(f.has_elems() for f in V):
        return None
    supports = [f.support() for f in V]
    cols = sorted({c for sup in supports for c in sup})
    if any(len(sup) != 1 for sup in supports) or len(cols) != len(V):
        return None
    return cols


def _coordinate_levels(manifold: Manifold, X0: RingField, oracle: GenericOracle, levels: List[List[VectorField]],
                       invol: List[bool], cols: List[int], check_involutive: bool) -> Optional[List[int]]:
    """The derived flag while its levels are coordinate distributions span{∂_j : j ∈ cols}.

    Such a level is involutive (coordinate fields commute), and by Rathinam-Sluis 1995 Def. 8
    the next one is span{∂_j} + span{[X0, ∂_j]}: the brackets of functions times the ∂_j lie in
    that span, and [X0, ∂_j] for the j of the level before lies in this level already, so only
    the new coordinates are bracketed, each [X0, ∂_j] = −∂X0/∂x_j a lazy bracket (its values are
    a column of X0's sparse Jacobian at the points; nothing is multiplied out).  The next level is
    again a coordinate distribution when its kept brackets lie in the span of exactly as many new
    coordinates as there are (a distribution inside span{∂_j : j ∈ T} of generic rank |T| is
    that span); the coordinates a bracket may involve are read from the monomials of X0
    (:meth:`~flatcli.kernel.ring_fields.RingField.structural_columns`, a superset: a cancellation
    only makes the test fail, and the general loop goes on).  Ranks are read at the oracle's
    points as :class:`_LevelSpans` reads them.

    Appends to ``levels`` and ``invol``; returns None when the flag is complete, else the
    indices of the new fields of its last level, which is not a coordinate distribution (the
    caller goes on from there)."""
    R = X0.ring
    full = len(manifold.coords) - 1
    fields: dict = {}

    def coord(j: int) -> RingField:
        if j not in fields:
            fields[j] = coordinate_field(R, j)
        return fields[j]

    structure = X0.structural_columns()     # [X0, ∂_j] is supported on structure[j]
    new_cols = list(cols)
    while True:
        if check_involutive:
            invol.append(True)
        if len(cols) == full:
            return None
        cand = [lazy_bracket(X0, coord(j)) for j in new_cols]
        kept = _coordinate_keep(oracle, cols, cand, levels[-1], X0, new_cols)
        if not kept:
            return None                     # the flag has stabilized
        support = set(cols).union(*(structure.get(new_cols[k], ()) for k in kept))
        if len(support) == len(cols) + len(kept):
            new_cols = sorted(support - set(cols))
            cols = sorted(support)
            levels.append([coord(j) for j in cols])
            continue
        nxt = [coord(j) for j in cols] + [cand[k] for k in kept]
        levels.append(nxt)
        return list(range(len(cols), len(nxt)))


def _coordinate_keep(oracle: GenericOracle, cols: Sequence[int], cand: Sequence[RingField],
                     cur: Sequence[VectorField], X0: RingField, new_cols: Sequence[int]) -> List[int]:
    """The candidates cand[k] = [X0, ∂_(new_cols[k])] (in order) independent of span{∂_j : j ∈ cols}
    and of those before them, at the first of the oracle's points where their rank is largest (the
    oracle's rule; the coordinate fields are independent everywhere).  Their values off ``cols`` go
    into a :class:`SparseEchelon` per point; the values are those of −∂X0/∂x_j, a column of X0's
    sparse Jacobian at the point ([X0, ∂_j]^c = X0(δ_jc) − ∂_j X0^c), read without a dense vector
    per candidate.  A point where a candidate cannot be evaluated hands the decision to the
    oracle (which skips such points)."""
    colset = set(cols)
    try:
        best: Optional[Tuple[int, List[bool]]] = None
        for idx in range(oracle.points):
            pt = oracle.point(idx)
            ech = SparseEchelon()
            J = X0.jacobian_mod(pt)
            flags = [ech.add({c: -v % PRIME for c, v in J.get(j, {}).items() if v % PRIME and c not in colset})
                     for j in new_cols]
            if best is None or ech.rank > best[0]:
                best = (ech.rank, flags)
        return [k for k, ok in enumerate(best[1]) if ok] if best else []
    except (SingularPoint, ZeroDivisionError, NotExact):
        keep = _independent(oracle, list(cur) + list(cand), keep=range(len(cur)), start=1)
        return sorted(i - len(cur) for i in keep if i >= len(cur))


def _spans_or_none(oracle: GenericOracle, probe: Sequence[VectorField], fields: Sequence[VectorField]):
    """:class:`_LevelSpans` of ``fields`` when ``probe`` (the fields and the drift) are ring
    fields, else None (the oracle decides each rank as before)."""
    if all_ring_fields(list(probe)) is None or not fields:
        return None
    try:
        return _LevelSpans(oracle, fields)
    except (SingularPoint, ZeroDivisionError, NotExact):
        return None


def _level_rank(oracle, spans: Optional[_LevelSpans], cur, extra) -> int:
    """Generic rank of cur + extra (t-components dropped), incrementally when ``spans`` holds cur."""
    if spans is not None and all_ring_fields(list(extra)) is not None:
        try:
            return spans.rank_with(extra)
        except (SingularPoint, ZeroDivisionError, NotExact):
            pass
    return _rank(oracle, list(cur) + list(extra), 1)


def _level_keep(oracle, spans: Optional[_LevelSpans], cur, cand):
    """(sorted kept indices of cand = cur + extra, cur first; the spans of the next level or None)."""
    extra = cand[len(cur):]
    if spans is not None and all_ring_fields(list(extra)) is not None:
        try:
            keep, extended = spans.next_level(len(cur), extra)
            keep = sorted(keep)
            if not extended:
                spans = _spans_or_none(oracle, [cand[i] for i in keep], [cand[i] for i in keep])
            return keep, spans
        except (SingularPoint, ZeroDivisionError, NotExact):
            pass
    keep = _independent(oracle, cand, keep=range(len(cur)), start=1) if cand else []
    return sorted(keep), None


def annihilator_at_points(V: List[VectorField], oracle: GenericOracle):
    """At each generic point, a basis of the covectors β (over x, u) with β(V_i) = 0.

    These are the (x, u)-parts of the forms of ann(V) modulo dt.
    """
    if all_ring_fields(V) is not None:
        ncols = len(V[0]) - 1 if V else 0
        skipped = oracle.skipped
        try:        # sparse rows (hundreds of coordinate fields): the same kernels, without dense elimination
            return [(True, sparse_nullspace_q(rows, ncols)) for rows in fields_sparse_values_q(oracle, V, 1)]
        except NotExact:
            oracle.skipped = skipped        # the points are visited again below
        try:
            return [(m.exact, nullspace_at(m)) for m in fields_values_q(oracle, V, 1)]
        except NotExact:
            pass        # a general atom (sin of a polynomial) has no exact rational value: as below
    rows = _rows(V)
    return [(m.exact, nullspace_at(m)) for m in oracle.values(rows)]
