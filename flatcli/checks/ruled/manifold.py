"""Points of the manifold {F = 0} and the line identity F(x, p + λa) ≡ 0 at one point.

Explicit models are sampled as random (x, u) with the velocities forced to p = f(x, u);
implicit models as random values for all jets except n - m in which F is affine, those
solved for exactly (:class:`ImplicitSampler`).  At a point, :func:`line_conditions` gives the
polynomial conditions over Q on the direction a (and, for Theorem 6, the corrections Q).
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from fractions import Fraction
from typing import Callable, Dict, List, Sequence, Tuple

import sympy

from ...kernel.eliminate import velocity
from ...kernel.generic import (GenericOracle, GenericPoint, PointMatrix, evaluate_exact, factor_for_report,
                               rank_at, row_echelon)
from ...kernel.jets import ExplicitSystem
from ...model import jet_symbol
from ...result import canonical
from .common import Skip, Unsupported


def first_order_form(variables, eqs, order):
    """Velocity variables for the jets below each variable's own order: F(x, ..., x^(r)) = 0 becomes
    z_{v,j}' = z_{v,j+1}, F(z, z') = 0 (DESIGN §1, conversions).  Returns (variables, equations,
    {new variable: jet it stands for})."""
    taken = {v.name for v in variables} | {s.name for e in eqs for s in e.free_symbols}
    newvars = list(variables)
    rep = {}
    extra_eqs = []
    names = {}
    for v in variables:
        prev = v
        for j in range(1, order[v]):
            name = f"{v.name}_d{j}"
            while name in taken:
                name += "_"
            taken.add(name)
            z = sympy.Symbol(name, **v.assumptions0)
            newvars.append(z)
            names[name] = jet_symbol(v, j).name
            rep[jet_symbol(v, j)] = z
            extra_eqs.append(jet_symbol(prev, 1) - z)
            prev = z
        if order[v] >= 2:
            rep[jet_symbol(v, order[v])] = jet_symbol(prev, 1)
    feqs = tuple(extra_eqs) + tuple(e.xreplace(rep) for e in eqs)
    return tuple(newvars), feqs, dict(sorted(names.items()))


def exact_rational(expr: sympy.Expr, point: GenericPoint, memo: dict) -> sympy.Rational:
    """The exact rational value of ``expr`` at ``point`` as a sympy number."""
    v = evaluate_exact(expr, point, memo)
    return sympy.Rational(v.numerator, v.denominator)


def partial(expr: sympy.Expr, point: GenericPoint, keep: frozenset, memo: dict,
            value: Callable[[sympy.Expr, GenericPoint, dict], sympy.Expr] = exact_rational) -> sympy.Expr:
    """``expr`` with every subexpression free of ``keep`` replaced by its ``value`` at ``point``
    (exact over Q by default; :mod:`.modular` passes the value in GF(p)).  Exponents stay exponents."""
    if not (expr.free_symbols & keep):
        return value(expr, point, memo)
    if expr.is_Symbol:
        return expr
    if expr.is_Pow:
        return sympy.Pow(partial(expr.base, point, keep, memo, value), expr.exp)
    return expr.func(*[partial(a, point, keep, memo, value) for a in expr.args])


@dataclass
class ImplicitProblem:
    """An implicit model F(x, x', ..., x^(r)) = 0: its variables, equations, order r and each variable's order."""
    variables: Tuple[sympy.Symbol, ...]
    equations: Tuple[sympy.Expr, ...]
    r: int
    order: Dict[sympy.Symbol, int]

    def jets(self, i: int) -> List[sympy.Symbol]:
        """The i-th derivatives of the variables."""
        return [jet_symbol(v, i) for v in self.variables]

    @property
    def perturbed(self) -> frozenset:
        """The jets of orders 1..r (the coordinates moved along the line p + λa)."""
        return frozenset(j for i in range(1, self.r + 1) for j in self.jets(i))


class ExplicitSampler:
    """Random (x, u); the velocities are forced to p = f(x, u) (exactly).  A point where a pivot
    of the elimination (``pivots``, expressions in x and u) vanishes is skipped."""

    def __init__(self, system: ExplicitSystem, seed: int, pivots: Sequence[sympy.Expr] = ()):
        self.system = system
        self.seed = seed
        self.pivots = tuple(pivots)
        self.forced = frozenset(velocity(x) for x in system.states)

    def __call__(self, index: int) -> GenericPoint:
        gp = GenericPoint(self.seed, index)
        memo: dict = {}
        for piv in self.pivots:
            if evaluate_exact(piv, gp, memo) == 0:
                raise Skip(f"the elimination pivot {factor_for_report(piv)} vanishes here")
        vals = [evaluate_exact(e, gp, memo) for e in self.system.f]
        for x, v in zip(self.system.states, vals):
            gp._values[velocity(x).name] = v
        return gp


class ImplicitSampler:
    """Random values for all jets except n - m of them, in which F is affine; those are solved for.

    The solved coordinates S are chosen once (generically, by the oracle):
    highest derivatives first, F jointly affine in S, ∂F/∂S of full rank.
    """

    def __init__(self, problem: ImplicitProblem, oracle: GenericOracle):
        self.problem = problem
        self.seed = oracle.seed
        eqs = problem.equations
        k = len(eqs)
        present = set().union(*(e.free_symbols for e in eqs))
        cands = [j for i in range(problem.r, -1, -1) for j in problem.jets(i) if j in present]
        chosen: List[sympy.Symbol] = []
        for s in cands:
            trial = chosen + [s]
            second = [sympy.diff(e, s, t) for e in eqs for t in trial]
            if not oracle.all_zero(second):
                continue
            if oracle.rank([[sympy.diff(e, t) for t in trial] for e in eqs]) < len(trial):
                continue
            chosen = trial
            if len(chosen) == k:
                break
        if len(chosen) < k:
            raise Unsupported("no set of coordinates in which F is affine with an invertible Jacobian: "
                               "cannot produce exact points of the manifold")
        self.solved = tuple(chosen)
        self.forced = frozenset(chosen)
        zero = {s: 0 for s in chosen}
        self.A = [[sympy.diff(e, s).xreplace(zero) for s in chosen] for e in eqs]
        self.b = [e.xreplace(zero) for e in eqs]

    def __call__(self, index: int) -> GenericPoint:
        gp = GenericPoint(self.seed, index)
        memo: dict = {}
        A = PointMatrix([[evaluate_exact(x, gp, memo) for x in row] for row in self.A], True)
        b = [evaluate_exact(x, gp, memo) for x in self.b]
        k = len(b)
        aug = PointMatrix([A.rows[i] + [-b[i]] for i in range(k)], True)
        rows, pivots = row_echelon(aug)
        if pivots != list(range(k)):
            raise Skip("the equations cannot be solved for " + ", ".join(s.name for s in self.solved))
        for i, s in enumerate(self.solved):
            gp._values[s.name] = rows[i][k]
        return gp



def lambda_symbol(i: int) -> sympy.Symbol:
    """The symbol lambda_i of the line parameters."""
    return sympy.Symbol(f"lambda_{i}")


def direction_symbol(v: sympy.Symbol) -> sympy.Symbol:
    """The symbol a_v of the direction's component for the variable v."""
    return sympy.Symbol(f"a_{v.name}")


def correction_monomials(i: int) -> List[Tuple[int, ...]]:
    """Exponents (e_1..e_{i-1}) of the correction of the i-th derivative: e_k <= i + 1 - k, not all 0."""
    ranges = [range(0, i + 2 - k) for k in range(1, i)]
    return [e for e in itertools.product(*ranges) if any(e)]


def monomial_str(e: Sequence[int], prefix: str = "lambda_") -> str:
    """The monomial of exponents ``e`` in prefix1, prefix2, ... as a string ("1" for the constant)."""
    parts = []
    for k, d in enumerate(e, start=1):
        if d == 1:
            parts.append(f"{prefix}{k}")
        elif d > 1:
            parts.append(f"{prefix}{k}**{d}")
    return "*".join(parts) if parts else "1"



@dataclass
class PointConditions:
    """The λ-conditions at one point, with what the second-order test needs there."""
    conditions: List[sympy.Poly]
    a: List[sympy.Symbol]
    extra: List[sympy.Symbol]
    truncated: bool
    jacobian: List[List[Fraction]]          # ∂F/∂x^(r) at the point (exact)
    parts: List[sympy.Expr]                 # F with everything but the jets replaced by values
    top: List[sympy.Symbol]
    p0r: Dict[sympy.Symbol, sympy.Rational]
    keep: frozenset
    point: GenericPoint

    def top_hessians(self) -> List[List[List[Fraction]]]:
        """∂²F_i/∂x^(r)∂x^(r) at the point, exactly, one n×n matrix per equation."""
        out = []
        for e in self.parts:
            grads = [sympy.diff(e, s) for s in self.top]
            H = [[Fraction(0)] * len(self.top) for _ in self.top]
            for i, gi in enumerate(grads):
                for j in range(i, len(self.top)):
                    v = value_at(sympy.diff(gi, self.top[j]), self.point, self.p0r, self.keep)
                    H[i][j] = H[j][i] = v
            out.append(H)
        return out


def line_conditions(problem: ImplicitProblem, gp: GenericPoint, forced: frozenset, max_order: int):
    """Polynomial conditions (over Q) on the unknowns (a, Q) at the point ``gp``
    (a :class:`PointConditions`)."""
    r = problem.r
    keep = problem.perturbed
    memo: dict = {}
    parts = []
    for e in problem.equations:
        parts.append(partial(e, gp, keep, memo))
    p0 = {s: gp.value(s) for s in keep}
    p0r = {s: sympy.Rational(v.numerator, v.denominator) for s, v in p0.items()}
    # the point lies on the manifold (exactly)
    for e in parts:
        if not is_rational_in(e, keep):
            continue
        v = sympy.together(e.xreplace(p0r))
        if v != 0:
            raise Unsupported(f"a sampled point is not on {{F = 0}} (F = {canonical(v)} there): the "
                               "equations do not vanish identically on the sampled set")
    # regularity: rank of ∂F/∂x^(r) at the point
    top = problem.jets(r)
    J = []
    for e in parts:
        row = []
        for s in top:
            d = sympy.diff(e, s)
            row.append(value_at(d, gp, p0r, keep))
        J.append(row)
    if rank_at(PointMatrix(J, True)) < len(parts):
        raise Skip(f"∂F/∂x^({r}) drops rank here")
    a = [direction_symbol(v) for v in problem.variables]
    lams = [lambda_symbol(i) for i in range(1, r + 1)]
    extra: List[sympy.Symbol] = []
    subs = {}
    for i in range(1, r + 1):
        monos = correction_monomials(i)
        for v, av in zip(problem.variables, a):
            s = jet_symbol(v, i)
            val = p0r[s] + lams[i - 1] * av
            for e in monos:
                q = sympy.Symbol(f"Q{i - 1}_{v.name}[{monomial_str(e)}]")
                extra.append(q)
                val += q * sympy.Mul(*[lams[k] ** d for k, d in enumerate(e)])
            subs[s] = val
    conds: List[sympy.Poly] = []
    truncated = False
    gens = lams + a + extra
    for e in parts:
        if is_rational_in(e, keep):
            num, den = sympy.together(e).as_numer_denom()
            if den.free_symbols & keep and sympy.together(den.xreplace(p0r)) == 0:
                raise Skip("a denominator of F vanishes here")
            P = sympy.Poly(num.xreplace(subs), *gens, domain="QQ")
            conds.extend(split_by_lambda(P, len(lams), a + extra))
        else:
            if r > 1:
                raise Unsupported("F is not rational in the derivatives (Theorem 6 needs an exact expansion)")
            inside = set()
            for f in e.atoms(sympy.Function):
                inside |= f.free_symbols
            if inside & forced:
                raise Unsupported("F is not rational in derivatives that are solved for at the sample points")
            conds.extend(taylor_conditions(e, gp, keep, problem.jets(1), a, max_order))
            truncated = True
    return PointConditions(conds, a, extra, truncated, J, parts, top, p0r, keep, gp)


def is_rational_in(e: sympy.Expr, syms) -> bool:
    """Whether ``e`` is a rational function of the symbols of ``syms`` it contains."""
    return bool(e.is_rational_function(*sorted(syms & e.free_symbols, key=lambda s: s.name)))


def value_at(expr: sympy.Expr, gp: GenericPoint, p0r, keep) -> Fraction:
    """The exact rational value of ``expr`` at the point (substituting ``p0r`` when rational in ``keep``;
    Skip when not finite there).
    """
    if is_rational_in(expr, keep):
        v = sympy.together(expr.xreplace(p0r))
        if not v.is_Rational:
            raise Skip(f"not finite here: {canonical(expr)}")
        return Fraction(int(v.p), int(v.q))
    return evaluate_exact(expr, gp)


def split_by_lambda(P: sympy.Poly, nl: int, unknowns) -> List[sympy.Poly]:
    """The coefficients of ``P`` in the λ-monomials (first ``nl`` generators), as polynomials in the
    unknowns: the conditions of F(x, p + λa) ≡ 0 (Rouchon 1992 Thm 5).
    """
    groups: Dict[Tuple[int, ...], Dict[Tuple[int, ...], object]] = {}
    for mon, c in P.terms():
        groups.setdefault(mon[:nl], {})[mon[nl:]] = c
    out = []
    for key in sorted(groups):
        if not any(key):
            if any(c != 0 for c in groups[key].values()):
                raise RuntimeError("internal: the identity fails at λ = 0")
            continue
        q = sympy.Poly.from_dict(groups[key], *unknowns, domain="QQ")
        if not q.is_zero:
            out.append(q)
    return out


def taylor_conditions(e, gp, keep, vel, a, N) -> List[sympy.Poly]:
    """Coefficients of λ^k, 1 <= k <= N, of F(x, p + λa): Σ_{|β|=k} ∂^β F/β! a^β (truncated)."""
    out = []
    for k in range(1, N + 1):
        terms = sympy.Integer(0)
        for combo in itertools.combinations_with_replacement(range(len(vel)), k):
            d = e
            for j in combo:
                d = sympy.diff(d, vel[j])
            if d == 0:
                continue
            val = evaluate_exact(d, gp)
            beta = [combo.count(j) for j in range(len(vel))]
            coeff = sympy.Rational(val.numerator, val.denominator) / sympy.Mul(*[math.factorial(b) for b in beta])
            terms += coeff * sympy.Mul(*[a[j] ** beta[j] for j in range(len(vel))])
        q = sympy.Poly(terms, *a, domain="QQ")
        if not q.is_zero:
            out.append(q)
    return out

