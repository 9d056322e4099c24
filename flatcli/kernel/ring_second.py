"""Exact values, gradients and Hessians of ring elements at a rational point (second-order forward mode).

The x-flat search (:mod:`flatcli.checks.derived_xflat`) needs the exact rational values of the
second brackets b_ij = [g_i, [f, g_j]] at many points near one base point.  Written out, [f, g_j]
is a sum of products of derivatives (thousands of operations for a rewritten crane) and its
derivative along g_i larger still; the values need none of it:

    w_j = Dg_j·f − Df·g_j,
    Dw_j·g_i = D²g_j(f, g_i) + Dg_j·(Df·g_i) − D²f(g_j, g_i) − Df·(Dg_j·g_i),
    b_ij = Dw_j·g_i − Dg_i·w_j,

so first and second directional derivatives of the components of f and g_i at the point (small
sparse polynomials and fractions of :mod:`flatcli.kernel.ring`) are all that is evaluated.  Each
polynomial is evaluated once, with its partials of first and second order in its generators, in
integers over one common denominator (no gcd per operation); the directions are applied after.

The arithmetic is gmpy2's (C integers and rationals, the ground types of sympy here): the points
near a base point have values of large height (denominators of 10^9 and more per coordinate, their
powers in every monomial), where Python's :class:`fractions.Fraction` spends most of its time in
gcds; the values are the same rationals.

Derivatives are the ring's formal derivations (:meth:`~flatcli.kernel.ring.DiffRing.chain_rules`):
DP·u = Σ_g P_g α_g(u) and D²P(u, v) = Σ_(g,h) P_gh α_g(u) α_h(v) + Σ_g P_g β_g(u, v), with P_g,
P_gh the partials of the polynomial in its generators, α_g(u) = Σ_a u_a m_ag, β_g(u, v) =
Σ_(a,b) u_a v_b ∂_b m_ag, and m_ag the multiplier of generator g in the rule of coordinate a.  A
fraction N/D by the quotient rule.  At the generic points the generators' values satisfy their relations (S² + C² = 1),
so the values equal those of the sympy expressions (module docstring of :mod:`flatcli.kernel.ring`).
"""
from __future__ import annotations

from math import gcd
from typing import Dict, List, Sequence, Tuple

try:
    from gmpy2 import mpq, mpz
except ImportError:             # pragma: no cover - gmpy2 is a dependency; the same rationals without it
    from fractions import Fraction as mpq
    mpz = int
from sympy.polys.fields import FracElement

from .generic import GenericPoint, SingularPoint

PolyJet = Tuple[mpq, Dict[int, mpq], Dict[Tuple[int, int], mpq]]


def _fraction(c) -> mpq:
    """A rational (a coefficient of the ring's domain, a value of the ring at the point) as an mpq."""
    return mpq(int(c.numerator), int(c.denominator)) if hasattr(c, "denominator") else mpq(int(c))


class SecondOrder:
    """First and second directional derivatives of ring elements at one rational point."""

    def __init__(self, R, point: GenericPoint):
        self.R = R
        self.n = len(R.coords)
        self.vals = [_fraction(v) for v in R.generator_values_q(point)]
        if any(v == 0 for v in self.vals):
            raise SingularPoint("a generator vanishes at the point (its partials are read by division)")
        self.nums = [mpz(v.numerator) for v in self.vals]
        self.dens = [mpz(v.denominator) for v in self.vals]
        # the chain rule at the point: m[g] = {a: m_ag}, dm[g] = {(a, b): ∂_b m_ag}
        self.m: Dict[int, Dict[int, mpq]] = {}
        self.dm: Dict[int, Dict[Tuple[int, int], mpq]] = {}
        for a, rule in enumerate(R.chain_rules()):
            for g, mult in rule:
                mg = self.m.setdefault(g, {})
                mg[a] = mg.get(a, mpq(0)) + (1 if mult == 1 else _fraction(R.value_q(mult, point)))
                if mult == 1:
                    continue
                for b in R.coordinates_of(mult):
                    d = R.partial(mult, b)
                    if d:
                        dmg = self.dm.setdefault(g, {})
                        dmg[(a, b)] = dmg.get((a, b), mpq(0)) + _fraction(R.value_q(d, point))
        self._memo: Dict[int, tuple] = {}

    def poly(self, p) -> PolyJet:
        """Value, partials and second partials of a polynomial in its generators (sparse), in integers
        over the common denominator Π den_g^(max degree) · lcm of the coefficients' denominators."""
        hit = self._memo.get(id(p))
        if hit is not None and hit[0] is p:
            return hit[1]
        nums, dens = self.nums, self.dens
        terms = list(p.items())
        maxdeg = [max(d) for d in zip(*(m for m, _ in terms))] if terms else []
        cden = 1
        for _, c in terms:
            cd = int(c.denominator) if hasattr(c, "denominator") else 1
            cden = cden * cd // gcd(cden, cd)
        total = 0
        grad: Dict[int, int] = {}
        hess: Dict[Tuple[int, int], int] = {}
        for monom, coeff in terms:
            c = _fraction(coeff)
            t = c.numerator * (cden // c.denominator)
            nz = [(g, e) for g, e in enumerate(monom) if e]
            for g, dg in enumerate(maxdeg):
                if dg:
                    e = monom[g]
                    if e:
                        t *= nums[g] ** e
                    if e != dg:
                        t *= dens[g] ** (dg - e)
            total += t
            for i, (g, e) in enumerate(nz):
                tg = t * e // nums[g]
                grad[g] = grad.get(g, 0) + tg
                for h, eh in nz[i:]:
                    if h == g:
                        if e > 1:
                            hess[(g, g)] = hess.get((g, g), 0) + tg * (e - 1) // nums[g]
                    else:
                        hess[(g, h)] = hess.get((g, h), 0) + tg * eh // nums[h]
        den = cden
        for g, dg in enumerate(maxdeg):
            if dg:
                den *= dens[g] ** dg
        out = (mpq(total, den), {g: mpq(x * dens[g], den) for g, x in grad.items() if x},
               {(g, h): mpq(x * dens[g] * dens[h], den) for (g, h), x in hess.items() if x})
        self._memo[id(p)] = (p, out)
        return out

    def alpha(self, u: Sequence[mpq]) -> Dict[int, mpq]:
        """α_g(u) = Σ_a u_a m_ag: the derivatives of the generators along u."""
        out = {}
        for g, mg in self.m.items():
            x = sum((u[a] * y for a, y in mg.items() if u[a]), mpq(0))
            if x:
                out[g] = x
        return out

    def beta(self, u: Sequence[mpq], v: Sequence[mpq]) -> Dict[int, mpq]:
        """β_g(u, v) = Σ_(a,b) u_a v_b ∂_b m_ag: the second derivatives of the generators along u, v."""
        out = {}
        for g, dmg in self.dm.items():
            x = sum((u[a] * v[b] * y for (a, b), y in dmg.items() if u[a] and v[b]), mpq(0))
            if x:
                out[g] = x
        return out


def _d1(pj: PolyJet, al: Dict[int, mpq]) -> mpq:
    return sum((x * al[g] for g, x in pj[1].items() if g in al), mpq(0))


def _d2(pj: PolyJet, au, av, buv) -> mpq:
    out = sum((x * buv[g] for g, x in pj[1].items() if g in buv), mpq(0))
    for (g, h), x in pj[2].items():
        if g == h:
            out += x * au.get(g, 0) * av.get(g, 0)
        else:
            out += x * (au.get(g, 0) * av.get(h, 0) + au.get(h, 0) * av.get(g, 0))
    return out


class _Element:
    """The jets of one ring element (a fraction as numerator and denominator) at the point."""

    def __init__(self, so: SecondOrder, el):
        self._d1: Dict[int, tuple] = {}
        if not el:
            self.num, self.den = None, None
            self.value = mpq(0)
            return
        if isinstance(el, FracElement):
            self.num, self.den = so.poly(el.numer), so.poly(el.denom)
            if self.den[0] == 0:
                raise SingularPoint("denominator vanishes")
            self.value = self.num[0] / self.den[0]
        else:
            self.num, self.den = so.poly(el), None
            self.value = self.num[0]

    def d1(self, al) -> mpq:
        """D el · u (from α(u)), and for a fraction D(denominator) · u (cached per α)."""
        return self._first(al)[0]

    def _first(self, al) -> Tuple[mpq, mpq]:
        hit = self._d1.get(id(al))
        if hit is not None and hit[0] is al:
            return hit[1]
        if self.num is None:
            out = (mpq(0), mpq(0))
        elif self.den is None:
            out = (_d1(self.num, al), mpq(0))
        else:
            dd = _d1(self.den, al)
            out = ((_d1(self.num, al) - self.value * dd) / self.den[0], dd)
        self._d1[id(al)] = (al, out)
        return out

    def d2(self, au, av, buv) -> mpq:
        """D² el (u, v): (D²N − Dq·u DD·v − Dq·v DD·u − q D²D)/D for el = q = N/D."""
        if self.num is None:
            return mpq(0)
        if self.den is None:
            return _d2(self.num, au, av, buv)
        (du, ddu), (dv, ddv) = self._first(au), self._first(av)
        return (_d2(self.num, au, av, buv) - du * ddv - dv * ddu - self.value * _d2(self.den, au, av, buv)) / self.den[0]


def second_brackets_q(R, f: Sequence, gs: Sequence[Sequence], point: GenericPoint) -> Dict[str, tuple]:
    """The exact values of g_i, w_j = [f, g_j] = Dg_j·f − Df·g_j and b_ij = [g_i, w_j] at the point
    (keys "g1", "w1", "b12", …), from the directional derivatives of the components of f and g_i
    (module docstring); SingularPoint or NotExact where the point does not serve."""
    so = SecondOrder(R, point)
    F = [_Element(so, e) for e in f]
    Gs = [[_Element(so, e) for e in g] for g in gs]
    fv = [x.value for x in F]
    gv = [[x.value for x in g] for g in Gs]
    a_f = so.alpha(fv)
    a_g = [so.alpha(v) for v in gv]

    def along(comps, u):
        al = so.alpha(u)
        return [x.d1(al) for x in comps]
    m = len(gs)
    w = [[a - b for a, b in zip([x.d1(a_f) for x in Gs[j]], [x.d1(a_g[j]) for x in F])] for j in range(m)]
    out: Dict[str, tuple] = {}
    hess_f: Dict[Tuple[int, int], List[mpq]] = {}
    for i in range(m):
        out[f"g{i + 1}"] = tuple(gv[i])
        out[f"w{i + 1}"] = tuple(w[i])
        f_gi = [x.d1(a_g[i]) for x in F]
        b_f_gi = so.beta(fv, gv[i])
        for j in range(m):
            t1 = [x.d2(a_f, a_g[i], b_f_gi) for x in Gs[j]]
            t2 = along(Gs[j], f_gi)
            key = (min(i, j), max(i, j))         # D²f(g_j, g_i) is symmetric (the derivations commute)
            if key not in hess_f:
                hess_f[key] = [x.d2(a_g[j], a_g[i], so.beta(gv[j], gv[i])) for x in F]
            t3 = hess_f[key]
            t4 = along(F, [x.d1(a_g[i]) for x in Gs[j]])
            t5 = along(Gs[i], w[j])
            out[f"b{i + 1}{j + 1}"] = tuple(a + b - c - d - e for a, b, c, d, e in zip(t1, t2, t3, t4, t5))
    return out
