"""Real quadratic forms at real points: exact or certified definiteness.

A real line through a point of a surface has, at second order, a direction w with
Q(w, w) = 0 for every quadratic form Q of the surface's second fundamental form (one per
normal).  If some real combination Σ c_k Q_k is definite, no real w ≠ 0 exists.  This
module decides such sign questions *rigorously*: never with floating point alone.

**Numbers.**  A value is an exact :class:`fractions.Fraction` or an ``mpmath.iv`` interval
that encloses the true real value (outward rounding).  Signs of exact values are exact; the
sign of an interval is *certified* only when 0 is not in it (:func:`sign` raises
:class:`Uncertain` otherwise).  The linear algebra below is written once for both kinds:
pivots are chosen among entries with a certified nonzero sign, so every computed interval
encloses the corresponding exact quantity of the true matrix.

**Real points** (:class:`RealPoint`).  :mod:`flatcli.kernel.generic` evaluates at *generic*
points, where cos q, sin q is a rational point of the unit circle independent of the
rational value of q, and exp q an independent positive rational.  That is sound for zero
and rank questions (Schwartz-Zippel) but not for signs: (q, cos q, sin q) with independent
values is not a real point when q also appears outside the trigonometric functions.  A
:class:`RealPoint` is a genuine real point:

* *exact* when every symbol is used in one way only across the expressions: only
  rationally (its value is the point's rational), only inside sin/cos/tan of integer
  combinations (the point's rational point of the unit circle is (cos θ, sin θ) of a real
  angle θ, which is the symbol's value), or only inside exp/sinh/cosh/tanh of integer
  combinations (the point's positive rational e is exp(log e)).  The values are then
  computed here, exactly, from :meth:`GenericPoint.value`, :meth:`~GenericPoint.circle` and
  :meth:`~GenericPoint.exp` (not by ``evaluate_exact``, whose generic conventions may
  legitimately change: the real-point argument is made here);
* otherwise *interval*: every symbol takes the point's rational value and every
  function (exp, log, sqrt and rational powers, trigonometric and hyperbolic functions)
  is enclosed with ``mpmath.iv`` at :data:`PRECISION` bits (then 4·PRECISION if a sign
  was uncertain).

**Quadratic forms.**  :func:`definite_sign` decides definiteness by an LDLᵀ factorization
without pivoting (Sylvester's criterion in product form: the k-th leading principal minor is
d_1···d_k), :func:`leading_principal_minors` computes the minors directly (fraction-free),
:func:`normal_forms` / :func:`kernel_forms` build the forms of a parametrized surface
u ↦ f(u) (ν·f_uu for the normals ν of im f_u) and of an implicit one F(p) = 0
(Kᵀ F_pp K with K a basis of ker F_p), and :func:`definite_combination` searches a definite
combination: every form alone, seeded random small-integer combinations, and a combination
proposed by floating-point maximization of the smallest eigenvalue; *every* candidate is
verified exactly (or with certified intervals).  Not finding a definite combination proves
nothing: several forms can have no common real zero without any definite combination.
"""
from __future__ import annotations

import contextlib
import random
from dataclasses import dataclass
from fractions import Fraction
from typing import Dict, Iterator, List, Optional, Sequence, Tuple, Union

import mpmath
import sympy
from mpmath import iv

from .generic import GenericPoint, NotExact, SingularPoint, trig_from_unit

PRECISION = 192          # bits of the interval evaluation (a second try uses 4x)
RANDOM_COMBINATIONS = 8  # seeded random integer combinations tried after the single forms
GUIDED_ITERATIONS = 60   # supergradient steps of the floating-point proposal

Value = Union[Fraction, "mpmath.ctx_iv.ivmpf"]
Matrix = List[List[Value]]


class Uncertain(ArithmeticError):
    """An interval contains 0 where a certified sign was needed (message says where)."""


class RankDeficient(ArithmeticError):
    """The matrix has (exactly) lower rank than required."""


# ----------------------------------------------------------------------------
# numbers


def is_exact(v: Value) -> bool:
    """Whether ``v`` is an exact rational value (Fraction or int), not an interval."""
    return isinstance(v, (Fraction, int))


def sign(v: Value, what: str = "a value") -> int:
    """The sign of ``v``: exact for a Fraction, certified for an interval (else Uncertain)."""
    if is_exact(v):
        return (v > 0) - (v < 0)
    if 0 in v:
        raise Uncertain(f"{what}: the interval {format_value(v)} contains 0")
    return 1 if v.a > 0 else -1


def nonzero(v: Value) -> Optional[bool]:
    """True / False when decided (exact, or an interval without 0 / equal to [0, 0]), None if unknown."""
    if is_exact(v):
        return v != 0
    if 0 not in v:
        return True
    if v.a == 0 and v.b == 0:
        return False
    return None


def magnitude(v: Value):
    """|v| (the midpoint's, for an interval): only used to choose among certified pivots of one
    matrix (all exact or all intervals)."""
    return abs(Fraction(v)) if is_exact(v) else abs(_endpoint(v.mid, 0))


def _endpoint(v, which: int) -> "mpmath.mpf":
    """The lower (0) or upper (1) end of an interval as an mpf."""
    return mpmath.mpf(v._mpi_[which])


def to_interval(v: Value):
    """``v`` as an mpmath interval (exact rationals enclosed exactly; intervals unchanged)."""
    if is_exact(v):
        v = Fraction(v)
        return iv.mpf(v.numerator) / iv.mpf(v.denominator)
    return v


def lift(mat: Sequence[Sequence[Value]], interval: bool) -> Matrix:
    """The matrix with every entry an interval when ``interval`` (mpmath.iv does not mix with
    Fraction), else unchanged."""
    if not interval:
        return [list(r) for r in mat]
    return [[to_interval(x) for x in r] for r in mat]


def any_interval(*mats: Sequence[Sequence[Value]]) -> bool:
    """Whether some entry of the matrices is an interval (not exact)."""
    return any(not is_exact(x) for M in mats for r in M for x in r)


def format_value(v: Value, digits: int = 12) -> str:
    """Exact rationals as ``p/q``; intervals as ``[lo, hi]`` (display only, ``digits`` digits)."""
    if is_exact(v):
        return str(Fraction(v))
    return f"[{mpmath.nstr(_endpoint(v, 0), digits)}, {mpmath.nstr(_endpoint(v, 1), digits)}]"


@contextlib.contextmanager
def precision(bits: int) -> Iterator[None]:
    """``mpmath.iv`` at ``bits`` bits inside the block (the context's precision is restored)."""
    old = iv.prec
    iv.prec = bits
    try:
        yield
    finally:
        iv.prec = old


# ----------------------------------------------------------------------------
# real points


_TRIG = (sympy.sin, sympy.cos, sympy.tan)
_HYPERBOLIC = (sympy.exp, sympy.sinh, sympy.cosh, sympy.tanh)


def _integer_linear(arg: sympy.Expr) -> bool:
    """arg = Σ k_i q_i (integer k_i, symbols q_i), plus a multiple of pi/2 for trig arguments."""
    for term, coeff in arg.as_coefficients_dict().items():
        if term.is_Symbol and coeff.is_Integer:
            continue
        if term == 1 or term.is_number:
            continue
        return False
    return True


def symbol_uses(exprs: Sequence[sympy.Expr]) -> Dict[sympy.Symbol, set]:
    """How each symbol occurs: ``value`` (rationally or under any other function),
    ``angle`` (only in sin/cos/tan of an integer combination), ``exp`` (only in
    exp/sinh/cosh/tanh of an integer combination)."""
    uses: Dict[sympy.Symbol, set] = {}
    seen: set = set()

    def walk(e: sympy.Expr, ctx: str) -> None:
        if (e, ctx) in seen:
            return
        seen.add((e, ctx))
        if e.is_Symbol:
            uses.setdefault(e, set()).add(ctx)
            return
        if isinstance(e, _TRIG) or isinstance(e, _HYPERBOLIC):
            arg = e.args[0]
            kind = "angle" if isinstance(e, _TRIG) else "exp"
            if _integer_linear(arg):
                for s in arg.free_symbols:
                    uses.setdefault(s, set()).add(kind)
                return
            walk(arg, "value")
            return
        for a in e.args:
            walk(a, "value")

    for ex in exprs:
        walk(sympy.sympify(ex), "value")
    return uses


def consistent_uses(exprs: Sequence[sympy.Expr]) -> bool:
    """Every symbol is used in one way only: the generic point's exact values are a real point."""
    return all(len(kinds) == 1 for kinds in symbol_uses(exprs).values())


class RealPoint:
    """The values of ``exprs`` at a real point built from the generic point ``point``
    (module docstring): exact where the uses are consistent and every value is rational,
    else intervals at the point's rational coordinates.  All expressions are evaluated
    together (``values``, aligned with ``exprs``), so they belong to one and the same real
    point.  Raises SingularPoint (a pole, a log of a non-positive number), Uncertain (an
    interval too wide for a sign the evaluation needs) or NotExact (a function without an
    enclosure).  Interval values must be further computed with under ``precision(self.bits)``
    (mpmath.iv rounds to the context's precision)."""

    def __init__(self, point: GenericPoint, exprs: Sequence[sympy.Expr], bits: int = PRECISION):
        self.point = point
        self.bits = bits
        exprs = [sympy.sympify(e) for e in exprs]
        self.uses = symbol_uses(exprs)
        self.exact = all(len(k) == 1 for k in self.uses.values())
        self._memo: dict = {}
        self.values: List[Value] = []
        if self.exact:
            try:
                self.values = [self._exact(e) for e in exprs]
            except NotExact:
                self.exact = False
                self._memo = {}
        if not self.exact:
            with precision(bits):
                self.values = [self._interval(e) for e in exprs]

    def record(self, also: Sequence[sympy.Symbol] = ()) -> Dict[str, object]:
        """The point for a report: exact rationals as strings, sorted by name (``also``: further
        coordinates of the point that the expressions do not use, with their rational values)."""
        coords: Dict[str, str] = {}
        circle: Dict[str, List[str]] = {}
        exps: Dict[str, str] = {}
        for s in also:
            if s not in self.uses:
                coords[s.name] = str(self.point.value(s))
        for s in sorted(self.uses, key=lambda t: t.name):
            kinds = self.uses[s]
            if self.exact and kinds == {"angle"}:
                c, sn = self.point.circle(s)
                circle[s.name] = [str(c), str(sn)]
            elif self.exact and kinds == {"exp"}:
                exps[s.name] = str(self.point.exp(s))
            else:
                coords[s.name] = str(self.point.value(s))
        out: Dict[str, object] = {"coordinates": dict(sorted(coords.items())),
                                  "evaluation": "exact (rational arithmetic)" if self.exact else
                                  f"interval arithmetic (mpmath.iv, {self.bits} bits) at the rational coordinates"}
        if circle:
            out["unit_circle"] = circle
            out["unit_circle_meaning"] = "(cos q, sin q) of the real angle q, for symbols used only as angles"
        if exps:
            out["exp_values"] = exps
            out["exp_values_meaning"] = "exp(q) for symbols used only in exponentials (q = log of the value)"
        return out

    # -- exact evaluation (consistent uses only)

    def _exact(self, e: sympy.Expr) -> Fraction:
        hit = self._memo.get(e)
        if hit is not None:
            return hit
        v = self._exact_node(e)
        self._memo[e] = v
        return v

    def _exact_node(self, e: sympy.Expr) -> Fraction:
        if e.is_Rational:
            return Fraction(int(e.p), int(e.q))
        if e.is_Symbol:
            return self.point.value(e)
        if e.is_Add:
            return sum((self._exact(a) for a in e.args), Fraction(0))
        if e.is_Mul:
            out = Fraction(1)
            for a in e.args:
                out *= self._exact(a)
            return out
        if e.is_Pow and e.args[1].is_Integer:
            b, k = self._exact(e.args[0]), int(e.args[1])
            if b == 0 and k < 0:
                raise SingularPoint(f"division by zero in {e}")
            return b ** k
        if isinstance(e, _TRIG):
            return trig_from_unit(e, *self._unit(e.args[0]))
        if isinstance(e, _HYPERBOLIC):
            ep = self._exp(e.args[0])
            if isinstance(e, sympy.exp):
                return ep
            em = 1 / ep
            return {sympy.sinh: (ep - em) / 2, sympy.cosh: (ep + em) / 2}.get(type(e), (ep - em) / (ep + em))
        if isinstance(e, sympy.Abs):
            return abs(self._exact(e.args[0]))
        if isinstance(e, sympy.sign):
            v = self._exact(e.args[0])
            return Fraction((v > 0) - (v < 0))
        raise NotExact(f"{type(e).__name__} is not evaluated exactly at a real point")

    def _unit(self, arg: sympy.Expr) -> Tuple[Fraction, Fraction]:
        """(cos arg, sin arg) for arg = Σ k_i q_i + j·pi/2 (integers k_i, j), from the circle points."""
        c, s = Fraction(1), Fraction(0)
        for term, coeff in arg.as_coefficients_dict().items():
            if term.is_Symbol and coeff.is_Integer:
                ct, st = self.point.circle(term)
                k = int(coeff)
                zc, zs = Fraction(1), Fraction(0)
                for _ in range(abs(k)):
                    zc, zs = zc * ct - zs * st, zc * st + zs * ct
                if k < 0:
                    zs = -zs
            elif term.is_number and (term * coeff / (sympy.pi / 2)).is_Integer:
                zc, zs = ((1, 0), (0, 1), (-1, 0), (0, -1))[int(term * coeff / (sympy.pi / 2)) % 4]
            else:
                raise NotExact(f"trigonometric argument {arg}")
            c, s = c * zc - s * zs, c * zs + s * zc
        return c, s

    def _exp(self, arg: sympy.Expr) -> Fraction:
        """exp(arg) for arg = Σ k_i q_i (integers k_i), from the positive rationals exp(q_i)."""
        out = Fraction(1)
        for term, coeff in arg.as_coefficients_dict().items():
            if not (term.is_Symbol and coeff.is_Integer):
                raise NotExact(f"exp({arg})")
            out *= self.point.exp(term) ** int(coeff)
        return out

    # -- interval evaluation at the rational coordinates

    def _interval(self, e: sympy.Expr):
        hit = self._memo.get(e)
        if hit is not None:
            return hit
        v = self._interval_node(e)
        if not (mpmath.isfinite(_endpoint(v, 0)) and mpmath.isfinite(_endpoint(v, 1))):
            raise Uncertain(f"no finite enclosure of {e}")
        self._memo[e] = v
        return v

    def _interval_node(self, e: sympy.Expr):
        if e.is_Rational:
            return iv.mpf(int(e.p)) / iv.mpf(int(e.q))
        if e.is_Float:
            return to_interval(Fraction(str(e)))
        if e.is_Symbol:
            return to_interval(self.point.value(e))
        if e == sympy.pi:
            return iv.pi
        if e == sympy.E:
            return iv.e
        if e.is_Add:
            acc = iv.mpf(0)
            for a in e.args:
                acc = acc + self._interval(a)
            return acc
        if e.is_Mul:
            acc = iv.mpf(1)
            for a in e.args:
                acc = acc * self._interval(a)
            return acc
        if e.is_Pow:
            return self._power(e)
        if isinstance(e, sympy.exp):
            return iv.exp(self._interval(e.args[0]))
        if isinstance(e, sympy.log) and len(e.args) == 1:
            x = self._interval(e.args[0])
            if sign(x, f"the argument of {e}") <= 0:
                raise SingularPoint(f"log of a non-positive number in {e}")
            return iv.log(x)
        if isinstance(e, _TRIG):
            x = self._interval(e.args[0])
            if isinstance(e, sympy.sin):
                return iv.sin(x)
            if isinstance(e, sympy.cos):
                return iv.cos(x)
            c = iv.cos(x)
            sign(c, f"cos in {e}")
            return iv.sin(x) / c
        if isinstance(e, (sympy.sinh, sympy.cosh, sympy.tanh)):
            ep = iv.exp(self._interval(e.args[0]))
            em = 1 / ep
            if isinstance(e, sympy.sinh):
                return (ep - em) / 2
            if isinstance(e, sympy.cosh):
                return (ep + em) / 2
            return (ep - em) / (ep + em)
        if isinstance(e, sympy.Abs):
            x = self._interval(e.args[0])
            return x if sign(x, f"the argument of {e}") > 0 else -x
        if isinstance(e, sympy.sign):
            return iv.mpf(sign(self._interval(e.args[0]), f"the argument of {e}"))
        raise NotExact(f"{type(e).__name__} has no interval enclosure here")

    def _power(self, e: sympy.Expr):
        b, x = e.args
        if b == sympy.E:
            return iv.exp(self._interval(x))
        base = self._interval(b)
        if x.is_Integer:
            k = int(x)
            if k < 0 and sign(base, f"the base of {e}") == 0:
                raise SingularPoint(f"division by zero in {e}")
            return base ** k if k >= 0 else 1 / (base ** (-k))
        if x.is_Rational:
            p, q = int(x.p), int(x.q)
            s = sign(base, f"the base of {e}")
            if s == 0:
                raise Uncertain(f"root of an interval around 0 in {e}")
            if s < 0 and q % 2 == 0:
                raise SingularPoint(f"even root of a negative number in {e}")
            root = iv.exp(iv.log(base if s > 0 else -base) / q)
            if s < 0:
                root = -root
            return root ** p if p >= 0 else 1 / (root ** (-p))
        s = sign(base, f"the base of {e}")
        if s <= 0:
            raise SingularPoint(f"power of a non-positive base in {e}")
        return iv.exp(self._interval(x) * iv.log(base))


# ----------------------------------------------------------------------------
# linear algebra with certified pivots


def _pivot_row(rows: Matrix, col: int, candidates: Sequence[int]) -> Tuple[Optional[int], bool]:
    """(row of the largest certified-nonzero entry of column ``col`` among ``candidates``,
    whether some entry was undecided)."""
    best, undecided = None, False
    for i in candidates:
        nz = nonzero(rows[i][col])
        if nz is None:
            undecided = True
        elif nz and best is None:
            best = i
            if is_exact(rows[i][col]):
                break                     # exact: the first nonzero entry (natural choice of rows)
        elif nz and magnitude(rows[i][col]) > magnitude(rows[best][col]):
            best = i                      # intervals: the largest entry (narrowest quotients)
    return best, undecided


def independent_rows(mat: Matrix) -> List[int]:
    """Rows R (one per column, in column order) with mat[R, :] invertible, certified.

    Raises Uncertain if the rank cannot be certified, or :class:`RankDeficient` if it is
    certainly below the number of columns."""
    rows = [list(r) for r in mat]
    ncols = len(rows[0]) if rows else 0
    free = list(range(len(rows)))
    chosen: List[int] = []
    for c in range(ncols):
        best, undecided = _pivot_row(rows, c, free)
        if best is None:
            if undecided:
                raise Uncertain(f"column {c + 1}: no entry with a certified nonzero sign")
            raise RankDeficient(f"rank < {ncols}")
        chosen.append(best)
        free.remove(best)
        piv = rows[best][c]
        for i in free:
            if nonzero(rows[i][c]) is not False:
                f = rows[i][c] / piv
                rows[i] = [a - f * b for a, b in zip(rows[i], rows[best])]
    return chosen


def solve_square(A: Matrix, B: Matrix) -> Matrix:
    """X with A X = B (A square, invertible with certified pivots; Gauss-Jordan)."""
    n = len(A)
    aug = [list(A[i]) + list(B[i]) for i in range(n)]
    for c in range(n):
        best, undecided = _pivot_row(aug, c, range(c, n))
        if best is None:
            raise Uncertain("singular pivot") if undecided else RankDeficient("singular matrix")
        aug[c], aug[best] = aug[best], aug[c]
        piv = aug[c][c]
        aug[c] = [x / piv for x in aug[c]]
        for i in range(n):
            if i != c and nonzero(aug[i][c]) is not False:
                f = aug[i][c]
                aug[i] = [a - f * b for a, b in zip(aug[i], aug[c])]
    return [row[n:] for row in aug]


# ----------------------------------------------------------------------------
# the quadratic forms of a surface


def normal_forms(fu: Matrix, fuu: Sequence[Matrix]) -> Tuple[List[int], List[Matrix]]:
    """Second fundamental forms of the parametrized surface u ↦ f(u) at a point.

    ``fu``: the n×m Jacobian (rank m, certified); ``fuu[i]``: the m×m Hessian of f_i.  With
    rows R of f_u chosen invertible, the normals are ν_i = e_i - (f_u[i,:] f_u[R,:]^{-1}) on R
    (i ∉ R: a basis of the left kernel of f_u), and the forms are
    Q_i = ν_i·f_uu = f_uu[i] - Σ_r (f_u[i,:] f_u[R,:]^{-1})_r f_uu[R_r].
    Returns (R, [Q_i for i ∉ R in order])."""
    interval = any_interval(fu, *fuu)
    fu = lift(fu, interval)
    fuu = [lift(H, interval) for H in fuu]
    n, m = len(fu), len(fu[0])
    R = independent_rows(fu)
    others = [i for i in range(n) if i not in R]
    # M = f_u[others,:] FR^{-1}, as M^T = FR^{-T} f_u[others,:]^T
    FRt = [[fu[R[j]][i] for j in range(m)] for i in range(m)]
    rhs = [[fu[o][i] for o in others] for i in range(m)]
    Mt = solve_square(FRt, rhs) if others else []
    one = to_interval(Fraction(1)) if interval else Fraction(1)
    forms = []
    for k, i in enumerate(others):
        forms.append(_combine([fuu[i]] + [fuu[r] for r in R], [one] + [-Mt[j][k] for j in range(m)]))
    return R, forms


def kernel_forms(jac: Matrix, hessians: Sequence[Matrix]) -> Tuple[List[int], List[Matrix]]:
    """Forms of the implicit surface F(p) = 0 at a point: Kᵀ H_i K with K a basis of
    ker F_p (``jac``: k×n of rank k, certified; ``hessians[i]``: n×n Hessian of F_i).
    K has the free columns' unit vectors with the pivot columns P solved:
    K_j = e_j - F_P^{-1} F_p[:, j] on P.  Returns (free columns, forms)."""
    interval = any_interval(jac, *hessians)
    jac = lift(jac, interval)
    hessians = [lift(H, interval) for H in hessians]
    k, n = len(jac), len(jac[0])
    cols = independent_rows([[jac[i][j] for i in range(k)] for j in range(n)])
    free = [j for j in range(n) if j not in cols]
    FP = [[jac[i][c] for c in cols] for i in range(k)]
    rhs = [[jac[i][j] for j in free] for i in range(k)]
    X = solve_square(FP, rhs) if free else []
    zero, one = (to_interval(Fraction(0)), to_interval(Fraction(1))) if interval else (Fraction(0), Fraction(1))
    K: Matrix = [[zero] * len(free) for _ in range(n)]
    for t, j in enumerate(free):
        K[j][t] = one
        for s, c in enumerate(cols):
            K[c][t] = -X[s][t]
    forms = []
    for H in hessians:
        HK = [[_dot([H[a][b] for b in range(n)], [K[b][t] for b in range(n)], zero) for t in range(len(free))]
              for a in range(n)]
        forms.append([[_dot([K[a][s] for a in range(n)], [HK[a][t] for a in range(n)], zero)
                       for t in range(len(free))] for s in range(len(free))])
    return free, forms


def _dot(xs: Sequence[Value], ys: Sequence[Value], zero: Value) -> Value:
    acc = zero
    for x, y in zip(xs, ys):
        if is_exact(x) and x == 0 or is_exact(y) and y == 0:
            continue
        acc = acc + x * y
    return acc


def _combine(forms: Sequence[Matrix], coeffs: Sequence[Value]) -> Matrix:
    """Σ c_k Q_k (lifted to intervals when a form or a coefficient is one)."""
    interval = any_interval(*forms) or any(not is_exact(c) for c in coeffs)
    forms = [lift(Q, interval) for Q in forms]
    coeffs = [to_interval(c) if interval else c for c in coeffs]
    m = len(forms[0])
    zero = to_interval(Fraction(0)) if interval else Fraction(0)
    out: Matrix = [[zero] * m for _ in range(m)]
    for Q, c in zip(forms, coeffs):
        if is_exact(c) and c == 0:
            continue
        for i in range(m):
            for j in range(m):
                out[i][j] = out[i][j] + c * Q[i][j]
    return out


# ----------------------------------------------------------------------------
# definiteness


def ldl_pivots(A: Matrix) -> Tuple[List[Value], bool]:
    """The pivots d_1, d_2, ... of A = L D Lᵀ without pivoting, and whether the factorization
    ran to the end (it stops after the first pivot that is zero or of uncertain sign)."""
    m = len(A)
    S = [list(r) for r in A]
    pivots: List[Value] = []
    for i in range(m):
        d = S[i][i]
        pivots.append(d)
        if nonzero(d) is not True:
            return pivots, False
        for r in range(i + 1, m):
            f = S[r][i] / d
            for c in range(i + 1, m):
                S[r][c] = S[r][c] - f * S[i][c]
    return pivots, True


def definite_sign(A: Matrix) -> Tuple[int, List[Value]]:
    """(+1, pivots) if A is positive definite, (-1, pivots) if negative definite (certified
    for intervals, exact for rationals), else (0, pivots computed).  A is symmetric; an
    LDLᵀ factorization without pivoting exists with all d_i > 0 iff A is positive definite
    (Sylvester: the leading principal minors d_1···d_k are all positive)."""
    pivots, complete = ldl_pivots(A)
    if not complete or not pivots:
        return 0, pivots
    try:
        signs = [sign(d) for d in pivots]
    except Uncertain:
        return 0, pivots
    if all(s == signs[0] for s in signs):
        return signs[0], pivots
    return 0, pivots


def leading_principal_minors(A: Sequence[Sequence[Fraction]]) -> List[Fraction]:
    """det A[:k, :k] for k = 1..m, exactly (Bareiss fraction-free elimination on rationals)."""
    m = len(A)
    M = [[Fraction(x) for x in row] for row in A]
    out: List[Fraction] = []
    prev = Fraction(1)
    for k in range(m):
        # det of the leading (k+1)-block = M[k][k] after k Bareiss steps without pivoting;
        # a zero pivot forces a direct determinant for this and the following minors
        if M[k][k] == 0:
            return out + [_det([row[:j + 1] for row in A[:j + 1]]) for j in range(k, m)]
        out.append(M[k][k])
        for i in range(k + 1, m):
            for j in range(k + 1, m):
                M[i][j] = (M[i][j] * M[k][k] - M[i][k] * M[k][j]) / prev
        prev = M[k][k]
    return out


def _det(A: Sequence[Sequence[Fraction]]) -> Fraction:
    M = [[Fraction(x) for x in row] for row in A]
    n = len(M)
    det = Fraction(1)
    for c in range(n):
        r = next((i for i in range(c, n) if M[i][c] != 0), None)
        if r is None:
            return Fraction(0)
        if r != c:
            M[c], M[r] = M[r], M[c]
            det = -det
        det *= M[c][c]
        for i in range(c + 1, n):
            f = M[i][c] / M[c][c]
            M[i] = [a - f * b for a, b in zip(M[i], M[c])]
    return det


@dataclass(frozen=True)
class Combination:
    """A definite combination Σ c_k Q_k of the forms (``sign`` +1: positive definite)."""
    coefficients: Tuple[Fraction, ...]
    sign: int
    form: Tuple[Tuple[Value, ...], ...]
    pivots: Tuple[Value, ...]
    found_by: str

    def to_dict(self) -> Dict[str, object]:
        """The combination for the report: coefficients, which definiteness, the form and its LDLᵀ pivots."""
        return {"coefficients": [str(c) for c in self.coefficients],
                "definite": "positive" if self.sign > 0 else "negative",
                "form": [[format_value(x) for x in row] for row in self.form],
                "ldl_pivots": [format_value(d) for d in self.pivots],
                "found_by": self.found_by}


def definite_combination(forms: Sequence[Matrix], seed: int = 0,
                         random_tries: int = RANDOM_COMBINATIONS) -> Optional[Combination]:
    """A definite real combination of ``forms`` (m×m symmetric, exact or interval), or None.

    Tried in order: each form alone, ``random_tries`` seeded random combinations with
    coefficients in {-3, ..., 3}, and one combination proposed by floating point
    (maximize the smallest eigenvalue of Σ c_k Q_k over |c| = 1) and rounded to rationals.
    Every candidate is verified by :func:`definite_sign`.  None proves nothing."""
    k = len(forms)
    if k == 0 or not forms[0]:
        return None
    candidates: List[Tuple[Tuple[Fraction, ...], str]] = []
    for i in range(k):
        candidates.append((tuple(Fraction(int(i == j)) for j in range(k)), f"normal {i + 1} alone"))
    if k > 1:
        rng = random.Random(f"definite:{seed}:{k}:{len(forms[0])}")
        for t in range(random_tries):
            c = tuple(Fraction(rng.randint(-3, 3)) for _ in range(k))
            if any(c):
                candidates.append((c, "seeded random combination"))
    for c, how in candidates:
        found = _check_candidate(forms, c, how)
        if found is not None:
            return found
    if k > 1:
        for c in _guided_candidates(forms):
            found = _check_candidate(forms, c, "floating-point proposal (max of the smallest eigenvalue), "
                                               "rounded and verified")
            if found is not None:
                return found
    return None


def _check_candidate(forms, c, how) -> Optional[Combination]:
    A = _combine(forms, c)
    s, pivots = definite_sign(A)
    if s == 0:
        return None
    return Combination(tuple(c), s, tuple(tuple(r) for r in A), tuple(pivots), how)


def _as_float_matrix(Q: Matrix):
    return mpmath.matrix([[mpmath.mpf(x.numerator) / x.denominator if is_exact(x) else _endpoint(x.mid, 0)
                           for x in row] for row in Q])


def _guided_candidates(forms: Sequence[Matrix]) -> List[Tuple[Fraction, ...]]:
    """Rational roundings of the c maximizing λ_min(Σ c_k Q_k / |Q_k|) on the unit sphere
    (projected supergradient ascent: λ_min is concave in c).  Proposals only."""
    with mpmath.workdps(30):
        mats = [_as_float_matrix(Q) for Q in forms]
        norms = [mpmath.mnorm(M, "f") or mpmath.mpf(1) for M in mats]
        mats = [M / nrm for M, nrm in zip(mats, norms)]
        k = len(mats)

        def lam_min(c):
            A = sum((ci * M for ci, M in zip(c[1:], mats[1:])), c[0] * mats[0])
            E, V = mpmath.eigsy(A)
            i = min(range(len(E)), key=lambda j: E[j])
            return E[i], V[:, i]

        best_c, best_val = None, None
        for start in range(k):
            c = [mpmath.mpf(int(j == start)) for j in range(k)]
            for t in range(1, GUIDED_ITERATIONS + 1):
                val, v = lam_min(c)
                if best_val is None or val > best_val:
                    best_c, best_val = list(c), val
                g = [(v.T * M * v)[0] for M in mats]
                c = [ci + gi / mpmath.sqrt(t) for ci, gi in zip(c, g)]
                nrm = mpmath.sqrt(sum(ci ** 2 for ci in c))
                c = [ci / nrm for ci in c]
        if best_val is None or best_val <= 0:
            return []
        out = []
        for den in (10, 1000, 10 ** 6):
            r = tuple(Fraction(str(mpmath.nstr(ci / nrm_, 20))).limit_denominator(den)
                      for ci, nrm_ in zip(best_c, norms))
            if any(r) and r not in out:
                out.append(r)
        return out
