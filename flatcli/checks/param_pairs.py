"""Angles from two equations at once, and multiple angles expanded, for the flag-order parameterization.

Fliess, Lévine, Martin, Rouchon 1995 §3 (the crane; Lévine 2009, the two- and three-dimensional
cranes): the direction of the rope is that of the load's acceleration minus gravity, so the rope
angles are angles of vectors of the flat jets.  In the equations the flag order reaches, such an
angle a enters two equations at once, each linear in (cos a, sin a) on the circle,

    p1·sin a + q1·cos a + r1 = 0,    p2·sin a + q2·cos a + r2 = 0,

with p, q, r free of a (they may hold another unknown, the crane's second angle).  The 2×2 system
gives (sin a, cos a) = (Sn, Cn)/Δ by Cramer's rule, Δ = p1·q2 − p2·q1, hence a = atan2(Sn·Δ, Cn·Δ)
(no branch to choose: Δ² > 0) and one equation free of a, Sn² + Cn² = Δ² (:func:`solve_angle_pair`).
When r1 ≡ r2 ≡ 0 the system is homogeneous: it has a solution only where Δ = 0, an equation free of
a that replaces the two, and a follows from their combination p1·E1 + p2·E2 (the crane).

The explicit forms of Lagrangian models hold sin 2θ, cos 2θ (sympy's simplification of
2 sin θ cos θ); :func:`expand_multiple_angles` writes them back in sin θ, cos θ before solving.
"""
from __future__ import annotations

from typing import Optional, Tuple

import sympy

from ..kernel.generic import GenericOracle, SingularPoint
from ..kernel.ore_cancel import cancel
from .param_factor import factor
from .param_solvers import circle_reduced, in_sine_cosine, shifted_trig_rules, tree_size

PAIR_MAX_OPS = 400       # equations up to this size (tree nodes) are read as linear in (cos a, sin a)
Form = Tuple[sympy.Expr, sympy.Expr, sympy.Expr]      # (p, q, r) of p·sin a + q·cos a + r


def expand_multiple_angles(e: sympy.Expr) -> sympy.Expr:
    """e with sin, cos, tan of k·s (k an integer, |k| ≥ 2, s a symbol) written in sin s, cos s
    (sin 2θ = 2 sin θ cos θ, cos 2θ = 2 cos²θ − 1, by sympy's ``expand_trig``); e itself when it
    holds none."""
    rules = {}
    for f in e.atoms(sympy.sin, sympy.cos, sympy.tan):
        k, s = f.args[0].as_coeff_Mul()
        if s.is_Symbol and k.is_Integer and abs(k) >= 2:
            rules[f] = sympy.expand_trig(f)
    return e.xreplace(rules) if rules else e


def is_angle_of(eq: sympy.Expr, unknown: sympy.Symbol) -> bool:
    """Whether the unknown enters eq through sin, cos, tan of ±u + c only (c free of it), at least
    once: a syntactic test, before any decision at random points."""
    s = sympy.Dummy("S")
    return shifted_trig_rules(eq, unknown, s, s) is not None


def linear_on_circle(eq: sympy.Expr, angle: sympy.Symbol, oracle: GenericOracle) -> Optional[Form]:
    """(p, q, r) free of the angle a with eq = 0 ⟺ p·sin a + q·cos a + r = 0 (off the zeros and poles
    of the factors canceled), or None.

    With t = tan(a/2), sin a = 2t/(1 + t²), cos a = (1 − t²)/(1 + t²) (for a, or ±a + c through the
    addition formulas, :func:`shifted_trig_rules`), eq is a rational function of t, exactly, whatever
    identities of the circle it hides; after cancellation its numerator N(t) = α·t² + β·t + γ of
    degree ≤ 2 is (1 + t²)·(p·sin a + q·cos a + r) with p = β/2, q = (γ − α)/2, r = (γ + α)/2 (the
    crane's cos a·(k·cos a + l)/cos a, and sin a·(k·sin a + l·cos a)/sin a written with sin²a =
    1 − cos²a); the other angles' sin² + cos² = 1 first (:func:`circle_reduced`).  (p, q) ≢ 0 is
    decided at the oracle's random points."""
    if tree_size(eq, PAIR_MAX_OPS) > PAIR_MAX_OPS:
        return None
    eq = circle_reduced(eq, PAIR_MAX_OPS)
    S, C, t = sympy.Dummy("S"), sympy.Dummy("C"), sympy.Dummy("t")
    e = in_sine_cosine(eq, angle, S, C)
    if e is None:
        return None
    e = e.xreplace({S: 2 * t / (1 + t ** 2), C: (1 - t ** 2) / (1 + t ** 2)})
    num, _ = sympy.fraction(cancel(sympy.together(e)))
    if not num.is_polynomial(t):
        return None
    poly = sympy.Poly(num, t)
    if poly.degree() > 2:
        return None
    alpha, beta, gamma = (poly.coeff_monomial(t ** k) for k in (2, 1, 0))
    p, q, r = (circle_reduced(sympy.expand(k), PAIR_MAX_OPS)
               for k in (beta / 2, (gamma - alpha) / 2, (gamma + alpha) / 2))
    try:
        if oracle.is_zero(p) and oracle.is_zero(q):
            return None
    except SingularPoint:
        return None
    return p, q, r


def solve_angle_pair(first: Form, second: Form, oracle: GenericOracle):
    """The angle from two equations p·sin a + q·cos a + r = 0 (the forms (p, q, r) of
    :func:`linear_on_circle`), by Cramer's rule (module docstring).  Returns ``("angle",
    atan2(Sn·Δ, Cn·Δ), Sn² + Cn² − Δ²)`` (the last None when it vanishes identically),
    ``("condition", a, Δ)`` for a homogeneous pair (Δ = 0 is the equation left, a from the
    combination of the two, :func:`_gram_combination`), or None (Δ ≡ 0: the two equations are
    one).  Common factors of Sn, Cn, Δ are canceled (the quotient (Sn, Cn)/Δ is unchanged)."""
    (p1, q1, r1), (p2, q2, r2) = first, second
    det = sympy.expand(p1 * q2 - p2 * q1)
    try:
        if oracle.is_zero(det):
            return None
        if oracle.is_zero(r1) and oracle.is_zero(r2):
            return "condition", _gram_combination(first, second), factor(det)
        sn, cn = sympy.expand(q1 * r2 - q2 * r1), sympy.expand(p2 * r1 - p1 * r2)
        common = sympy.gcd(sympy.gcd(sn, cn), det)
        sn, cn, det = (factor(cancel(t / common)) for t in (sn, cn, det))
        rest = circle_reduced(factor(sn ** 2 + cn ** 2 - det ** 2), PAIR_MAX_OPS)
        left = None if oracle.is_zero(rest) else rest
    except SingularPoint:
        return None
    if det.is_number:
        sign = sympy.sign(det)
        return "angle", sympy.atan2(sign * sn, sign * cn), left
    return "angle", sympy.atan2(factor(sn * det), factor(cn * det)), left


def _gram_combination(first: Form, second: Form) -> sympy.Expr:
    """a = atan(−Q/P) from p1·E1 + p2·E2 = P·sin a + Q·cos a, P = p1² + p2², Q = p1·q1 + p2·q2, for a
    homogeneous pair E_i = p_i·sin a + q_i·cos a (Δ ≢ 0, so p1, p2 are not both ≡ 0): where Δ = 0
    the two are proportional and this solves both, on the branch where cos a has the sign of P > 0,
    i.e. a in (−π/2, π/2) (the crane's rope angle with a positive rope length:
    (g − ÿ)²·sin θ + (g − ÿ)·(η̈·sin φ + ξ̈·cos φ)·cos θ = 0 once φ is known)."""
    (p1, q1, _), (p2, q2, _) = first, second
    return sympy.atan(-circle_reduced(cancel((p1 * q1 + p2 * q2) / (p1 ** 2 + p2 ** 2)), PAIR_MAX_OPS))
