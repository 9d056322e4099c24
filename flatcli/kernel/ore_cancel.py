"""``sympy.cancel`` of the coefficients of K[d/dt], computed in the polynomial ring of their generators.

:func:`flatcli.kernel.ore.normalize` (the cosmetic size reduction of the coefficients of the Ore
algebra, Antritter-Lévine 2008 eq. 21, Lévine 2011 Appendix A; never a zero decision) cancels
every coefficient it is handed, and the Smith test's size bounds (``ops`` of the coefficients,
the work budget) are read on the cancelled expressions.  :func:`cancel` returns the very
expression ``sympy.cancel`` returns, so every bound, charge and report stays the same, and hands
to ``sympy.cancel`` whatever it cannot prove it treats the same way.  ``sympy.cancel`` spends most
of its time in two rewriting passes over the whole expression (``signsimp``, ``factor_terms``)
and in expanding p and q built as products of every distinct denominator; here p/q is built in
Q[generators] directly, each subexpression once, with the least common multiple of the
denominators of a sum (issue 15 item 1: sympy.cancel was ~43 % of a Smith job).
"""
from __future__ import annotations

from typing import Dict, Optional, Tuple

import sympy
from sympy.polys.domains import QQ
from sympy.polys.orderings import lex
from sympy.polys.polyutils import _gens_order, _max_order, _re_gen
from sympy.polys.rings import PolyRing, sring

MEMO_SIZE = 100000        # entries of each memo below before it is cleared (bounded memory)

_STABLE: Dict[sympy.Expr, bool] = {}     # generator -> sympy.cancel treats it as an atom it leaves unchanged
_RINGS: Dict[frozenset, PolyRing] = {}   # generator set -> Q[generators] in sympy's generator order


def cancel(e: sympy.Expr) -> sympy.Expr:
    """``sympy.cancel(e)``: the same expression, computed in Q[generators].

    ``sympy.cancel`` rewrites ``e`` (``signsimp``, ``factor_terms``: neither changes the rational
    function outside function arguments), takes p/q (``as_numer_denom``), converts both into
    polynomials of their generators (``sring``, generators in ``_sort_gens`` order, a key of each
    generator alone) and reduces them to lowest terms (``PolyElement.cancel``: coprime integer
    polynomials, the denominator's leading coefficient positive), i.e. one result per rational
    function and generator order.  Here the same rational function is built directly in
    Q[generators] and reduced by the same ``PolyElement.cancel``; extra generators (the symbols
    inside function arguments) do not move the relative order of the others nor the leading terms.
    Used only when every power has an integer exponent, there is no float, I or number symbol,
    and every function application is a generator that ``sympy.cancel`` leaves unchanged, that is
    its own base (``as_base_exp``: exp(2x) is exp(x)**2 to ``sring``) and has no denominator
    (:func:`_generators`); anything else goes to ``sympy.cancel``."""
    e = sympy.sympify(e)
    found = _generators(e) if isinstance(e, sympy.Expr) else None
    if found is None:
        return sympy.cancel(e)
    gens = found[0] | found[1]
    if not gens:
        return sympy.cancel(e)
    ring = _ring_of(gens)
    try:
        num, den = _fraction_in(ring, e, {g: i for i, g in enumerate(ring.symbols)}, {})
    except _NotPolynomial:
        return sympy.cancel(e)
    if not den:
        return sympy.cancel(e)          # a zero denominator: sympy's own answer (zoo, nan)
    p, q = num.cancel(den)
    return p.as_expr() / q.as_expr()


def _ring_of(gens: frozenset) -> PolyRing:
    """Q[gens] with the generators in ``sring``'s order (the order decides which term leads, hence
    the sign that the reduction to lowest terms gives the denominator)."""
    hit = _RINGS.get(gens)
    if hit is None:
        if len(_RINGS) > MEMO_SIZE:
            _RINGS.clear()
        order = _sorted_generators(gens)
        if order is None:
            order = sring(sympy.Add(*gens))[0].symbols
        hit = _RINGS[gens] = PolyRing(order, QQ, lex)
    return hit


_ORDER_KEYS: Dict[sympy.Expr, object] = {}     # generator -> its key in sympy's _sort_gens (False: none)


def _sorted_generators(gens: frozenset):
    """``sring(Add(*gens))``'s generators without building the polynomial: sympy sorts them by a key
    of each generator alone (``polyutils._sort_gens``: the preferred letters, then name and index of
    ``str(g)``), once ``expand`` has rewritten their arguments.  So where every generator is left
    unchanged by ``expand``, is not a number (a coefficient to ``sring``) and no two keys tie (the
    sort would keep the set's order), the order is the generators sorted by their keys (each
    computed once); None otherwise (``sring`` decides)."""
    keyed = []
    for g in gens:
        k = _ORDER_KEYS.get(g)
        if k is None:
            if len(_ORDER_KEYS) > MEMO_SIZE:
                _ORDER_KEYS.clear()
            k = _ORDER_KEYS[g] = _order_key(g) if not g.is_number and _expand_stable(g) else False
        if k is False:
            return None
        keyed.append((k, g))
    keyed.sort(key=lambda kg: kg[0])
    if any(a[0] == b[0] for a, b in zip(keyed, keyed[1:])):
        return None
    return tuple(g for _, g in keyed)


def _order_key(g: sympy.Expr) -> tuple:
    """``polyutils._sort_gens``'s key of a generator (no ``wrt``, no ``sort`` option: ``sring``'s)."""
    name, index = _re_gen.match(str(g)).groups()
    index = int(index) if index else 0
    return (_gens_order.get(name, _max_order), name, index)


class _NotPolynomial(Exception):
    """A subexpression that is not a sum, product, integer power, rational or generator."""


def _fraction_in(ring: PolyRing, e: sympy.Expr, index: Dict[sympy.Expr, int], memo: Dict) -> Tuple:
    """(numerator, denominator) of ``e`` in ``ring`` (Q[generators]; not reduced, but the
    denominator of a sum is the lcm of its terms' denominators: a product of every distinct
    denominator grows with the nesting of the sums, the pendulum of Lévine 2011 §5.3)."""
    hit = memo.get(e)
    if hit is not None:
        return hit
    one = ring.one
    if e.is_Rational:
        out = (ring.ground_new(QQ(int(e.p), int(e.q))), one)
    elif e in index:
        out = (ring.gens[index[e]], one)
    elif e.is_Add:
        out = _sum_in(ring, e, index, memo)
    elif e.is_Mul:
        n, d = one, one
        for a in e.args:
            n2, d2 = _fraction_in(ring, a, index, memo)
            n, d = n * n2, d * d2
        out = (n, d)
    elif e.is_Pow and e.exp.is_Integer:
        n, d = _fraction_in(ring, e.base, index, memo)
        k = int(e.exp)
        out = (n ** k, d ** k) if k >= 0 else (d ** -k, n ** -k)
    else:
        raise _NotPolynomial(type(e).__name__)
    memo[e] = out
    return out


def _sum_in(ring: PolyRing, e: sympy.Expr, index: Dict[sympy.Expr, int], memo: Dict) -> Tuple:
    """(numerator, denominator) of a sum: terms grouped by denominator, then brought to the lcm of
    the distinct denominators (a gcd per distinct denominator)."""
    groups: Dict = {}
    for a in e.args:
        n, d = _fraction_in(ring, a, index, memo)
        groups[d] = groups[d] + n if d in groups else n
    dens = list(groups)
    lcm = dens[0]
    for d in dens[1:]:
        if d != lcm:
            lcm = lcm * d.exquo(lcm.gcd(d)) if not d.is_ground else lcm * d
    num = ring.zero
    for d in dens:
        num += groups[d] * (lcm.exquo(d) if d != lcm else ring.one)
    return num, lcm


def _generators(e: sympy.Expr) -> Optional[Tuple[frozenset, frozenset]]:
    """(symbols, function applications) of ``e`` (its ``atoms(Symbol)``, ``atoms(Function)``) when its
    only non-polynomial parts are function applications that ``sympy.cancel`` takes as generators and
    returns unchanged (no radicals, no symbolic exponents, no Piecewise, no exp), with rational
    coefficients only (no floats, no I, no pi or E: other domains or generators); else None.  One
    walk of the tree (``e.has(Float, I, pi, E, exp)``, every Pow's exponent, every function)."""
    syms, funcs = set(), set()
    for node in sympy.preorder_traversal(e):
        if node.is_Symbol:
            syms.add(node)
        elif node.is_Float or node is sympy.I or node is sympy.pi or node is sympy.E:
            return None
        elif node.is_Pow:
            if not node.exp.is_Integer:
                return None
        elif isinstance(node, sympy.Function):
            if isinstance(node, sympy.exp):
                return None
            funcs.add(node)
    for g in funcs:
        hit = _STABLE.get(g)
        if hit is None:
            if len(_STABLE) > MEMO_SIZE:
                _STABLE.clear()
            hit = _STABLE[g] = _stable(g)
        if not hit:
            return None
    return frozenset(syms), frozenset(funcs)


def _stable(g: sympy.Expr) -> bool:
    """Whether ``sympy.cancel`` takes the function application ``g`` as one generator it leaves as
    it is: no Piecewise, integer powers only inside, its own base, no denominator, and
    ``sympy.cancel(g) == g`` (the rewriting passes also rewrite arguments: sin(2*x + 2*y) becomes
    sin(2*(x + y)), another generator)."""
    if g.has(sympy.Piecewise, sympy.Float, sympy.I):
        return False
    if any(not p.exp.is_Integer for p in g.atoms(sympy.Pow)):
        return False
    if g.as_base_exp() != (g, 1) or g.as_numer_denom() != (g, sympy.S.One):
        return False
    return sympy.cancel(g) == g


_EXPAND_STABLE: Dict[sympy.Expr, bool] = {}     # function application -> expand leaves it unchanged


def pythagoras_reduced(e: sympy.Expr, angles) -> "sympy.Expr | None":
    """``expand`` of the polynomial ``e`` with sin(a)^k (k ≥ 2) rewritten s^(k mod 2)·(1 − cos(a)²)^(k div 2)
    for every a of ``angles`` in turn (sin² + cos² = 1; the result is linear in each sin(a)): the
    expression :func:`flatcli.kernel.ore._reduce_pythagoras` returns, computed in Q[generators] (one
    conversion, the reduction on exponent vectors, one ``as_expr``) instead of repeated ``expand`` of
    the whole expression.  The expanded form of a polynomial is its sum of monomials, one expression per
    polynomial, so the two agree where ``e`` is a polynomial with rational coefficients in generators
    that ``expand`` leaves unchanged and that hold no sin(a), cos(a) of ``angles`` but as themselves
    (which ``_reduce_pythagoras`` hides from ``expand``); None otherwise (the caller expands)."""
    e = sympy.sympify(e)
    found = _generators(e) if isinstance(e, sympy.Expr) else None
    if found is None:
        return None
    pairs = [(sympy.sin(a), sympy.cos(a)) for a in angles]
    if any(not (isinstance(s, sympy.sin) and isinstance(c, sympy.cos)) for s, c in pairs):
        return None                 # sin(-a) = -sin(a): not a generator
    hidden = {g for sc in pairs for g in sc}
    for g in found[1]:
        if g in hidden:
            continue
        if any(g.has(h) for h in hidden) or not _expand_stable(g):
            return None
    gens = found[0] | found[1] | hidden
    ring = _ring_of(gens)
    index = {g: i for i, g in enumerate(ring.symbols)}
    try:
        num, den = _fraction_in(ring, e, index, {})
    except _NotPolynomial:
        return None
    if not den.is_ground or not den:
        return None
    poly = num.quo_ground(den.LC) if den != ring.one else num
    for s, c in pairs:
        poly = _linear_in(poly, ring, index[s], index[c])
        if poly is None:
            return None
    return poly.as_expr()


def _expand_stable(g: sympy.Expr) -> bool:
    hit = _EXPAND_STABLE.get(g)
    if hit is None:
        if len(_EXPAND_STABLE) > MEMO_SIZE:
            _EXPAND_STABLE.clear()
        hit = _EXPAND_STABLE[g] = sympy.expand(g) == g
    return hit


def _linear_in(poly, ring: PolyRing, i_s: int, i_c: int):
    """``poly`` with s^k = s^(k mod 2)·(1 − c²)^(k div 2), s, c the generators ``i_s``, ``i_c``
    (None past the 64 rewriting rounds of ``_reduce_pythagoras``: an s-degree above 129)."""
    groups: Dict[int, Dict] = {}
    for monom, coeff in poly.items():
        k = monom[i_s]
        if k > 129:
            return None
        m = list(monom)
        m[i_s] = k % 2
        groups.setdefault(k // 2, {})[tuple(m)] = coeff
    if set(groups) <= {0}:
        return poly
    one_minus_c2 = ring.one - ring.gens[i_c] ** 2
    out = ring.zero
    for j in sorted(groups):
        part = ring.from_dict(groups[j])
        out += part * one_minus_c2 ** j if j else part
    return out
