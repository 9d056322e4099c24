"""The λ samples: special values of one unknown from GF(p) samples (rational reconstruction, gcd over
coordinate points), and the span of the sampled condition polynomials (:func:`sample_span`).
"""
from __future__ import annotations

from fractions import Fraction
from typing import Dict, List, Optional

import sympy
from sympy import QQ

from ...kernel.generic import PRIME, NotExact, SingularPoint, rational_reconstruction
from ...kernel import deadline, unipoly
from .points import MAX_LAMBDA_DEGREE, BatchPoint, LambdaBatch, SymbolicPoint, check_term_pairs, field_term_pairs
from ...kernel.dag_oracle import FixedPoint, IdMemo
from ...kernel.field_echelon import subtract_scaled
from sympy.polys.fields import field as frac_field
from ...kernel.seeds import purpose_seed


class PointStore:
    """The points of one family's case tree, shared by its cases: a symbolic point (and its memo of
    node values) per (unknowns, index, fixed values), a GF(p) point with its memo per (index, fixed
    values).  A node's value depends on the node and the point only, and the cases' DAGs share
    nodes (hash-consed, and a child's brackets are its parent's with a substitution, which keeps
    every node free of the substituted unknowns), so sibling and nested cases read them once."""

    def __init__(self, phases: bool = False):
        self.symbolic: Dict[tuple, SymbolicPoint] = {}
        self.fixed: Dict[tuple, tuple] = {}
        self.batches: Dict[tuple, LambdaBatch] = {}
        self.phases = phases        # the symbolic points read sin/cos by phase terms (SymbolicPoint)
        #: the number of values of λ a reconstruction of this kind of condition needed last (see
        #: :func:`lambda_gcd`), by the caller's name of the condition
        self.lambda_values: Dict[str, int] = {}

    def symbolic_point(self, unknowns, seed: int, index: int, fixed) -> SymbolicPoint:
        """The :class:`SymbolicPoint` of these arguments (created once)."""
        key = (tuple(unknowns), seed, index, tuple(sorted((fixed or {}).items())))
        sp = self.symbolic.get(key)
        if sp is None:
            sp = self.symbolic[key] = SymbolicPoint(unknowns, seed, index, fixed, self.phases)
        return sp

    def forget(self, unknown_sets) -> None:
        """Drop the symbolic points (and their memos) of these tuples of unknowns once the case that
        made them is decided: its sub-cases have fewer unknowns (their points are others), and the
        nodes a sibling with the same unknowns would share are few (measured on the 3D rigid body:
        no CPU time lost, peak memory 3.1 -> 2.1 GB when dropped after the sub-cases)."""
        for key in [k for k in self.symbolic if k[0] in unknown_sets]:
            del self.symbolic[key]

    def lambda_batch(self, base: FixedPoint, lam: sympy.Symbol, xs, shared: IdMemo, differ) -> LambdaBatch:
        """The :class:`LambdaBatch` of these values of ``lam`` at the GF(p) point ``base`` (created once
        per case: the pivot minors of every level and the residuals of a case read the same fields,
        W_0 .. W_k, at the same values 1, 2, ... of λ).  What is read from a batch does not depend on
        what it holds: the N/D reconstructed from its values is unique, and a value of λ at which a
        node divided by zero is skipped by every reader.  Not for the check of a root (one value, where
        a pole decides: :func:`lambda_components` builds that batch itself)."""
        key = (id(base), lam, tuple(xs))
        batch = self.batches.get(key)
        if batch is None:
            batch = self.batches[key] = LambdaBatch(base, lam, xs, shared, differ)
        return batch

    def forget_batches(self) -> None:
        """Drop the λ batches (their node values) once a case is decided."""
        self.batches.clear()

    def forget_symbolic(self) -> None:
        """Drop every symbolic point (a case stopped by a size bound leaves its points behind)."""
        self.symbolic.clear()

    def fixed_point(self, seed: int, index: int, fixed) -> tuple:
        """(the :class:`FixedPoint` of these arguments, its GF(p) memo), created once."""
        key = (seed, index, tuple(sorted((fixed or {}).items())))
        hit = self.fixed.get(key)
        if hit is None:
            hit = self.fixed[key] = (FixedPoint(seed, index, fixed=dict(fixed or {})), IdMemo())
        return hit


#: the values of λ of a first reconstruction (and 3 more to check it), doubled while it fails: the
#: reconstructed N/D and so the gcd and its roots do not depend on it (unique when deg N + deg D is
#: small enough for the points, MCA Thm 5.16; a wrong fit fails the 3 checks but with probability
#: about deg/p each).  3D rigid body: every reconstruction has deg N + deg D <= 9, 16 values were
#: always used, 8 suffice in most calls (11 values instead of 19)
FIRST_LAMBDA_VALUES = 8


def lambda_gcd(fn, lam: sympy.Symbol, fixed: Dict[str, Fraction], seed: int, differ,
               coordinate_points: int = 2, store: Optional[PointStore] = None, kind: str = "") -> Optional[list]:
    """The gcd (mod p) of the numerators of the entries of fn, as rational functions of the
    single unknown ``lam`` at random coordinate points with the other unknowns ``fixed``;
    ``[]`` when every entry vanishes there, None when undecided (singular samples, degree
    beyond ``MAX_LAMBDA_DEGREE``, functions that GF(p) cannot evaluate).

    Each entry is evaluated in GF(p) at many values of λ and reconstructed as N/D by
    :func:`~flatcli.kernel.unipoly.rational_function_reconstruction` (checked at three extra values).
    Its roots are the values of λ for which fn vanishes at these coordinate points: a
    superset (equal with high probability) of those for which it vanishes identically.

    ``kind`` names the condition (e.g. "{I^(2), dt} integrable"): a reconstruction starts with as
    many values as the last one of its kind in the family needed (every walk over a batch
    dispatches each node of the DAG once, whatever the batch's length: the integrability residuals
    of the 3D rigid body need 16 values, and 8 first cost a second walk).  The reconstructed N/D,
    and so the gcd, do not depend on it (unique once deg N + deg D < the values used)."""
    g: list = []
    store = store or PointStore()
    first = max(FIRST_LAMBDA_VALUES, store.lambda_values.get(kind, 0)) if kind else FIRST_LAMBDA_VALUES
    for index in range(coordinate_points):
        base, shared = store.fixed_point(purpose_seed(seed, "reduction.conditions"), 1000 + index, fixed)
        xs: List[int] = []
        cols: Optional[List[List[int]]] = None
        x = 0
        need = first
        while True:
            while len(xs) < need + 3:
                want = need + 3 - len(xs)
                if x + want > 4 * MAX_LAMBDA_DEGREE + 64:
                    return None
                batch = store.lambda_batch(base, lam, range(x + 1, x + 1 + want), shared, differ)
                x += want
                for j, xv in enumerate(batch.xs):
                    try:
                        vals = [v.v for v in fn(BatchPoint(batch, j))]
                    except (SingularPoint, ZeroDivisionError):
                        continue
                    except NotExact:
                        return None
                    if j in batch.bad:
                        continue
                    if cols is None:
                        cols = [[] for _ in vals]
                    if len(vals) != len(cols):
                        return None
                    xs.append(xv)
                    for c, v in zip(cols, vals):
                        c.append(v)
            nums = []
            for c in cols:
                if not any(c):
                    continue
                rec = unipoly.rational_function_reconstruction(xs[:need], c[:need])
                if rec is None or any(unipoly.evaluate(rec[0], xv) != cv * unipoly.evaluate(rec[1], xv) % PRIME
                                      for xv, cv in zip(xs[need:], c[need:])):
                    nums = None
                    break
                nums.append(rec[0])
            if nums is not None:
                if kind:
                    store.lambda_values[kind] = need
                break
            if need >= MAX_LAMBDA_DEGREE:
                return None
            need = min(2 * need, MAX_LAMBDA_DEGREE)
        for N in nums:
            g = N if not g else unipoly.gcd(g, N)
            if unipoly.degree(g) == 0:
                return g
    return g


def lambda_components(fn, lam: sympy.Symbol, fixed: Dict[str, Fraction], fixed2: Optional[Dict[str, Fraction]],
                      seed: int, differ, store: Optional[PointStore] = None,
                      kind: str = "") -> Optional[List[sympy.Rational]]:
    """The rational values c of the single unknown ``lam`` for which fn vanishes identically
    (for generic values of the other unknowns), from GF(p) values only; None if undecided.

    The roots of :func:`lambda_gcd` at random values ``fixed`` of the other unknowns (a superset of
    the constant roots for generic values: none is lost), each the image of a small rational c
    (Wang's rational reconstruction); c is then checked at random values of everything.  A root
    that moves with the other unknowns (λ = φ(parameters)) fails that check and leaves the
    question undecided.  ``fixed2`` (other random values of the other unknowns, None when there
    is none) is not read: the roots there had to be the same residues, which the check at random
    values of everything already requires of each (3D rigid body: half of the GF(p) walks of a
    condition with a root)."""
    store = store or PointStore()
    g = lambda_gcd(fn, lam, fixed, seed, differ, store=store, kind=kind)
    if g is None or not g:
        return None
    rts = unipoly.roots(g, seed)
    if rts is None:
        return None
    out = []
    for r in rts:
        c = rational_reconstruction(r)
        if c is None:
            return None
        # c must make fn vanish at random values of everything (the other unknowns too)
        for index in range(2):
            point, shared = store.fixed_point(purpose_seed(seed, "reduction.conditions"), 2000 + index, {})
            batch = LambdaBatch(point, lam, [r], shared, differ)   # its own: any pole met there decides (None)
            try:
                vals = [v.v for v in fn(BatchPoint(batch, 0))]
            except (SingularPoint, ZeroDivisionError, NotExact):
                return None
            if batch.bad or any(vals):
                return None
        out.append(sympy.Rational(c.numerator, c.denominator))
    return out


class PointPool:
    """Symbolic points shared by every sampled quantity of one case (their caches too)."""

    def __init__(self, unknowns, seed, fixed: Optional[Dict[str, Fraction]] = None,
                 store: Optional[PointStore] = None):
        self.unknowns = tuple(unknowns)
        self.seed = seed
        self.fixed = fixed
        self.store = store or PointStore()
        self._points: Dict[int, SymbolicPoint] = {}

    def get(self, i: int) -> SymbolicPoint:
        """The symbolic point of index ``i`` (seeded for the reduction's conditions; from the store)."""
        sp = self._points.get(i)
        if sp is None:
            sp = self.store.symbolic_point(self.unknowns, purpose_seed(self.seed, "reduction.conditions"), i,
                                           self.fixed)
            self._points[i] = sp
        return sp


class SpecializedPool:
    """The points of ``full`` (a pool with every unknown of the case symbolic) read with the unknowns
    ``values`` substituted: the values of :class:`PointPool` ``(lam, fixed=values)`` at the same
    coordinates (a node's value is a rational function of the unknowns; substituted and reduced, it is
    the one computed with them fixed: the same field elements, so the same spans), from the symbolic
    points that the conditions with every unknown symbolic read afterwards when the ones at fixed
    values do not decide (3D rigid body: the pivot minors of V^(3) at k1 = 0, k2 = k3 were evaluated
    at 16 points twice).  A value whose denominator vanishes there is a singular point (skipped)."""

    def __init__(self, full: PointPool, lam, values: Dict[str, Fraction]):
        self.full, self.unknowns, self.fixed = full, tuple(lam), values
        self.F = frac_field(list(self.unknowns), QQ)[0]
        self.ring = self.F.ring
        names = [u.name for u in full.unknowns]
        self._keep = [names.index(u.name) for u in self.unknowns]
        self._subst = [(j, QQ(values[n].numerator, values[n].denominator)) for j, n in enumerate(names)
                       if j not in self._keep]

    def get(self, i: int) -> "_SpecializedPoint":
        """The full pool's point ``i``, read with the values substituted."""
        return _SpecializedPoint(self, self.full.get(i))

    def _poly(self, f):
        out: Dict[tuple, object] = {}
        keep, subst = self._keep, self._subst
        for mon, c in f.items():
            for j, a in subst:
                if mon[j]:
                    c = c * a ** mon[j]
            m = tuple(mon[j] for j in keep)
            out[m] = out.get(m, 0) + c
        return self.ring.from_dict({m: c for m, c in out.items() if c})

    def specialize(self, v):
        """The field element ``v`` of Q(every unknown) with the values substituted (ZeroDivisionError
        where its denominator vanishes)."""
        den = self._poly(v.denom)
        if not den:
            raise ZeroDivisionError("a denominator vanishes at the fixed values")
        return self.F(self._poly(v.numer)) / self.F(den)


class _SpecializedPoint:
    """A point of a :class:`SpecializedPool` (``F``, ``fe`` of a :class:`SymbolicPoint`)."""

    def __init__(self, pool: SpecializedPool, sp: SymbolicPoint):
        self.pool, self.sp, self.F = pool, sp, pool.F

    def fe(self, e):
        """The value of e in the field Q(the pool's unknowns)."""
        return self.pool.specialize(self.sp.fe(e))


class RowSpace:
    """Reduced row echelon basis (over Q) of polynomials viewed as vectors over monomials.

    Graded order, highest monomials eliminated first: the basis is canonical
    (independent of the points that produced the polynomials once their span
    is complete) and contains the lowest-degree polynomials of the span.
    """

    def __init__(self, gens):
        self.gens = tuple(gens)
        self.rows: Dict[tuple, Dict[tuple, object]] = {}   # leading monomial -> row

    @staticmethod
    def _key(m):
        return (sum(m), m)

    def add(self, p) -> bool:
        """Reduce the polynomial ``p`` against the basis and add it if it is new; whether it was independent."""
        v = {mon: c for mon, c in p.items() if c}
        for lead in sorted(self.rows, key=self._key, reverse=True):
            c = v.get(lead)
            if c:
                for mon, rc in self.rows[lead].items():
                    nv = v.get(mon, 0) - c * rc
                    if nv:
                        v[mon] = nv
                    else:
                        v.pop(mon, None)
        if not v:
            return False
        lead = max(v, key=self._key)
        lc = v[lead]
        v = {mon: c / lc for mon, c in v.items()}
        for other, row in self.rows.items():
            c = row.get(lead)
            if c:
                subtract_scaled(row, c, v)
        self.rows[lead] = v
        return True

    def lowest_degree(self) -> int:
        """The total degree of the lowest leading monomial (-1 for the empty basis)."""
        return min((sum(m) for m in self.rows), default=-1)

    def polys(self) -> List[sympy.Poly]:
        """The basis as sympy polynomials over Q, lowest leading monomial first."""
        out = []
        for lead in sorted(self.rows, key=self._key):
            row = self.rows[lead]
            out.append(sympy.Poly.from_dict({m: QQ(c) for m, c in row.items()}, *self.gens, domain=QQ)
                       if self.gens else sympy.Poly(row.get((), 0), sympy.Dummy(), domain=QQ))
        return out


#: the factoring solver reads a partial span (or its saturation's basis) for an inconsistency
#: proof only when its lowest polynomial has at most this total degree (3D rigid body: at degree
#: 3-4 it factored partial spans for seconds each)
INCONSISTENCY_DEGREE = 2


def sample_span(pool: PointPool, fn, min_points: int = 3, max_points: int = 16,
                inconsistent=None) -> Optional[List[sympy.Poly]]:
    """The span of the polynomials fn(point) over random coordinate points (λ symbolic).

    Points are added until two consecutive ones add nothing.  None if no point is regular.

    ``inconsistent(polys)``, if given, is asked after every point that enlarged the span: True
    means the polynomials of the span so far have no common solution (an exact proof by the
    caller, e.g. :meth:`~.cases.CaseConditions.no_solution`: a unit saturation ideal, or every
    branch of :meth:`Solver.components` ending in a nonzero constant); the span is then
    returned at once.  This is exact, not a heuristic: the span read at more points
    contains the span read so far, so its solutions are among those of the partial span, and
    there are none (Rathinam-Sluis 1995 §3: the conditions must hold at every point).
    """
    space = RowSpace(pool.unknowns)
    used = stable = 0
    i = 0
    while used < max_points and i < 3 * max_points:
        deadline.check()            # a safe point of the job's time budget (every point)
        sp = pool.get(i)
        i += 1
        try:
            polys = fn(sp)
        except (SingularPoint, ZeroDivisionError, NotExact):
            continue
        used += 1
        grew = False
        for q in polys:
            if space.add(q):
                grew = True
        stable = 0 if grew else stable + 1
        if used >= min_points and stable >= 2:
            break
        if grew and inconsistent is not None:
            if inconsistent(space.polys()):
                break
    if used == 0:
        return None
    return space.polys()


def field_solve_residual(B, C, Q):
    """Residual of the row C modulo the rows B (field elements), pivot columns Q.

    Returns (residual entries outside Q, det of B_Q) or raises ZeroDivisionError
    when B_Q is singular at this point (:class:`~.points.QLambdaSizeLimit` where a step in
    Q(unknowns) would exceed ``MAX_QLAMBDA_TERM_PAIRS``).
    """
    r = len(B)
    M = [list(B[i][c] for c in Q) for i in range(r)]
    # solve alpha * M = C_Q  <=>  M^T alpha^T = C_Q^T, by Gaussian elimination
    A = [[M[j][i] for j in range(r)] + [C[Q[i]]] for i in range(r)]
    det = A[0][0].field(1) if r else None
    for col in range(r):
        piv = next((i for i in range(col, r) if A[i][col] != 0), None)
        if piv is None:
            raise ZeroDivisionError("singular pivot minor")
        if piv != col:
            A[col], A[piv] = A[piv], A[col]
            det = -det
        p = A[col][col]
        check_term_pairs(max(field_term_pairs(x, p) for x in A[col] + [det]), "an elimination step")
        det = det * p
        A[col] = [x / p for x in A[col]]
        for i in range(r):
            if i != col and A[i][col] != 0:
                f = A[i][col]
                check_term_pairs(max(field_term_pairs(f, b) for b in A[col]), "an elimination step")
                A[i] = [a - f * b for a, b in zip(A[i], A[col])]
    alpha = [A[i][r] for i in range(r)]
    res = []
    for j in range(len(C)):
        if j in Q:
            continue
        v = C[j]
        for i in range(r):
            check_term_pairs(field_term_pairs(alpha[i], B[i][j]), "a residual")
            v = v - alpha[i] * B[i][j]
        res.append(v)
    return res, det
