"""Elementary functions as a differential-field tower, evaluated exactly in GF(p) (issue 19).

The zero tests of :mod:`flatcli.kernel.generic` evaluate an element of a differential field at
a random point and read "zero" only when the value is zero (Schwartz-Zippel, DESIGN §1).  For
the field Q(x) of the coordinates (and parameters) a random point of GF(p)^N will do; this
module extends the field by the elementary atoms of a model, each a generator θ of a tower

    K0 = Q(x)  ⊂  K1 = K0(log f_i, arg g_j)  ⊂  K2 = K1(exp t_k)  ⊂  K2(b^(1/q))

with its derivation rule (∂ log f = ∂f/f, ∂ atan a = ∂a/(1 + a²), ∂ exp t = exp t·∂t,
∂ b^(1/q) = b^(1/q)·∂b/(q b)), and says which values a random point may give each generator:

* **primitives**: log|f| for an irreducible f ∈ Q[x], and arg g for a non-real irreducible
  g ∈ Q(i)[x] (one of each conjugate pair): atan a = Σ n·arg g* + κ_a from the factorization of
  D + iN over Q(i) for a = N/D (:mod:`flatcli.kernel.tower_args`).  Kolchin-Ostrowski (Ostrowski
  1946; Kolchin 1968, Ann. of Math. 88): primitives θ_i over K with no new constants are
  algebraically dependent iff Σ c_i θ_i ∈ K for constants c_i not all zero; for these canonical
  ones no such sum lies in C(x) (its derivative has simple poles with non-zero residues, a
  derivative of a rational function has none), so each takes an independent random value.
  Dependent atoms are *merged*, not refused: atan x and atan(1/x) are ±arg(x − i) plus constants,
  atan a + atan b and atan((a + b)/(1 − ab)) are written in the same arg's, log(x²) = 2 log|x|.
  The constants κ_a = Σ f_p Arg π_p + rπ (Gaussian primes π_p, r ∈ Z/4) are read on the
  component of a reference real point; :func:`primitives_independent` (the rank of gradients at
  auxiliary random points) checks the independence in the tests.
* **exponentials** exp(t/D) of the phase terms of :func:`flatcli.kernel.modular.phase_terms`
  (monomials times at most one atom; a term c·log f is an algebraic atom f^c and is split off
  first, Risch's structure theorem 1979: exp(g) is algebraic over the tower iff g is a rational
  combination of its logarithms and exponents plus a constant).  Over K1, Kolchin-Ostrowski again:
  the exponentials are dependent iff Π exp(t_k/D)^(n_k) ∈ K1, which for distinct non-constant
  terms without a bare c·log f needs n = 0.
* **radicals** b^(n/q) for b rational in the symbols: b = ± Π primes^e Π f_i^(k_i) with
  irreducible primitive f_i; b^(n/q) = Π f_i^(k_i n/q) ···, and every root is the root of
  :func:`flatcli.kernel.tower_roots.residue_root` of the factor's value (:func:`root_mod`): one
  q-th root per (value, q), with root(a, q)^(q/q') = root(a, q') for q' | q, for every order q --
  square roots, cube roots and q-th roots with q | p − 1 alike.  Distinct irreducible factors
  (and distinct primes) are independent modulo N-th powers, so K(f_1^(1/N_1), …) has the full
  degree (Capelli, Kummer) and this consistent choice is a field embedding; the choice depends on
  the factor's value only, so it is the same in every expression of the model that shares the
  atom (the proof is kernel/tower_roots.py's docstring).  A non-zero element maps to zero at the
  point only if a resultant in K vanishes there (probability ≤ deg/p per factor, times
  gcd(N, p − 1) for the conditioning on a residue).  A point where the factor's value is not a
  q-th power raises :class:`NonSquare` (the oracle skips it, like a pole: half of the points for
  a square root, two thirds for a cube root).
* **constants**: log of a rational is split into logs of primes, atan of a rational into the
  arguments Arg π_p of Gaussian primes and π (Machin's atan(1/5)·4 − atan(1/239) = π/4 holds
  exactly), π itself is a generator; each gets an independent random value (that log 2, log 3,
  …, Arg(2 + i), …, π, e satisfy no algebraic relation is Schanuel's conjecture; each alone is
  transcendental, Lindemann 1882).  A root of a prime c is the root of kernel/tower_roots.py when
  c is a q-th power residue mod p (any root of x^q − c embeds Q(c^(1/q)); distinct primes are
  independent, Besicovitch 1940).  A square root of a non-square (√3, √7: p ≡ 1 mod 3, p ≡ 3
  mod 4) or a cube root of a non-cube (5^(1/3)) has no image in GF(p) (:class:`NeedsExtension`);
  it has one in a field GF(p^K) = GF(p)[τ_K], τ_K^K = 37, K | p − 1 (3^(1/4), 7^(1/8) in GF(p²),
  5^(1/9) in GF(p⁹)), with roots chosen consistently over the divisors of every order and equal to
  GF(p)'s where those exist (kernel/extension.py, the proof there): the oracle then reads the
  matrix there (kernel/modular.py: evaluate_ext), the ring's generators take their values there,
  and the certificate's series compute in the smallest GF(p^L) holding the model's constants
  (kernel/series_ext.py).  A root whose field would need a degree K ∤ p − 1 (5^(1/27)) is not
  exact.
* **primitives over radical constants**: log|f| and atan a for f, a rational in the symbols over
  radical constants (atan(√3·x), log(x + √3)) are primitives of their own, each with a random
  value after a check that their gradients and those of the primitives above are linearly
  independent over the constants (Kolchin-Ostrowski for primitives of logarithmic type); a
  dependent one is not merged but read by numbers (kernel/tower_ext.py).

**One branch convention** (issue 19 item 4), in every evaluator -- GF(p), GF(p^K), Q, the ring,
the certificate's series, and the numeric fallback (kernel/numeric_tower.py): log means log|·|
(d log|f| = df/f), a root of a product is the product of the roots of the factors (the positive
root where a factor is positive, the real root of an odd order), the constants of merged atans and
the signs of absolute values (|g| = σ_g·g, sign g = σ_g; a root of an even power of a factor,
√(x²) = σ_x·x) are those of the component of the reference point x* with positive coordinates.
The decisions are those of the differential field of the tower; a function of the model equals
its element of the field on the component of x* (there |g| = σ_g·g holds as functions), and an
identity that holds there is read as an identity at every point, exact or numeric.
"""
from __future__ import annotations

import functools
import hashlib
import random
from fractions import Fraction
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import sympy

from .tower_args import BranchUndecided, atan_parts, reference_value
from .tower_roots import PRIME, residue_root

AUX_POINT_KEY = "tower-aux"


class NotExact(Exception):
    """The expression cannot be evaluated exactly in Q at this point."""


class NeedsExtension(NotExact):
    """A root of a constant that is not a residue in GF(p) (√3, √7): no image in GF(p); square
    roots of every order have one in an extension GF(p^K), K | p − 1 (kernel/extension.py)."""


class SingularPoint(ArithmeticError):
    """A denominator vanishes (or a log/sqrt argument is invalid) at this point."""


class NonSquare(SingularPoint):
    """A q-th root of a radicand whose value is not a q-th power in GF(p) at this point (half of
    the points for each square root of a non-monomial factor, two thirds for a cube root): loops
    over points may try further ones (:data:`NON_SQUARE_TRIES` times their bound: 2560 points; at
    the reduction of a rational point, kernel/generic.py's ReducedPoint, three square-root and three
    cube-root factors leave one point in 216 regular)."""


NON_SQUARE_TRIES = 64


def seeded_residue(seed: int, index: int, key: str) -> int:
    """A random non-zero element of GF(p) that depends only on (seed, index, key)."""
    digest = hashlib.sha256(f"{seed}:{index}:{key}".encode()).digest()
    return random.Random(int.from_bytes(digest[:8], "big")).randrange(1, PRIME)


def root_mod(a: int, q: int) -> int:
    """The q-th root of ``a`` in GF(p) of kernel/tower_roots.py (one per (a, q), consistent over the
    divisors of q: root(a, 2q)² = root(a, q), root(a, 6)² = root(a, 3); for q prime to p − 1 the
    unique root, an even root in the subgroup of squares, an odd root of −a is −(root of a)).

    Raises NonSquare (a SingularPoint) when ``a`` is not a q-th power at this point."""
    r = residue_root(a, q)
    if r is None:
        raise NonSquare(f"{q}-th root of a non-residue at this point")
    return r


# ----------------------------------------------------------------------------
# normalization of arguments (pure sympy, cached)


def _is_rational_in_symbols(e: sympy.Expr) -> bool:
    return not e.atoms(sympy.Function) and not any(
        p.args[0] == sympy.E or not p.args[1].is_Integer for p in e.atoms(sympy.Pow)) and not e.has(
        sympy.pi, sympy.E, sympy.Float)


@functools.lru_cache(maxsize=4096)
def factorization(base: sympy.Expr) -> Tuple[int, Tuple[Tuple[int, int], ...], Tuple[Tuple[sympy.Expr, int], ...]]:
    """base = sign · Π prime^e · Π f^k for a rational function of the symbols, as
    (sign, ((prime, e), ...), ((f, k), ...)): f irreducible over Q, primitive, positive leading
    coefficient (sympy's ``factor_list``), e and k non-zero integers.  NotExact otherwise."""
    if not _is_rational_in_symbols(base):
        raise NotExact(f"factors of {base}")
    num, den = sympy.fraction(sympy.together(base))
    sign, primes, factors = 1, {}, {}
    for part, s in ((num, 1), (den, -1)):
        c, fl = sympy.factor_list(sympy.expand(part))
        c = sympy.Rational(c)
        if c < 0:
            sign, c = -sign, -c
        for n, k in ((c.p, 1), (c.q, -1)):
            for pr, e in sympy.factorint(int(n)).items():
                primes[pr] = primes.get(pr, 0) + s * k * e
        for f, k in fl:
            if f.free_symbols:
                factors[f] = factors.get(f, 0) + s * k
    prim = tuple(sorted((p, e) for p, e in primes.items() if e))
    fac = tuple(sorted(((f, k) for f, k in factors.items() if k), key=lambda t: sympy.default_sort_key(t[0])))
    return sign, prim, fac


def radical_parts(base: sympy.Expr, exponent: sympy.Rational, extension: bool = False):
    """base^exponent as [(kind, factor, w, q, r)] ("f" a polynomial factor, "p" a prime): the value
    is Π value(factor)^w · root_q(value(factor))^r (:func:`root_mod`), or (None, −1, n, 1) for a
    sign (−1)^n.  The sign of ``base`` is absorbed into the first factor of odd multiplicity (−f is
    then the radicand).  A root of an even power f^k is a power of |f| = σ·f, with σ the sign of f
    at the reference point x* of kernel/tower_args.py (the component where the merged atans'
    constants are read, positive coordinates: √(x²) = x there).  NotExact for a root of a
    negative constant, or where f vanishes at x*; NeedsExtension for a root of a prime that is
    not a residue mod p, unless ``extension`` (the caller evaluates it elsewhere: GF(p^K), reals)."""
    sign, primes, factors = factorization(signed_abs(base))
    out = []
    signed = list(factors)
    if sign < 0:
        odd = next((i for i, (f, k) in enumerate(signed) if k % 2), None)
        if odd is None:
            if exponent.q % 2 == 0:
                raise NotExact(f"root of a negative number in {base}**{exponent}")
            out.append((None, sympy.Integer(-1), int(exponent.p) % 2, 1))
        else:
            f, k = signed[odd]
            signed[odd] = (sympy.expand(-f), k)
    for f, k in signed:
        e = k * exponent
        if k % 2 == 0 and not (e.is_integer and int(e) % 2 == 0):
            f = absolute_factor(f)          # |f|^e: an odd or fractional power of an absolute value
        out.append(_split_power("f", f, e))
    for pr, e in primes:
        part = _split_power("p", sympy.Integer(pr), e * exponent)
        if part[4] and not extension:
            constant_root_mod(pr, part[3])          # NeedsExtension for √3: no image in GF(p)
        out.append(part)
    return out


@functools.lru_cache(maxsize=4096)
def absolute_factor(f: sympy.Expr) -> sympy.Expr:
    """|f| as ±f on the component of the reference point x* (kernel/tower_args.py): f or −f,
    whichever is positive at x*.  NotExact where f vanishes at x*."""
    v = f.xreplace({s: sympy.Rational(reference_value(s).numerator, reference_value(s).denominator)
                    for s in f.free_symbols})
    if v == 0:
        raise NotExact(f"|{f}| at the reference point")
    return f if v > 0 else sympy.expand(-f)


@functools.lru_cache(maxsize=4096)
def abs_sign(g: sympy.Expr) -> int:
    """σ = ±1 with |g| = σ·g and sign(g) = σ on the component of the reference point x* (g
    rational in the symbols, non-zero at x*; NotExact otherwise): the same convention as
    :func:`absolute_factor`, in every field (Q, GF(p), the ring)."""
    if not g.free_symbols and g.is_Rational:
        return 1 if g >= 0 else -1
    if not _is_rational_in_symbols(g):
        raise NotExact(f"|{g}| of a non-rational argument")
    return 1 if absolute_factor(sympy.expand(g)) == sympy.expand(g) else -1


@functools.lru_cache(maxsize=4096)
def signed_abs(expr: sympy.Expr) -> sympy.Expr:
    """expr with |g| = σ_g·g and sign g = σ_g (:func:`abs_sign`) for every g rational in the
    symbols: |x|^(4/3) (the loader's (x·x)^(2/3)) is then the radical x^(4/3) of the tower."""
    if not expr.has(sympy.Abs, sympy.sign):
        return expr
    rep = {}
    for a in expr.atoms(sympy.Abs, sympy.sign):
        try:
            sigma = abs_sign(a.args[0])
        except NotExact:
            continue
        rep[a] = sigma * a.args[0] if isinstance(a, sympy.Abs) else sympy.Integer(sigma)
    return expr.xreplace(rep) if rep else expr


def _split_power(kind: str, base, e: sympy.Rational):
    e = sympy.Rational(e)
    whole = e.p // e.q
    frac = e - whole
    return (kind, base, whole, int(frac.q), int(frac.p))


def constant_root_mod(c: int, q: int) -> int:
    """The q-th root in GF(p) of a prime radicand ``c`` (a constant of the tower: any root of
    x^q − c gives an embedding of Q(c^(1/q)), Besicovitch 1940 for several primes), the root of
    kernel/tower_roots.py; NeedsExtension when ``c`` is not a q-th power residue mod p."""
    r = residue_root(c, q)
    if r is None:
        raise NeedsExtension(f"{q}-th root of {c}: not a residue in GF(p)")
    return r


def power_mod(base: sympy.Expr, exponent: sympy.Rational, value: Callable[[sympy.Expr], int]) -> int:
    """base^exponent in GF(p) for a rational exponent (radicals of the tower): ``value`` evaluates a
    factor (a polynomial in the symbols) at the point."""
    v = 1
    for part in radical_parts(base, sympy.Rational(exponent)):
        if part[0] is None:                 # (-1)^n
            v = v * (-1) ** part[2] % PRIME
            continue
        _, f, whole, q, r = part
        a = value(f) % PRIME
        if a == 0:
            if whole < 0:
                raise SingularPoint(f"division by zero in {base}**{exponent}")
            return 0
        if whole:
            v = v * (pow(a, whole, PRIME) if whole > 0 else pow(pow(a, PRIME - 2, PRIME), -whole, PRIME)) % PRIME
        if r:
            v = v * pow(root_mod(a, q) if part[0] == "f" else constant_root_mod(int(f), q), r, PRIME) % PRIME
    return v


@functools.lru_cache(maxsize=4096)
def log_parts(arg: sympy.Expr) -> Tuple[Tuple[str, object, sympy.Rational], ...]:
    """log|arg| = Σ c·(part) with parts ("prime", p) (log p, a constant), ("log", f) (log|f| of an
    irreducible polynomial: a primitive of the tower) and ("value", g) (log exp g = g): the
    normalization log(Π b_i^e_i) = Σ e_i log b_i, log exp g = g.  NotExact otherwise."""
    parts: Dict[Tuple[str, object], sympy.Rational] = {}

    def add(kind, obj, c):
        parts[(kind, obj)] = parts.get((kind, obj), 0) + c

    for factor in sympy.Mul.make_args(sympy.factor_terms(arg)):
        b, e = factor.as_base_exp()
        if not e.is_Rational:
            if b == sympy.E:
                add("value", e, sympy.Integer(1))
                continue
            raise NotExact(f"log of {factor}")
        if isinstance(b, sympy.exp):
            add("value", b.args[0], e)
            continue
        if b == sympy.E:
            add("value", sympy.Integer(1), e)
            continue
        _, primes, factors = factorization(b)          # the sign is |·|: log|arg|
        for pr, k in primes:
            add("prime", pr, e * k)
        for f, k in factors:
            add("log", f, e * k)
    out = tuple((kind, obj, sympy.Rational(c)) for (kind, obj), c in parts.items() if c)
    return tuple(sorted(out, key=lambda t: (t[0], sympy.default_sort_key(sympy.sympify(t[1])))))


@functools.lru_cache(maxsize=4096)
def atan_normal(arg: sympy.Expr) -> Tuple[int, sympy.Expr]:
    """atan(arg) = sign·atan(a) with a = arg in lowest terms and sign chosen so that a has no
    extractable minus sign (atan is odd).  NotExact for an argument that is not rational in the
    symbols (a rational number is one: atan of a constant, kernel/tower_args.py)."""
    if not _is_rational_in_symbols(arg):
        raise NotExact(f"atan of {arg}")
    return odd_normal(arg)


def odd_normal(arg: sympy.Expr) -> Tuple[int, sympy.Expr]:
    """(sign, a) with arg = sign·a, a over a common denominator (sympy's cancel) with no extractable
    minus sign: the argument of an odd function (atan) up to its sign."""
    a = sympy.cancel(sympy.together(arg))
    if a.could_extract_minus_sign():
        return -1, sympy.cancel(-a)
    return 1, a


def atan_decomposition(arg: sympy.Expr):
    """atan(arg) in the canonical primitives and constants of kernel/tower_args.py, as
    (((g*, n), ...), ((p, f_p), ...), r): atan(arg) = Σ n·arg(g*) + Σ f_p·Arg(π_p) + r·π on the
    component of the reference point.  NotExact when the branch is not decided there."""
    sign, a = atan_normal(arg)
    try:
        phis, primes, r = atan_parts(a)
    except BranchUndecided as exc:
        raise NotExact(str(exc)) from None
    if sign < 0:
        phis, primes, r = tuple((g, -n) for g, n in phis), tuple((p, -f) for p, f in primes), -r
    return phis, primes, r


# ----------------------------------------------------------------------------
# algebraic independence of the primitives (Kolchin-Ostrowski, see the module docstring)


def _rational_mod(e: sympy.Expr, vals: Dict[sympy.Symbol, int]) -> int:
    if e.is_Rational:
        return int(e.p) * pow(int(e.q), PRIME - 2, PRIME) % PRIME
    if e.is_Symbol:
        return vals[e]
    if e.is_Add:
        return sum(_rational_mod(a, vals) for a in e.args) % PRIME
    if e.is_Mul:
        v = 1
        for a in e.args:
            v = v * _rational_mod(a, vals) % PRIME
        return v
    if e.is_Pow and e.args[1].is_Integer:
        b = _rational_mod(e.args[0], vals)
        k = int(e.args[1])
        if k < 0:
            if b == 0:
                raise SingularPoint("pole")
            b, k = pow(b, PRIME - 2, PRIME), -k
        return pow(b, k, PRIME)
    raise NotExact(f"{e} is not rational")


@functools.lru_cache(maxsize=1024)
def primitive_gradients(kind: str, f: sympy.Expr) -> Tuple[Tuple[sympy.Symbol, sympy.Expr], ...]:
    """∂θ/∂s for θ = log|f| (∂f/f), atan f (∂f/(1 + f²)) or arg f for f = P + iQ ∈ Q(i)[x]
    ((P ∂Q − Q ∂P)/(P² + Q²)), per symbol s of f (sorted)."""
    syms = sorted(f.free_symbols, key=lambda s: s.name)
    if kind == "arg":
        re = sympy.expand(f).xreplace({sympy.I: 0})
        im = sympy.expand((f - re) / sympy.I)
        return tuple((s, (re * sympy.diff(im, s) - im * sympy.diff(re, s)) / (re ** 2 + im ** 2)) for s in syms)
    den = f if kind == "log" else 1 + f ** 2
    return tuple((s, sympy.diff(f, s) / den) for s in syms)


@functools.lru_cache(maxsize=1024)
def primitives_independent(items: Tuple[Tuple[str, sympy.Expr], ...]) -> bool:
    """Whether the primitives (("log", f) / ("atan", a), ...) are algebraically independent over
    Q(symbols): the rank of their gradients at len(items) + 1 auxiliary random points of GF(p)
    equals their number (C-linear independence of the gradients; module docstring)."""
    n = len(items)
    grads = [dict(primitive_gradients(k, f)) for k, f in items]
    syms = sorted(set().union(*[g.keys() for g in grads]), key=lambda s: s.name)
    rows: List[List[int]] = []
    index, tries = 0, 0
    while len(rows) < (n + 1) * max(1, len(syms)) and tries < 4 * (n + 1):
        tries += 1
        vals = {s: seeded_residue(index, tries, f"{AUX_POINT_KEY}:{s.name}") for s in syms}
        try:
            block = [[_rational_mod(g.get(s, sympy.Integer(0)), vals) for g in grads] for s in syms]
        except SingularPoint:
            continue
        rows += block
    return _rank_mod(rows, n) == n


def _rank_mod(rows: Sequence[Sequence[int]], ncols: int) -> int:
    rows = [list(r) for r in rows]
    rank = 0
    for c in range(ncols):
        piv = next((i for i in range(rank, len(rows)) if rows[i][c] % PRIME), None)
        if piv is None:
            continue
        rows[rank], rows[piv] = rows[piv], rows[rank]
        inv = pow(rows[rank][c], PRIME - 2, PRIME)
        rows[rank] = [x * inv % PRIME for x in rows[rank]]
        for i in range(len(rows)):
            if i != rank and rows[i][c] % PRIME:
                f = rows[i][c]
                rows[i] = [(x - f * y) % PRIME for x, y in zip(rows[i], rows[rank])]
        rank += 1
    return rank


def _inverse(v: int) -> int:
    if v % PRIME == 0:
        raise SingularPoint("division by zero")
    return pow(v, PRIME - 2, PRIME)


def rational_reconstruction(a: int, m: int = PRIME) -> Optional[Fraction]:
    """The fraction n/d with |n|, d ≤ sqrt(m/2) congruent to a mod m, or None (Wang's algorithm)."""
    a %= m
    bound = int((m // 2) ** 0.5)
    r0, r1, s0, s1 = m, a, 0, 1
    while r1 > bound:
        q = r0 // r1
        r0, r1 = r1, r0 - q * r1
        s0, s1 = s1, s0 - q * s1
    if s1 == 0 or abs(s1) > bound:
        return None
    return Fraction(r1, s1)


def reduce_fraction(v: Fraction) -> int:
    """The residue of a rational number mod p (SingularPoint for a denominator divisible by p)."""
    if v.denominator % PRIME == 0:
        raise SingularPoint("a denominator divisible by p")
    return v.numerator % PRIME * pow(v.denominator % PRIME, PRIME - 2, PRIME) % PRIME


class ModP:
    """An element of GF(PRIME) that reads like a Fraction: field operations with ints, Fractions and
    other ModP (a Fraction stands for its reduction), ==, hash, and ``numerator``/``denominator``
    of its rational reconstruction (Wang).  The exact value of a tower atom at a
    :class:`ReducedPoint`, for callers written for rational point values.  No order (<): a
    residue has no sign."""
    __slots__ = ("v",)

    def __init__(self, v: int):
        if not isinstance(v, int):      # a value in GF(p^K) (kernel/extension.py) has no rational preimage
            raise NotExact(f"a residue of GF(p) expected, not {type(v).__name__}")
        self.v = v % PRIME

    @staticmethod
    def _lift(x) -> int:
        if isinstance(x, ModP):
            return x.v
        if isinstance(x, int):
            return x % PRIME
        if isinstance(x, Fraction):
            return reduce_fraction(x)
        raise TypeError(f"ModP and {type(x).__name__}")

    def __add__(self, o):
        return ModP(self.v + ModP._lift(o))

    __radd__ = __add__

    def __sub__(self, o):
        return ModP(self.v - ModP._lift(o))

    def __rsub__(self, o):
        return ModP(ModP._lift(o) - self.v)

    def __mul__(self, o):
        return ModP(self.v * ModP._lift(o))

    __rmul__ = __mul__

    def __truediv__(self, o):
        return ModP(self.v * _inverse(ModP._lift(o)))

    def __rtruediv__(self, o):
        return ModP(ModP._lift(o) * _inverse(self.v))

    def __neg__(self):
        return ModP(-self.v)

    def __pos__(self):
        return self

    def __bool__(self):
        return self.v != 0

    def __eq__(self, o):
        try:
            return self.v == ModP._lift(o)
        except (TypeError, SingularPoint):
            return NotImplemented

    def __hash__(self):
        q = rational_reconstruction(self.v)
        return hash(q) if q is not None else hash(("ModP", self.v))

    def _fraction(self) -> Fraction:
        q = rational_reconstruction(self.v)
        if q is None:
            raise NotExact("a residue without a small rational preimage")
        return q

    @property
    def numerator(self) -> int:
        """The numerator of the rational reconstruction of this residue."""
        return self._fraction().numerator

    @property
    def denominator(self) -> int:
        """The denominator of the rational reconstruction of this residue."""
        return self._fraction().denominator

    def __repr__(self):
        return f"ModP({self.v})"


@functools.lru_cache(maxsize=4096)
def split_log_terms(arg: sympy.Expr) -> Tuple[Tuple[Tuple[sympy.Expr, sympy.Rational], ...], sympy.Expr]:
    """arg = Σ c·log(b) + rest with rational c (the log terms as ((b, c), ...), sorted)."""
    if not arg.has(sympy.log):
        return (), arg
    logs, rest = [], []
    for t in sympy.Add.make_args(sympy.expand(arg)):
        c, f = t.as_coeff_Mul()
        if isinstance(f, sympy.log) and c.is_Rational:
            logs.append((f.args[0], c))
        else:
            rest.append(t)
    return tuple(sorted(logs, key=lambda t: sympy.default_sort_key(t[0]))), sympy.Add(*rest)


@functools.lru_cache(maxsize=8192)
def over_radicals(e: sympy.Expr) -> bool:
    """Whether ``e`` is a rational function of the symbols over radical constants n^(r) (no other
    function, no π, e or floats) that has a radical constant: the arguments of this module."""
    if e.atoms(sympy.Function) or e.has(sympy.pi, sympy.E, sympy.Float):
        return False
    radical = False
    for p in e.atoms(sympy.Pow):
        b, x = p.args
        if x.is_Integer:
            continue
        if not (b.is_Integer and b > 0 and x.is_Rational):
            return False
        radical = True
    return radical


def atom_arguments(exprs: Sequence[sympy.Expr]):
    """The tower atoms of kernel/tower.py in the expressions: arguments of log and atan, and
    (base, q) of the radicals base**(n/q), sorted canonically."""
    logs, atans, roots = set(), set(), set()
    for e in exprs:
        e = sympy.sympify(e)
        for a in e.atoms(sympy.log):
            logs.add(a.args[0])
        for a in e.atoms(sympy.atan):
            atans.add(a.args[0])
        for a in e.atoms(sympy.Pow):
            b, x = a.args
            if x.is_Rational and not x.is_Integer and b != sympy.E:
                roots.add((b, int(x.q)))
    # only atoms the tower evaluates exactly (their values are read at every point); NotExact otherwise
    for a in logs:                  # (over radical constants: primitives of kernel/tower_ext.py)
        if not over_radicals(a):
            log_parts(a)
    for a in atans:
        if not over_radicals(a):
            atan_decomposition(a)
    for b, q in roots:
        radical_parts(b, sympy.Rational(1, q), extension=True)     # √3: read in GF(p^K) (kernel/extension.py)
    key = sympy.default_sort_key
    return (sorted(logs, key=key), sorted(atans, key=key),
            sorted(roots, key=lambda t: (key(t[0]), t[1])))


ATOM_TYPES = (sympy.sin, sympy.cos, sympy.tan, sympy.exp, sympy.log, sympy.atan)


def atom_depth(arg: sympy.Expr) -> int:
    """How many atoms (sin, cos, tan, exp, log, atan, radicals) occur inside an argument: chain
    rules are built innermost first."""
    radicals = [a for a in arg.atoms(sympy.Pow) if not a.args[1].is_Integer]
    return len(arg.atoms(*ATOM_TYPES)) + len(radicals)


def generator_expr(kind: str, item) -> sympy.Expr:
    """The sympy expression of a tower generator (its value at a point is that expression's value)."""
    if kind == "GL":
        return sympy.log(item)
    if kind == "GT":
        return sympy.atan(item)
    if kind == "GR":
        return sympy.Pow(item[0], sympy.Rational(1, item[1]))
    if kind == "GI":
        return sympy.Pow(item, -1)
    if kind == "GP":
        return item                             # π, a constant of the tower
    num, den = atan_fraction(item)             # "GJ": 1/(N² + D²) for atan(N/D)
    return sympy.Pow(1 + item ** 2, -1) if den == 1 else sympy.Pow(num ** 2 + den ** 2, -1)


@functools.lru_cache(maxsize=4096)
def atan_fraction(a: sympy.Expr) -> Tuple[sympy.Expr, sympy.Expr]:
    """(N, D) with a = N/D in lowest terms (sympy's cancel): ∂ atan a = (D·∂N − N·∂D)/(N² + D²)."""
    return sympy.fraction(sympy.cancel(sympy.together(a)))


class Tower:
    """The tower's generators met at one generic point, with their values.

    Every generator is one of the canonical, algebraically independent primitives -- log|f| of
    an irreducible f ∈ Q[x], arg g of a non-real irreducible g ∈ Q(i)[x] (kernel/tower_args.py)
    -- or one of the constants log p, Arg π_p, π; each gets an independent random value that
    depends only on (seed, index, generator).  Dependent atoms (atan x, atan(1/x)) are merged:
    their values are combinations of the same generators (:func:`atan_mod`)."""

    def __init__(self, seed: int, index: int):
        self.seed = seed
        self.index = index
        self.primitives: List[Tuple[str, sympy.Expr]] = []
        self._values: Dict[Tuple[str, object], int] = {}
        self.atoms: set = set()         # (atom, derivation rule) met at this point, for reports
        self._noted: set = set()
        # primitives over radical constants (kernel/tower_ext.py), its independence check, and
        # whether a dependency among them and the primitives above was found at this point
        self.ext_primitives: List[Tuple[str, sympy.Expr]] = []
        self.ext_check: Optional[Callable[["Tower"], None]] = None
        self.ext_dependent = False
        self.ext_unchecked = False      # a primitive joined without the check (inside tower_ext.trusted)
        self.trusted = 0

    def note(self, kind: str, item) -> None:
        """Record an atom evaluated at this point for the report: ``kind`` "exp" (item: the
        argument), "root" ((base, q)), "log" (the argument) or "atan" (the argument)."""
        if (kind, item) not in self._noted:
            self._noted.add((kind, item))
            self.atoms.add(report_entry(kind, item))

    def generator(self, kind: str, item) -> int:
        """The seeded GF(p) value of the generator (kind, item): kind "log" (log|f|), "arg"
        (arg g), "logprime" (log p), "garg" (Arg π_p) or "pi"."""
        key = (kind, item)
        v = self._values.get(key)
        if v is None:
            name = sympy.srepr(item) if isinstance(item, sympy.Basic) else repr(item)
            v = seeded_residue(self.seed, self.index, f"tower:{kind}:{name}")
            self._values[key] = v
            if kind in ("log", "arg"):
                self.primitives.append(key)
                if self.ext_primitives and self.ext_check is not None and self.trusted:
                    self.ext_unchecked = True
                elif self.ext_primitives and self.ext_check is not None:
                    try:
                        self.ext_check(self)        # kernel/tower_ext.py: NotExact on a dependency
                    except NotExact:
                        self.ext_dependent = True
                        raise
        return v

    def primitive(self, kind: str, f: sympy.Expr) -> int:
        """The GF(p) value of log|f| (``kind`` "log", f irreducible) or arg g ("arg")."""
        if kind == "log":
            self.note("log", f)
        return self.generator(kind, f)

    def log_prime(self, p: int) -> int:
        """The seeded GF(p) value of log p for a prime ``p`` (independent of every other primitive)."""
        return self.generator("logprime", p)

    def pi(self) -> int:
        """The seeded GF(p) value of π (transcendental, Lindemann; kernel/tower_args.py)."""
        return self.generator("pi", 0)

    def describe(self) -> List[str]:
        """The primitives met at this point, as sorted strings "log(f)" / "arg(g)"."""
        return sorted(f"{k}({sympy.sstr(f)})" for k, f in self.primitives)


def log_mod(arg: sympy.Expr, tower: Tower, value: Callable[[sympy.Expr], int], parts=None,
            primitive: Optional[Callable[[str, sympy.Expr], int]] = None) -> int:
    """log|arg| in GF(p) by :func:`log_parts` (or the given ``parts``); ``value`` evaluates the
    exponents g of exp factors, ``primitive`` the parts of other kinds (kernel/tower_ext.py)."""
    v = 0
    for kind, obj, c in (log_parts(arg) if parts is None else parts):
        if kind == "prime":
            t = tower.log_prime(obj)
        elif kind == "log":
            t = tower.primitive("log", obj)
        elif kind == "value":
            t = value(obj)
        else:
            t = primitive(kind, obj)
        v += int(c.p) * pow(int(c.q), PRIME - 2, PRIME) % PRIME * t
    return v % PRIME


def _rational(c) -> int:
    c = Fraction(c)
    return c.numerator % PRIME * pow(c.denominator, PRIME - 2, PRIME) % PRIME


def atan_mod(arg: sympy.Expr, tower: Tower) -> int:
    """The GF(p) value of atan(arg) at the tower's point: Σ n·arg(g*) + Σ f_p·Arg(π_p) + r·π
    (:func:`atan_decomposition`), so that merged atoms get consistent values."""
    phis, primes, r = atan_decomposition(arg)
    if arg.free_symbols:
        tower.note("atan", arg)
    v = _rational(r) * tower.pi()
    for g, n in phis:
        v += n * tower.primitive("arg", g)
    for p, f in primes:
        v += f * tower.generator("garg", p)
    return v % PRIME


@functools.lru_cache(maxsize=4096)
def report_entry(kind: str, item) -> Tuple[str, str]:
    """(atom, derivation rule) of :meth:`Tower.note` for the report (built once per atom)."""
    if kind == "exp":
        atom = sympy.exp(item)
    elif kind == "root":
        atom = item[0] ** sympy.Rational(1, item[1])
    elif kind == "log":
        atom = sympy.log(item)
    elif kind == "atanx":
        atom = sympy.atan(item)             # an argument over radical constants (kernel/tower_ext.py)
    else:
        atom = sympy.atan(atan_normal(item)[1])
    return sympy.sstr(atom), RULES[kind]


RULES = {
    "exp": "d exp(a) = exp(a) da",
    "log": "d log(a) = da / a",
    "atan": "d atan(a) = da / (1 + a^2)",
    "atanx": "d atan(a) = da / (1 + a^2)",
    "root": "d a^(1/q) = a^(1/q) da / (q a); (a^(1/q))^q = a",
}


def tower_atoms(exprs: Sequence[sympy.Expr]) -> List[Tuple[str, str]]:
    """The elementary atoms of the expressions as (atom, derivation rule), sorted: for reports."""
    out = set()
    for e in exprs:
        e = sympy.sympify(e)
        for a in e.atoms(sympy.exp, sympy.log, sympy.atan):
            out.add((sympy.sstr(a), RULES[type(a).__name__]))
        for a in e.atoms(sympy.Pow):
            if a.args[0] == sympy.E:
                out.add((sympy.sstr(a), RULES["exp"]))
            elif a.args[1].is_Rational and not a.args[1].is_Integer and a.args[0].free_symbols:
                out.add((sympy.sstr(a.args[0] ** sympy.Rational(1, a.args[1].q)), RULES["root"]))
    return sorted(out)
