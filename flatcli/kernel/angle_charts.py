"""Coordinates in which every trigonometric argument is a coordinate (or an integer multiple of one).

A model rewritten by a random state map (flatcli.rewrite, DESIGN §2.6) carries sines of compound
arguments such as sin(z_6 − z_5²/18) or sin(z_5/2).  At a rational point such an atom has no exact
rational value, while sin(q) and cos(q) of a coordinate q do at the circle points (rational tangent
of the half angle).  :func:`search_coordinates` finds a triangular, invertible change of coordinates
q̂ = a(q) (an argument a linear in one state with a constant coefficient) after which every argument
is an integer-linear combination of coordinates, and returns the map back.  A change of state
coordinates is a diffeomorphism (a static Lie-Bäcklund isomorphism: Fliess, Lévine, Martin, Rouchon
1995), so flatness, flat outputs (mapped back) and the ruled-manifold property are the same in both
charts.  Pure sympy.
"""
from __future__ import annotations

from typing import Dict, Tuple

import sympy

from .jets import ExplicitSystem

__all__ = ["angle_coordinates", "angle_step", "integer_angles", "search_coordinates", "integer_linear"]


def integer_linear(arg: sympy.Expr, states) -> bool:
    """Whether arg is Σ c_i q_i with rational c_i and no constant term (exact circle values)."""
    if not arg.is_polynomial(*states):
        return False
    p = sympy.Poly(arg, *states)
    return p.total_degree() <= 1 and p.coeff_monomial(1) == 0 and all(c.is_Rational for c in p.coeffs())


def angle_step(system: ExplicitSystem, used: set):
    """(state s, argument a, coefficient c) for the first sine/cosine argument a that is not an
    integer-linear combination of the states but is linear in an unused state s with a constant
    rational coefficient c; None when there is none."""
    states = list(system.states)
    atoms = set()
    for e in system.f:
        atoms |= sympy.sympify(e).atoms(sympy.sin, sympy.cos, sympy.tan)
    for t in sorted(atoms, key=sympy.default_sort_key):
        arg = t.args[0]
        if integer_linear(arg, states):
            continue
        for q in states:
            if q in used or not arg.has(q) or not arg.is_polynomial(q):
                continue
            p = sympy.Poly(arg, q)
            if p.degree() == 1 and p.coeff_monomial(q).is_Rational:
                return q, arg, p.coeff_monomial(q)
    return None


def angle_coordinates(system: ExplicitSystem) -> Tuple[ExplicitSystem, Dict[sympy.Symbol, sympy.Expr]]:
    """The system in coordinates where the trigonometric arguments are coordinates: while some
    argument a (a rewritten PVTOL's z_6 − z_5²/18, an angle with an offset z_4 − 1, an argument that
    itself contains a sine) is linear in a state q not yet replaced, with a constant coefficient c,
    q is replaced by the new coordinate q̂ = a (q = (q̂ − (a − c q))/c: triangular, invertible).  Returns
    the new system (the new coordinates keep the old names) and {q̂: q̂ as a function of the original
    states}, which brings a function of the new coordinates back."""
    back: Dict[sympy.Symbol, sympy.Expr] = {q: q for q in system.states}
    used: set = set()
    for _ in range(len(system.states)):
        step = angle_step(system, used)
        if step is None:
            break
        q, arg, c = step
        used.add(q)
        rhs = dict(zip(system.states, system.f))
        velocity = sum((sympy.diff(arg, x) * rhs[x] for x in system.states if arg.has(x)), sympy.Integer(0))
        inverse = {q: (q - (arg - c * q)) / c}
        f = tuple((velocity if x == q else e).xreplace(inverse) for x, e in zip(system.states, system.f))
        back = {**back, q: arg.xreplace(back)}
        system = ExplicitSystem(system.states, system.inputs, f, system.singular, system.origin)
    return system, {q: e for q, e in back.items() if e != q}


def search_coordinates(system: ExplicitSystem) -> Tuple[ExplicitSystem, Dict[sympy.Symbol, sympy.Expr]]:
    """:func:`angle_coordinates`, then :func:`integer_angles`, and the composed map back (each final
    coordinate as a function of the original states)."""
    angled, back1 = angle_coordinates(system)
    scaled, back2 = integer_angles(angled)
    full = {q: sympy.sympify(back2.get(q, q)).xreplace(back1) for q in system.states}
    return scaled, {q: e for q, e in full.items() if e != q}


def integer_angles(system: ExplicitSystem) -> Tuple[ExplicitSystem, Dict[sympy.Symbol, sympy.Expr]]:
    """The system in the coordinates q̂ = q / D_q, D_q the least common denominator of the coefficients
    of q in the arguments of sin, cos and tan (a rewritten crane's sin(z_5/2)), and the substitution
    {q̂: q / D_q} that brings a function of q̂ back.  With integer multiples only, the circle points of
    the coordinates give exact rational values of every trigonometric atom."""
    den: Dict[sympy.Symbol, int] = {}
    for e in system.f:
        for t in sympy.sympify(e).atoms(sympy.sin, sympy.cos, sympy.tan):
            for q in t.args[0].free_symbols & set(system.states):
                c = sympy.Poly(t.args[0], q).coeff_monomial(q) if t.args[0].is_polynomial(q) else None
                if c is not None and c.is_Rational:
                    den[q] = int(sympy.ilcm(den.get(q, 1), c.q))
    scale = {q: d for q, d in den.items() if d > 1}
    if not scale:
        return system, {}
    forward = {q: d * q for q, d in scale.items()}
    f = tuple(sympy.sympify(e).xreplace(forward) / scale.get(q, 1) for q, e in zip(system.states, system.f))
    back = {q: q / d for q, d in scale.items()}
    return ExplicitSystem(system.states, system.inputs, f, system.singular, system.origin), back
