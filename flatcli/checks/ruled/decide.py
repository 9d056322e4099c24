"""Theorems 5 / 6 at random points of {F = 0}: the per-point loop and the verdict."""
from __future__ import annotations

from typing import List, Optional

import sympy

from ...kernel.generic import GenericOracle, NotExact, SingularPoint
from ...kernel.quadratic import consistent_uses
from ...kernel.seeds import purpose_seed
from ...model import Model
from ...result import CheckResult, canonical
from ..options import CheckOptions
from .common import (MAX_TRIES, REAL_PROVED, THEOREM_5, THEOREM_6, TEST, Outcome, PointResult, Skip,
                     Unsupported, assumptions, needed_points, point_record)
from .directions import nonzero_direction, symbolic_directions, symbolic_kernel
from .manifold import ImplicitProblem, line_conditions
from .second_order import definite_at_point


def decide(model: Model, options: CheckOptions, oracle: GenericOracle, problem: ImplicitProblem,
           make_sampler, extra: dict, singular: List[str], real_point: bool) -> CheckResult:
    """Theorem 5 (r = 1) or 6 (r > 1) on F = ``problem.equations``; raises Unsupported.

    ``real_point``: the sampled points are real points and no symbolic parameter takes a
    random value there, so statements about real numbers at a point (Sturm counts, definite
    forms) are statements about the system (:func:`real_points_allowed`)."""
    r = problem.r
    eqs = problem.equations
    n, k = len(problem.variables), len(eqs)
    top = problem.jets(r)
    jac = [[sympy.diff(e, p) for p in top] for e in eqs]
    theorem = THEOREM_5 if r == 1 else THEOREM_6
    second = [sympy.diff(e, a, b) for e in eqs for i, a in enumerate(top) for b in top[i:]]
    affine_top = oracle.all_zero(second)
    if r == 1 and affine_top:
        ev = dict(extra)
        ev.update({"form": extra["form"] + ", affine in the derivatives", "order": 1,
                   "decided_by": "Theorem 5 (order 1)",
                   "equations": [canonical(e) for e in eqs],
                   "variables": [v.name for v in problem.variables],
                   "why": "F(x, p + λa) = F(x, p) + λ·∂F/∂x'·a: every a in the kernel of ∂F/∂x' "
                          f"(dimension {n - k} > 0) is a ruling direction"})
        kern = symbolic_kernel(jac, oracle)
        if kern is not None:
            ev["ruling_directions"] = kern
            ev["ruling_directions_meaning"] = "basis of ker ∂F/∂x' (components in the order of the variables)"
        return CheckResult(TEST, "inconclusive", theorem,
                           reason="F is affine in the derivatives: the kernel of ∂F/∂x' gives ruling lines",
                           evidence=ev, assumptions=assumptions(options, model, singular))
    sampler = make_sampler()
    outcome = run_points(problem, sampler, options, real_point)
    extra = dict(extra)
    symbolic = symbolic_directions(problem, outcome, sampler, oracle) if _all_real(outcome) else None
    if symbolic is not None:
        extra["ruling_directions"] = symbolic["directions"]
        extra["ruling_directions_meaning"] = (
            f"a(x, x') with {symbolic['normalization']}, solved symbolically from the λ-conditions "
            "(display only; checked exactly at every random point; components in the order of the variables)")
    if getattr(sampler, "solved", None):
        extra["solved_coordinates"] = [s.name for s in sampler.solved]
    if r > 1:
        extra["first_order_form"] = (
            "Theorem 5 on the first-order form (jets below order r as new variables) holds trivially: that "
            "form is affine in its derivatives" if affine_top else
            "examined only if Theorem 6 does not decide")
    return result(model, options, outcome, problem, extra, singular)


def real_points_allowed(model: Model, exprs) -> bool:
    """The generic points of :mod:`flatcli.kernel.generic` are real points for ``exprs``
    (every symbol used in one way only, :func:`flatcli.kernel.quadratic.consistent_uses`) and
    the model has no symbolic parameter (a real statement at random parameter values holds on
    an open set of values only, not generically)."""
    return not model.symbolic_parameters() and consistent_uses(list(exprs))


def _all_real(outcome: Outcome) -> bool:
    return all(p.direction is not None and p.direction.get("real") == REAL_PROVED for p in outcome.points)


def run_points(problem: ImplicitProblem, sampler, options: CheckOptions, real_point: bool) -> Outcome:
    """Rouchon 1992 Thm 5 / 6 at random points of {F = 0}: the line conditions and a ruling direction at
    each point, until the required number of regular points (or MAX_TRIES samples) is reached.
    """
    need = needed_points(options)
    out = Outcome(order=problem.r)
    idx = 0
    while len(out.points) < need and idx < MAX_TRIES:
        try:
            gp = sampler(idx)
            pc = line_conditions(problem, gp, sampler.forced, options.ruled_max_order)
            direction = nonzero_direction(pc.conditions, pc.a, pc.extra, real_point=real_point,
                                          seed=purpose_seed(options.seed, "ruled.direction", idx))
            second = None
            if direction is not None and direction.get("real") != REAL_PROVED and real_point:
                second = definite_at_point(pc)
                if second is not None:
                    direction = None
            coords, circ = point_record(gp)
            out.points.append(PointResult(idx, coords, circ, [canonical(c.as_expr()) for c in pc.conditions],
                                          pc.truncated, direction, second))
        except (Skip, SingularPoint, ZeroDivisionError) as exc:
            out.skipped.append(f"point {idx}: {exc}")
        except NotExact as exc:
            raise Unsupported(f"a coefficient cannot be evaluated exactly ({exc})")
        idx += 1
    return out


def result(model: Model, options: CheckOptions, outcome: Outcome, problem: Optional[ImplicitProblem],
           extra: dict, singular: List[str]) -> CheckResult:
    """The verdict from the per-point outcomes (``not_flat`` only if no point has a direction)."""
    r = outcome.order
    theorem = THEOREM_5 if r == 1 else THEOREM_6
    truncated = any(p.truncated for p in outcome.points)
    N = max(2, options.ruled_max_order)
    expansion, unknowns = _expansion(outcome, truncated, N)
    evidence = dict(extra)
    evidence.update({
        "order": r,
        "decided_by": f"Theorem {5 if r == 1 else 6} (order {r})",
        "expansion": expansion,
        "unknowns": unknowns,
        "points": [_point_dict(p) for p in outcome.points],
        "regular_points": len(outcome.points),
        "skipped_points": len(outcome.skipped),
        "skipped": outcome.skipped,
    })
    if problem is not None:
        evidence["equations"] = [canonical(e) for e in problem.equations]
        evidence["variables"] = [v.name for v in problem.variables]
    assume = assumptions(options, model, singular)
    assume["genericity"]["skipped_points"] = len(outcome.skipped)
    need = needed_points(options)
    if len(outcome.points) < need:
        return CheckResult(TEST, "inconclusive", theorem,
                           reason=f"only {len(outcome.points)} regular exact points found (need {need}); "
                                  f"{len(outcome.skipped)} skipped",
                           evidence=evidence, assumptions=assume)
    with_dir = [p for p in outcome.points if p.direction is not None]
    if not with_dir:
        if r == 1:
            why = ("no real a ≠ 0 with F(x, p + λa) ≡ 0 at any of the "
                   f"{len(outcome.points)} random points of the manifold: it is not ruled, the system is not flat")
            if outcome.parametric:
                why = ("no curve of inputs gives a line through f(x, u0) in the image of u ↦ f(x, u) "
                       f"(Taylor conditions up to order {N}) at any of the {len(outcome.points)} random points: "
                       "the system is not flat")
        else:
            why = (f"no real a ≠ 0 and corrections Q with the degree bounds of Theorem 6 make the order-{r} "
                   f"identity hold at any of the {len(outcome.points)} random points: the system is not flat")
        second = [p.index for p in outcome.points if p.second_order is not None]
        if second:
            why += (f" (at point(s) {', '.join(map(str, second))} the complex directions were excluded by a "
                    "definite quadratic form: no real line)")
        return CheckResult(TEST, "not_flat", theorem, reason=why, evidence=evidence, assumptions=assume)
    if len(with_dir) < len(outcome.points):
        evidence["genericity_conflict"] = sorted(p.index for p in outcome.points if p.direction is None)
        return CheckResult(TEST, "inconclusive", theorem,
                           reason="ruling directions exist at some random points and not at others: "
                                  "no generic conclusion",
                           evidence=evidence, assumptions=assume)
    unproved = [p.index for p in outcome.points if p.direction.get("real") != REAL_PROVED]
    if unproved:
        evidence["complex_only_points"] = unproved
        return CheckResult(TEST, "inconclusive", theorem,
                           reason=("directions exist over C; no real direction was found/proved at point(s) "
                                   f"{', '.join(map(str, unproved))} (a ruling must be real: the test neither "
                                   "shows nor excludes a real line there)"),
                           evidence=evidence, assumptions=assume)
    if outcome.parametric:
        why = f"the necessary conditions up to order {N} admit real nonzero directions at every random point"
    elif truncated:
        why = f"the λ-expansion up to order {N} admits real nonzero directions at every random point"
    else:
        why = ("the manifold is ruled: real nonzero directions exist at every random point (necessary "
               "condition holds)")
    return CheckResult(TEST, "inconclusive", theorem, reason=why, evidence=evidence, assumptions=assume)


def _expansion(outcome: Outcome, truncated: bool, N: int):
    """(how the λ-identity was expanded, what the unknowns are), for the evidence."""
    if outcome.parametric:
        return (f"parametric Taylor conditions up to order {N} in λ (necessary conditions; "
                "a solution means 'ruled up to that order' only)",
                "c = first-order input variation (a = ∂f/∂u·c)")
    if truncated:
        expansion = f"Taylor expansion in λ truncated at order {N} (F is not rational in the derivatives)"
    else:
        expansion = "exact: F rational in the derivatives, numerators expanded as polynomials in λ"
    unknowns = "a (direction)"
    if outcome.order > 1:
        unknowns += ("; coefficients Q{i-1}_x[monomial] of the correction of the i-th derivative, degree "
                     "<= i+1-k in lambda_k (Rouchon 1992 Thm 6)")
    return expansion, unknowns


def _point_dict(p: PointResult) -> dict:
    out = {"index": p.index, "coordinates": p.coordinates, "unit_circle": p.circle,
           "conditions": p.conditions, "ruling": p.direction}
    if p.second_order is not None:
        out["second_order"] = p.second_order
    return out
