"""Vector fields with components in the differential ring of :mod:`flatcli.kernel.ring`.

:class:`RingField` is a vector field whose components live in the ring.  It
reads like a tuple of sympy expressions (converted lazily, for display and
for code that needs sympy), caches its Jacobian, and its values (and the
values of its Jacobian) at the oracle's points.  A bracket is *lazy*: its
values at a point are JY·X − JX·Y from the values of its parents, and its
components are multiplied out only when something needs them (a further
bracket, a symbolic kernel); the Jacobian of an iterated bracket ±ad_A^k B
(:func:`bracket_chain`) is read from Taylor series along the flow of A
(:mod:`flatcli.kernel.ring_flows`) instead.  Rank questions about fields are answered by
:func:`fields_rank` / :func:`fields_independent` with exactly the oracle's
point-selection rules (``GenericOracle._eval_matrix_at_points``); the brackets
serve the derived flags of Rathinam-Sluis 1995 (Def. 8).  :class:`ImplicitField` is the drift of an
implicit model given by its equations M h + r = 0 (:mod:`flatcli.kernel.ring_implicit`).
"""
from __future__ import annotations

from fractions import Fraction
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import sympy
from sympy.polys.rings import PolyElement

from .generic import (PRIME, GenericOracle, GenericPoint, ModP, NotExact, PointMatrix,
                      independent_in_order, rank_at)
from .deadline import current_phase
from .jets import SolvedFormBound
from .ring import DiffRing, NotInRing, gradient, point_key
from .ring_flows import IteratedBrackets, NoFlow, RationalIteratedBrackets
from .ring_implicit import ImplicitIteratedBrackets, LinearSlots


class RingField:
    """A vector field over ``ring.coords`` with components in the ring.

    Reads like a tuple of sympy expressions (``len``, indexing, iteration,
    slicing convert lazily).  ``parents`` = (X, Y) marks a lazy bracket [X, Y].
    """

    __slots__ = ("ring", "_elems", "parents", "_jac", "_vals", "_jvals", "_sym", "_jcols", "_flows")
    implicit = False        # components given by equations (:class:`ImplicitField`)

    def __init__(self, ring_: DiffRing, elems=None, parents=None):
        self.ring = ring_
        self._elems = tuple(elems) if elems is not None else None
        self.parents = parents
        self._jac: Optional[list] = None
        self._vals: Dict[tuple, object] = {}     # per point: the values, and their nonzero entries
        self._jvals: Dict[tuple, Dict[int, Dict[int, int]]] = {}
        self._sym: Optional[tuple] = None
        self._jcols: Optional[Dict[int, List[int]]] = None
        self._flows: Dict[tuple, tuple] = {}      # as the base B of ad_A^k B: the series' results per (A, point)

    @property
    def elems(self) -> tuple:
        """The components as ring elements, computed on first use for a lazy bracket [X, Y] or combination."""
        if self._elems is None and self.parents[0] == "comb":
            R = self.ring
            out = [R.zero] * len(R.coords)
            for coef, F in self.parents[1]:
                coef = coef.element() if isinstance(coef, AppliedScalar) else coef
                out = [o + coef * e if e else o for o, e in zip(out, F.elems)]
            self._elems = tuple(R.reduce_circle(o) for o in out)
        if self._elems is None:
            X, Y = self.parents
            R = self.ring
            xe, ye = X.elems, Y.elems
            out = []
            for c in range(len(xe)):
                acc = R.zero
                for a in range(len(xe)):
                    if xe[a] and ye[c]:
                        d = Y.partial(c, a)
                        if d:
                            acc = acc + xe[a] * d
                    if ye[a] and xe[c]:
                        d = X.partial(c, a)
                        if d:
                            acc = acc - ye[a] * d
                out.append(R.reduce_circle(acc))
            self._elems = tuple(out)
        return self._elems

    def partial(self, c: int, a: int):
        """∂X^c/∂coords[a] (cached)."""
        if self._jac is None:
            self._jac = {}
        d = self._jac.get((c, a))
        if d is None:
            e = self.elems[c]
            d = self.ring.partial(e, a) if e else self.ring.zero
            self._jac[(c, a)] = d
        return d

    def has_elems(self) -> bool:
        """Whether the components are at hand (not a lazy bracket or combination still to multiply out)."""
        return self._elems is not None

    def support(self) -> List[int]:
        """The indices of the nonzero components (multiplies a lazy field out)."""
        return [c for c, e in enumerate(self.elems) if e]

    def structural_columns(self) -> Dict[int, List[int]]:
        """{a: [c, ...]}: the components c whose derivative along coords[a] may not vanish
        (:meth:`~flatcli.kernel.ring.DiffRing.coordinates_of`, read from the monomials, nothing
        differentiated); cached.  The support of the bracket [X, ∂_a] = −∂X/∂coords[a] lies in
        the list of a."""
        if self._jcols is None:
            cols: Dict[int, List[int]] = {}
            for c, e in enumerate(self.elems):
                if e:
                    for a in self.ring.coordinates_of(e):
                        cols.setdefault(a, []).append(c)
            self._jcols = cols
        return self._jcols

    # --- values at points (mod p) -------------------------------------------------

    def values_mod(self, point: GenericPoint) -> tuple:
        """The components' values in GF(p) at ``point`` (cached per point; lazy brackets and combinations
        evaluated from their parents' values and Jacobians without building their elements).
        """
        key = point_key(point)
        v = self._vals.get(key)
        if v is None:
            if self._elems is None and self.parents[0] == "comb":
                R = self.ring
                acc = [0] * len(R.coords)
                for coef, F in self.parents[1]:
                    cv = coef.value_mod(point) if isinstance(coef, AppliedScalar) else R.value_mod(coef, point)
                    acc = [a + cv * b for a, b in zip(acc, F.values_mod(point))]
                v = tuple(a % PRIME for a in acc)
            elif self._elems is None and self._chain_series(point, False, VALUES_FROM_CHAIN) is not None:
                v = self._chain_series(point, False, VALUES_FROM_CHAIN)[0]
            elif self._elems is None:
                X, Y = self.parents
                xv, yv = X.values_mod(point), Y.values_mod(point)
                N = len(xv)
                acc = [0] * N
                # JY·X − JX·Y by the columns of the nonzero components only, each column sparse:
                # fields of large sparse systems (chains, coordinate fields) have few, and
                # constant fields none
                for vec, J, sign in ((xv, Y.jacobian_mod(point), 1), (yv, X.jacobian_mod(point), -1)):
                    if not J:
                        continue
                    for a in [a for a in range(N) if vec[a]]:
                        col = J.get(a)
                        if col:
                            w = sign * vec[a]
                            for c, x in col.items():
                                acc[c] += w * x
                v = tuple(x % PRIME for x in acc)
            else:
                v = tuple(self.ring.value_mod(e, point) if e else 0 for e in self._elems)
            self._vals[key] = v
        return v

    def nonzero_values_mod(self, point: GenericPoint) -> List[Tuple[int, int]]:
        """[(coordinate, value)] of the nonzero values at the point (cached with the values)."""
        key = point_key(point) + ("nz",)
        hit = self._vals.get(key)
        if hit is None:
            hit = [(a, x) for a, x in enumerate(self.values_mod(point)) if x]
            self._vals[key] = hit
        return hit

    def jacobian_mod(self, point: GenericPoint) -> Dict[int, Dict[int, int]]:
        """The Jacobian at the point in GF(p) by columns, nonzero entries only:
        {a: {c: ∂X^c/∂coords[a]}} (a coordinate field: empty; a sparse field: its few entries)."""
        key = point_key(point)
        v = self._jvals.get(key)
        if v is None and self._elems is None and self.parents[0] == "comb":
            # J(Σ c F) = Σ c JF + F ⊗ ∇c, from values only
            R = self.ring
            acc: Dict[int, Dict[int, int]] = {}
            for coef, F in self.parents[1]:
                cv, cg = (coef.value_and_partials_mod(point) if isinstance(coef, AppliedScalar)
                          else R.value_and_partials_mod(coef, point))
                fv, JF = F.values_mod(point), F.jacobian_mod(point)
                if cv:
                    for a, col in JF.items():
                        out = acc.setdefault(a, {})
                        for c, x in col.items():
                            out[c] = out.get(c, 0) + cv * x
                support = [(c, f) for c, f in enumerate(fv) if f]
                for a, g in enumerate(cg):
                    if g and support:
                        out = acc.setdefault(a, {})
                        for c, f in support:
                            out[c] = out.get(c, 0) + f * g
            v = _reduced_columns(acc)
            self._jvals[key] = v
            return v
        if v is None and self._elems is None:
            v = self._chain_jacobian(point)
            if v is not None:
                self._jvals[key] = v
                return v
        if v is None:
            R = self.ring
            acc = {}
            vals = []
            for c, e in enumerate(self.elems):
                val = 0
                if e:
                    val, row = R.value_and_sparse_partials_mod(e, point)
                    for a, x in row.items():
                        acc.setdefault(a, {})[c] = x
                vals.append(val)
            v = acc
            self._jvals[key] = v
            self._vals.setdefault(key, tuple(vals))
        return v

    def _chain_jacobian(self, point: GenericPoint) -> Optional[Dict[int, Dict[int, int]]]:
        """The Jacobian of a lazy iterated bracket ±ad_A^k B (:func:`bracket_chain`) from the Taylor
        series along the flow of A (:mod:`flatcli.kernel.ring_flows`), its values stored with it;
        None when the field is no such chain or the series do not apply."""
        hit = self._chain_series(point, True, 1)
        if hit is None:
            return None
        self._vals.setdefault(point_key(point), hit[0])
        return hit[1]

    def _chain_series(self, point: GenericPoint, jacobians: bool, shortest: int = 2):
        """(values, Jacobian) of this iterated bracket at the point from the series of its chain
        (of length ≥ ``shortest``), cached on the chain's base B per (A, point, with Jacobians or
        not; values from the series with Jacobians when those exist), or None."""
        chain = bracket_chain(self)
        if chain is None or chain[2] < shortest:
            return None
        A, B, k, sign = chain
        pk = point_key(point)
        hit = None
        for mode in ((True,) if jacobians else (True, False)):
            got = B._flows.get((id(A), pk, mode))
            if got is not None and got[0] is A and len(got[1]) > k:
                hit = got
                break
        if hit is None:
            old = B._flows.get((id(A), pk, jacobians))
            prog = B._flows.get((id(A), "program"))
            # the length asked for at other points too (the same levels are read everywhere)
            K = max(k, 2, (len(old[1]) * 3) // 2 if old is not None and old[0] is A else 0,
                    prog[1].longest if prog is not None and prog[0] is A and prog[1] is not None else 0)
            if (prog is None or prog[0] is not A) and (A.implicit or B.implicit):
                try:
                    prog = (A, ImplicitIteratedBrackets(self.ring, flow_components(A), flow_components(B),
                                                        A._flows.setdefault(("implicit runs",), {})))
                except NoFlow:
                    prog = (A, None)
                B._flows[(id(A), "program")] = prog
            if prog is None or prog[0] is not A:
                if not all(isinstance(e, PolyElement) for e in A.elems + B.elems if e):
                    # a denominator: series quotients along the flow where multiplying out would cancel
                    # polynomial gcds, else multiplied out (monomial denominators cancel cheaply)
                    prog = (A, None)
                    if _has_denominator(A, B):
                        try:
                            prog = (A, RationalIteratedBrackets(self.ring, A.elems, B.elems))
                        except NoFlow:
                            pass
                    B._flows[(id(A), "program")] = prog
                    return self._chain_series(point, jacobians, shortest)
                JA = {}
                for c, e in enumerate(A.elems):
                    if e:
                        for a in self.ring.coordinates_of(e):
                            d = A.partial(c, a)
                            if d:
                                JA[(c, a)] = d
                try:
                    prog = (A, IteratedBrackets(self.ring, A.elems, JA, B.elems))
                except NoFlow:
                    prog = (A, None)
                B._flows[(id(A), "program")] = prog
            if prog[1] is None:
                return None
            hit = (A, prog[1].run(point, K, jacobians))
            B._flows[(id(A), pk, jacobians)] = hit
        vals, jac = hit[1][k]
        if sign < 0:
            vals = tuple(-x % PRIME for x in vals)
            jac = {a: {c: -x % PRIME for c, x in col.items()} for a, col in jac.items()}
        return vals, jac

    def values_q(self, point: GenericPoint) -> tuple:
        """Exact values at the rational point; where a tower atom (log, atan, a radical) has no
        rational value, the values at its reduction mod p (:class:`flatcli.kernel.generic.ModP`,
        equal to the reductions of the rational values where those exist)."""
        try:
            return tuple(self.ring.value_q(e, point) if e else Fraction(0) for e in self.elems)
        except NotExact:
            return tuple(ModP(v) for v in self.values_mod(point.reduced()))

    # --- tuple-like view of sympy components --------------------------------------

    def exprs(self) -> tuple:
        """The components as sympy expressions (converted once)."""
        if self._sym is None:
            self._sym = tuple(self.ring.to_expr(e) if e else sympy.Integer(0) for e in self.elems)
        return self._sym

    def __len__(self):
        return len(self.ring.coords)

    def __iter__(self):
        return iter(self.exprs())

    def __getitem__(self, i):
        return self.exprs()[i]


class ImplicitField(RingField):
    """A field whose components at ``slots.where`` are given by equations M h + r = 0
    (:class:`~flatcli.kernel.ring_flows.LinearSlots`: the drift X0 of an implicit model linear in
    its solved derivatives, kernel/jets.py :class:`LinearImplicit`); the other components are
    ring elements (``explicit``, None at the slots).

    Values, Jacobians and the series along its flow are read through the equations at the points
    (the implicit function theorem), so the solved right-hand side, a large rational function after
    a change of coordinates, is never converted.  Where code needs the components themselves (a
    bracket multiplied out), they are converted on first use from ``sources``, the sympy
    right-hand side (the same rational functions)."""

    __slots__ = ("explicit", "slots", "sources", "bound")
    implicit = True

    def __init__(self, ring_: DiffRing, explicit: Sequence, slots: LinearSlots, sources: Sequence[sympy.Expr],
                 bound: Optional[str] = None):
        super().__init__(ring_, None, parents=("implicit",))
        self.explicit, self.slots, self.sources, self.bound = tuple(explicit), slots, tuple(sources), bound

    @property
    def elems(self) -> tuple:
        """The components as ring elements (the slots converted from the sympy right-hand side;
        SolvedFormBound when ``bound`` says that it is too large for that)."""
        if self._elems is None:
            if self.bound is not None:
                where = current_phase()
                raise SolvedFormBound(f"a bracket had to be multiplied out{' in ' + where if where else ''}, "
                                      f"but {self.bound}")
            R = self.ring
            self._elems = tuple(R.reduce_circle(R.convert(src)) if e is None else e
                                for e, src in zip(self.explicit, self.sources))
        return self._elems

    def support(self) -> List[int]:
        """The nonzero explicit components and the slots (a slot's solution is taken as nonzero)."""
        where = set(self.slots.where)
        return [c for c, e in enumerate(self.explicit) if e or c in where]

    def structural_columns(self) -> Dict[int, List[int]]:
        """As :meth:`RingField.structural_columns`; a slot may depend on every coordinate of M and r."""
        if self._jcols is None:
            R = self.ring
            cols: Dict[int, List[int]] = {}
            for c, e in enumerate(self.explicit):
                if e:
                    for a in R.coordinates_of(e):
                        cols.setdefault(a, []).append(c)
            slot_coords = sorted({a for e in self.slots.entries() if e for a in R.coordinates_of(e)})
            for a in slot_coords:
                cols[a] = sorted(set(cols.get(a, [])) | set(self.slots.where))
            self._jcols = cols
        return self._jcols

    def values_mod(self, point: GenericPoint) -> tuple:
        """The components' values in GF(p), the slots solved at the point."""
        key = point_key(point)
        v = self._vals.get(key)
        if v is None:
            R = self.ring
            out = [R.value_mod(e, point) if e else 0 for e in self.explicit]
            for c, x in zip(self.slots.where, self.slots.values_mod(point)):
                out[c] = x
            v = self._vals[key] = tuple(out)
        return v

    def jacobian_mod(self, point: GenericPoint) -> Dict[int, Dict[int, int]]:
        """The Jacobian by columns in GF(p): the slots' from ∂h = −M⁻¹(∂r + (∂M) h)."""
        key = point_key(point)
        v = self._jvals.get(key)
        if v is None:
            R = self.ring
            acc: Dict[int, Dict[int, int]] = {}
            vals = [0] * len(self.explicit)
            for c, e in enumerate(self.explicit):
                if e:
                    vals[c], row = R.value_and_sparse_partials_mod(e, point)
                    for a, x in row.items():
                        acc.setdefault(a, {})[c] = x
            h, jac = self.slots.jacobian_mod(point)
            for l, c in enumerate(self.slots.where):
                vals[c] = h[l]
            for a, col in jac.items():
                for l, x in col.items():
                    acc.setdefault(a, {})[self.slots.where[l]] = x
            v = self._jvals[key] = acc
            self._vals.setdefault(key, tuple(vals))
        return v

    def values_q(self, point: GenericPoint) -> tuple:
        """Exact values at the rational point (the slots solved over Q)."""
        try:
            R = self.ring
            out = [R.value_q(e, point) if e else Fraction(0) for e in self.explicit]
            for c, x in zip(self.slots.where, self.slots.values_q(point)):
                out[c] = x
            return tuple(out)
        except NotExact:
            return tuple(ModP(v) for v in self.values_mod(point.reduced()))


def flow_components(F: RingField) -> Tuple[Sequence, Optional[LinearSlots]]:
    """(components with None at the slots, slots or None) of a field, for
    :class:`~flatcli.kernel.ring_flows.ImplicitIteratedBrackets`."""
    if F.implicit:
        return F.explicit, F.slots
    return F.elems, None


#: values of an iterated bracket come from its own series (values only) from this length on; a
#: shorter one reads them off its parents' values and Jacobians (a pair bracket [Z_1, [A, Z_1]]
#: of a flag level is a chain of length 2 of its own, not worth a series program)
VALUES_FROM_CHAIN = 3


def _cheap(F: RingField) -> bool:
    """Components at hand (or given by equations), or one bracket of fields whose components are at hand."""
    if F.has_elems() or F.implicit:
        return True
    par = F.parents
    return par is not None and par[0] != "comb" and par[0].has_elems() and par[1].has_elems()


def bracket_chain(Z: RingField) -> Optional[Tuple[RingField, RingField, int, int]]:
    """(A, B, k, sign) with Z = sign · ad_A^k B, k ≥ 2 (k = 1 when A or B has a denominator), for a
    lazy bracket whose every level brackets with the same field A (either side), A and B cheap to
    multiply out (:func:`_cheap`); None otherwise."""
    par = Z.parents
    if Z.has_elems() or par is None or isinstance(par[0], str):
        return None
    walks = [_walk(Z, A) for A in par if _cheap(A)]
    if not walks:
        return None
    A, cur, k, sign = max(walks, key=lambda w: w[2])       # the longer chain (the first on a tie)
    if not _cheap(cur) or (k < 2 and not (k == 1 and _has_denominator(A, cur))):
        return None         # [A, B] of cheap polynomial fields: multiplied out at little cost
    return A, cur, k, sign


def _walk(Z: RingField, A: RingField) -> Tuple[RingField, RingField, int, int]:
    """(A, B, k, sign): Z = sign · ad_A^k B with B not a bracket with A."""
    k, sign, cur = 0, 1, Z
    while cur.parents is not None and not isinstance(cur.parents[0], str):
        P, Q = cur.parents
        if P is A:
            cur = Q
        elif Q is A:
            cur, sign = P, -sign
        else:
            break
        k += 1
    return A, cur, k, sign


def _has_denominator(A: RingField, B: RingField) -> bool:
    """Whether A and B have their components at hand and one of them is a fraction whose denominator
    is not a monomial (a rewritten Lagrangian model's J M + J m sin²(…) + M m): multiplying out even
    one bracket [A, B] then cancels polynomial gcds at every sum, the series quotients of
    :mod:`.ring_flows` never do.  Monomial denominators (R, cos θ) cancel by exponents: multiplied out
    as before.  A lazy A or B is not multiplied out to find out.  A field given by equations
    (:class:`ImplicitField`) counts as one with a denominator (its components are quotients by det M)."""
    if (A.implicit and _cheap(B)) or (B.implicit and _cheap(A)):
        return True
    return A.has_elems() and B.has_elems() and any(e and not isinstance(e, PolyElement) and len(e.denom) > 1
                                                   for F in (A, B) for e in F.elems)


def _reduced_columns(acc: Dict[int, Dict[int, int]]) -> Dict[int, Dict[int, int]]:
    """Sparse columns reduced mod p, zero entries and empty columns dropped."""
    out = {}
    for a, col in acc.items():
        red = {c: r for c, r in ((c, x % PRIME) for c, x in col.items()) if r}
        if red:
            out[a] = red
    return out


def lazy_combination(terms: Sequence[Tuple[object, RingField]]) -> RingField:
    """Σ coef · F for ring elements coef, multiplied out only on demand."""
    return RingField(terms[0][1].ring, parents=("comb", tuple(terms)))


def lazy_bracket(X: RingField, Y: RingField) -> RingField:
    """[X, Y]^c = X(Y^c) − Y(X^c), multiplied out only on demand."""
    return RingField(X.ring, parents=(X, Y))


def coordinate_field(R: DiffRing, j: int) -> RingField:
    """The coordinate vector field ∂/∂coords[j]."""
    return RingField(R, [R.one if c == j else R.zero for c in range(len(R.coords))])


def apply_element(X: RingField, el):
    """X(el) for an element of X's ring."""
    R = X.ring
    out = R.zero
    for a, xa in enumerate(X.elems):
        if xa:
            d = R.partial(el, a)
            if d:
                out = out + xa * d
    return out


def all_ring_fields(fields) -> Optional[DiffRing]:
    """The common ring when every field is a RingField of one ring, else None."""
    R = None
    for f in fields:
        if not isinstance(f, RingField):
            return None
        if R is None:
            R = f.ring
        elif f.ring is not R:
            return None
    return R


# ----------------------------------------------------------------------------
# oracle decisions from values at points (the rules of GenericOracle)


def point_matrices(oracle: GenericOracle, rows_at: Callable[[GenericPoint], list],
                   modular: bool = True) -> List[PointMatrix]:
    """The matrices at the oracle's first ``points`` regular points (singular ones skipped and
    counted), in GF(p) or, with ``modular=False``, exact over Q."""
    return oracle.at_regular_points(lambda point: PointMatrix(rows_at(point), True, PRIME if modular else None))


def _field_rows(fields: Sequence[RingField], start: int):
    return lambda pt: [list(f.values_mod(pt)[start:]) for f in fields]


def fields_rank(oracle: GenericOracle, fields: Sequence[RingField], start: int = 0) -> int:
    """Generic rank of the fields (components from index ``start``), as ``oracle.rank`` decides it."""
    if not fields or start >= len(fields[0]):
        return 0
    return max(rank_at(m) for m in point_matrices(oracle, _field_rows(fields, start)))


def fields_independent(oracle: GenericOracle, fields: Sequence[RingField], keep: Sequence[int] = (),
                       start: int = 0) -> List[int]:
    """``oracle.independent_rows`` for fields: a maximal independent subset, ``keep`` first."""
    if not fields:
        return []
    mats = point_matrices(oracle, _field_rows(fields, start))
    best = max(mats, key=rank_at)
    keepset = set(keep)
    order = list(keep) + [i for i in range(len(fields)) if i not in keepset]
    return independent_in_order(best.rows, order, PRIME)


def fields_values_q(oracle: GenericOracle, fields: Sequence[RingField], start: int = 0) -> List[PointMatrix]:
    """``oracle.values`` for fields: the exact rational matrices at the regular points."""
    return point_matrices(oracle, lambda pt: [list(f.values_q(pt)[start:]) for f in fields], modular=False)


def fields_sparse_values_q(oracle: GenericOracle, fields: Sequence[RingField], start: int = 0) -> List[list]:
    """The rows of :func:`fields_values_q` as {column − start: nonzero value} dicts, at the same points
    (the oracle's point rules), evaluating the nonzero components only; raises NotExact where a
    value is not rational (the caller then takes :func:`fields_values_q`)."""
    def rows_at(pt: GenericPoint) -> list:
        out = []
        for f in fields:
            R = f.ring
            row = {}
            for c in f.support():
                if c >= start:
                    v = R.value_q(f.elems[c], pt)
                    if v:
                        row[c - start] = v
            out.append(row)
        return out
    return [m.rows for m in point_matrices(oracle, rows_at, modular=False)]


# ----------------------------------------------------------------------------
# derivatives X(g) of sympy functions along ring fields, read at points


def applied_rows(fields: Sequence[RingField], funcs: Sequence[sympy.Expr]):
    """rows_at(point) = [[X(g)(point) for g in funcs] for X in fields] in GF(p), from values only.

    Value and gradient of each function at the point: a product of two functions by the product
    rule from its factors (the degree-2 terms of the ansatz dictionary); a function inside the
    ring in one pass over its terms (:meth:`DiffRing.value_and_sparse_partials_mod`); others (logs)
    through their gradient elements.  Gradients are sparse, and a row is summed over the field's
    nonzero values and the functions depending on each such coordinate only.  Raises NotInRing when a gradient is outside the ring."""
    R = fields[0].ring
    recipes: list = []
    where: Dict[sympy.Expr, int] = {}

    def source(g) -> int:
        g = sympy.sympify(g)
        hit = where.get(g)
        if hit is not None:
            return hit
        recipe = None
        factors = None
        if g.is_Mul and len(g.args) == 2 and not any(a.is_number for a in g.args):
            factors = (source(g.args[0]), source(g.args[1]))
        elif g.is_Pow and g.args[1] == 2:
            factors = (source(g.args[0]),) * 2
        if factors is not None and all(recipes[i][0] != "grad" for i in factors):
            recipe = ("prod",) + factors       # both factors have values: product rule
        if recipe is None:
            try:
                recipe = ("el", R.convert(g))
            except NotInRing:
                recipe = ("grad", gradient(R, g))
        recipes.append(recipe)
        where[g] = len(recipes) - 1
        return where[g]

    index = [source(g) for g in funcs]

    def rows_at(pt: GenericPoint) -> List[List[int]]:
        vg: list = []           # (value, sparse gradient {coordinate: nonzero entry})
        for recipe in recipes:
            if recipe[0] == "prod":
                (v1, g1), (v2, g2) = vg[recipe[1]], vg[recipe[2]]
                grad = {a: r for a, r in ((a, (v1 * g2.get(a, 0) + v2 * g1.get(a, 0)) % PRIME)
                                          for a in sorted(g1.keys() | g2.keys())) if r}
                vg.append((v1 * v2 % PRIME, grad))
            elif recipe[0] == "el":
                el = recipe[1]
                vg.append(R.value_and_sparse_partials_mod(el, pt) if el else (0, {}))
            else:
                grad = {a: r for a, r in ((a, R.value_mod(d, pt)) for a, d in enumerate(recipe[1]) if d) if r}
                vg.append((None, grad))
        # by coordinate: which functions have a nonzero partial along it (a sparse system: few)
        by_coord: Dict[int, List[Tuple[int, int]]] = {}
        for gi, i in enumerate(index):
            for a, d in vg[i][1].items():
                by_coord.setdefault(a, []).append((gi, d))
        G = len(index)
        out = []
        for X in fields:
            row = [0] * G
            for a, x in X.nonzero_values_mod(pt):         # a coordinate field: one
                for gi, d in by_coord.get(a, ()):
                    row[gi] += x * d
            out.append([r % PRIME for r in row])
        return out
    return rows_at


class AppliedScalar:
    """The function X(h) = ±Σ_c X^c ∂h/∂coords[c] for a ring field X and the gradient of h, read at
    points from X's values and Jacobian (a lazy iterated bracket is never multiplied out for it):
    a coefficient of :func:`lazy_combination` (the kernel of dh in a flag level)."""

    __slots__ = ("field", "grad", "sign")

    def __init__(self, field: RingField, grad: list, sign: int = 1):
        self.field, self.grad, self.sign = field, grad, sign

    def __neg__(self) -> "AppliedScalar":
        return AppliedScalar(self.field, self.grad, -self.sign)

    def element(self):
        """The ring element (multiplies the field out)."""
        el = apply_gradient(self.field, self.grad)
        return el if self.sign > 0 else -el

    def value_mod(self, point: GenericPoint) -> int:
        """The value at the point in GF(p)."""
        R = self.field.ring
        xv = self.field.values_mod(point)
        total = sum(x * R.value_mod(g, point) for x, g in zip(xv, self.grad) if x and g)
        return self.sign * total % PRIME

    def value_and_partials_mod(self, point: GenericPoint) -> Tuple[int, List[int]]:
        """(value, [∂/∂coords[a]]) at the point: ∂_a Σ X^c g_c = Σ (∂_a X^c) g_c + X^c ∂_a g_c."""
        R = self.field.ring
        xv = self.field.values_mod(point)
        J = self.field.jacobian_mod(point)
        gv = {c: R.value_and_partials_mod(g, point) for c, g in enumerate(self.grad) if g}
        v = sum(xv[c] * g0 for c, (g0, _) in gv.items())
        out = [0] * len(xv)
        for a, col in J.items():
            for c, x in col.items():
                if c in gv:
                    out[a] += x * gv[c][0]
        for c, (_, gp) in gv.items():
            if xv[c]:
                for a, d in enumerate(gp):
                    if d:
                        out[a] += xv[c] * d
        return self.sign * v % PRIME, [self.sign * x % PRIME for x in out]


def applied(X: RingField, grad: list):
    """X(h) from the gradient of h: the ring element when X's components are at hand, else an
    :class:`AppliedScalar`."""
    return apply_gradient(X, grad) if X.has_elems() else AppliedScalar(X, grad)


def apply_gradient(X: RingField, grad: list):
    """X(g) as a ring element, from the gradient of g."""
    R = X.ring
    out = R.zero
    for xa, d in zip(X.elems, grad):
        if xa and d:
            out = out + xa * d
    return out


def applied_all_zero(oracle: GenericOracle, fields: Sequence[RingField], g: sympy.Expr) -> bool:
    """``oracle.all_zero([X(g) for X in fields])`` decided from values (raises NotInRing)."""
    if not fields:
        return True
    grad = gradient(fields[0].ring, g)
    if not any(grad):
        return True
    rows_at = applied_rows(fields, [g])
    return max(rank_at(m) for m in point_matrices(oracle, lambda pt: [[r[0] for r in rows_at(pt)]])) == 0


def element_is_zero(oracle: GenericOracle, R: DiffRing, el) -> bool:
    """``oracle.is_zero`` for a ring element (or an :class:`AppliedScalar`)."""
    if isinstance(el, AppliedScalar):
        return max(rank_at(m) for m in point_matrices(oracle, lambda pt: [[el.value_mod(pt)]])) == 0
    if not el:
        return True
    if isinstance(el, PolyElement) and el.is_ground:
        return False
    return max(rank_at(m) for m in point_matrices(oracle, lambda pt: [[R.value_mod(el, pt)]])) == 0
