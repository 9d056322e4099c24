"""Exact proofs that sampled conditions on the unknowns λ have no solution off the excluded set:
the saturation of their ideal by the nonzero conditions, by a Gröbner basis over Q.

The reduction test's conditions must vanish at every point (Rathinam–Sluis 1995 §3), so the span
read at the first few points already holds necessary conditions: if they have no solution with the
excluded factors g_j nonzero, the whole span has none.  For polynomials f_i and g = Π g_j,
{f = 0, g ≠ 0} is empty iff 1 ∈ ⟨f, 1 − t·g⟩ (Rabinowitsch's trick; Cox–Little–O'Shea, *Ideals,
Varieties, and Algorithms*, §4.4 Thm 14 and §4.2 Thm 2), and ⟨f, 1 − t·g⟩ ∩ Q[λ] is the saturation
⟨f⟩ : g^∞, whose zero set off {g = 0} is the same set (§3.1, the elimination theorem, with an
elimination order for t).  The reduced basis of that saturation is what the factoring solver then
reads: far smaller polynomials than the span's own at degree 3–4.

The sampled polynomials have coefficients of hundreds of digits, so a basis over Q costs from
milliseconds to seconds.  It is computed only where the same computation in GF(p) (with counted
work bounds, :func:`bounded_groebner`) predicts a proof: the unit ideal, or a basis, read back
to Q by rational reconstruction, on which the solver finds no component.  The proof itself is the
basis over Q (for a prime that is not unlucky, the same pairs are reduced, so the bounds of the
GF(p) run bound its work); the prediction only decides whether to try.
"""
from __future__ import annotations

from typing import Callable, List, Optional, Sequence

import sympy
from sympy import QQ
from sympy.polys.domains import GF
from sympy.polys.groebnertools import groebner, red_groebner, spoly
from sympy.polys.orderings import ProductOrder, grevlex, lex
from sympy.polys.polyerrors import CoercionFailed, PolynomialError
from sympy.polys.rings import PolyRing

from ...kernel.tower import PRIME, rational_reconstruction

#: deterministic bounds on when a basis is attempted and how far (outside them, or when the work
#: bounds are reached, the caller keeps its other route): the number of unknowns, the total degree
#: of the polynomials, their number and that of the excluded factors; the S-polynomials reduced and
#: the terms of one basis element in the GF(p) run (Buchberger's algorithm, counted, not timed).
#: The 3D rigid body's pre-checks have 2-3 unknowns, degree <= 7 and up to 18 polynomials.
MAX_SATURATION_UNKNOWNS = 4
MAX_SATURATION_DEGREE = 8
MAX_SATURATION_POLYS = 64
MAX_SATURATION_EXCLUDED = 8
MAX_SATURATION_PAIRS = 400
MAX_SATURATION_TERMS = 400

#: t first (lex on t), then graded reverse lex on λ: an elimination order for t (a block order,
#: Cox-Little-O'Shea §3.1 and §2.4 Exercise 9), far cheaper than lex on every variable
_ELIMINATE_T = ProductOrder((lex, lambda m: m[:1]), (grevlex, lambda m: m[1:]))


def bounded_groebner(F, R) -> Optional[list]:
    """A reduced Gröbner basis of the ideal of the ring elements ``F`` (Buchberger's algorithm with
    the normal selection strategy, the coprime-leading-monomial criterion and the chain criterion;
    Cox-Little-O'Shea §2.7, §2.9 Thm 6 and Prop. 10), or None when more than ``MAX_SATURATION_PAIRS`` S-polynomials would be reduced or
    a basis element has more than ``MAX_SATURATION_TERMS`` terms.  [1] as soon as a nonzero constant
    appears (the unit ideal)."""
    order = R.order
    G = []
    for f in F:
        if f:
            if f.is_ground:
                return [R.one]
            G.append(f.monic())
    pairs = {}                          # (i, j) -> selection key (the lcm's order key, then i, j)

    def add_pairs(k):
        b = G[k].LM
        for i in range(k):
            a = G[i].LM
            pairs[(i, k)] = (order(tuple(max(x, y) for x, y in zip(a, b))), i, k)
    for k in range(1, len(G)):
        add_pairs(k)
    done = 0
    while pairs:
        i, j = min(pairs, key=pairs.__getitem__)
        del pairs[(i, j)]
        a, b = G[i].LM, G[j].LM
        if all(not (x and y) for x, y in zip(a, b)):
            continue                    # coprime leading monomials: the S-polynomial reduces to 0
        lcm = tuple(max(x, y) for x, y in zip(a, b))
        if any(k != i and k != j and (min(i, k), max(i, k)) not in pairs and (min(j, k), max(j, k)) not in pairs
               and all(x <= y for x, y in zip(G[k].LM, lcm)) for k in range(len(G))):
            continue                    # Buchberger's chain criterion (Cox-Little-O'Shea §2.9, Prop. 10)
        done += 1
        if done > MAX_SATURATION_PAIRS:
            return None
        h = spoly(G[i], G[j], R).rem(G)
        if not h:
            continue
        if h.is_ground:
            return [R.one]
        if len(h) > MAX_SATURATION_TERMS:
            return None
        G.append(h.monic())
        add_pairs(len(G) - 1)
    return red_groebner(G, R)


def _system(polys, nonzero, gens, R, coeff):
    """The ring elements f_i and, with excluded factors, 1 - t·Π g_j of R (t its first generator then);
    ``coeff`` maps a QQ coefficient."""
    lift = (0,) if nonzero else ()

    def elem(p):
        return R.from_dict({lift + m: coeff(c) for m, c in p.rep.to_dict().items()})
    F = [elem(p) for p in polys]
    if nonzero:
        g = R.one
        for q in nonzero:
            g = g * elem(q)
        F.append(R.one - R.gens[0] * g)
    return F


def _ring(gens, domain, excluded):
    """The ring of the system: (t, *gens) in the elimination order for t with excluded factors, else
    ``gens`` in graded reverse lex (no variable to eliminate)."""
    if excluded:
        return PolyRing((sympy.Dummy("t"),) + tuple(gens), domain, _ELIMINATE_T)
    return PolyRing(tuple(gens), domain, grevlex)


def _eliminated(G, gens, domain_to_qq) -> List[sympy.Poly]:
    """The elements of the basis G free of t (every element without excluded factors), as
    polynomials in ``gens`` over Q (sorted)."""
    out = []
    skip = len(G[0].ring.gens) - len(gens) if G else 0
    for h in G:
        if skip and any(m[0] for m in h.keys()):
            continue
        out.append(sympy.Poly.from_dict({m[skip:]: domain_to_qq(c) for m, c in h.items()}, *gens, domain=QQ))
    return sorted(out, key=lambda p: (p.total_degree(), len(p.terms()), str(p.as_expr())))


def _excluded_polys(nonzero, gens) -> Optional[List[sympy.Poly]]:
    out = []
    for e in nonzero:
        try:
            q = sympy.Poly(e, *gens, domain=QQ)
        except (PolynomialError, CoercionFailed):
            return None
        out.append(q)
    return out


UNIT = "unit"


def saturation_basis(polys: Sequence[sympy.Poly], nonzero: Sequence[sympy.Expr], gens: Sequence[sympy.Symbol],
                     solver_proves: Callable[[List[sympy.Poly]], bool]) -> Optional[object]:
    """``UNIT`` when {polys = 0, nonzero ≠ 0} is provably empty (1 ∈ ⟨polys, 1 − t·Π nonzero⟩ over Q),
    else the reduced basis over Q of the saturation ⟨polys⟩ : (Π nonzero)^∞ (polynomials in ``gens``)
    when the GF(p) run predicts that ``solver_proves`` it has no solution; None when not attempted
    (bounds, an excluded expression that is not a polynomial, a prime dividing a denominator, or
    no proof predicted)."""
    gens = tuple(gens)
    if not gens or len(gens) > MAX_SATURATION_UNKNOWNS:
        return None
    polys = [p for p in polys if not p.is_zero]
    if not polys or len(polys) > MAX_SATURATION_POLYS or len(nonzero) > MAX_SATURATION_EXCLUDED:
        return None
    if any(p.total_degree() > MAX_SATURATION_DEGREE for p in polys):
        return None
    excluded = _excluded_polys(nonzero, gens)
    if excluded is None:
        return None
    if any(q.is_zero for q in excluded):
        return UNIT                                     # "0 ≠ 0": nothing satisfies it
    Fp = GF(PRIME)

    def to_mod(c):
        den = int(c.denominator) % PRIME
        if not den:
            raise ZeroDivisionError("the prime divides a denominator")
        return Fp(int(c.numerator) % PRIME * pow(den, -1, PRIME) % PRIME)
    try:
        # 1 ∈ I does not depend on the order: first graded reverse lex on every variable (cheapest)
        Rg = PolyRing(((sympy.Dummy("t"),) if excluded else ()) + gens, Fp, grevlex)
        Gp = bounded_groebner(_system(polys, excluded, gens, Rg, to_mod), Rg)
        unit = Gp is not None and len(Gp) == 1 and Gp[0].is_ground
        if not unit and excluded:
            Rp = _ring(gens, Fp, excluded)
            Gp = bounded_groebner(_system(polys, excluded, gens, Rp, to_mod), Rp)
    except ZeroDivisionError:
        return None
    if Gp is None:
        return None
    if unit:
        Rq = _ring(gens, QQ, excluded)      # over Q the block order was the faster (3D rigid body)
        Gq = groebner(_system(polys, excluded, gens, Rq, lambda c: c), Rq)
        return UNIT if len(Gq) == 1 and Gq[0].is_ground else None     # else an unlucky prime

    def to_qq(c):
        r = rational_reconstruction(int(c) % PRIME)
        if r is None:
            raise ValueError("no small rational")
        return QQ(r.numerator, r.denominator)
    try:
        predicted = _eliminated(Gp, gens, to_qq)
    except ValueError:
        return None
    if not predicted or not solver_proves(predicted):
        return None
    Rq = _ring(gens, QQ, excluded)
    Gq = groebner(_system(polys, excluded, gens, Rq, lambda c: c), Rq)
    if len(Gq) == 1 and Gq[0].is_ground:
        return UNIT
    return _eliminated(Gq, gens, lambda c: c)
