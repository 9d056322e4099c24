"""One unknown from one equation, for the parameterization (:mod:`flatcli.checks.parameterization`).

Closed-form solvers used one unknown at a time (Fliess, Levine, Martin, Rouchon 1995, §3: the
flag is solved triangularly): the root of a quadratic, an angle through its tangent (atan or
atan2), through its sine or cosine, and through the homogeneous linear factors in (cos θ, sin θ)
of the numerator of an equation polynomial in them.  Every root found here is only a candidate:
the caller checks the whole parameterization by substitution at random jets.
"""
from __future__ import annotations

from typing import Optional

import sympy

from ..kernel.generic import GenericOracle, SingularPoint
from ..kernel.ore_cancel import cancel
from ..kernel.ore_diff import diff
from . import param_factor


def tree_size(e: sympy.Expr, limit: int = 1200) -> int:
    """Number of nodes of the expression tree, counted up to ``limit + 1`` (deterministic, and
    cheap even on the huge trees of high derivatives)."""
    n = 0
    for _ in sympy.preorder_traversal(e):
        n += 1
        if n > limit:
            break
    return n


def solve_quadratic(eq: sympy.Expr, unknown: sympy.Symbol) -> Optional[sympy.Expr]:
    """A root of eq = 0 when its numerator is a polynomial of degree 2 in the unknown.

    General ``sympy.solve`` is not used: on some 100-node equations it ran for minutes.  The
    root with +sqrt is taken; the substitution check decides whether this branch is right.
    """
    num = sympy.numer(sympy.together(eq))
    if not num.is_polynomial(unknown):
        return None
    P = sympy.Poly(num, unknown)
    if P.degree() != 2:
        return None
    a, b, c = P.all_coeffs()
    if any(unknown in k.free_symbols for k in (a, b, c)):
        return None
    return (-b + sympy.sqrt(b ** 2 - 4 * a * c)) / (2 * a)


def solve_through_tangent(eq: sympy.Expr, unknown: sympy.Symbol, two_argument: bool = False) -> Optional[sympy.Expr]:
    """θ = atan(T) when eq depends on θ only through sin θ, cos θ, tan θ and, with sin θ = T cos θ,
    becomes cos θ^k · g(T) with g free of θ (e.g. a·sin θ − b·cos θ = 0 gives θ = atan(b/a)).
    The same for one shifted angle θ ± c (c free of θ, e.g. θ0 − θ1 of a trailer): θ = ±(atan(T) − c).
    With ``two_argument`` a linear g gives θ = atan2(n, d) for T = n/d (the flag-order route: the
    heading of a car from its velocity (ẋ, ẏ), defined all around the circle)."""
    trig = {f for f in eq.atoms(sympy.sin, sympy.cos, sympy.tan) if unknown in f.free_symbols}
    args = {f.args[0] for f in trig}
    if len(args) == 1 and args != {unknown}:
        arg = args.pop()
        slope = sympy.diff(arg, unknown)
        if slope not in (1, -1) or unknown in sympy.diff(arg, unknown).free_symbols:
            return None
        phi = sympy.Dummy("phi")
        rest = arg - slope * unknown
        inner = solve_through_tangent(eq.xreplace({f: f.func(phi) for f in trig}), phi)
        if inner is None or unknown in inner.free_symbols:
            return None
        return (inner - rest) / slope
    if not trig or any(f.args[0] != unknown for f in trig):
        return None
    T = sympy.Dummy("T")
    c = sympy.cos(unknown)
    e = sympy.together(eq.xreplace({sympy.tan(unknown): T, sympy.sin(unknown): T * c}))
    num = param_factor.factor(sympy.numer(e))
    factors = sympy.Mul.make_args(num)
    rest = sympy.Mul(*[f for f in factors if not (f == c or (f.is_Pow and f.base == c))])
    if unknown in rest.free_symbols or T not in rest.free_symbols:
        return None
    slope = diff(rest, T)
    if T not in slope.free_symbols:
        if slope == 0:
            return None
        ratio = cancel(-rest.xreplace({T: 0}) / slope)
        if two_argument:
            n, d = sympy.fraction(ratio)
            return sympy.atan2(n, d)
        return sympy.atan(ratio)
    root = solve_quadratic(rest, T)
    return sympy.atan(root) if root is not None else None


def solve_through_tangent_reduced(eq: sympy.Expr, unknown: sympy.Symbol,
                                   oracle: GenericOracle) -> Optional[sympy.Expr]:
    """θ = atan(T) for an equation polynomial in sin θ, cos θ (tan θ) whose numerator, with
    sin θ = T·c and c² = cos²θ = 1/(1 + T²), is c^j·g(T) (the crane's load direction:
    −ÿ2 + (−g sin θ − (ÿ1 + g sin θ cos θ) cos θ/(1 − cos²θ)) sin θ = 0); the factors of g, linear
    or quadratic, are tried in turn, and a root is kept only if it solves the equation (decided at
    random points: clearing denominators may add roots)."""
    trig = {f for f in eq.atoms(sympy.sin, sympy.cos, sympy.tan) if unknown in f.free_symbols}
    if not trig or any(f.args[0] != unknown for f in trig):
        return None
    T, c = sympy.Dummy("T"), sympy.Dummy("c")
    e = eq.xreplace({sympy.tan(unknown): T, sympy.sin(unknown): T * c, sympy.cos(unknown): c})
    num = sympy.numer(sympy.together(e))
    if unknown in num.free_symbols or not num.is_polynomial(c):
        return None
    poly = sympy.Poly(sympy.expand(num), c)
    even = sum((k * (1 / (1 + T ** 2)) ** (d[0] // 2) for d, k in poly.terms() if d[0] % 2 == 0), sympy.Integer(0))
    odd = sum((k * (1 / (1 + T ** 2)) ** (d[0] // 2) for d, k in poly.terms() if d[0] % 2 == 1), sympy.Integer(0))
    for part, other in ((even, odd), (odd, even)):
        if other == 0 or cancel(other) == 0:
            g = param_factor.factor(sympy.numer(sympy.together(part)))
            for factor in sorted({f.base if f.is_Pow else f for f in sympy.Mul.make_args(g)
                                  if T in f.free_symbols}, key=sympy.default_sort_key):
                slope = diff(factor, T)
                root = (cancel(-factor.xreplace({T: 0}) / slope) if T not in slope.free_symbols
                        else solve_quadratic(factor, T))
                if root is None:
                    continue
                try:                # a root of the cleared denominators (sin θ = 0 above) is no solution
                    if oracle.is_zero(eq.xreplace({unknown: sympy.atan(root)})):
                        return sympy.atan(root)
                except SingularPoint:
                    continue
    return None


def solve_through_sine(eq: sympy.Expr, unknown: sympy.Symbol) -> Optional[sympy.Expr]:
    """θ = asin(S) (acos(C)) when eq depends on θ only through sin θ (cos θ) and is linear in it
    (e.g. a − u·sin θ = 0 gives θ = asin(a/u)); the principal value is taken."""
    trig = {f for f in eq.atoms(sympy.sin, sympy.cos, sympy.tan) if unknown in f.free_symbols}
    kinds = {type(f) for f in trig}
    if len(trig) != 1 or kinds == {sympy.tan} or next(iter(trig)).args[0] != unknown:
        return None
    f = next(iter(trig))
    S = sympy.Dummy("S")
    e = eq.xreplace({f: S})
    if unknown in e.free_symbols:
        return None
    slope = diff(e, S)
    if S in slope.free_symbols or slope == 0:
        return None
    inverse = sympy.asin if isinstance(f, sympy.sin) else sympy.acos
    return inverse(-e.xreplace({S: 0}) / slope)


TRIG_MAX_OPS = 3000      # equations up to this size (tree nodes) are searched for factors in (cos θ, sin θ)


def solve_through_trig_factors(eq: sympy.Expr, unknown: sympy.Symbol, oracle: GenericOracle) -> Optional[sympy.Expr]:
    """θ = atan2(−b, a) for a factor a·sin θ + b·cos θ (a, b free of θ) of the numerator of eq.

    eq must depend on θ only through sin, cos, tan of ±θ + c (:func:`shifted_trig_rules`); with
    S = sin θ, C = cos θ independent
    symbols its numerator N(S, C) is factored, and every factor homogeneous of degree 1 in (S, C)
    gives (cos θ, sin θ) ∝ (a, −b), the angle of a vector (Fliess-Levine-Martin-Rouchon 1995 §3:
    the satellite's Euler angle θ from the rotated angular accelerations).  Factors are tried in
    sympy's canonical order; a root is kept only if the numerator vanishes there and the
    denominator does not, decided exactly (:func:`on_circle_zero`; clearing denominators may add
    roots, and S² + C² = 1 is not used by the factoring).
    Nonzero multiples of S² + C² are not factors of interest.  The branch: cos θ has the sign of a.
    """
    if tree_size(eq, TRIG_MAX_OPS) > TRIG_MAX_OPS:
        return None
    S, C = sympy.Dummy("S"), sympy.Dummy("C")
    e = in_sine_cosine(eq, unknown, S, C)
    if e is None:
        return None
    num, den = sympy.fraction(sympy.together(e))
    if not (num.is_polynomial(S, C) and den.is_polynomial(S, C)):
        return None
    _, factors = sympy.factor_list(on_circle_form(num, S, C, oracle))
    for factor, _ in sorted(factors, key=lambda fm: sympy.default_sort_key(fm[0])):
        if not ({S, C} & factor.free_symbols) or not factor.is_polynomial(S, C):
            continue
        poly = sympy.Poly(factor, S, C)
        if poly.total_degree() != 1 or not poly.is_homogeneous:
            continue
        a, b = poly.coeff_monomial(S), poly.coeff_monomial(C)
        if a == 0:
            continue                           # cos θ = 0: a constant angle, not a function of the jets
        try:
            if on_circle_zero(num, S, C, a, b, oracle) and not on_circle_zero(den, S, C, a, b, oracle):
                return sympy.atan2(-b, a)
        except SingularPoint:
            continue
    return None


def in_sine_cosine(eq: sympy.Expr, unknown: sympy.Symbol, S: sympy.Symbol, C: sympy.Symbol) -> Optional[sympy.Expr]:
    """eq with sin, cos, tan of ±θ + c written in S = sin θ, C = cos θ (:func:`shifted_trig_rules`),
    or None when θ enters it otherwise (or not through them at all)."""
    rules = shifted_trig_rules(eq, unknown, S, C)
    if rules is None:
        return None
    e = eq.xreplace(rules)
    return None if unknown in e.free_symbols else e


def shifted_trig_rules(eq: sympy.Expr, unknown: sympy.Symbol, S: sympy.Symbol, C: sympy.Symbol):
    """sin, cos, tan of ±θ + c (c free of θ, e.g. θ1 − θ2 of a trailer) in terms of S = sin θ,
    C = cos θ by the addition formulas; None when θ enters a trigonometric function otherwise."""
    rules = {}
    for f in eq.atoms(sympy.sin, sympy.cos, sympy.tan):
        if unknown not in f.free_symbols:
            continue
        arg = f.args[0]
        sign = sympy.diff(arg, unknown)
        if sign not in (1, -1):
            return None
        c = arg - sign * unknown
        if unknown in c.free_symbols:
            return None
        sin, cos = sign * S * sympy.cos(c) + C * sympy.sin(c), C * sympy.cos(c) - sign * S * sympy.sin(c)
        rules[f] = {sympy.sin: sin, sympy.cos: cos, sympy.tan: sin / cos}[f.func]
    return rules or None


def on_circle_zero(p: sympy.Expr, S: sympy.Symbol, C: sympy.Symbol, a: sympy.Expr, b: sympy.Expr,
                   oracle: GenericOracle) -> bool:
    """Whether the polynomial p(S, C) vanishes at (S, C) = (−b, a)/√(a² + b²), decided exactly: with
    S = −b·t, C = a·t, p is A(t²) + t·B(t²); t² = 1/(a² + b²) makes A and B rational in the jets, and
    t is not (generically), so p vanishes there iff A ≡ 0 and B ≡ 0 (at the oracle's random points).
    A and B are built from the coefficients of p in (S, C), unexpanded (the oracle evaluates them
    as they stand; expanding p(−b·t, a·t) multiplied out the large a, b of the satellite)."""
    q = 1 / (a ** 2 + b ** 2)
    parts = {0: [], 1: []}
    for (i, j), k in sympy.Poly(p, S, C).terms():      # k S^i C^j -> k (-b)^i a^j t^(i+j), t^2 = q
        parts[(i + j) % 2].append(k * (-b) ** i * a ** j * q ** ((i + j) // 2))
    even, odd = sympy.Add(*parts[0]), sympy.Add(*parts[1])
    return oracle.is_zero(even) and oracle.is_zero(odd)


def on_circle_form(p: sympy.Expr, S: sympy.Symbol, C: sympy.Symbol, oracle: GenericOracle) -> sympy.Expr:
    """A homogeneous polynomial equal to p(S, C) on the circle S² + C² = 1, when there is one:
    each monomial of degree k is multiplied by (S² + C²)^((D − k)/2), D the largest degree of its
    parity; when the part of one parity vanishes identically (decided at the oracle's random
    points), the other is the form (the pendulum's a·S³·(C·ÿ1 − S·(ÿ2 + 1)) is hidden in
    C·ẏ2²·(C² + S² − 1) + ...).  Otherwise p itself."""
    poly = sympy.Poly(sympy.expand(p), S, C)
    parts = {}
    for parity in (0, 1):
        terms = [(i, j, k) for (i, j), k in poly.terms() if (i + j) % 2 == parity]
        if terms:
            top = max(i + j for i, j, _ in terms)
            parts[parity] = sympy.Add(*[k * S ** i * C ** j * (S ** 2 + C ** 2) ** ((top - i - j) // 2)
                                        for i, j, k in terms])
    if len(parts) == 1:
        return next(iter(parts.values()))
    for parity in (0, 1):
        try:
            if oracle.is_zero(parts[1 - parity]):
                return parts[parity]
        except SingularPoint:
            continue
    return p


def trig_obstruction(eq: sympy.Expr, unknown: sympy.Symbol) -> Optional[str]:
    """Why eq = 0 is not polynomial in sin θ, cos θ, when θ enters sin, cos, tan of k·θ + c with
    some slope k ≠ ±1: a rational k (a multiple angle) is outside the solver's rules; a k that is
    not a rational number (e.g. the ratio of inertias of the coupled rigid bodies, Rathinam-Sluis
    1995 §4.1, with th1 = (Y3 − β·th2)/α) makes the equation transcendental in θ for symbolic
    parameters, with no closed form by atan, asin or roots."""
    slopes = set()
    for f in eq.atoms(sympy.sin, sympy.cos, sympy.tan):
        if unknown in f.free_symbols:
            slopes.add(sympy.diff(f.args[0], unknown))
    odd = sorted((k for k in slopes if k not in (1, -1)), key=sympy.default_sort_key)
    if not odd:
        return None
    name = unknown.name
    if any(unknown in k.free_symbols for k in odd):
        return (f"{name} enters a trigonometric function of its equation through an argument nonlinear in "
                f"{name}, outside the solver's rules")
    shown = ", ".join(sympy.sstr(k) for k in odd)
    if all(k.is_Rational for k in odd):
        return (f"{name} enters its equation through multiple angles (slopes {shown}), which the solver "
                f"does not expand")
    return (f"the equation reached for {name} holds trigonometric functions of k*{name} + c with k in "
            f"{{{shown}}}, not rational numbers, besides those of {name}: it is transcendental in {name} for "
            f"symbolic parameters, with no closed form by atan, asin or roots ({name} is a function of the "
            f"flat jets by the implicit function theorem only)")


CIRCLE_MAX_OPS = 400     # expressions up to this size (tree nodes) are reduced on the circles of their angles


def circle_reduced(e: sympy.Expr, limit: int = CIRCLE_MAX_OPS) -> sympy.Expr:
    """e rewritten with sin²a = 1 − cos²a for every angle a of its sines and cosines (a a symbol:
    a flat jet or the placeholder of a solved angle), as one canceled fraction; e itself when that
    is not smaller (tree nodes) or e is larger than ``limit``.  With S = sin a, C = cos a
    independent, the numerator and denominator are polynomials in S, C reduced modulo S² + C² − 1
    (the remainder is linear in S), which collapses sin²a/cos a + cos a to 1/cos a: the size of the
    parameterization's `where` entries (satellite, Rouchon 1992 §2.1) stays that of the system."""
    if tree_size(e, limit) > limit:
        return e
    trig = sorted({f for f in e.atoms(sympy.sin, sympy.cos, sympy.tan) if f.args[0].is_Symbol},
                  key=sympy.default_sort_key)
    angles = sorted({f.args[0] for f in trig}, key=sympy.default_sort_key)
    S = {a: sympy.Dummy(f"S_{a.name}") for a in angles}
    C = {a: sympy.Dummy(f"C_{a.name}") for a in angles}
    rules = {}
    for f in trig:
        a = f.args[0]
        rules[f] = {sympy.sin: S[a], sympy.cos: C[a], sympy.tan: S[a] / C[a]}[f.func]
    num, den = sympy.fraction(sympy.together(e.xreplace(rules)))
    gens = [S[a] for a in angles]
    try:
        parts = [_reduce_on_circle(sympy.Poly(p, *gens), S, C, angles) if gens else p for p in (num, den)]
    except sympy.PolynomialError:
        return e
    back = {S[a]: sympy.sin(a) for a in angles}
    back.update({C[a]: sympy.cos(a) for a in angles})
    out = param_factor.factor(cancel(parts[0] / parts[1])).xreplace(back)   # = sympy.factor, faster
    return out if tree_size(out, limit) < tree_size(e, limit) else e


def _reduce_on_circle(poly: sympy.Poly, S, C, angles) -> sympy.Expr:
    """The polynomial with every S_a^k replaced by S_a^(k mod 2)·(1 − C_a²)^(k div 2), expanded."""
    out = []
    for monom, coeff in poly.terms():
        term = coeff
        for a, k in zip(angles, monom):
            term *= S[a] ** (k % 2) * (1 - C[a] ** 2) ** (k // 2)
        out.append(term)
    return sympy.expand(sympy.Add(*out))
