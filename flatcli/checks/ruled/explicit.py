"""Theorem 5 on an explicit model x' = f(x, u).

Order of attempts (the first that decides wins; the evidence lists the earlier ones under
``attempts``):

1. f affine in u: ruled (x' ∈ f0(x) + im G(x)); Theorem 5 then runs on the reduced system
   (:mod:`.flag`: the first integrals of the involutive input distribution, Rouchon 1992 §3.3,
   coordinate-free, no integration): a definite second fundamental form at the required real
   points ⇒ ``not_flat``; otherwise ``inconclusive`` ("ruled");
2. the parametric second-order test (:mod:`.second_order`): a definite quadratic form
   ν·f_uu at regular real points ⇒ ``not_flat``, without eliminating the inputs;
3. the inputs eliminated (:mod:`flatcli.kernel.eliminate`) and Theorem 5 on F(x, x') = 0
   per point (Gröbner bases, real directions demanded: :mod:`.directions`);
4. the parametric Taylor conditions (:mod:`.taylor`).

Routes 3 and 4 run under the test's wall-clock budget (:mod:`.budget`); a route that does
not finish is named in the reason.
"""
from __future__ import annotations

import time
from dataclasses import replace
from typing import List, Optional, Sequence, Tuple

from ...kernel.eliminate import EliminationError, eliminate_inputs
from ...kernel.generic import GenericOracle, GenericPoint, NotExact
from ...kernel.jets import ExplicitSystem
from ...kernel.quadratic import PRECISION, RealPoint, independent_rows, nonzero, precision
from ...model import Model
from ...result import CheckResult, canonical
from ..options import CheckOptions
from .budget import OutOfTime, run_before
from .common import (BUDGET_SECONDS, REAL_PROVED, TEST, THEOREM_5, Unsupported, assumptions, evaluations,
                     needed_points)
from .decide import decide, real_points_allowed, result
from .flag import reduced_route
from .manifold import ExplicitSampler, ImplicitProblem
from .second_order import (METHOD as SECOND_ORDER, InputDerivatives, SecondOrderOutcome, parametric_second_order,
                           state_names)
from .taylor import run_parametric

ELIMINATION = "inputs eliminated, Theorem 5 at random points of F(x, x') = 0"
TAYLOR = "parametric Taylor conditions (inputs not eliminated)"


def check_explicit(model: Model, options: CheckOptions, oracle: Optional[GenericOracle] = None,
                   elimination: Sequence[str] = ("solve", "groebner"), second_order: bool = True,
                   deadline: Optional[float] = None) -> CheckResult:
    """Theorem 5 on x' = f(x, u) (module docstring for the order of the routes).

    ``elimination`` lists the elimination methods of route 3 (``()``: skip it);
    ``second_order=False`` skips route 2; ``deadline`` (``time.monotonic()``) defaults to
    :data:`~.common.BUDGET_SECONDS` from now."""
    oracle = oracle or options.oracle()
    deadline = time.monotonic() + BUDGET_SECONDS if deadline is None else deadline
    system = ExplicitSystem(tuple(model.states), tuple(model.inputs), tuple(model.equations))
    der = InputDerivatives.of(system)
    early = _structural(model, options, oracle, system, der)
    if early is not None and early.evidence.get("form") == "explicit, control-affine":
        return reduced_route(model, options, oracle, system, deadline) or early
    if early is not None:
        return early
    attempts: List[dict] = []
    if second_order:
        decided, summary = _second_order_route(model, options, system, der, deadline)
        if decided is not None:
            return decided
        attempts.append(summary)
    elim_result, why = None, "no elimination method requested"
    if elimination:
        try:
            elim_result = run_before(deadline, "elimination route", _elimination_route, model, options, oracle,
                                     system, tuple(elimination))
        except (OutOfTime, EliminationError, Unsupported) as exc:
            why = str(exc)
    if elim_result is not None and _settled(elim_result, options):
        return _with_attempts(elim_result, attempts)
    elim_line = ({"method": ELIMINATION, "verdict": elim_result.verdict, "reason": elim_result.reason}
                 if elim_result is not None else {"method": ELIMINATION, "outcome": why})
    try:
        taylor = run_before(deadline, "parametric Taylor route", _taylor_route, model, options, system, why)
        taylor_line = {"method": TAYLOR, "verdict": taylor.verdict, "reason": taylor.reason}
    except OutOfTime as exc:
        taylor, taylor_line = None, {"method": TAYLOR, "outcome": str(exc)}
    if taylor is not None and (taylor.verdict == "not_flat" or elim_result is None):
        return _with_attempts(taylor, attempts + [elim_line])
    if elim_result is not None:
        return _with_attempts(elim_result, attempts + [taylor_line])
    attempts += [elim_line, taylor_line]
    return CheckResult(TEST, "inconclusive", THEOREM_5,
                       reason="no route decided within the time budget of the ruled test "
                              f"({BUDGET_SECONDS:g} s): " + "; ".join(_attempt_line(a) for a in attempts),
                       evidence={"form": "explicit", "attempts": attempts},
                       assumptions=assumptions(options, model))


def _structural(model: Model, options: CheckOptions, oracle: GenericOracle, system: ExplicitSystem,
                der: InputDerivatives) -> Optional[CheckResult]:
    """The cases decided by the shape of f: hypotheses failing, control-affine, fully actuated."""
    n, m = system.n, system.m
    if m == 0 or m > n:
        return CheckResult(TEST, "not_applicable", THEOREM_5,
                           reason=f"{m} inputs for {n} states: Theorem 5 needs 0 < m <= n",
                           assumptions=assumptions(options, model))
    if not _full_rank(der.fu, options.seed, m) and oracle.rank(der.fu) < m:
        return CheckResult(TEST, "not_applicable", THEOREM_5,
                           reason="∂f/∂u has generic rank < m (redundant inputs): the hypothesis of "
                                  "Theorem 5 fails", assumptions=assumptions(options, model))
    if _affine(der, options.seed, oracle):
        zero = {u: 0 for u in system.inputs}
        cols = [[canonical(der.fu[i][j].xreplace(zero)) for i in range(n)] for j in range(m)]
        return CheckResult(
            TEST, "inconclusive", THEOREM_5,
            reason="f is affine in the inputs: every line x' = f(x, u) + λ·∂f/∂u·v lies in the image, "
                   "the ruled-manifold condition holds (Rouchon 1992 §3.2)",
            evidence={"form": "explicit, control-affine", "states": [s.name for s in system.states],
                      "ruling_directions": cols,
                      "ruling_directions_meaning": "columns of ∂f/∂u (components in the order of the states)"},
            assumptions=assumptions(options, model))
    if m == n:
        return CheckResult(TEST, "inconclusive", THEOREM_5,
                           reason="as many inputs as states: no equation remains, every direction is a ruling",
                           evidence={"form": "explicit, fully actuated"}, assumptions=assumptions(options, model))
    return None


FAST_POINTS = 3     # real points tried by the fast paths of the structural questions


def _full_rank(fu, seed: int, m: int) -> bool:
    """∂f/∂u has rank m at some real point (certified): then its generic rank is m.  False
    means "not shown here" (the generic oracle decides)."""
    entries = [x for row in fu for x in row]
    for idx in range(FAST_POINTS):
        try:
            with precision(PRECISION):
                vals = RealPoint(GenericPoint(seed, idx), entries).values
                independent_rows([vals[i * m:(i + 1) * m] for i in range(len(fu))])
            return True
        except (ArithmeticError, NotExact, ValueError):
            continue
    return False


def _affine(der: InputDerivatives, seed: int, oracle: GenericOracle) -> bool:
    """Every ∂²f/∂u_i∂u_j vanishes identically: structurally zero, or not certified nonzero at a
    real point and zero for the generic oracle."""
    second = [x for H in der.fuu for a, row in enumerate(H) for x in row[a:] if x != 0]
    if not second:
        return True
    for idx in range(FAST_POINTS):
        try:
            with precision(PRECISION):
                vals = RealPoint(GenericPoint(seed, idx), second).values
                if any(nonzero(v) for v in vals):
                    return False
        except (ArithmeticError, NotExact, ValueError):
            continue
    return oracle.all_zero(second)


# ----------------------------------------------------------------------------
# route 2: parametric second-order test


def _second_order_route(model: Model, options: CheckOptions, system: ExplicitSystem, der: InputDerivatives,
                        deadline: float) -> Tuple[Optional[CheckResult], dict]:
    params = {p.name for p in model.symbolic_parameters()}
    used = sorted({s.name for e in system.f for s in e.free_symbols if s.name in params})
    if used and system.m > 1:
        return None, {"method": SECOND_ORDER,
                      "outcome": "not attempted: f depends on the symbolic parameters " + ", ".join(used) +
                                 " (a definite form at sampled parameter values is not a generic statement; "
                                 "with one input it is: a nonzero 1×1 form is nonzero generically)"}
    need = needed_points(options)
    out = parametric_second_order(system, der, options.seed, need, deadline)
    if len(out.certified) < need:
        return None, {**out.summary(), "outcome": _undecided_why(out, need)}
    return _second_order_result(model, options, system, out), {}


def _undecided_why(out: SecondOrderOutcome, need: int) -> str:
    parts = [f"{len(out.certified)} of the {need} required points certified"]
    if out.undecided:
        parts.append(f"no definite combination found at {len(out.undecided)} regular point(s) "
                     "(this proves nothing: the surface may or may not be ruled there)")
    if out.skipped:
        parts.append(f"{len(out.skipped)} point(s) skipped")
    if out.stopped:
        parts.append(f"stopped: {out.stopped}")
    return "; ".join(parts)


def _second_order_result(model: Model, options: CheckOptions, system: ExplicitSystem,
                         out: SecondOrderOutcome) -> CheckResult:
    points = []
    multi = False
    for rec in sorted(out.certified, key=lambda p: p["index"]):
        rec = dict(rec)
        rows = rec.pop("rows_of_f_u")
        rec["rows_of_f_u"] = state_names(system, rows)
        rec["normals_for_states"] = [s.name for i, s in enumerate(system.states) if i not in rows]
        multi = multi or sum(c != "0" for c in rec["combination"]["coefficients"]) > 1
        points.append(rec)
    indices = ", ".join(str(p["index"]) for p in points)
    signs = {p["combination"]["definite"] for p in points}
    sign = signs.pop() + " " if len(signs) == 1 else ""
    form = "a combination Σ c_k ν_k·f_uu(x, u0)[w, w]" if multi else "ν·f_uu(x, u0)[w, w]"
    reason = (f"Rouchon 1992 Thm 5: the quadratic form {form} is {sign}definite at the regular real points "
              f"{indices} ({evaluations(points)}): no real line lies in the velocity surface {{f(x, u)}} through "
              "them (a line needs a real w ≠ 0 with ν·f_uu[w, w] = 0 for every normal ν, a = ∂f/∂u·w); "
              "definiteness holds on an open set, so the velocity surface is not ruled there and the system "
              "is not flat")
    evidence = {
        "form": "explicit, parametric (inputs not eliminated)",
        "order": 1,
        "decided_by": "Theorem 5 (order 1): second-order test, a definite quadratic form ν·f_uu",
        "method": SECOND_ORDER,
        "states": [s.name for s in system.states],
        "inputs": [u.name for u in system.inputs],
        "points": points,
        "normals_meaning": ("ν_i = e_i - (∂f_i/∂u)·(∂f_R/∂u)^{-1} on the rows R (rows_of_f_u), one per state i "
                            "not in R (normals_for_states, in that order: the order of the coefficients); the "
                            "form is Σ c_i ν_i·∂²f/∂u² in the order of the inputs; ldl_pivots: D of its LDLᵀ "
                            "factorization, all of one sign (Sylvester's criterion)"),
        "regular_points": len(points),
        "undecided_points": sorted(p["index"] for p in out.undecided),
        "skipped_points": len(out.skipped),
        "skipped": out.skipped,
    }
    assume = assumptions(options, model)
    assume["genericity"]["skipped_points"] = len(out.skipped)
    assume["genericity"]["rule"] = (f"one regular real point with a definite form suffices (an open condition); "
                                    f"the verdict asks for {needed_points(options)}")
    return CheckResult(TEST, "not_flat", THEOREM_5, reason=reason, evidence=evidence, assumptions=assume)


# ----------------------------------------------------------------------------
# routes 3 and 4 (run in a child process under the budget)


def _elimination_route(model: Model, options: CheckOptions, oracle: GenericOracle, system: ExplicitSystem,
                       methods: Tuple[str, ...]) -> CheckResult:
    elim = eliminate_inputs(system, oracle, methods=methods)
    problem = ImplicitProblem(tuple(system.states), tuple(elim.equations), 1, {s: 1 for s in system.states})
    extra = {"form": f"explicit, inputs eliminated ({elim.method})",
             "eliminated_from_rows": [system.states[i].name for i in elim.input_rows]}
    real = real_points_allowed(model, list(system.f) + list(elim.equations) + list(elim.pivots))
    try:
        return decide(model, options, oracle, problem, lambda: ExplicitSampler(system, oracle.seed, elim.pivots),
                      extra, list(elim.singular), real)
    except Unsupported as exc:
        raise Unsupported(f"inputs eliminated ({elim.method}) but {exc}") from None


def _taylor_route(model: Model, options: CheckOptions, system: ExplicitSystem, why: str) -> CheckResult:
    sampler = ExplicitSampler(system, options.seed)
    outcome = run_parametric(system, sampler, options, real_points_allowed(model, system.f))
    extra = {"form": "explicit, parametric (inputs not eliminated)", "elimination_failure": why}
    return result(model, options, outcome, None, extra, [])


def _settled(res: CheckResult, options: CheckOptions) -> bool:
    """not_flat, or ruled with real directions at every required point (nothing later can decide)."""
    if res.verdict == "not_flat":
        return True
    ev = res.evidence
    if res.verdict != "inconclusive":
        return False
    if "why" in ev:                       # F affine in the derivatives: ker ∂F/∂x' gives real lines
        return True
    pts = ev.get("points", [])
    return (len(pts) >= needed_points(options) and "genericity_conflict" not in ev
            and all(p.get("ruling") and p["ruling"].get("real") == REAL_PROVED for p in pts))


def _with_attempts(res: CheckResult, attempts: List[dict]) -> CheckResult:
    return replace(res, evidence={**res.evidence, "attempts": attempts}) if attempts else res


def _attempt_line(a: dict) -> str:
    return f"{a.get('method')}: {a.get('outcome') or a.get('reason')}"
