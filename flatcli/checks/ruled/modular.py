"""Theorem 5 at random points of {F = 0} over GF(p), for implicit models without exact rational points.

The exact route (:mod:`.manifold`) needs rational points of the manifold: rational coordinates, the
trigonometric functions of coordinates at rational points of the unit circle, and n - m jets in which
F is affine to solve for.  After a change of variables neither exists in general (cos of a sum of
coordinates has no rational value; the momenta equations of Rouchon 1992 (22) are affine in p' but not
in any set of the new velocities).  Over GF(p), p = 2^61 - 1, both exist: the coordinates and the
trigonometric and elementary atoms take the kernel's consistent random values (:mod:`flatcli.kernel.
modular`), and the k velocities left after random values for the others are solved from the k
polynomial equations by a lex Gröbner basis and the roots of its univariate polynomials in GF(p)
(:func:`solve_in_field`).  At such a point the conditions of F(x, p + λa) ≡ 0 (Rouchon 1992 Thm 5)
are polynomials in a over GF(p).

What this route can conclude (module docstring of :mod:`.directions` for the exact route): a point is
"not ruled" only when every case a_1 = ... = a_(j-1) = 0, a_j = 1 of the conditions has the reduced
Gröbner basis {1} over GF(p): no direction over the algebraic closure of GF(p).  If a complex ruling
direction existed at the generic point of {F = 0}, the Gröbner basis of the conditions over the
function field would be a proper one, and so would its specialization at a random point of the
manifold over GF(p) outside a proper closed set (probability of a bad point ~ degree / p, as for every
zero test of the kernel); so "no direction" at every random point means no complex, hence no real,
ruling at the generic point, and the system is not flat (Thm 5).  Any other outcome (a case with
solutions over the closure, which this route cannot prove real) leaves the test ``inconclusive``.
Only for the order-1 form (Thm 5); Thm 6's corrections are not attempted here.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence, Tuple

import sympy

from ...kernel.generic import (PRIME, GenericOracle, GenericPoint, NotExact, PointMatrix, SingularPoint,
                               evaluate_mod, rank_at)
from ...kernel.tower import NeedsExtension
from ...model import Model
from ...result import CheckResult, canonical
from ..common import genericity_block
from ..options import CheckOptions
from .common import MAX_TRIES, TEST, THEOREM_5, Skip, Unsupported, assumptions, needed_points
from .manifold import ImplicitProblem, direction_symbol, lambda_symbol, partial, split_by_lambda

#: How this route uses its points (the genericity block's rule).
MODULAR_RULE = ("verdict confirmed at every regular random point of {F = 0} over GF(p) (coordinates and "
                "atoms random, the remaining velocities solved by a lex Gröbner basis and roots in GF(p)); a "
                "point has no ruling only when every case a_1 = ... = a_(j-1) = 0, a_j = 1 of the "
                "λ-conditions has the Gröbner basis {1} over GF(p), i.e. no direction over its algebraic "
                "closure; any other outcome is inconclusive")
MAX_ROOT_DEGREE = 64      # univariate polynomials of higher degree are not factored (the point is skipped)


@dataclass
class FieldPoint(GenericPoint):
    """A generic point whose solved velocities have given GF(p) values (the other coordinates random)."""
    solved: Dict[str, int] = field(default_factory=dict)

    def value_mod(self, sym: sympy.Symbol) -> int:
        """The solved value of a solved velocity; otherwise the random value of :class:`GenericPoint`."""
        v = self.solved.get(sym.name)
        return super().value_mod(sym) if v is None else v


def value_in_field(expr: sympy.Expr, point: GenericPoint, memo: dict) -> sympy.Integer:
    """The GF(p) value of ``expr`` at ``point`` as a sympy integer (for :func:`.manifold.partial`)."""
    return sympy.Integer(evaluate_mod(expr, point, memo))


def field_roots(poly: sympy.Poly) -> List[int]:
    """The roots in GF(p) of a univariate polynomial over GF(p), sorted (from its linear factors)."""
    if poly.degree() > MAX_ROOT_DEGREE:
        raise Skip(f"a univariate eliminant of degree {poly.degree()} > {MAX_ROOT_DEGREE}")
    roots = []
    for factor, _ in poly.factor_list()[1]:
        if factor.degree() == 1:
            c1, c0 = (int(c) % PRIME for c in factor.all_coeffs())
            roots.append(-c0 * pow(c1, PRIME - 2, PRIME) % PRIME)
    return sorted(set(roots))


def solve_in_field(polys: Sequence[sympy.Expr], unknowns: Sequence[sympy.Symbol]) -> Optional[Dict[str, int]]:
    """A point of GF(p)^k where every polynomial of ``polys`` vanishes (the smallest root first at each
    step of the lex Gröbner basis, last unknown first), or None if there is none; Skip when the solution
    set is not finite."""
    polys = [p for p in polys if p != 0]
    if not unknowns:
        return None if any(sympy.Integer(p) % PRIME for p in polys) else {}
    if not polys:
        raise Skip("the fibre of {F = 0} over the random values is not finite")
    basis = sympy.groebner(polys, *unknowns, order="lex", modulus=PRIME).exprs
    if basis == [1]:
        return None
    last = unknowns[-1]
    univariate = [g for g in basis if g.free_symbols == {last}]
    if not univariate:
        raise Skip("the fibre of {F = 0} over the random values is not finite")
    for root in field_roots(sympy.Poly(univariate[0], last, modulus=PRIME)):
        rest = solve_in_field([sympy.expand(g.xreplace({last: root})) for g in basis], unknowns[:-1])
        if rest is not None:
            rest[last.name] = root
            return rest
    return None


class FieldSampler:
    """Random points of {F = 0} over GF(p): random coordinates and velocities except k velocities S,
    chosen once with ∂F/∂S of generic rank k, which are solved for (:func:`solve_in_field`)."""

    def __init__(self, problem: ImplicitProblem, oracle: GenericOracle):
        self.problem = problem
        self.seed = oracle.seed
        eqs = problem.equations
        velocities = problem.jets(1)
        chosen: List[sympy.Symbol] = []
        for s in velocities:
            trial = chosen + [s]
            if oracle.rank([[sympy.diff(e, t) for t in trial] for e in eqs]) == len(trial):
                chosen = trial
                if len(chosen) == len(eqs):
                    break
        if len(chosen) < len(eqs):
            raise Unsupported("∂F/∂x' has generic rank < the number of equations")
        self.solved = tuple(chosen)
        self.velocities = tuple(velocities)

    def __call__(self, index: int) -> Tuple[FieldPoint, List[sympy.Poly]]:
        """The point of index ``index`` and the numerators of F there (polynomials over GF(p) in the
        velocities)."""
        gp = FieldPoint(self.seed, index)
        keep = frozenset(self.velocities)
        memo: dict = {}
        numerators, denominators = [], []
        for e in self.problem.equations:
            reduced = partial(e, gp, keep, memo, value_in_field)
            if not reduced.is_rational_function(*self.velocities):
                raise Unsupported("F is not rational in the derivatives")
            num, den = sympy.together(reduced).as_numer_denom()
            numerators.append(sympy.Poly(num, *self.velocities, modulus=PRIME))
            denominators.append(sympy.Poly(den, *self.velocities, modulus=PRIME))
        others = {v: gp.value_mod(v) for v in self.velocities if v not in self.solved}
        fibre = [n.eval(others).as_expr() if others else n.as_expr() for n in numerators]
        values = solve_in_field(fibre, self.solved)
        if values is None:
            raise Skip("no point of {F = 0} over GF(p) above these random values")
        gp.solved.update(values)
        at = {v: gp.value_mod(v) for v in self.velocities}
        if any(int(d.eval(at)) % PRIME == 0 for d in denominators):
            raise Skip("a denominator of F vanishes here")
        jac = [[int(n.diff(v).eval(at)) % PRIME for v in self.velocities] for n in numerators]
        if rank_at(PointMatrix(jac, True, PRIME)) < len(numerators):
            raise Skip("∂F/∂x' drops rank here")
        return gp, numerators


def line_conditions_in_field(problem: ImplicitProblem, gp: FieldPoint, numerators: Sequence[sympy.Poly]):
    """The conditions over GF(p) on the direction a of F(x, p + λa) ≡ 0 at the point (Rouchon 1992
    Thm 5): the coefficients of λ^k, k >= 1, of the numerators, as polynomials in a."""
    lam = lambda_symbol(1)
    a = [direction_symbol(v) for v in problem.variables]
    line = {jet: sympy.Integer(gp.value_mod(jet)) + lam * av for jet, av in zip(problem.jets(1), a)}
    conditions: List[sympy.Poly] = []
    for num in numerators:
        poly = sympy.Poly(num.as_expr().xreplace(line), lam, *a, modulus=PRIME)
        conditions.extend(split_by_lambda(poly, 1, a))
    return conditions, a


def no_direction_over_closure(conditions: Sequence[sympy.Poly], a: Sequence[sympy.Symbol]) -> bool:
    """Whether every case a_1 = ... = a_(j-1) = 0, a_j = 1 of the conditions has the Gröbner basis {1}
    over GF(p) (no direction over the algebraic closure: module docstring)."""
    exprs = [c.as_expr() for c in conditions]
    for j in range(len(a)):
        fixed = {a[i]: 0 for i in range(j)}
        fixed[a[j]] = 1
        rest = list(a[j + 1:])
        case = [sympy.Poly(e.xreplace(fixed), *(rest or [a[j]]), modulus=PRIME) for e in exprs]
        case = [c for c in case if not c.is_zero]
        if any(c.is_ground for c in case):
            continue                     # a nonzero constant: this case has no solution
        if not case or sympy.groebner([c.as_expr() for c in case], *rest, order="grevlex",
                                      modulus=PRIME).exprs != [1]:
            return False
    return True


def decide_in_field(model: Model, options: CheckOptions, oracle: GenericOracle, problem: ImplicitProblem,
                    extra: dict, why_exact_failed: str) -> CheckResult:
    """Theorem 5 at random points of {F = 0} over GF(p) (module docstring); raises Unsupported."""
    if problem.r != 1:
        raise Unsupported("the GF(p) route covers the order-1 form (Theorem 5) only")
    sampler = FieldSampler(problem, oracle)
    need = needed_points(options)
    points: List[dict] = []
    skipped: List[str] = []
    index = 0
    while len(points) < need and index < MAX_TRIES:
        try:
            gp, numerators = sampler(index)
            conditions, a = line_conditions_in_field(problem, gp, numerators)
            ruled = not no_direction_over_closure(conditions, a)
            points.append({"index": index, "conditions": sorted(canonical(c.as_expr()) for c in conditions),
                           "solved": {k: str(v) for k, v in sorted(gp.solved.items())},
                           "no_direction_over_closure": not ruled})
        except (Skip, SingularPoint, ZeroDivisionError) as exc:
            skipped.append(f"point {index}: {exc}")
        except (NotExact, NeedsExtension) as exc:
            raise Unsupported(f"a coefficient cannot be evaluated in GF(p) ({exc})")
        index += 1
    evidence = dict(extra)
    evidence.update({"order": 1, "decided_by": "Theorem 5 (order 1) at random points over GF(p)",
                     "route": "GF(p) points of the manifold", "exact_route": why_exact_failed,
                     "solved_coordinates": [s.name for s in sampler.solved], "points": points,
                     "regular_points": len(points), "skipped_points": len(skipped), "skipped": skipped,
                     "equations": [canonical(e) for e in problem.equations],
                     "variables": [v.name for v in problem.variables]})
    assume = assumptions(options, model)
    assume["genericity"] = genericity_block(options.seed, need, MODULAR_RULE, skipped_points=len(skipped),
                                            tower=oracle.tower_atoms())
    if len(points) < need:
        return CheckResult(TEST, "inconclusive", THEOREM_5,
                           reason=f"only {len(points)} regular points of the manifold over GF(p) found in "
                                  f"{MAX_TRIES} tries (need {need}); {len(skipped)} skipped",
                           evidence=evidence, assumptions=assume)
    if all(p["no_direction_over_closure"] for p in points):
        return CheckResult(TEST, "not_flat", THEOREM_5,
                           reason=(f"no a ≠ 0, even over the algebraic closure of GF(p), with F(x, p + λa) ≡ 0 at "
                                   f"any of the {len(points)} random points of the manifold over GF(p): it is "
                                   "not ruled, the system is not flat"),
                           evidence=evidence, assumptions=assume)
    return CheckResult(TEST, "inconclusive", THEOREM_5,
                       reason=("directions may exist over the algebraic closure of GF(p) at point(s) "
                               f"{', '.join(str(p['index']) for p in points if not p['no_direction_over_closure'])}"
                               ": the GF(p) route cannot show a real ruling line nor exclude one"),
                       evidence=evidence, assumptions=assume)
