"""The Smith decomposition of P(F) on values: Ore polynomials over K[d/dt] whose coefficients are
their truncated Taylor series of dual numbers in GF(p) along a generic trajectory.

A coefficient a ∈ K (a function on the jet space) is represented at a seeded point ζ of the
oracle by the series [a(ζ), (Da)(ζ)/1!, (D²a)(ζ)/2!, ...] of dual numbers (value and exact
gradient with respect to the jet coordinates), computed by :class:`flatcli.kernel.series.SeriesEval`
from the model's equations (no symbolic derivative is ever built).  d/dt acts as the derivative of
the series (one coefficient is lost: the series records how many of its terms are exact), so the
Ore product (Lévine 2011, eq. (21)), the Euclidean divisions and the Smith (Jacobson) reduction of
Appendix A run on these values; a zero test is the value at ζ (Schwartz-Zippel: a non-zero function
vanishes at the random point with probability ≤ deg/p).  The reduction is the one of
:func:`flatcli.kernel.ore_smith.smith` (least degree, then a constant leading coefficient, then the
column preference), so the expression swell of the symbolic coefficients after a change of
coordinates (the sizes grow, the values do not) never occurs.

What it gives (Lévine 2011 §4, eq. (22)-(25)): the degrees of the Smith form of P(F)
(hyper-regularity) and, at ζ, the variational flat output ω = Q̃₀ dz as covectors on the jet
coordinates together with dω (exact gradients of the coefficients), so that the integrability of
W_0 = span_K ω (dω ≡ 0 mod ω, Frobenius) is decided at the seeded points.
"""
from __future__ import annotations

from dataclasses import dataclass
from math import comb
from typing import Dict, List, Optional, Sequence, Tuple

import sympy

from .packed_echelon import rref_mod
from ..model import split_jet
from .generic import PRIME, SingularPoint, kernel_from_echelon
from .packed_series import PackedOps, PSer
from .series import NoSeries, SeriesEval

Ser = PSer               # exact Taylor coefficients t^0 .. t^(len-1), each a dual number (packed)
Poly = List[Ser]          # Σ a_k D^k (no trailing zero coefficient)


class Exhausted(NoSeries):
    """A series ran out of exact terms (more derivatives than the truncation allows)."""


class ValueRing:
    """K[d/dt] on series of dual numbers at one point (module docstring); GF(p) only.  A coefficient is a
    :class:`flatcli.kernel.packed_series.PSer` (values listed, gradients packed in one integer)."""

    def __init__(self, N: int):
        self.N = N
        self.p = PRIME
        self.work = 0           # dual-number products so far (a deterministic measure of the cost)
        self.ops = PackedOps(N)

    # -- coefficients ------------------------------------------------------------------
    def const(self, v: int, length: int) -> Ser:
        """The series of the constant ``v`` (exact to any order: ``length`` terms)."""
        return self.ops.const(v, length)

    def from_list(self, s: Sequence[Sequence[int]]) -> Ser:
        """The coefficient of a series given as a list of dual numbers [value, g_1, …, g_N]."""
        return self.ops.from_list(s)

    def to_list(self, a: Ser) -> List[List[int]]:
        """The coefficient as a list of dual numbers."""
        return self.ops.to_list(a)

    def is_zero(self, a: Ser) -> bool:
        """The value at the point is zero (the generic zero test)."""
        if not a:
            raise Exhausted("a coefficient has no exact term left")
        return a.v[0] == 0

    def is_const(self, a: Ser) -> bool:
        """No gradient and no higher Taylor term: a constant (a preference of the pivot choice only)."""
        return not a.g and not any(a.v[1:])

    def add(self, a: Ser, b: Ser, sign: int = 1) -> Ser:
        """a + sign·b, term by term (exact to the shorter length)."""
        return self.ops.add(a, b, sign)

    def mul(self, a: Ser, b: Ser) -> Ser:
        """The Cauchy product of the series, products of dual numbers (exact to the shorter length)."""
        T = min(len(a), len(b))
        self.work += T * (T + 1) // 2
        return self.ops.mul(a, b)

    def scal(self, c: int, a: Ser) -> Ser:
        """c·a for an integer c."""
        return self.ops.scal(c, a)

    def inv(self, a: Ser) -> Ser:
        """1/a (SingularPoint when a vanishes at the point)."""
        p = self.p
        v = a.v[0]
        if v == 0:
            raise SingularPoint("division by a coefficient that vanishes at the point")
        return self.ops.inv(a, pow(v, p - 2, p))

    def deriv(self, a: Ser) -> Ser:
        """D a: the series shifted (times k); one exact term fewer."""
        return self.ops.deriv(a)

    def deriv_k(self, a: Ser, k: int) -> Ser:
        """D^k a (k exact terms fewer)."""
        for _ in range(k):
            a = self.deriv(a)
        return a

    # -- polynomials -------------------------------------------------------------------
    def trim(self, cs: Poly) -> Poly:
        """The polynomial without its trailing coefficients that vanish at the point."""
        cs = list(cs)
        while cs and self.is_zero(cs[-1]):
            cs.pop()
        return cs

    def padd(self, a: Poly, b: Poly, sign: int = 1) -> Poly:
        """a + sign·b for polynomials (trimmed)."""
        out = []
        for k in range(max(len(a), len(b))):
            if k >= len(b):
                out.append(a[k])
            elif k >= len(a):
                out.append(self.scal(sign, b[k]))
            else:
                out.append(self.add(a[k], b[k], sign))
        return self.trim(out)

    def pmul(self, a: Poly, b: Poly) -> Poly:
        """(Σ a_i D^i)(Σ b_j D^j) = Σ C(i,l) a_i (D^(i−l) b_j) D^(j+l) (Lévine 2011, eq. (21))."""
        if not a or not b:
            return []
        out: List[Optional[Ser]] = [None] * (len(a) + len(b) - 1)
        for j, bj in enumerate(b):
            ders = [bj]
            for _ in range(len(a) - 1):
                ders.append(self.deriv(ders[-1]))
            for i, ai in enumerate(a):
                if self.is_zero(ai) and self.is_const(ai):
                    continue
                for l in range(i + 1):
                    t = self.mul(ai, ders[i - l])
                    c = comb(i, l)
                    if c != 1:
                        t = self.scal(c, t)
                    out[j + l] = t if out[j + l] is None else self.add(out[j + l], t)
        n = min(len(a[0]), len(b[0]))
        return self.trim([x if x is not None else self.const(0, n) for x in out])

    def monomial(self, c: Ser, k: int) -> Poly:
        """The monomial c·D^k."""
        return [self.const(0, len(c)) for _ in range(k)] + [c]

    def divmod(self, a: Poly, b: Poly, left: bool) -> Tuple[Poly, Poly]:
        """left: a = b·q + r; else a = q·b + r (deg r < deg b), the leading terms cancelled exactly."""
        if not b:
            raise ZeroDivisionError("division by the zero polynomial")
        db = len(b) - 1
        ilb = self.inv(b[-1])
        q: Poly = []
        r = a
        guard = 0
        while r and len(r) - 1 >= db:
            guard += 1
            if guard > 4 * (len(a) + 2):
                raise Exhausted("Euclidean division does not terminate")
            k = len(r) - 1 - db
            c = self.mul(r[-1], ilb)
            t = self.monomial(c, k)
            step = self.pmul(b, t) if left else self.pmul(t, b)
            cs = [self.add(x, step[i], -1) if i < len(step) else x for i, x in enumerate(r)]
            r = self.trim(cs[: len(r) - 1])
            q = self.padd(q, t)
        return q, r


@dataclass
class ValueSmith:
    """The outcome of the reduction at one point: the Smith diagonal degrees and the rows of U⁻¹."""
    degrees: List[int]                  # degrees of the nonzero diagonal entries
    rank: int
    right: list                         # the right actions (kind, i, j, poly)

    @property
    def hyper_regular(self) -> bool:
        """Every diagonal entry of degree 0 (Lévine 2011, Prop. 3; the caller compares the rank with p)."""
        return all(d == 0 for d in self.degrees)


def _cost(R: ValueRing, x: Poly, pref: int) -> tuple:
    return (len(x) - 1, 0 if R.is_const(x[-1]) else 1, pref)


def value_smith(R: ValueRing, A: List[List[Poly]], column_preference: Optional[Sequence[int]] = None,
                max_steps: int = 2000) -> ValueSmith:
    """V·A·U = (Δ, 0) on values (the algorithm of :func:`flatcli.kernel.ore_smith.smith`, Lévine 2011
    Appendix A): an entry of least degree as pivot, its row cleared by right divisions (column
    actions, recorded), its column by left divisions (row actions, not recorded: ω needs U only)."""
    W = [[list(x) for x in row] for row in A]
    p, q = len(W), len(W[0]) if W else 0
    colid = list(range(q))
    pref = {j: (q - 1 - j if column_preference is None else column_preference[j]) for j in range(q)}
    right: list = []

    def do_right(kind, i, j=-1, poly=None):
        for r in W:
            if kind == "swap":
                r[i], r[j] = r[j], r[i]
            elif kind == "scale":
                r[i] = R.pmul(r[i], poly)
            elif r[j]:
                r[i] = R.padd(r[i], R.pmul(r[j], poly))
        right.append((kind, i, j, poly))
        if kind == "swap":
            colid[i], colid[j] = colid[j], colid[i]

    def do_left_add(i, j, poly):
        W[i] = [R.padd(x, R.pmul(poly, y)) if y else x for x, y in zip(W[i], W[j])]

    degrees: List[int] = []
    steps = 0
    t = 0
    while t < min(p, q):
        best = None
        for i in range(t, p):
            for j in range(t, q):
                if W[i][j]:
                    c = _cost(R, W[i][j], pref[colid[j]]) + (i,)
                    if best is None or c < best[0]:
                        best = (c, i, j)
        if best is None:
            break
        _, i0, j0 = best
        if i0 != t:
            W[t], W[i0] = W[i0], W[t]
        if j0 != t:
            do_right("swap", t, j0)
        while True:
            steps += 1
            if steps > max_steps:
                raise Exhausted("the reduction did not terminate")
            piv = W[t][t]
            changed = False
            order = sorted((_cost(R, W[t][j], pref[colid[j]]), j) for j in range(t + 1, q) if W[t][j])
            rest, unit = [], None
            for _, j in order:
                qq, r = R.divmod(W[t][j], piv, left=True)
                if qq:
                    do_right("add", j, t, R.padd([], qq, -1))
                if r:
                    if len(r) == 1 and len(piv) > 1:
                        unit = j
                        break
                    rest.append((_cost(R, r, pref[colid[j]]), j))
            if unit is not None or rest:
                do_right("swap", t, unit if unit is not None else min(rest)[1])
                changed = True
            if not changed:
                rest, unit = [], None
                order = sorted((_cost(R, W[i][t], 0), i) for i in range(t + 1, p) if W[i][t])
                for _, i in order:
                    qq, r = R.divmod(W[i][t], piv, left=False)
                    if qq:
                        do_left_add(i, t, R.padd([], qq, -1))
                    if r:
                        if len(r) == 1 and len(piv) > 1:
                            unit = i
                            break
                        rest.append((_cost(R, r, 0), i))
                if unit is not None or rest:
                    k = unit if unit is not None else min(rest)[1]
                    W[t], W[k] = W[k], W[t]
                    changed = True
            if not changed:
                break
        piv = W[t][t]
        if len(piv) == 1:
            do_right("scale", t, -1, [R.inv(piv[0])])
        degrees.append(len(W[t][t]) - 1)
        t += 1
    return ValueSmith(degrees, len(degrees), right)


def inverse_rows(R: ValueRing, right: list, n: int, rows: Sequence[int], length: int) -> List[List[Poly]]:
    """The given rows of U⁻¹ = E_k⁻¹ ... E_1⁻¹ (as :func:`flatcli.kernel.ore.right_product_inverse_rows`)."""
    one = [R.const(1, length)]
    X = [[one if c == r else [] for c in range(n)] for r in range(n)]
    for kind, i, j, poly in right:
        if kind == "swap":
            X[i], X[j] = X[j], X[i]
        elif kind == "scale":
            inv = [R.inv(poly[0])]
            X[i] = [R.pmul(inv, x) if x else x for x in X[i]]
        else:                           # col_i += col_j·p  ⇒  row_j −= p·row_i in U⁻¹
            X[j] = [R.padd(x, R.pmul(poly, y), -1) if y else x for x, y in zip(X[j], X[i])]
    return [X[r] for r in rows]


@dataclass
class PointOmega:
    """ω and dω at one point: ``omega[i]`` the covector of ω_i on the jet coordinates, ``domega[i]``
    the 2-form dω_i as pairs (dc, dζ) of covectors with dω_i = Σ dc ∧ dζ."""
    omega: List[List[int]]
    domega: List[List[Tuple[List[int], List[int]]]]
    degrees: List[int]
    work: int = 0                       # the ring's dual-number products (deterministic cost)


def input_jet_depth(system, exprs: Sequence[sympy.Expr]) -> int:
    """Highest input derivative order (above the input itself) among the symbols of ``exprs``."""
    bases = {split_jet(u)[0]: split_jet(u)[1] for u in system.inputs}
    depth = 0
    for e in exprs:
        for c in sympy.sympify(e).free_symbols:
            b, k = split_jet(c)
            if c not in system.states and b in bases:
                depth = max(depth, k - bases[b])
    return depth


class PointSeries:
    """P(F) on series at one point and truncation (what :func:`omega_at_point` evaluates before the
    reduction; independent of the column preference, so the decompositions tried at the same point
    share it): ``A`` the entries of P(F), :meth:`variables` the series of the variables (on demand)."""

    def __init__(self, system, point, variables: Sequence[sympy.Symbol], P: List[List[List[sympy.Expr]]],
                 order: int):
        flat = [c for row in P for e in row for c in e]
        depth = order + input_jet_depth(system, flat)
        self.ev = ev = SeriesEval(system, point, order, depth)
        self.N, self.T = ev.N, ev.T
        self.env = ev.trajectory()
        self.memo: Dict = {}
        self._variables = list(variables)
        self._zs: Optional[List[Ser]] = None
        R = ValueRing(ev.N)
        self.A: List[List[Poly]] = [[R.trim([R.from_list(self.ser(c)) for c in e]) for e in row] for row in P]

    def ser(self, e) -> Ser:
        """The series of an expression of the jet space along the trajectory."""
        e = sympy.sympify(e)
        if e == 0:
            return [[0] * (self.N + 1) for _ in range(self.T)]
        return self.ev.evaluate(e, self.env, self.memo)

    def variables(self) -> List[Ser]:
        """The series of the variables z_j (their t^k coefficient's dual part: the gradient of D^k z_j / k!)."""
        if self._zs is None:
            ev, env = self.ev, self.env
            self._zs = [env[z] if z in env else ev.input_series(z) if ev.is_input_jet(z) else self.ser(z)
                        for z in self._variables]
        return self._zs


def omega_at_point(system, point, variables: Sequence[sympy.Symbol], P: List[List[List[sympy.Expr]]],
                   order: int, column_preference: Optional[Sequence[int]] = None,
                   series: Optional[PointSeries] = None) -> PointOmega:
    """The value-based Smith reduction of P(F) (entries given by their symbolic coefficient lists) at
    ``point`` with series of ``order`` + 1 terms, and ω = Q̃₀ dz, dω there (Lévine 2011, eq. (22)-(25)).
    ``column_preference`` as in :func:`value_smith` (another decomposition: another basis ω of the same
    module); ``series``: the :class:`PointSeries` of the same arguments when already evaluated.
    Raises NoSeries / Exhausted (truncation too short) / SingularPoint."""
    if series is None:
        series = PointSeries(system, point, variables, P, order)
    R = ValueRing(series.N)
    A = series.A
    p, q = len(A), len(A[0])
    red = value_smith(R, A, column_preference)
    if red.rank < p or not red.hyper_regular:
        return PointOmega([], [], red.degrees, R.work)
    Q = inverse_rows(R, red.right, q, list(range(p, q)), series.T)
    # d(z_j^(k)): the gradient of D^k z_j = k!·(dual part of the t^k coefficient of z_j's series)
    zs = series.variables()
    fact = [1]
    for k in range(1, series.T):
        fact.append(fact[-1] * k % PRIME)
    omega, domega = [], []
    for row in Q:
        w = [0] * R.N
        terms = []
        for j, poly in enumerate(row):
            for k, c in enumerate(poly):
                if k >= len(zs[j]):
                    raise Exhausted("a jet of a variable beyond the truncation")
                if not c:
                    raise Exhausted("a coefficient of ω has no exact term left")
                dz = [g * fact[k] % PRIME for g in zs[j][k][1:]]
                v = c.v[0]
                w = [(a + v * b) % PRIME for a, b in zip(w, dz)]
                if not R.ops.gradient_zero(c, 0):
                    terms.append((R.ops.gradient(c, 0), dz))
        omega.append(w)
        domega.append(terms)
    return PointOmega(omega, domega, red.degrees, R.work)


def _kernel(rows: List[List[int]], N: int) -> Tuple[int, List[List[int]]]:
    """(rank, basis of the right kernel) of a matrix over GF(p)."""
    rref, pivots = rref_mod([list(r) for r in rows], N, PRIME)
    return len(pivots), kernel_from_echelon(rref, pivots, N, modulus=PRIME)


def integrable_at(pw: PointOmega) -> Optional[bool]:
    """Whether dω_i vanishes on ker ω at the point for every i (Frobenius: W_0 = span ω integrable);
    None when ω has not full rank there."""
    if not pw.omega:
        return None
    N = len(pw.omega[0])
    rank, K = _kernel(pw.omega, N)
    if rank < len(pw.omega):
        return None
    p = PRIME
    for terms in pw.domega:
        acc: Dict[Tuple[int, int], int] = {}
        for g, h in terms:
            gK = [sum(a * b for a, b in zip(g, v)) % p for v in K]
            hK = [sum(a * b for a, b in zip(h, v)) % p for v in K]
            nzg = [(a, x) for a, x in enumerate(gK) if x]
            nzh = [(b, y) for b, y in enumerate(hK) if y]
            for a, x in nzg:
                for b, y in nzh:
                    if a < b:
                        acc[(a, b)] = (acc.get((a, b), 0) + x * y) % p
                    elif b < a:
                        acc[(b, a)] = (acc.get((b, a), 0) - x * y) % p
        if any(acc.values()):
            return False
    return True
