"""Ore polynomials and matrices over K[d/dt]; Smith (Jacobson) decomposition.

K is the differential field of a system: sympy expressions in its jet
coordinates, with the total derivative ``a -> ȧ`` as derivation (for an
explicit system :class:`flatcli.kernel.jets.TotalDerivative`).  An element of
K[d/dt] is ``Σ a_k (d/dt)^k`` with the coefficients written on the left; the
product follows the commutation rule ``(d/dt)·a = a·(d/dt) + ȧ``, i.e.
(Antritter–Lévine 2008, eq. 21)

    (a D^i)(b D^j) = Σ_l C(i, l) a b^(i-l) D^(j+l).

Every decision "is this coefficient zero" (degrees, pivots, remainders) is
taken by the generic oracle (:class:`flatcli.kernel.generic.GenericOracle`);
a coefficient the oracle declares zero is replaced by an exact 0.  Coefficients
are normalised with ``sympy.cancel`` only to keep them small, never to decide.

The Smith decomposition (Lévine 2011, Appendix A) diagonalises a matrix by
elementary left and right actions, which are kept as a list; U = E1 E2 ... and
U⁻¹ = ... E2⁻¹ E1⁻¹ (and likewise for V) are rebuilt from the actions.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from math import comb
from typing import Callable, Dict, Iterable, List, Optional, Sequence, Tuple

import sympy

from . import deadline
from .generic import GenericOracle
from .opcount import ops
from .ore_cancel import cancel, pythagoras_reduced

ZERO = sympy.Integer(0)
ONE = sympy.Integer(1)
_DISPLAY_D = sympy.Symbol("D", commutative=False)     # d/dt in displayed operators (kept on the right)


def _reduce_pythagoras(poly_expr: sympy.Expr, s: sympy.Expr, c: sympy.Expr) -> sympy.Expr:
    """Rewrite s^k (k ≥ 2) as s^(k-2)·(1 - c²) until the expression is linear in s = sin(a)."""
    S, C = sympy.Dummy("S"), sympy.Dummy("C")
    e = sympy.expand(poly_expr.xreplace({s: S, c: C}))
    for _ in range(64):
        pows = [p for p in e.atoms(sympy.Pow) if p.base == S and p.exp.is_Integer and p.exp >= 2]
        if not pows:
            break
        e = sympy.expand(e.xreplace({p: S ** (p.exp - 2) * (1 - C ** 2) for p in pows}))
    return e.xreplace({S: s, C: c})


def _pythagoras(poly_expr: sympy.Expr, angles: Sequence[sympy.Expr]) -> sympy.Expr:
    """:func:`_reduce_pythagoras` for each angle in turn: in Q[generators] where that gives the same
    expression (:func:`flatcli.kernel.ore_cancel.pythagoras_reduced`), else by ``expand``."""
    out = pythagoras_reduced(poly_expr, angles)
    if out is not None:
        return out
    for a in angles:
        poly_expr = _reduce_pythagoras(poly_expr, sympy.sin(a), sympy.cos(a))
    return poly_expr


NORMALIZE_LIMIT = 250       # larger coefficients are left as they are (cancel's cost explodes)
EXPANSION_LIMIT = 400       # ... and so are those whose expanded numerator would have more terms than this


def expansion_terms(e: sympy.Expr, cap: int = 10 ** 6) -> int:
    """An upper estimate of the number of terms of ``expand(e)`` (capped): Σ over sums, Π over
    products, powers of sums by the multinomial count; other subexpressions count 1 (atoms of the
    cancellation)."""
    if e.is_Add:
        return min(cap, sum(expansion_terms(a, cap) for a in e.args))
    if e.is_Mul:
        out = 1
        for a in e.args:
            out = min(cap, out * expansion_terms(a, cap))
        return out
    if e.is_Pow and e.exp.is_Integer:
        t, k = expansion_terms(e.base, cap), abs(int(e.exp))
        return min(cap, comb(t + k - 1, k)) if t > 1 else 1
    return 1


def normalize_light(expr) -> sympy.Expr:
    """:func:`normalize`, except that a coefficient whose expanded numerator would exceed
    ``EXPANSION_LIMIT`` terms is left as it is (for P(F) of a rewritten model, where ``cancel`` of
    ∂f/∂x can take seconds per entry)."""
    e = sympy.sympify(expr)
    if e.is_Atom or expansion_terms(e) > EXPANSION_LIMIT:
        return e
    return normalize(e)


_NORMAL: Dict[sympy.Expr, sympy.Expr] = {}


def normalize(expr) -> sympy.Expr:
    """Cheap size reduction of a coefficient (cosmetic: never used to decide zero-ness).

    tan is written sin/cos; ``cancel`` (sin and cos as independent generators), then, where sin(a)² occurs,
    numerator and denominator are reduced modulo sin² + cos² = 1 (made linear in
    sin(a)) and cancelled again.

    Memoised (a pure function of the expression; the Smith decomposition hands the same
    coefficient over again and again: products, remainders, the zero tests' cleaning), and
    its result is recorded as its own normal form (``cancel`` of a cancelled quotient
    returns it).  Bounded memo: cleared when it holds 100000 entries.
    """
    e = sympy.sympify(expr)
    if e.is_Atom:
        return e
    if ops(e) > NORMALIZE_LIMIT:      # cancel is pathological on large expressions
        return e
    hit = _NORMAL.get(e)
    if hit is None:
        if len(_NORMAL) > 100000:
            _NORMAL.clear()
        hit = _NORMAL[e] = _normal_form(e)
        _NORMAL.setdefault(hit, hit)
    return hit


def _normal_form(e: sympy.Expr) -> sympy.Expr:
    """:func:`normalize` of a non-atomic expression of at most ``NORMALIZE_LIMIT`` operations."""
    if e.has(sympy.tan):
        e = e.replace(sympy.tan, lambda a: sympy.sin(a) / sympy.cos(a))
    try:
        e = cancel(e)
    except (sympy.PolynomialError, TypeError, ValueError):  # pragma: no cover - defensive
        return e
    sq = {p.base.args[0] for p in e.atoms(sympy.Pow)
          if isinstance(p.base, sympy.sin) and p.exp.is_Integer and abs(p.exp) >= 2}
    if not sq:
        return e
    num, den = sympy.fraction(e)
    angles = sorted(sq, key=sympy.default_sort_key)
    try:
        num, den = (_pythagoras(x, angles) for x in (num, den))
        out = cancel(num / den)
    except (sympy.PolynomialError, TypeError, ValueError):  # pragma: no cover - defensive
        return e
    return out if ops(out) <= ops(e) else e


class OreError(ArithmeticError):
    """An operation that is undefined (division by zero, non-invertible scale...)."""


class TooLarge(OreError):
    """An expansion was abandoned because an entry exceeded the size limit."""


class BudgetExhausted(TooLarge):
    """The total symbolic work of a test exceeded its :class:`WorkBudget` (``timed``: its
    CPU-time part)."""

    def __init__(self, message: str, timed: bool = False):
        super().__init__(message)
        self.timed = timed


CANCEL_WEIGHT = 40      # work units of one operation of a coefficient that ``normalize`` cancels (measured)


class WorkBudget:
    """A deterministic bound on the symbolic work of one test: every coefficient handed to the
    budgeted simplifier is charged its size (``ops``); past ``limit`` operations in total,
    :class:`BudgetExhausted` is raised (instead of a wall-clock limit, which would make the
    verdict depend on the machine; ``limit`` None only counts).  ``used`` is the total charged so far.

    ``seconds``: a budget of processor time as well (this process's CPU seconds, checked at every
    charge and at the callers' safe points, from :meth:`start_clock`): it only turns a run that
    would exceed the caller's timeout into an ``inconclusive`` that names the bound, never into a
    verdict.  CPU time, not wall-clock time: the load of other processes on the machine does not
    move the point where it stops (the caller's wall-clock timeout, the runner's soft deadline,
    is checked at the same safe points: :func:`flatcli.kernel.deadline.check`)."""

    def __init__(self, limit: Optional[int], seconds: Optional[float] = None):
        self.limit = limit          # None: count only
        self.used = 0
        self.seconds = seconds
        self.deadline: Optional[float] = None

    def start_clock(self) -> None:
        """Start the clock: the deadline is this process's CPU time now + ``seconds`` (nothing when
        ``seconds`` is None)."""
        if self.seconds is not None:
            self.deadline = time.process_time() + self.seconds

    def out_of_time(self, share: float = 1.0) -> bool:
        """Whether the CPU-time deadline (if any) has passed; ``share`` < 1: whether that share
        of the budget is spent."""
        if self.deadline is None:
            return False
        return time.process_time() > self.deadline - (1.0 - share) * self.seconds

    def check_clock(self) -> None:
        """BudgetExhausted past the CPU-time deadline (when the budget has a limit, as in
        :meth:`charge`): called before a step that may take long before its result is charged."""
        if self.limit is not None and self.out_of_time():
            raise BudgetExhausted(f"the time budget of {self.seconds:g} s (CPU) of the test was reached", timed=True)

    def charge(self, amount: int) -> None:
        """Charge ``amount`` operations; BudgetExhausted past ``limit`` or past the CPU-time deadline
        (a safe point of the job's time budget as well).
        """
        deadline.check()            # a safe point of the job's time budget (every charged simplification)
        self.used += amount
        if self.limit is not None and self.used > self.limit:
            raise BudgetExhausted(f"the symbolic work bound of {self.limit} operations was reached")
        self.check_clock()          # counting only (limit None): never stops

    def simplifier(self, simplify: Callable[[sympy.Expr], sympy.Expr] = None) -> Callable[[sympy.Expr], sympy.Expr]:
        """``simplify`` (default :func:`normalize`) charging each argument's size first."""
        inner = normalize if simplify is None else simplify

        def run(expr):
            e = sympy.sympify(expr)
            if not e.is_Atom:
                size = ops(e)
                # ``cancel`` (below NORMALIZE_LIMIT) costs far more per operation than the rest
                self.charge(size + (CANCEL_WEIGHT * (size + 10) if size <= NORMALIZE_LIMIT else 0))
            return inner(e)
        return run


# ---------------------------------------------------------------------------
# the ring


class OreAlgebra:
    """The Ore algebra K[d/dt] of a differential field.

    ``derivation`` maps a sympy expression to its total time derivative.
    ``oracle`` decides zero-ness.  ``simplify`` is applied to every coefficient
    produced by an operation (default :func:`normalize`).
    """

    def __init__(self, derivation: Callable[[sympy.Expr], sympy.Expr], oracle: GenericOracle,
                 simplify: Callable[[sympy.Expr], sympy.Expr] = normalize):
        self.derivation = derivation
        self.oracle = oracle
        self.simplify = simplify
        self._der: Dict[Tuple[sympy.Expr, int], sympy.Expr] = {}
        self._zero: Dict[sympy.Expr, bool] = {}
        self.max_ops: Optional[int] = None     # when set, a derivative larger than this raises TooLarge
        self.checkpoint: Optional[Callable[[], None]] = None    # called before a new derivative is computed

    # -- coefficients -------------------------------------------------------
    def derivative(self, a, k: int = 1) -> sympy.Expr:
        """k-th total derivative of the coefficient ``a`` (cached)."""
        a = sympy.sympify(a)
        if k == 0:
            return a
        if a.is_number:
            return ZERO
        key = (a, k)
        hit = self._der.get(key)
        if hit is None:
            deadline.check()
            if self.checkpoint is not None:
                self.checkpoint()
            hit = self.simplify(self.derivation(self.derivative(a, k - 1)))
            if self.max_ops is not None and ops(hit) > self.max_ops:
                raise TooLarge(f"a coefficient derivative exceeds {self.max_ops} operations")
            self._der[key] = hit
        return hit

    def coeff_is_zero(self, a) -> bool:
        """Whether the coefficient ``a`` of K is zero: exact for numbers, else the oracle's generic test (memoized)."""
        a = sympy.sympify(a)
        if a.is_number:
            return bool(a == 0) if a.is_zero is None else bool(a.is_zero)
        hit = self._zero.get(a)
        if hit is None:
            hit = self.oracle.is_zero(a)
            self._zero[a] = hit
        return hit

    def clean(self, a) -> sympy.Expr:
        """The coefficient, simplified, or exact 0 when the oracle says it vanishes."""
        a = self.simplify(sympy.sympify(a))
        return ZERO if self.coeff_is_zero(a) else a

    # -- constructors -------------------------------------------------------
    def poly(self, coeffs: Iterable) -> "OrePoly":
        """Σ coeffs[k] D^k (trailing zeros removed by the oracle)."""
        cs = [self.clean(c) for c in coeffs]
        while cs and cs[-1] == 0:
            cs.pop()
        return OrePoly(self, cs)

    def const(self, a) -> "OrePoly":
        """The constant polynomial ``a`` (degree 0 in d/dt)."""
        return self.poly([a])

    @property
    def zero(self) -> "OrePoly":
        """The zero polynomial."""
        return OrePoly(self, [])

    @property
    def one(self) -> "OrePoly":
        """The polynomial 1."""
        return OrePoly(self, [ONE])

    @property
    def D(self) -> "OrePoly":
        """The operator d/dt itself."""
        return OrePoly(self, [ZERO, ONE])

    def monomial(self, a, k: int) -> "OrePoly":
        """The monomial a·D^k."""
        return self.poly([ZERO] * k + [a])

    def lift(self, x) -> "OrePoly":
        """``x`` itself if it is an Ore polynomial, else the constant polynomial ``x``."""
        return x if isinstance(x, OrePoly) else self.const(x)

    # -- arithmetic (raw coefficient lists) ---------------------------------
    def _trim(self, cs: List[sympy.Expr]) -> List[sympy.Expr]:
        cs = list(cs)
        while cs and (cs[-1] == 0 or self.coeff_is_zero(cs[-1])):
            cs.pop()
        return cs

    def _add(self, a: Sequence, b: Sequence, sign: int = 1) -> List[sympy.Expr]:
        n = max(len(a), len(b))
        out = []
        for k in range(n):
            x = a[k] if k < len(a) else ZERO
            y = b[k] if k < len(b) else ZERO
            out.append(x + sign * y if y != 0 else x)
        return out

    def _mul(self, a: Sequence, b: Sequence) -> List[sympy.Expr]:
        """(Σ a_i D^i)(Σ b_j D^j) by eq. (21)."""
        if not a or not b:
            return []
        out: List[sympy.Expr] = [ZERO] * (len(a) + len(b) - 1)
        for i, ai in enumerate(a):
            if ai == 0:
                continue
            for j, bj in enumerate(b):
                if bj == 0:
                    continue
                for l in range(i + 1):
                    d = self.derivative(bj, i - l)
                    if d == 0:
                        continue
                    out[j + l] += comb(i, l) * ai * d
        return out

    def _finish(self, cs: Sequence) -> "OrePoly":
        return OrePoly(self, self._trim([self.simplify(c) for c in cs]))

    # -- Euclidean division -------------------------------------------------
    def divmod_left(self, a: "OrePoly", b: "OrePoly") -> Tuple["OrePoly", "OrePoly"]:
        """(q, r) with a = b·q + r and deg r < deg b  (b is a left factor)."""
        return self._divmod(a, b, left=True)

    def divmod_right(self, a: "OrePoly", b: "OrePoly") -> Tuple["OrePoly", "OrePoly"]:
        """(q, r) with a = q·b + r and deg r < deg b  (b is a right factor)."""
        return self._divmod(a, b, left=False)

    def _divmod(self, a: "OrePoly", b: "OrePoly", left: bool):
        a, b = self.lift(a), self.lift(b)
        if b.is_zero():
            raise OreError("division by the zero polynomial")
        db, lb = b.degree(), b.lc()
        q = self.zero
        r = a
        guard = 0
        while not r.is_zero() and r.degree() >= db:
            k = r.degree() - db
            guard += 1
            if guard > 4 * (a.degree() + 2):  # pragma: no cover - the degree always drops
                raise OreError("Euclidean division does not terminate (inconsistent zero tests)")
            if left:
                # b·(c D^k): leading term b_db c D^(db+k)  =>  c = r_lead / b_db
                c = self.simplify(r.lc() / lb)
                t = self.monomial(c, k)
                step = b * t
            else:
                # (c D^k)·b: leading term c b_db D^(k+db)  =>  c = r_lead / b_db
                c = self.simplify(r.lc() / lb)
                t = self.monomial(c, k)
                step = t * b
            # the leading coefficient cancels exactly: drop it before trimming
            cs = self._add(r.coeffs, step.coeffs, -1)
            cs = cs[: r.degree()]
            r = self._finish(cs)
            q = q + t
        return q, r

    # -- matrices -----------------------------------------------------------
    def matrix(self, rows: Sequence[Sequence]) -> "OreMatrix":
        """The Ore matrix of ``rows`` (entries lifted to polynomials)."""
        return OreMatrix(self, [[self.lift(x) for x in row] for row in rows])

    def identity(self, n: int) -> "OreMatrix":
        """The n×n identity matrix over K[d/dt]."""
        return OreMatrix(self, [[self.one if i == j else self.zero for j in range(n)] for i in range(n)])

    def zeros(self, p: int, q: int) -> "OreMatrix":
        """The p×q zero matrix over K[d/dt]."""
        return OreMatrix(self, [[self.zero for _ in range(q)] for _ in range(p)])


class OrePoly:
    """An element Σ a_k D^k of K[d/dt] (immutable; coefficients low degree first)."""

    __slots__ = ("ring", "coeffs")

    def __init__(self, ring: OreAlgebra, coeffs: Sequence[sympy.Expr]):
        self.ring = ring
        self.coeffs: Tuple[sympy.Expr, ...] = tuple(coeffs)

    # -- structure ----------------------------------------------------------
    def is_zero(self) -> bool:
        """Whether this is the zero polynomial (no coefficients)."""
        return not self.coeffs

    def degree(self) -> int:
        """Degree in d/dt; -1 for the zero polynomial."""
        return len(self.coeffs) - 1

    def lc(self) -> sympy.Expr:
        """The leading coefficient (OreError for the zero polynomial)."""
        if not self.coeffs:
            raise OreError("the zero polynomial has no leading coefficient")
        return self.coeffs[-1]

    def coeff(self, k: int) -> sympy.Expr:
        """The coefficient of D^k (0 outside the degree range)."""
        return self.coeffs[k] if 0 <= k < len(self.coeffs) else ZERO

    def is_unit(self) -> bool:
        """Invertible in K[d/dt]: a nonzero element of K."""
        return self.degree() == 0

    # -- arithmetic ---------------------------------------------------------
    def __add__(self, other):
        other = self.ring.lift(other)
        return self.ring._finish(self.ring._add(self.coeffs, other.coeffs))

    __radd__ = __add__

    def __sub__(self, other):
        other = self.ring.lift(other)
        return self.ring._finish(self.ring._add(self.coeffs, other.coeffs, -1))

    def __rsub__(self, other):
        return self.ring.lift(other) - self

    def __neg__(self):
        return OrePoly(self.ring, [-c for c in self.coeffs])

    def __mul__(self, other):
        other = self.ring.lift(other)
        return self.ring._finish(self.ring._mul(self.coeffs, other.coeffs))

    def __rmul__(self, other):
        return self.ring.lift(other) * self

    def __pow__(self, k: int):
        out = self.ring.one
        for _ in range(k):
            out = out * self
        return out

    def apply(self, f) -> sympy.Expr:
        """The operator applied to a function: Σ a_k f^(k)."""
        return self.ring.simplify(sum((c * self.ring.derivative(f, k) for k, c in enumerate(self.coeffs)), ZERO))

    def equals(self, other) -> bool:
        """Equality decided by the oracle."""
        return (self - other).is_zero()

    def map_coeffs(self, fn) -> "OrePoly":
        """The polynomial with ``fn`` applied to every coefficient."""
        return self.ring.poly([fn(c) for c in self.coeffs])

    def as_expr(self, D: sympy.Symbol = _DISPLAY_D) -> sympy.Expr:
        """A sympy expression Σ a_k D^k (D a commuting placeholder) for display."""
        return sum((c * D ** k for k, c in enumerate(self.coeffs)), ZERO)

    def __repr__(self) -> str:
        return f"OrePoly({sympy.sstr(self.as_expr())})"


# ---------------------------------------------------------------------------
# matrices


class OreMatrix:
    """A p×q matrix over K[d/dt] (rows of OrePoly)."""

    __slots__ = ("ring", "rows")

    def __init__(self, ring: OreAlgebra, rows: Sequence[Sequence[OrePoly]]):
        self.ring = ring
        self.rows: List[List[OrePoly]] = [list(r) for r in rows]

    @property
    def shape(self) -> Tuple[int, int]:
        """(rows, columns)."""
        return (len(self.rows), len(self.rows[0]) if self.rows else 0)

    def __getitem__(self, ij):
        i, j = ij
        return self.rows[i][j]

    def copy(self) -> "OreMatrix":
        """A copy with new row lists (the entries, immutable, are shared)."""
        return OreMatrix(self.ring, [list(r) for r in self.rows])

    def __mul__(self, other: "OreMatrix") -> "OreMatrix":
        p, q = self.shape
        q2, s = other.shape
        if q != q2:
            raise ValueError(f"shapes {self.shape} and {other.shape} do not multiply")
        R = self.ring
        out = []
        for i in range(p):
            row = []
            for j in range(s):
                acc: List[sympy.Expr] = []
                for l in range(q):
                    a, b = self.rows[i][l], other.rows[l][j]
                    if a.is_zero() or b.is_zero():
                        continue
                    acc = R._add(acc, R._mul(a.coeffs, b.coeffs))
                row.append(R._finish(acc))
            out.append(row)
        return OreMatrix(R, out)

    def __add__(self, other: "OreMatrix") -> "OreMatrix":
        return OreMatrix(self.ring, [[a + b for a, b in zip(r1, r2)] for r1, r2 in zip(self.rows, other.rows)])

    def __sub__(self, other: "OreMatrix") -> "OreMatrix":
        return OreMatrix(self.ring, [[a - b for a, b in zip(r1, r2)] for r1, r2 in zip(self.rows, other.rows)])

    def submatrix(self, rows: Sequence[int], cols: Sequence[int]) -> "OreMatrix":
        """The submatrix of the given row and column indices (in that order)."""
        return OreMatrix(self.ring, [[self.rows[i][j] for j in cols] for i in rows])

    def degree(self) -> int:
        """Largest degree of an entry (-1 for the zero matrix)."""
        return max((x.degree() for r in self.rows for x in r), default=-1)

    def is_zero(self) -> bool:
        """Whether every entry is the zero polynomial."""
        return all(x.is_zero() for r in self.rows for x in r)

    def equals(self, other: "OreMatrix") -> bool:
        """Entry-wise equality decided by the oracle."""
        if self.shape != other.shape:
            return False
        return (self - other).is_zero()

    def is_identity(self) -> bool:
        """Whether the matrix is square and equal to the identity."""
        p, q = self.shape
        return p == q and self.equals(self.ring.identity(p))

    def apply(self, fs: Sequence) -> List[sympy.Expr]:
        """The operator matrix applied to a vector of functions."""
        R = self.ring
        return [R.simplify(sum((self.rows[i][j].apply(fs[j]) for j in range(len(fs))), ZERO))
                for i in range(len(self.rows))]

    def as_sympy(self, D: sympy.Symbol = _DISPLAY_D) -> sympy.Matrix:
        """The matrix as a sympy Matrix of polynomials in the display symbol ``D`` (for the report)."""
        return sympy.Matrix([[x.as_expr(D) for x in r] for r in self.rows])

    def __repr__(self) -> str:
        return f"OreMatrix({sympy.sstr(self.as_sympy().tolist())})"


# ---------------------------------------------------------------------------
# elementary actions


@dataclass(frozen=True)
class Action:
    """An elementary unimodular action (Lévine 2011, Appendix A).

    kind "swap": exchange rows/columns i and j.
    kind "scale": left: row_i ← a·row_i; right: col_i ← col_i·a  (a ∈ K, a ≠ 0).
    kind "add": left: row_i ← row_i + p·row_j; right: col_i ← col_i + col_j·p.
    (``i`` is always the row/column that changes.)
    """
    kind: str
    i: int
    j: int = -1
    p: Optional[OrePoly] = None      # "add": the polynomial; "scale": the constant as OrePoly

    def inverse(self) -> "Action":
        """The inverse elementary action (swap: itself; add: −p; scale: 1/a) (Lévine 2011, Appendix A)."""
        if self.kind == "swap":
            return self
        if self.kind == "add":
            return Action("add", self.i, self.j, -self.p)
        R = self.p.ring
        return Action("scale", self.i, -1, R.const(R.simplify(1 / self.p.lc())))

    def matrix(self, n: int, ring: OreAlgebra, side: str) -> OreMatrix:
        """The elementary n×n matrix E with E·A (side "left") or A·E (side "right")."""
        E = ring.identity(n)
        if self.kind == "swap":
            i, j = self.i, self.j
            E.rows[i][i], E.rows[j][j] = ring.zero, ring.zero
            E.rows[i][j], E.rows[j][i] = ring.one, ring.one
        elif self.kind == "scale":
            E.rows[self.i][self.i] = self.p
        elif side == "left":
            E.rows[self.i][self.j] = self.p          # row_i += p row_j
        else:
            E.rows[self.j][self.i] = self.p          # col_i += col_j p
        return E

    def describe(self, side: str) -> str:
        """Deterministic text (canonical ``lex`` order; D = d/dt written on the right of coefficients)."""
        what = "row" if side == "left" else "col"
        if self.kind == "swap":
            return f"swap {what}s {self.i + 1},{self.j + 1}"
        if self.kind == "scale":
            return f"{what} {self.i + 1} scaled by {sympy.sstr(self.p.lc(), order='lex')}"
        text = sympy.sstr(self.p.as_expr(_DISPLAY_D), order="lex")
        if side == "left":
            return f"row {self.i + 1} += ({text})·row {self.j + 1}"
        return f"col {self.i + 1} += col {self.j + 1}·({text})"


def apply_left(A: OreMatrix, act: Action) -> None:
    """A ← E·A for the left action ``act`` (in place)."""
    if act.kind == "swap":
        A.rows[act.i], A.rows[act.j] = A.rows[act.j], A.rows[act.i]
    elif act.kind == "scale":
        A.rows[act.i] = [act.p * x for x in A.rows[act.i]]
    else:
        A.rows[act.i] = [x + act.p * y if not y.is_zero() else x
                         for x, y in zip(A.rows[act.i], A.rows[act.j])]


def apply_right(A: OreMatrix, act: Action) -> None:
    """A ← A·E for the right action ``act`` (in place)."""
    if act.kind == "swap":
        for r in A.rows:
            r[act.i], r[act.j] = r[act.j], r[act.i]
    elif act.kind == "scale":
        for r in A.rows:
            r[act.i] = r[act.i] * act.p
    else:
        for r in A.rows:
            if not r[act.j].is_zero():
                r[act.i] = r[act.i] + r[act.j] * act.p


def check_size(polys, max_ops: Optional[int], what: str = "an entry") -> None:
    """TooLarge if one of ``polys`` has coefficients of more than ``max_ops`` operations in total
    (no bound when ``max_ops`` is None).
    """
    if max_ops is None:
        return
    for x in polys:
        if sum(ops(c) for c in x.coeffs) > max_ops:
            raise TooLarge(f"{what} exceeds {max_ops} operations")


def right_product(actions: Sequence[Action], n: int, ring: OreAlgebra,
                  max_ops: Optional[int] = None) -> OreMatrix:
    """U = E1 E2 ... Ek for right actions applied in this order.

    ``max_ops``: abandon (raise :class:`TooLarge`) as soon as an entry is larger.
    """
    U = ring.identity(n)
    for a in actions:
        if max_ops is not None and a.kind == "add":       # predicted before the product is paid for
            check_size([r[a.j] for r in U.rows], max_ops)
            check_size([a.p], max_ops, "an elementary action")
            if any(_product_estimate(r[a.j], a.p) > max_ops for r in U.rows):
                raise TooLarge(f"an entry would exceed {max_ops} operations")
        apply_right(U, a)
        check_size([r[a.i] for r in U.rows], max_ops)
    return U


def _product_estimate(x: OrePoly, p: OrePoly) -> int:
    """A cheap size estimate of x·p (each D-power of x differentiates p's coefficients once more)."""
    if x.is_zero() or p.is_zero():
        return 0
    return sum(ops(c) for c in x.coeffs) + (x.degree() + 1) * sum(ops(c) for c in p.coeffs)


def right_product_inverse(actions: Sequence[Action], n: int, ring: OreAlgebra,
                          max_ops: Optional[int] = None) -> OreMatrix:
    """U⁻¹ = Ek⁻¹ ... E1⁻¹ (built as the product of the inverse actions)."""
    X = ring.identity(n)
    for a in actions:
        if max_ops is not None and a.kind != "swap":
            check_size([x for r in X.rows for x in r], max_ops)
            if a.kind == "add" and any(_product_estimate(a.p, x) > max_ops for x in X.rows[a.i]):
                raise TooLarge(f"an entry would exceed {max_ops} operations")
        apply_left(X, _inverse_on_other_side(a))        # X ← E⁻¹·X, as a row operation
    return X


def right_product_inverse_rows(actions: Sequence[Action], n: int, ring: OreAlgebra,
                               rows: Sequence[int]) -> OreMatrix:
    """Only the given rows of U⁻¹ = Ek⁻¹ ... E1⁻¹ (rows nobody needs are never built)."""
    # backward pass: which rows are needed before each action
    need = set(rows)
    needs = [None] * (len(actions) + 1)
    needs[len(actions)] = set(need)
    for k in range(len(actions) - 1, -1, -1):
        a = actions[k]
        if a.kind == "swap":
            need = {a.j if r == a.i else a.i if r == a.j else r for r in need}
        elif a.kind == "add" and a.j in need:          # row_j += (-p)·row_i
            need = need | {a.i}
        needs[k] = set(need)
    X: List[Optional[List[OrePoly]]] = [None] * n
    for r in needs[0]:
        X[r] = [ring.one if c == r else ring.zero for c in range(n)]
    for k, a in enumerate(actions):
        after = needs[k + 1]
        if a.kind == "swap":
            X[a.i], X[a.j] = X[a.j], X[a.i]
        elif a.kind == "scale":
            if a.i in after:
                inv = ring.const(ring.simplify(1 / a.p.lc()))
                X[a.i] = [inv * x for x in X[a.i]]
        elif a.j in after:
            X[a.j] = [x - a.p * y if not y.is_zero() else x for x, y in zip(X[a.j], X[a.i])]
        for r in range(n):
            if r not in after:
                X[r] = None
    return OreMatrix(ring, [X[r] for r in rows])


def left_product(actions: Sequence[Action], n: int, ring: OreAlgebra) -> OreMatrix:
    """V = Ek ... E1 for left actions applied in this order."""
    V = ring.identity(n)
    for a in actions:
        apply_left(V, a)
    return V


def left_product_inverse(actions: Sequence[Action], n: int, ring: OreAlgebra) -> OreMatrix:
    """V⁻¹ = E1⁻¹ ... Ek⁻¹ (built as the product of the inverse actions)."""
    X = ring.identity(n)
    for a in actions:
        apply_right(X, _inverse_on_other_side(a))       # X ← X·E⁻¹, as a column operation
    return X


def _inverse_on_other_side(a: Action) -> Action:
    """E⁻¹ of an action as the action of the other side that multiplies by the same matrix.

    A right "add" (col_i += col_j·p) is the matrix with entry [j][i] = p; its inverse has
    [j][i] = -p, which as a row operation is row_j ← row_j + (-p)·row_i (and symmetrically for a
    left action).  Swaps and scalings are their own transposes."""
    inv = a.inverse()
    return Action("add", inv.j, inv.i, inv.p) if inv.kind == "add" else inv
