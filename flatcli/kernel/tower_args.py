"""atan as a sum of arguments of Gaussian irreducibles: the canonical primitives of the tower (issue 19).

For a real rational function a = N/D (N, D coprime in Q[x]) the principal argument gives
atan a = Arg(1 + i·a) exactly, and 1 + i·a = (D + i·N)/D.  Factor D + i·N over Q(i)
(sympy's ``factor_list(..., gaussian=True)``: a constant c and monic irreducibles g_j):

    atan a = Σ_j e_j σ_j Φ(g*_j) + κ_a,      κ_a = Arg c − Arg D + 2πm,

where g*_j is the canonical one of g_j and its conjugate ḡ_j (both monic, the smaller by sympy's
sort key), σ_j = ±1 accordingly (arg ḡ = −arg g), and Φ(g) = arg g is a primitive with
dΦ(g) = Im(dg/g).  No g_j is real (a real factor would divide both D and N) and no conjugate
pair occurs in one factorization, so D real makes Arg D ∈ {0, π} locally constant.

**Independence.**  The functions log|f| (f irreducible over Q) and Φ(g) (g irreducible over Q(i),
not associated to a real polynomial, one per conjugate pair) are Q-linear combinations of
log h for pairwise coprime squarefree h ∈ Q(i)[x] (log|f| = log f, or log g + log ḡ when f = g·ḡ;
Φ(g) = (log g − log ḡ)/(2i)), with an invertible change of basis.  A combination
Σ c_h log h lies in C(x) only if all c_h = 0: its derivative has simple poles along the
components of h = 0 with residues c_h, a derivative of a rational function has none.  By
Kolchin-Ostrowski (Kolchin 1968, Ann. of Math. 88, Thm. 2) these primitives are therefore
algebraically independent over C(x): each may take an independent random value.  Dependent
atoms such as atan x and atan(1/x) (sum ±π/2), or atan a + atan b − atan((a + b)/(1 − ab)),
are *merged*: they are expressed in the same Φ's and differ by constants κ.

**The constants κ.**  κ_a = Arg c + kπ with c ∈ Q(i) and an integer k that depends on the
connected component of the real domain (atan x + atan(1/x) = π/2 for x > 0, −π/2 for x < 0).
The component is fixed by a reference real point x* with positive rational coordinates
(:func:`reference_value`, the same for every seed: the decisions hold on the component of x*,
where also every monomial radicand of kernel/tower.py is positive), and k is read there from
60-digit values (an integer known to be an integer, residual checked).  Arg c is split over the
Gaussian primes: c = unit·(1 + i)^t·Π q^(·)·Π π_p^(f_p) with π_p = u + iv, u > v > 0,
u² + v² = p for the split primes p ≡ 1 (mod 4), so Arg c = Σ f_p A_p + sπ/4 (mod 2π) with
A_p = Arg π_p.  Hence κ_a = Σ f_p A_p + rπ with r ∈ Z/4 (:func:`atan_parts`).

The constants π and A_p are Q-linearly independent (unique factorization in Z[i]: a relation
would make Π (π_p/π̄_p)^(n_p) a root of unity), hence Q̄-linearly independent (Baker 1966);
π is transcendental (Lindemann 1882).  That π, the A_p, the log p of kernel/tower.py and e are
algebraically independent, as their independent random values assume, is Schanuel's
conjecture (e.g. Lang 1966, Introduction to Transcendental Numbers, Ch. III) -- the same
assumption the tower already makes for log 2, log 3, π and e.
"""
from __future__ import annotations

import functools
import hashlib
import random
from fractions import Fraction
from typing import Dict, Tuple

import mpmath
import sympy
from sympy.solvers.diophantine.diophantine import cornacchia

REFERENCE_DIGITS = 60
REFERENCE_SLACK = mpmath.mpf(10) ** -30


class BranchUndecided(ValueError):
    """The reference point lies on a branch cut of an argument (a measure-zero event)."""


def reference_value(sym: sympy.Symbol) -> Fraction:
    """The positive rational coordinate of the reference real point x* (depends on the name only)."""
    digest = hashlib.sha256(f"tower-reference:{sym.name}".encode()).digest()
    rng = random.Random(int.from_bytes(digest[:8], "big"))
    return Fraction(rng.randint(1, 10 ** 6), rng.randint(1, 10 ** 6))


def _conjugate(g: sympy.Expr) -> sympy.Expr:
    return sympy.expand(g.xreplace({sympy.I: -sympy.I}))


def _at_reference(g: sympy.Expr) -> Tuple[sympy.Rational, sympy.Rational]:
    subs = {s: sympy.Rational(reference_value(s).numerator, reference_value(s).denominator)
            for s in g.free_symbols}
    re, im = sympy.expand(g.xreplace(subs)).as_real_imag()
    return sympy.Rational(re), sympy.Rational(im)


def _arg(re: sympy.Rational, im: sympy.Rational):
    return mpmath.atan2(mpmath.mpf(int(im.p)) / int(im.q), mpmath.mpf(int(re.p)) / int(re.q))


@functools.lru_cache(maxsize=4096)
def gaussian_prime(p: int) -> Tuple[int, int]:
    """The canonical Gaussian prime u + iv over a prime p ≡ 1 (mod 4): u² + v² = p, u > v > 0."""
    (u, v), = cornacchia(1, 1, p)
    return (max(u, v), min(u, v))


def _gaussian_divide(z: Tuple[int, int], w: Tuple[int, int]):
    """z / w in Z[i], or None when w does not divide z."""
    (a, b), (c, d) = z, w
    n = c * c + d * d
    re, im = a * c + b * d, b * c - a * d
    if re % n or im % n:
        return None
    return (re // n, im // n)


def gaussian_arguments(c: sympy.Expr) -> Tuple[Tuple[Tuple[int, int], ...], Fraction]:
    """Arg c for c ∈ Q(i)^× as (((p, f_p), ...), s): Arg c ≡ Σ f_p A_p + s·π (mod 2π),
    A_p = Arg π_p of :func:`gaussian_prime`, s ∈ Z/4 in [0, 2)."""
    re, im = (sympy.Rational(t) for t in sympy.expand(c).as_real_imag())
    den = sympy.ilcm(re.q, im.q)
    z = (int(re * den), int(im * den))
    parts: Dict[int, int] = {}
    for p, e in sympy.factorint(z[0] * z[0] + z[1] * z[1]).items():
        if p % 4 != 1:
            continue
        u, v = gaussian_prime(p)
        for w, sign in (((u, v), 1), ((u, -v), -1)):
            while True:
                q = _gaussian_divide(z, w)
                if q is None:
                    break
                z = q
                parts[p] = parts.get(p, 0) + sign
    with mpmath.workdps(REFERENCE_DIGITS):
        rest = _arg(re, im) - sum(f * _arg(sympy.Integer(gaussian_prime(p)[0]), sympy.Integer(gaussian_prime(p)[1]))
                                  for p, f in parts.items())
        s = Fraction(int(mpmath.nint(4 * rest / mpmath.pi)), 4)
        if abs(rest - s.numerator * mpmath.pi / s.denominator) > REFERENCE_SLACK:
            raise BranchUndecided(f"Arg {c}")
    return tuple(sorted((p, f) for p, f in parts.items() if f)), s % 2


@functools.lru_cache(maxsize=4096)
def atan_parts(a: sympy.Expr):
    """atan a (a rational in the symbols, or a rational number) as
    (((g*, n), ...), ((p, f_p), ...), r): atan a = Σ n·Φ(g*) + Σ f_p A_p + r·π on the component
    of the reference point x*, with n integers, r ∈ Z/4 (module docstring).
    BranchUndecided when x* lies on a branch cut (then the atom is not exact)."""
    num, den = sympy.fraction(sympy.cancel(sympy.together(a)))
    c, factors = sympy.factor_list(sympy.expand(den + sympy.I * num), gaussian=True)
    phis: Dict[sympy.Expr, int] = {}
    with mpmath.workdps(REFERENCE_DIGITS):
        total = mpmath.mpf(0)
        for g, e in factors:
            gc = _conjugate(g)
            star = min(g, gc, key=sympy.default_sort_key)
            n = int(e) if star == g else -int(e)
            phis[star] = phis.get(star, 0) + n
            re, im = _at_reference(star)
            if im == 0 and re <= 0:
                raise BranchUndecided(f"arg({star}) at the reference point")
            total += n * _arg(re, im)
        primes, s = gaussian_arguments(c)
        nre, _ = _at_reference(sympy.sympify(num))
        dre, _ = _at_reference(sympy.sympify(den))
        if dre == 0:
            raise BranchUndecided(f"{den} vanishes at the reference point")
        value = mpmath.atan(mpmath.mpf(int(nre.p)) / int(nre.q) / (mpmath.mpf(int(dre.p)) / int(dre.q)))
        for p, f in primes:
            u, v = gaussian_prime(p)
            total += f * _arg(sympy.Integer(u), sympy.Integer(v))
        rest = (value - total) / mpmath.pi
        r = Fraction(int(mpmath.nint(4 * rest)), 4)
        if abs(rest - mpmath.mpf(r.numerator) / r.denominator) > REFERENCE_SLACK:
            raise BranchUndecided(f"the constant of atan({a})")
    if (r - s) % 1:                 # κ = Arg c − Arg D + 2πm: r ≡ s modulo integers
        raise BranchUndecided(f"atan({a}): inconsistent constant")
    key = sympy.default_sort_key
    out_phi = tuple(sorted(((g, n) for g, n in phis.items() if n), key=lambda t: key(t[0])))
    return out_phi, primes, r
