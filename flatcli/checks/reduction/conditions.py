"""The solver of the obstruction conditions on the unknowns λ and the parameters: factorization and
rational elimination into cases (Rathinam-Sluis 1995 §3; each solution is a new case of the tree).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import sympy
from sympy import QQ
from sympy.polys.fields import field as frac_field

from ...kernel.field_echelon import reduced_row_echelon
from ...model import Model
from ...result import canonical


# ----------------------------------------------------------------------------
# polynomial conditions: solution components by factorization and rational elimination


def nice(expr) -> sympy.Expr:
    """Canonical readable form of a rational function: factored, denominators with positive leading term."""
    e = sympy.cancel(sympy.sympify(expr))
    if e.has(sympy.nan, sympy.zoo):
        return e
    num, den = sympy.fraction(sympy.factor(e))
    try:
        syms = sorted(e.free_symbols, key=lambda x: x.name)
        if syms and den != 1 and sympy.Poly(den, *syms).LC() < 0:
            num, den = -num, -den
        if syms and num != 0 and den == 1:
            return sympy.factor(num)
    except sympy.PolynomialError:
        return e
    return sympy.Mul(sympy.factor(num), sympy.Pow(sympy.factor(den), -1)) if den != 1 else num


def negative_lead(e) -> bool:
    """Whether ``e`` is a polynomial with a negative leading coefficient (in the sorted free symbols)."""
    syms = sorted(sympy.sympify(e).free_symbols, key=lambda x: x.name)
    try:
        return bool(syms) and sympy.Poly(e, *syms).LC() < 0
    except sympy.PolynomialError:
        return False


def positive_symbols(model: Model) -> set:
    """The symbols of the model's parameters assumed positive."""
    return {p.symbol for p in model.parameters if "positive" in p.assume}


def nonzero_symbols(model: Model) -> set:
    """The symbols of the model's parameters assumed positive or nonzero."""
    return {p.symbol for p in model.parameters if "positive" in p.assume or "nonzero" in p.assume}


@dataclass
class Solver:
    """Solution components of polynomial systems in the unknowns (λ first, then parameters)."""
    order: Tuple[sympy.Symbol, ...]          # preferred order of elimination
    positive: frozenset
    nonzero: frozenset
    primary: frozenset = frozenset()         # the unknown constants λ (the others are parameters)
    max_depth: int = 12

    def to_poly(self, p) -> sympy.Poly:
        """A polynomial over ``self.order`` from an expression or a ring element."""
        gens = self.order
        if hasattr(p, "ring"):
            pos = [gens.index(s) for s in p.ring.symbols]
            terms = {}
            for mon, c in p.items():
                full = [0] * len(gens)
                for i, e in zip(pos, mon):
                    full[i] = e
                terms[tuple(full)] = c
            if not terms:
                return sympy.Poly(0, *gens, domain=QQ)
            return sympy.Poly.from_dict(terms, *gens, domain=QQ)
        return sympy.Poly(sympy.sympify(p), *gens, domain=QQ)

    def linear_reduce(self, P: Sequence[sympy.Poly]) -> List[sympy.Poly]:
        """Row-reduce the polys as vectors over their monomials in λ, coefficients in Q(parameters).

        The conditions come from random coordinate points: each one alone may be
        irreducible of high degree while their span contains the low-degree
        polynomials that describe the solution (a Macaulay-matrix step).  Rows
        are polynomial combinations of the input (denominators cleared), so no
        solution is lost.
        """
        gens = self.order
        used = [i for i, g in enumerate(gens) if any(q.degree(g) > 0 for q in P)]
        lam = [i for i in used if gens[i] in self.primary] or used
        par = [i for i in used if i not in lam]
        if len(P) <= 1 or not lam:
            return list(P)
        Fp = frac_field([gens[i] for i in par], QQ)[0]
        Rp = Fp.ring
        vecs = []
        for q in P:
            v: Dict[tuple, dict] = {}
            for mon, c in q.terms():
                lm = tuple(mon[i] for i in lam)
                pm = tuple(mon[i] for i in par)
                v.setdefault(lm, {})[pm] = c
            vecs.append({lm: Fp(Rp.from_dict(d)) for lm, d in v.items()})
        monos = sorted({m for v in vecs for m in v}, key=lambda m: (-sum(m), tuple(-x for x in m)))
        rows, _ = reduced_row_echelon([[v.get(m, Fp.zero) for m in monos] for v in vecs])
        out = []
        for row in rows:
            den = Rp.one
            for x in row:
                if x != 0:
                    den = den.lcm(x.denom)
            terms = {}
            for m, x in zip(monos, row):
                if x == 0:
                    continue
                num = x.numer * den.exquo(x.denom)
                for pm, cc in num.items():
                    full = [0] * len(gens)
                    for i, e in zip(lam, m):
                        full[i] = e
                    for i, e in zip(par, pm):
                        full[i] = e
                    terms[tuple(full)] = terms.get(tuple(full), 0) + cc
            out.append(sympy.Poly.from_dict(terms, *gens, domain=QQ))
        return out

    def known_nonzero(self, q: sympy.Poly) -> bool:
        """q cannot vanish for real unknowns under the parameter assumptions."""
        if q.is_ground:
            return q.as_expr() != 0
        syms = q.free_symbols
        terms = q.terms()
        if len(terms) == 1:
            return syms <= self.nonzero
        pos_vars = syms & self.positive
        if all(c > 0 for _, c in terms):
            # every monomial is >= 0 if non-positive variables have even exponents;
            # > 0 overall if some monomial involves positive variables only
            gens = q.gens
            even_ok = True
            strict = False
            for mon, _c in terms:
                others = [e for g, e in zip(gens, mon) if g not in pos_vars and e]
                if any(e % 2 for e in others):
                    even_ok = False
                    break
                if not others:
                    strict = True
            if even_ok and strict:
                return True
        return False

    def reduce(self, polys: Sequence[sympy.Poly], nonzero_factors: Sequence[sympy.Poly]):
        """Strip known-nonzero and assumed-nonzero factors; None if some poly is a nonzero constant."""
        out = []
        seen = set()
        nz = {f.monic().as_expr() for f in nonzero_factors if not f.is_ground}
        for p in polys:
            if p.is_zero:
                continue
            _, facs = p.factor_list()
            keep = [f for f, _m in facs if not f.is_ground and not self.known_nonzero(f)
                    and f.monic().as_expr() not in nz]
            if not keep:
                return None
            q = keep[0]
            for f in keep[1:]:
                q = q * f
            key = q.monic().as_expr()
            if key in seen:
                continue
            seen.add(key)
            out.append(q)
        return out

    def components(self, polys: Sequence[sympy.Expr], nonzero: Sequence[sympy.Expr] = ()):
        """Components of {polys = 0, nonzero != 0}: (list of substitution dicts, list of unsolved exprs)."""
        gens = self.order
        P = [q for q in (self.to_poly(p) for p in polys) if not q.is_zero]
        if not P:
            return [{}], []
        if any(q.is_ground for q in P):
            return [], []
        P = self.linear_reduce(P)
        NZ = []
        for e in nonzero:
            pe = self.to_poly(e)
            if not pe.is_ground:
                NZ += [f for f, _m in pe.factor_list()[1]]
        comps, unsolved = self._components(P, NZ, gens, 0)
        out = []
        keys = set()
        for chain in comps:
            sol = self._back_substitute(chain)
            if sol is None or not self.admissible(sol):
                continue
            key = tuple(sorted((str(k), canonical(v)) for k, v in sol.items()))
            if key in keys:
                continue
            keys.add(key)
            out.append(sol)
        out = self._drop_contained(out)
        out.sort(key=lambda s: (len(s), sorted((str(k), canonical(v)) for k, v in s.items())))
        uns = []
        useen = set()
        for chain, q in unsolved:
            sol = self._back_substitute(chain) or {}
            e = sympy.factor(q.as_expr().subs(sol)) if sol else q.as_expr()
            s = canonical(e)
            if s not in useen:
                useen.add(s)
                uns.append((sol, e))
        return out, uns

    def _components(self, P, NZ, gens, depth):
        if depth > self.max_depth:      # search bound: the equations left are unsolved, never dropped
            return [], [([], q) for q in P[:1]]
        P = self.reduce(P, NZ)
        if P is None:
            return [], []
        if not P:
            return [[]], []
        P.sort(key=lambda p: (p.total_degree(), len(p.terms()), str(p.as_expr())))
        p = P[0]
        comps, unsolved = [], []
        _, facs = p.factor_list()
        for q, _m in facs:
            if q.is_ground or self.known_nonzero(q):
                continue
            choice = None
            for rank, v in enumerate(gens):
                if q.degree(v) != 1:
                    continue
                a = sympy.Poly(q.as_expr().coeff(v, 1), *gens) if False else self._coeff(q, v, 1)
                key = (0 if a.is_ground else 1, rank, len(a.terms()))
                if choice is None or key < choice[0]:
                    choice = (key, v, a)
            if choice is None:
                S = self.real_zero_polys(q)
                if S is None:
                    S = self.real_zero_polys(-q)
                if S is not None and not (len(S) == 1 and S[0].monic() == q.monic()):
                    # q is a sum of nonnegative terms: its real zeros are the common zeros of S
                    c4, u4 = self._components(P[1:] + S, NZ, gens, depth + 1)
                    comps += c4
                    unsolved += u4
                else:
                    unsolved.append(([], q))
                continue
            _, v, a = choice
            b = self._coeff(q, v, 0)
            value = -b.as_expr() / a.as_expr()
            rest = [self._substitute(r, v, a, b) for r in P[1:]]
            sub_nz = NZ + ([f for f, _m in a.factor_list()[1]] if not a.is_ground else [])
            sub_nz = [self._substitute(f, v, a, b) for f in sub_nz]
            sub_nz = [f for f in sub_nz if not f.is_ground]
            c2, u2 = self._components(rest, sub_nz, gens, depth + 1)
            comps += [[(v, value)] + c for c in c2]
            unsolved += [([(v, value)] + c, qq) for c, qq in u2]
            if not a.is_ground and not self.known_nonzero(a):
                c3, u3 = self._components(P + [a, b], NZ, gens, depth + 1)
                comps += c3
                unsolved += u3
        return comps, unsolved

    def real_zero_polys(self, q: sympy.Poly) -> Optional[List[sympy.Poly]]:
        """Polynomials whose common real zeros are the real zeros of q, if q is provably >= 0.

        q >= 0 is proved for a positive multiple of a product of even powers, and
        recursively for Σ_k c_k v^(2k) with every c_k >= 0 (a sum of squares such as
        λ2²(λ1 + k3)² + λ3²(λ1 + k2)² of the 3D rigid body).  Unknowns and parameters are real.
        """
        if q.is_zero:
            return None
        if q.is_ground:
            return [q] if q.LC() > 0 else None
        const, facs = q.factor_list()
        if const > 0 and all(m % 2 == 0 for _f, m in facs):
            prod = sympy.Poly(1, *q.gens, domain=QQ)
            for f, _m in facs:
                prod = prod * f
            return [prod]
        for i, v in enumerate(q.gens):
            if q.degree(v) <= 0:
                continue
            if any(mon[i] % 2 for mon, _c in q.terms()):
                continue
            out = []
            ok = True
            for k in range(0, q.degree(v) + 1, 2):
                ck = self._coeff(q, v, k)
                if ck.is_zero:
                    continue
                sub = self.real_zero_polys(ck)
                if sub is None:
                    ok = False
                    break
                vk = sympy.Poly(v, *q.gens, domain=QQ) if k else None
                out += [s_ * vk if vk is not None else s_ for s_ in sub]
            if ok:
                return out
        return None

    @staticmethod
    def _coeff(q, v, k):
        gens = q.gens
        i = gens.index(v)
        terms = {}
        for mon, c in q.terms():
            if mon[i] == k:
                m = list(mon)
                m[i] = 0
                terms[tuple(m)] = c
        if not terms:
            return sympy.Poly(0, *gens)
        return sympy.Poly.from_dict(terms, *gens, domain=q.domain)

    @staticmethod
    def _substitute(r, v, a, b):
        """Numerator of r(v = -b/a) times a^deg (a polynomial)."""
        d = r.degree(v)
        if d <= 0:
            return r
        out = sympy.Poly(0, *r.gens)
        for k in range(d + 1):
            ck = Solver._coeff(r, v, k)
            if ck.is_zero:
                continue
            out = out + ck * (-b) ** k * a ** (d - k)
        return out

    @staticmethod
    def _back_substitute(chain):
        sol: Dict[sympy.Symbol, sympy.Expr] = {}
        for v, value in reversed(chain):
            sol[v] = nice(sympy.sympify(value).xreplace(sol))
        for v in list(sol):
            sol[v] = nice(sol[v].xreplace(sol))
        if any(e.has(sympy.nan, sympy.zoo, sympy.oo, -sympy.oo) for e in sol.values()):
            return None
        return sol

    def admissible(self, sol) -> bool:
        """False if a parameter assumed positive / nonzero gets a value that violates it."""
        for v, e in sol.items():
            if v in self.positive and (e.is_nonpositive or e.is_zero):
                return False
            if v in self.nonzero and e.is_zero:
                return False
        return True

    @staticmethod
    def _drop_contained(sols):
        """Drop a component contained in another one (its values satisfy the other's equations)."""
        keep = []
        for i, a in enumerate(sols):
            contained = False
            for j, b in enumerate(sols):
                if i == j or len(b) >= len(a):
                    continue
                ok = True
                for v, e in b.items():
                    try:
                        diff = sympy.cancel(sympy.sympify(v).xreplace(a) - e.xreplace(a))
                    except ZeroDivisionError:
                        ok = False
                        break
                    if diff != 0 or diff.has(sympy.zoo, sympy.nan):
                        ok = False
                        break
                if ok:
                    contained = True
                    break
            if not contained:
                keep.append(a)
        return keep
