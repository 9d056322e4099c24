"""Univariate polynomials over GF(p) (p = :data:`~flatcli.kernel.generic.PRIME`), dense.

A polynomial is a list of coefficients, constant term first, without trailing zeros
(the zero polynomial is ``[]``).  Only what the reduction test needs to decide, from
values of a rational function of one unknown λ at many points, whether several such
functions have a common zero: Newton interpolation, rational reconstruction by the
extended Euclidean algorithm (the Padé form of the interpolant; von zur Gathen &
Gerhard, *Modern Computer Algebra*, §5.7), and the gcd.
"""
from __future__ import annotations

import random
from typing import List, Optional, Sequence, Tuple

from .generic import PRIME

Poly = List[int]


def _inv(a: int) -> int:
    return pow(a, PRIME - 2, PRIME)


def trim(a: Sequence[int]) -> Poly:
    """The coefficients mod PRIME without trailing zeros."""
    a = [x % PRIME for x in a]
    while a and not a[-1]:
        a.pop()
    return a


def degree(a: Poly) -> int:
    """The degree (−1 for the zero polynomial)."""
    return len(a) - 1          # -1 for the zero polynomial


def evaluate(a: Poly, x: int) -> int:
    """a(x) in GF(p) by Horner's rule."""
    v = 0
    for c in reversed(a):
        v = (v * x + c) % PRIME
    return v


def sub(a: Poly, b: Poly) -> Poly:
    """a − b."""
    n = max(len(a), len(b))
    return trim([(a[i] if i < len(a) else 0) - (b[i] if i < len(b) else 0) for i in range(n)])


def mul(a: Poly, b: Poly) -> Poly:
    """a·b (schoolbook product)."""
    if not a or not b:
        return []
    out = [0] * (len(a) + len(b) - 1)
    for i, x in enumerate(a):
        if x:
            for j, y in enumerate(b):
                out[i + j] += x * y
    return trim(out)


def divmod_poly(a: Poly, b: Poly) -> Tuple[Poly, Poly]:
    """(q, r) with a = q·b + r and deg r < deg b (ZeroDivisionError for b = 0)."""
    if not b:
        raise ZeroDivisionError("division by the zero polynomial")
    r = list(a)
    q = [0] * max(0, len(a) - len(b) + 1)
    lead = _inv(b[-1])
    for k in range(len(a) - len(b), -1, -1):
        c = r[k + len(b) - 1] * lead % PRIME
        q[k] = c
        if c:
            for j, y in enumerate(b):
                r[k + j] = (r[k + j] - c * y) % PRIME
    return trim(q), trim(r[:len(b) - 1])


def gcd(a: Poly, b: Poly) -> Poly:
    """Monic gcd (``[]`` only when both are zero)."""
    a, b = trim(a), trim(b)
    while b:
        a, b = b, divmod_poly(a, b)[1]
    if not a:
        return []
    lead = _inv(a[-1])
    return [c * lead % PRIME for c in a]


def interpolate(xs: Sequence[int], ys: Sequence[int]) -> Poly:
    """The polynomial of degree < len(xs) through the points (Newton's divided differences)."""
    n = len(xs)
    coef = [y % PRIME for y in ys]
    for j in range(1, n):
        for i in range(n - 1, j - 1, -1):
            coef[i] = (coef[i] - coef[i - 1]) * _inv((xs[i] - xs[i - j]) % PRIME) % PRIME
    out: Poly = []
    for i in range(n - 1, -1, -1):
        out = sub(mul(out, [-xs[i] % PRIME, 1]), [-coef[i]])   # out*(x - xs[i]) + coef[i]
    return out


def rational_function_reconstruction(xs: Sequence[int], ys: Sequence[int]) -> Optional[Tuple[Poly, Poly]]:
    """(N, D) with N/D = y at every x, deg N + deg D < len(xs), gcd(N, D) = 1, or None.

    The extended Euclidean algorithm on (∏(λ - x_i), interpolant) stopped at the first
    remainder of degree < len(xs)/2; unique when it exists (MCA Thm 5.16)."""
    n = len(xs)
    m: Poly = [1]
    for x in xs:
        m = mul(m, [-x % PRIME, 1])
    r0, r1 = m, interpolate(xs, ys)
    t0, t1 = [], [1]
    half = n // 2
    while r1 and degree(r1) >= half:
        q, r = divmod_poly(r0, r1)
        r0, r1 = r1, r
        t0, t1 = t1, sub(t0, mul(q, t1))
    if not t1:
        return None
    N, D = r1, t1
    if any(evaluate(D, x) == 0 for x in xs):
        return None
    g = gcd(N, D) if N else [1]
    if degree(g) > 0:
        N, D = divmod_poly(N, g)[0], divmod_poly(D, g)[0]
    return N, D


def powmod(base: Poly, e: int, m: Poly) -> Poly:
    """base**e mod m."""
    out: Poly = [1]
    b = divmod_poly(base, m)[1]
    while e:
        if e & 1:
            out = divmod_poly(mul(out, b), m)[1]
        b = divmod_poly(mul(b, b), m)[1]
        e >>= 1
    return out


def roots(a: Poly, seed: int = 0) -> Optional[List[int]]:
    """The roots of a in GF(p), or None if a has a root outside GF(p) or a repeated factor
    whose roots are not all in GF(p) (then its GF(p)-roots do not account for its zeros).

    gcd(a, λ^p - λ) collects the distinct linear factors; Cantor-Zassenhaus splits them."""
    a = trim(a)
    if degree(a) <= 0:
        return []
    x = [0, 1]
    lin = gcd(a, sub(powmod(x, PRIME, a), x))
    # every irreducible factor of a must be linear: the squarefree part must equal lin
    rest = a
    while degree(rest) > 0:
        g = gcd(rest, lin)
        if degree(g) <= 0:
            return None
        rest = divmod_poly(rest, g)[0]
    rng = random.Random(seed)
    out: List[int] = []
    todo = [lin]
    while todo:
        f = todo.pop()
        if degree(f) == 1:
            out.append(-f[0] * _inv(f[1]) % PRIME)
            continue
        while True:
            c = rng.randrange(PRIME)
            h = gcd(f, sub(powmod([c, 1], (PRIME - 1) // 2, f), [1]))
            if 0 < degree(h) < degree(f):
                todo += [h, divmod_poly(f, h)[0]]
                break
    return sorted(out)
