"""Values at a random coordinate point with the unknowns λ kept symbolic (Q(λ)), and in GF(p) for
batches of values of one λ (Rathinam-Sluis 1995 §3: the conditions must vanish identically in the
coordinates and the jets of Y, so they are read at random points).
"""
from __future__ import annotations

from fractions import Fraction
from typing import Dict, List, Optional, Sequence

import sympy
from sympy import QQ
from sympy.polys.fields import field as frac_field

from ...kernel import deadline
from ...kernel.generic import (PRIME, GenericPoint, NotExact, SingularPoint, exp_value_q, point_rng, trig_from_unit,
                               unit_complex_q)
from ...kernel.modular import PHASE_DENOMINATOR, cmul, cpow, phase_terms
from ...kernel.dag_oracle import FixedPoint, IdMemo, evaluate_dag_mod, int_power_mod


#: deterministic size bounds on one operation on values with the unknowns symbolic (issue 20): the
#: pairs of terms an operation multiplies, counted before it runs -- |a|·|b| for a product a·b (and
#: for lifting a sum's term to the common denominator), |a|^k for a power, |n|^2 for factoring a
#: denominator n, each at most MAX_QLAMBDA_TERM_PAIRS; |n|·|d| for the gcd that converts n / d to
#: the field Q(unknowns) at most MAX_QLAMBDA_REDUCTION_PAIRS (sympy's heuristic gcd: 1.5 s at 5·10^6
#: pairs in eight unknowns, where a product of 10^6 pairs of 100-bit rational coefficients ran past
#: 20 s).  The bundled models and the acceptance suite reach at most 270 / 930 (3D rigid body); with
#: ``--auto-candidates`` the 2D crane's flat family 1 365 / 105 840; the planar coupled rigid bodies'
#: body-1 families (eight unknowns) reached 10^6 pairs in one product, which ran past the job's
#: timeout.  A case that reaches a bound ends ``inconclusive`` with the bound named.
MAX_QLAMBDA_TERM_PAIRS = 100_000
MAX_QLAMBDA_REDUCTION_PAIRS = 8_000_000


class QLambdaSizeLimit(Exception):
    """An operation on Q(unknowns) values would exceed :data:`MAX_QLAMBDA_TERM_PAIRS` (or, for the
    reduction of a fraction, :data:`MAX_QLAMBDA_REDUCTION_PAIRS`)."""


def check_term_pairs(pairs: int, what: str, reduction: bool = False) -> None:
    """Raise :class:`QLambdaSizeLimit` if an operation of ``pairs`` pairs of terms exceeds its bound."""
    bound, name = ((MAX_QLAMBDA_REDUCTION_PAIRS, "MAX_QLAMBDA_REDUCTION_PAIRS") if reduction
                   else (MAX_QLAMBDA_TERM_PAIRS, "MAX_QLAMBDA_TERM_PAIRS"))
    if pairs > bound:
        raise QLambdaSizeLimit(f"{what} of polynomials in the unknowns would multiply {pairs} pairs of terms, more "
                               f"than {name} = {bound} (deterministic size limit of the symbolic conditions, "
                               f"counted before the operation)")


def field_term_pairs(x, y) -> int:
    """The pairs of terms of x·y for elements of Q(unknowns) (0 for GF(p) elements)."""
    if not hasattr(x, "denom"):
        return 0
    return len(x.numer) * len(y.numer) + len(x.denom) * len(y.denom)


class _Atoms:
    """Irreducible denominators met while evaluating at one symbolic point (shared by its values)."""

    def __init__(self, ring):
        self.ring = ring
        self.polys: List = []
        self.index: Dict = {}
        self._factors: Dict = {}
        self._powers: Dict = {}
        self._products: Dict = {}

    def atom(self, f) -> int:
        """The index of the irreducible denominator ``f`` (made monic; registered on first sight)."""
        f = f.monic()
        i = self.index.get(f)
        if i is None:
            i = len(self.polys)
            self.polys.append(f)
            self.index[f] = i
        return i

    def power(self, i: int, e: int):
        """atom_i ** e (memoized)."""
        key = (i, e)
        hit = self._powers.get(key)
        if hit is None:
            hit = self.polys[i] ** e
            self._powers[key] = hit
        return hit

    def product(self, key):
        """Π atom_i^k_i for key = ((i, k_i), ...) (cached: a sum lifts its terms by few distinct
        factors, and one product of small atoms before one multiplication of the large numerator)."""
        hit = self._products.get(key)
        if hit is None:
            hit = self.ring.one
            for i, k in key:
                hit = hit * self.power(i, k)
            self._products[key] = hit
        return hit

    def factor(self, n):
        """n = c * Π atom_i^e_i."""
        hit = self._factors.get(n)
        if hit is None:
            c, facs = n.factor_list()
            d = {}
            for f, m in facs:
                lc = f.LC
                c = c * lc ** m
                i = self.atom(f)
                d[i] = d.get(i, 0) + m
            hit = (c, d)
            self._factors[n] = hit
        return hit


class LazyFrac:
    """n / Π atom_i^e_i with the denominator kept factored: sums take the lcm of the
    factored denominators, so no polynomial gcd is ever computed (the gcds of
    ``FracField`` arithmetic dominate the cost on large expression trees)."""
    __slots__ = ("n", "d", "A")

    def __init__(self, n, d, A):
        self.n = n
        self.d = d
        self.A = A

    def _lift(self, L):
        key = tuple(sorted((i, e - self.d.get(i, 0)) for i, e in L.items() if e - self.d.get(i, 0)))
        if not key:
            return self.n
        f = self.A.product(key)
        check_term_pairs(len(self.n) * len(f), "a sum's common denominator")
        return self.n * f

    def __add__(self, o):
        if not o.n:
            return self
        if not self.n:
            return o
        if self.d == o.d:
            n = self.n + o.n
            return LazyFrac(n, self.d if n else {}, self.A)
        L = dict(self.d)
        for i, e in o.d.items():
            if e > L.get(i, 0):
                L[i] = e
        n = self._lift(L) + o._lift(L)
        return LazyFrac(n, L if n else {}, self.A)

    def __neg__(self):
        return LazyFrac(-self.n, self.d, self.A)

    def __sub__(self, o):
        return self + (-o)

    def __mul__(self, o):
        if not self.n or not o.n:
            return LazyFrac(self.A.ring.zero, {}, self.A)
        pairs = len(self.n) * len(o.n)
        if pairs > MAX_QLAMBDA_TERM_PAIRS:
            check_term_pairs(pairs, "a product")
        if not o.d:
            d = self.d          # denominators are never changed in place: shared
        elif not self.d:
            d = o.d
        else:
            d = dict(self.d)
            for i, e in o.d.items():
                d[i] = d.get(i, 0) + e
        return LazyFrac(self.n * o.n, d, self.A)

    def inverse(self):
        """1 / self, with the numerator factored into atoms (SingularPoint for zero)."""
        if not self.n:
            raise SingularPoint("division by zero")
        num = self.A.ring.one
        for i, e in self.d.items():
            num = num * self.A.power(i, e)
        if self.n.is_ground:
            return LazyFrac(num * (1 / self.n.LC), {}, self.A)
        check_term_pairs(len(self.n) ** 2, "the factorization of a denominator")
        c, d = self.A.factor(self.n)
        return LazyFrac(num * (1 / c), d, self.A)

    def __pow__(self, k: int):
        if k < 0:
            return self.inverse() ** (-k)
        if k > 1:
            check_term_pairs(len(self.n) ** k, "a power")
        return LazyFrac(self.n ** k, {i: e * k for i, e in self.d.items()}, self.A)

    def __bool__(self):
        return bool(self.n)

    def __eq__(self, o):
        if isinstance(o, int) and o == 0:
            return not self.n
        return NotImplemented

    def __ne__(self, o):
        if isinstance(o, int) and o == 0:
            return bool(self.n)
        return NotImplemented

    __hash__ = None

    @property
    def numer(self):
        """The numerator with the denominator's atoms cancelled where they divide it."""
        return _divide_out(self.n, [self.A.polys[i] for i in self.d])

    def den_poly(self):
        """The denominator Π atom_i^e_i as one polynomial."""
        out = self.A.ring.one
        for i, e in self.d.items():
            out = out * self.A.power(i, e)
        return out


def lazy_sum(terms: Sequence[LazyFrac], zero: LazyFrac) -> LazyFrac:
    """The sum of ``terms`` with the numerator and the factored denominator of ``((0 + t1) + t2) + ...``
    by :meth:`LazyFrac.__add__` (the lcm of the denominators since the last zero partial sum, term by
    term in order), the partial numerators accumulated in place: the sequential sums copied the
    growing numerator at every term (a sum of k terms cost k copies)."""
    A = zero.A
    acc, accd = None, {}
    for w in terms:
        if not w.n:
            continue
        if acc is None:
            acc, accd = w.n.copy(), w.d
            continue
        add = w.n
        if accd != w.d:
            L = dict(accd)
            for i, e in w.d.items():
                if e > L.get(i, 0):
                    L[i] = e
            acc = LazyFrac(acc, accd, A)._lift(L)
            add, accd = w._lift(L), L
        get = acc.get
        for mon, c in add.items():
            old = get(mon)
            if old is None:
                acc[mon] = c
            else:
                c = old + c
                if c:
                    acc[mon] = c
                else:
                    del acc[mon]
        if not acc:
            acc, accd = None, {}
    return zero if acc is None else LazyFrac(acc, accd, A)


def _phase_root(seed: int, index: int, key: str) -> tuple:
    """exp(i·t/PHASE_ROOT) for the phase term named ``key``: a seeded rational point of the unit circle."""
    rng = point_rng(seed, index, "phase:" + key)
    s = Fraction(rng.randint(1, 97), rng.randint(1, 31)) * (1 if rng.random() < 0.5 else -1)
    return ((1 - s * s) / (1 + s * s), 2 * s / (1 + s * s))


def _rational(v):
    """A ``Fraction`` (or int) of the point's coordinates as an element of QQ."""
    return QQ(v.numerator, v.denominator)


#: exp(i·t/PHASE_ROOT) is one rational point of the unit circle per phase term t at a symbolic point
#: with ``phases`` on: sin/cos of rational multiples a·t with 6a an integer are exact in Q
PHASE_ROOT = 6


def needs_phases(exprs) -> bool:
    """Whether a sin/cos/tan in ``exprs`` has an argument that is not an integer combination of
    coordinates plus a multiple of π/2 (a rewritten model's sin(3·z4/2 − 1)): the family's symbolic
    points then read every such function by its phase decomposition (:class:`SymbolicPoint`)."""
    probe = GenericPoint(0, 0)
    for e in exprs:
        for f in sympy.sympify(e).atoms(sympy.sin, sympy.cos, sympy.tan):
            try:
                unit_complex_q(f.args[0], probe)
            except NotExact:
                return True
    return False


class SymbolicPoint:
    """A random point of the coordinates and Y-jets; ``unknowns`` stay symbolic.

    Values are :class:`LazyFrac` over Q[unknowns] (``fe`` converts to the field Q(unknowns)).
    With ``phases``, sin/cos/tan are read by the phase decomposition of the GF(p) evaluator
    (:func:`~flatcli.kernel.modular.phase_terms`: arg = q·π/2 + Σ a_t·t over terms t that are
    Q-linearly independent modulo constants, the constant 1 a term of its own), each exp(i·t/6) an
    independent random rational point of the unit circle: the functions exp(i·t/6) are
    algebraically independent over the coordinates (Ax 1971; exp(i/6) transcendental by
    Lindemann-Weierstrass), so an expression vanishes identically iff it vanishes at such generic
    values, and the conditions read there are those of the model (Rathinam-Sluis 1995 §3).
    """

    def __init__(self, unknowns: Sequence[sympy.Symbol], seed: int, index: int,
                 fixed: Optional[Dict[str, Fraction]] = None, phases: bool = False):
        self.unknowns = tuple(unknowns)
        self.phases = phases
        self._roots: Dict[str, tuple] = {}
        self.point = FixedPoint(seed, index, fixed=dict(fixed or {}))
        self.F, *gens = frac_field(list(self.unknowns), QQ)
        self.ring = self.F.ring
        self.gen = dict(zip(self.unknowns, self.ring.gens))
        self.A = _Atoms(self.ring)
        self.memo: dict = {}
        self.lazy_memo: dict = {}
        self._zero = LazyFrac(self.ring.zero, {}, self.A)

    def const(self, v):
        """The rational constant ``v`` (a QQ element or a ``Fraction``) as a value at this point."""
        return LazyFrac(self.ring(v if type(v) is QQ.dtype else QQ(v.numerator, v.denominator)), {}, self.A)

    def zero(self):
        """The value 0 at this point (one shared object: values are never changed in place, and every
        sum starts from it -- a fresh ``ring.zero`` per sum was 9 % of the pre-checks' profile)."""
        return self._zero

    def fe(self, e):
        """The value of e in the field Q(unknowns)."""
        v = self.ev(e)
        d = v.den_poly()
        check_term_pairs(len(v.n) * len(d), "the reduction of a fraction", reduction=True)
        return self.F(v.n) / self.F(d)

    def ev(self, e):
        """The value of e as a :class:`LazyFrac`."""
        e = sympy.sympify(e)
        return self._lazy_of(e, self._ev(e))

    def _lazy_of(self, e, v):
        """v (the value of the node e) as a :class:`LazyFrac`, converted once per node."""
        if isinstance(v, LazyFrac):
            return v
        hit = self.lazy_memo.get(id(e))
        if hit is None:
            hit = self.lazy_memo[id(e)] = self.const(v)
        return hit

    def _ev(self, e):
        """The value of e: a rational of QQ where e is free of the unknowns (plain rational
        arithmetic, in the ground domain's type: no conversion per product), else a :class:`LazyFrac` built by the same operations, in the same order,
        as if every constant were a ground polynomial (the factored denominators, and so the
        numerators read off them, do not depend on the fast path)."""
        hit = self.memo.get(id(e))         # keyed by node identity (hash-consed DAGs, see Differ)
        if hit is not None:
            return hit[1]
        deadline.check()            # a safe point of the job's time budget (every new node value)
        if e.is_Rational:
            v = QQ(int(e.p), int(e.q))
        elif e.is_Symbol:
            g = self.gen.get(e)
            v = LazyFrac(g, {}, self.A) if g is not None else _rational(self.point.value(e))
        elif e.is_Add or e.is_Mul:
            memo = self.memo
            vals = []
            for a in e.args:
                h = memo.get(id(a))         # most arguments are shared nodes met before
                vals.append(h[1] if h is not None else self._ev(a))
            # combined apart from the recursion: one interpreter frame per level of the DAG (every
            # frame-stack chunk a recursion crosses is mapped and unmapped again, CPython 3.11)
            v = self._combine(e, vals)
        elif e.is_Pow:
            v = self._ev_pow(e)
        else:
            v = self._ev_function(e)
        self.memo[id(e)] = (e, v)
        return v

    def _combine(self, e, vals):
        """The value of the sum or product ``e`` from the values ``vals`` of its arguments."""
        if e.is_Mul:
            # a product's polynomial and its factored denominator do not depend on the order
            # of its factors: the rational ones are multiplied first, as one ground factor
            c = QQ(1)
            v = None
            for w in vals:
                if type(w) is LazyFrac:
                    if not w.n:
                        return self.zero()      # the product of the lazies would be zero
                    v = w if v is None else v * w
                else:
                    c = c * w
            if v is None:
                return c
            if not c:
                return self.zero()
            return v if c == 1 else LazyFrac(v.n.mul_ground(c), v.d, self.A)
        lazies = [w for w in vals if isinstance(w, LazyFrac)]
        if not lazies:
            out = QQ(0)
            for w in vals:
                out = out + w
            return out
        return lazy_sum([self._lazy_of(a, w) for a, w in zip(e.args, vals)], self.zero())

    def _ev_pow(self, e):
        b, x = e.args
        if not x.is_Integer:
            if b == sympy.E and not x.has(*self.unknowns):
                return _rational(exp_value_q(x, self.point))
            raise NotExact(f"power {e}")
        bv = self._ev(b)
        k = int(x)
        if k < 0 and not bv:
            raise SingularPoint(f"division by zero in {e}")
        if isinstance(bv, LazyFrac):
            return bv ** k
        return bv ** k if k >= 0 else (1 / bv) ** (-k)

    def _ev_function(self, e):
        if isinstance(e, (sympy.sin, sympy.cos, sympy.tan)):
            if e.args[0].has(*self.unknowns):
                raise NotExact(f"unknown inside {e}")
            z = self._unit_by_phases(e.args[0]) if self.phases else unit_complex_q(e.args[0], self.point)
            return _rational(trig_from_unit(e, *z))
        if isinstance(e, sympy.exp):
            if e.args[0].has(*self.unknowns):
                raise NotExact(f"unknown inside {e}")
            return _rational(exp_value_q(e.args[0], self.point))
        raise NotExact(type(e).__name__)

    def _unit_by_phases(self, arg):
        """exp(i·arg) = i^q · Π exp(i·t/PHASE_ROOT)^(PHASE_ROOT·a_t) exactly (NotExact when some
        PHASE_ROOT·a_t is not an integer)."""
        quarter, terms = phase_terms(arg)
        r = {0: (1, 0), 1: (0, 1), 2: (-1, 0), 3: (0, -1)}[quarter % 4]
        z = (Fraction(r[0]), Fraction(r[1]))
        for key, _sym, k in terms:
            e = Fraction(k) * PHASE_ROOT / PHASE_DENOMINATOR
            if e.denominator != 1:
                raise NotExact(f"phase coefficient {e / PHASE_ROOT} in {arg}")
            w = self._roots.get(key)
            if w is None:
                w = self._roots[key] = _phase_root(self.point.seed, self.point.index, key)
            z = cmul(z, cpow(w, int(e)))
        return z


class _Mod:
    """An element of GF(PRIME) with the interface of the field elements of
    :class:`SymbolicPoint` (``field``, ``numer``, ``!= 0``, ``/``) so that the sampled
    condition functions (:func:`minor_at`, :func:`residuals_at`) run unchanged at a
    :class:`BatchPoint`."""
    __slots__ = ("v",)

    def __init__(self, v: int):
        self.v = v % PRIME

    @staticmethod
    def field(v):
        """``v`` as a GF(p) element (the field conversion of :class:`SymbolicPoint` values)."""
        return _Mod(v)

    @property
    def numer(self):
        """The numerator: the element itself (a field element of GF(p))."""
        return self

    def __add__(self, o):
        return _Mod(self.v + o.v)

    def __sub__(self, o):
        return _Mod(self.v - o.v)

    def __neg__(self):
        return _Mod(-self.v)

    def __mul__(self, o):
        return _Mod(self.v * o.v)

    def __truediv__(self, o):
        if not o.v:
            raise ZeroDivisionError("division by zero in GF(p)")
        return _Mod(self.v * pow(o.v, -1, PRIME))

    def __eq__(self, o):
        return self.v == (o.v if isinstance(o, _Mod) else o % PRIME)

    def __ne__(self, o):
        return not self == o

    def __bool__(self):
        return bool(self.v)

    __hash__ = None


MAX_LAMBDA_DEGREE = 160   # bound on deg N + deg D of the rational functions of one λ reconstructed mod p


class LambdaBatch:
    """Values in GF(p) at one coordinate point for a batch of values of λ at once: a node that
    depends on λ holds the list of its values over the batch, so the λ-dependent part of the
    DAG is walked once per batch instead of once per value (nodes free of λ: one scalar, in
    the memo shared by every batch of the point).  A division by zero marks that value bad."""

    def __init__(self, base: FixedPoint, lam: sympy.Symbol, xs: Sequence[int], shared: IdMemo, differ):
        self.base, self.lam, self.xs, self.shared, self.differ = base, lam, list(xs), shared, differ
        self.memo = IdMemo()
        self.bad: set = set()

    def vec(self, e):
        """The value of ``e`` over the batch: a list (one GF(p) value per λ) if it depends on λ, else one scalar
        (both memoized per node of the batch; the scalars also in the memo shared by every batch of the
        point, as :func:`~flatcli.kernel.dag_oracle.evaluate_dag_mod` keeps them).  Whether a node
        depends on λ is read off its arguments' values (no free-symbol sets: one lookup per node)."""
        memo = self.memo
        hit = dict.get(memo, id(e))        # the IdMemo read as the plain dict it is
        if hit is not None:
            return hit[1]
        shared = self.shared
        hit = dict.get(shared, id(e))
        if hit is not None:
            v = hit[1]
            dict.__setitem__(memo, id(e), (e, v))
            return v
        p = PRIME
        get = dict.get
        if e.is_Add:
            s, vecs = 0, []
            for a in e.args:
                h = get(memo, id(a))
                w = h[1] if h is not None else self.vec(a)
                if isinstance(w, int):
                    s += w
                else:
                    vecs.append(w)
            if not vecs:
                v = s % p
            else:
                v = [(s + sum(col)) % p for col in zip(*vecs)] if len(vecs) > 1 else [(s + t) % p for t in vecs[0]]
        elif e.is_Mul:
            s, v = 1, None
            for a in e.args:
                h = get(memo, id(a))
                w = h[1] if h is not None else self.vec(a)
                if isinstance(w, int):
                    s = s * w % p
                else:
                    v = w if v is None else [t * u % p for t, u in zip(v, w)]
            if v is None:
                v = s
            elif s != 1:
                v = [t * s % p for t in v]
        elif e.is_Pow and e.args[1].is_Integer:
            b, k = self.vec(e.args[0]), int(e.args[1])
            if isinstance(b, int):
                v = int_power_mod(b, k)
            else:
                if k < 0:
                    b, k = self._inverses(b), -k
                v = b if k == 1 else [t * t % p for t in b] if k == 2 else [pow(t, k, p) for t in b]
        elif e.is_Symbol and e == self.lam:
            v = [x % p for x in self.xs]
        elif self.lam in self.differ.free(e):
            raise NotExact(f"{type(e).__name__} of the unknown")
        else:
            v = evaluate_dag_mod(e, self.base, shared)     # coordinates, numbers, functions free of λ
        if isinstance(v, int):
            dict.__setitem__(shared, id(e), (e, v))
        else:
            deadline.check()        # a safe point of the job's time budget (every new λ-dependent node)
        dict.__setitem__(memo, id(e), (e, v))
        return v

    def _inverses(self, b: List[int]) -> List[int]:
        """1/t for every entry (0 where t = 0, that value of λ marked bad), by one inversion
        and three products per entry (Montgomery's batch inversion)."""
        p = PRIME
        nz = []
        for j, t in enumerate(b):
            if t:
                nz.append(j)
            else:
                self.bad.add(j)
        pre, acc = [], 1
        for j in nz:
            pre.append(acc)
            acc = acc * b[j] % p
        inv = pow(acc, -1, p) if nz else 1
        out = [0] * len(b)
        for i in range(len(nz) - 1, -1, -1):
            j = nz[i]
            out[j] = inv * pre[i] % p
            inv = inv * b[j] % p
        return out


class BatchPoint:
    """The j-th value of λ of a :class:`LambdaBatch`, with the interface of a
    :class:`SymbolicPoint` (``F``, ``fe``) that the sampled condition functions use."""

    def __init__(self, batch: LambdaBatch, j: int):
        self.batch, self.j = batch, j

    @staticmethod
    def F(v):
        """``v`` as a GF(p) element (the ``F`` of a :class:`SymbolicPoint`)."""
        return _Mod(v)

    def fe(self, e):
        """The GF(p) value of ``e`` at this batch's j-th value of λ."""
        v = self.batch.vec(sympy.sympify(e))
        return _Mod(v if isinstance(v, int) else v[self.j])


def _divide_out(n, polys):
    """n divided by each of ``polys`` as often as it divides exactly."""
    for f in polys:
        while n:
            q, r = n.div(f)
            if r:
                break
            n = q
    return n
