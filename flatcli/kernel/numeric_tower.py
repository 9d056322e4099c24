"""The tower's branch convention at a real point, for the numeric evaluator (issue 19 item 4).

The exact evaluators (GF(p), Q, the ring, the certificate's series) read the elementary atoms of a
model in the differential field of kernel/tower.py, with its real branches fixed on the component of
the reference point x* (kernel/tower_args.py, positive coordinates):

* |g| = σ_g·g and sign g = σ_g, σ_g the sign of g at x* (:func:`flatcli.kernel.tower.abs_sign`);
* log b = Σ c·log|f| + Σ c·log p + g by :func:`flatcli.kernel.tower.log_parts` (log means log|·|);
* atan a = Σ n·arg g* + Σ f_p·Arg π_p + r·π by :func:`flatcli.kernel.tower.atan_decomposition`
  (the constants of merged atans read at x*: atan x + atan(1/x) = π/2 at every point);
* b^(n/q) = Π f^(w) · root_q(f)^r over the factors of :func:`flatcli.kernel.tower.radical_parts`
  (a root of an even power of f is a power of σ_f·f), every root a function of the factor's value
  only, consistent over the divisors of q (kernel/tower_roots.py);
* exp(Σ c·log b + rest) = Π b^c · exp(rest) (:func:`flatcli.kernel.tower.split_log_terms`).

The numeric evaluator of kernel/numeric.py reads these atoms *in the same convention*, so that a
decision never depends on which path evaluated it: an identity of the tower (√x·√y = √(xy),
atan x + atan(1/x) = π/2, |x| = x, log(−x) = log x) is 0 at every real point, not only on the
component of x*.  A factor's value a is real at a real point; its q-th root is the positive root
for a > 0 and, for a < 0, |a|^(1/q)·ζ_q with ζ_q = exp(iπ·u/2^e), q = 2^e·w (w odd), u = w^(-1) mod
2^(e+1): ζ_q^q = −1, ζ_q^(q/q') = ζ_q' for q' | q (ζ_q = exp(iπ·c/q) with c ≡ 0 mod w, c ≡ 1 mod
2^(e+1), one element of the profinite integers for all q), and ζ_q = −1 for odd q -- the real
branch, as in GF(p) (odd root of −a = −(root of a)); an even root of a negative value is complex
(the caller reads the final value).  Atoms whose arguments are not rational in the symbols
(log(1 + sin x), |sin x|) have no exact counterpart and keep their principal values, except |g| and
sign g, whose σ_g is then the sign of g's numeric value at x*.
"""
from __future__ import annotations

from typing import Callable, Dict, Optional

import mpmath
import sympy

from .tower import (NotExact, SingularPoint, abs_sign, atan_decomposition, log_parts, radical_parts,
                    split_log_terms)
from .tower_args import gaussian_prime, reference_value

Evaluate = Callable[[sympy.Expr], object]
_REFERENCE_SIGNS: Dict[sympy.Expr, Optional[int]] = {}


def zeta(q: int):
    """ζ_q = exp(iπ·u/2^e) for q = 2^e·w, u = w^(-1) mod 2^(e+1) (module docstring)."""
    e, w = 0, q
    while w % 2 == 0:
        e, w = e + 1, w // 2
    if e == 0:
        return mpmath.mpf(-1)
    u = pow(w, -1, 2 ** (e + 1))
    return mpmath.expjpi(mpmath.mpf(u) / 2 ** e)


def factor_root(a, q: int):
    """The q-th root of the real factor value ``a`` in the convention of the module docstring."""
    if a > 0:
        return mpmath.root(a, q)
    return mpmath.root(-a, q) * zeta(q)


def power(base: sympy.Expr, exponent: sympy.Rational, value: Evaluate):
    """base^exponent over the factors of radical_parts (NotExact when base is not rational in the
    symbols); ``value`` evaluates a factor at the point (ZeroDivisionError for 1/0)."""
    v = mpmath.mpf(1)
    for part in radical_parts(base, sympy.Rational(exponent), extension=True):
        if part[0] is None:
            v = v * (-1) ** part[2]
            continue
        _, f, whole, q, r = part
        a = value(f)
        if isinstance(a, mpmath.mpc):
            raise NotExact("a complex factor value")
        a = mpmath.mpf(a)
        if a == 0:
            if whole < 0:
                raise ZeroDivisionError(f"a negative power of zero in {base}**{exponent}")
            return mpmath.mpf(0)
        v = v * a ** whole
        if r:
            v = v * factor_root(a, q) ** r
    return v


def log_value(arg: sympy.Expr, value: Evaluate):
    """log|arg| by log_parts: Σ c·log|f| + Σ c·log p + g (NotExact when arg has no such form)."""
    total = mpmath.mpf(0)
    for kind, obj, c in log_parts(arg):
        if kind == "prime":
            t = mpmath.log(obj)
        elif kind == "log":
            a = value(obj)
            if a == 0:
                raise ZeroDivisionError(f"log of zero: {obj}")
            t = mpmath.log(abs(a))
        else:
            t = value(obj)
        total += mpmath.mpf(int(c.p)) / int(c.q) * t
    return total


def atan_value(arg: sympy.Expr, value: Evaluate):
    """atan(arg) = Σ n·arg g*(pt) + Σ f_p·Arg π_p + r·π (NotExact when arg is not rational)."""
    phis, primes, r = atan_decomposition(arg)
    total = mpmath.mpf(r.numerator) / r.denominator * mpmath.pi
    for g, n in phis:
        z = value(g)
        if z == 0:
            raise ZeroDivisionError(f"arg of zero: {g}")
        total += n * mpmath.arg(z)
    for p, f in primes:
        u, v = gaussian_prime(p)
        total += f * mpmath.atan2(v, u)
    return total


def exp_value(arg: sympy.Expr, value: Evaluate):
    """exp(Σ c·log b + rest) = Π b^c·exp(rest), or None when arg has no log term."""
    logs, rest = split_log_terms(arg)
    if not logs:
        return None
    v = mpmath.exp(value(rest))
    for b, c in logs:
        v = v * power(b, c, value)
    return v


def reference_sign(g: sympy.Expr, evaluate_at: Callable[[sympy.Expr, Dict], object]) -> Optional[int]:
    """σ_g: the sign of g at the reference point x* (abs_sign for g rational in the symbols, else of
    g's numeric value there by ``evaluate_at(g, values)``); None where g vanishes or is not real at x*."""
    if g in _REFERENCE_SIGNS:
        return _REFERENCE_SIGNS[g]
    try:
        sigma: Optional[int] = abs_sign(g)
    except NotExact:
        values = {s: mpmath.mpf(reference_value(s).numerator) / reference_value(s).denominator
                  for s in g.free_symbols}
        try:
            v = evaluate_at(g, values)
        except (ZeroDivisionError, SingularPoint, NotExact):
            v = mpmath.mpf(0)
        small = mpmath.mpf(10) ** (-mpmath.mp.dps // 3)
        if isinstance(v, mpmath.mpc) or abs(v) <= small:
            sigma = None
        else:
            sigma = 1 if v > 0 else -1
    _REFERENCE_SIGNS[g] = sigma
    return sigma
