"""Theorems 5 and 6 on an implicit model F(x, x', ..., x^(r)) = 0.

Theorem 6 on the order-r form; where it does not decide, Theorem 5 on the first-order form
(velocity variables for the jets below each variable's order), which can be stronger when the
variables have different orders relative to a flat output.  Each attempt runs under the
test's wall-clock budget (:mod:`.budget`).  When a trigonometric argument is not integer-linear
(a rewritten model), the test runs in the chart of :mod:`.chart` (an equivalent system whose
random points are exact), and the evidence names the chart.
"""
from __future__ import annotations

from dataclasses import replace

import sympy

from ...kernel.generic import GenericOracle
from ...kernel.jets import jet_orders
from ...model import Model, jet_symbol
from ...result import CheckResult, canonical
from ..options import CheckOptions
from .budget import OutOfTime, run_before
from .chart import implicit_chart, needs_chart
from .common import TEST, THEOREM_5, THEOREM_6, Unsupported, assumptions
from .decide import decide, real_points_allowed
from .manifold import ImplicitProblem, ImplicitSampler, first_order_form
from .modular import decide_in_field


def check_implicit(model: Model, options: CheckOptions, oracle: GenericOracle, deadline: float) -> CheckResult:
    """Theorem 5 (r = 1) or 6 (r > 1), then Theorem 5 on the first-order form (module docstring);
    in the chart of :mod:`.chart` when a trigonometric argument is not integer-linear."""
    variables = tuple(model.variables)
    eqs = tuple(sympy.sympify(e) for e in model.implicit)
    if needs_chart(variables, eqs):
        chart = implicit_chart(variables, eqs)
        if chart is not None:
            res = _check_implicit(replace(model, implicit=chart[0]), options, oracle, deadline)
            return res.with_evidence(chart={q.name: canonical(e) for q, e in sorted(chart[1].items(),
                                                                                   key=lambda t: t[0].name)},
                                     chart_meaning=CHART_MEANING)
    return _check_implicit(model, options, oracle, deadline)


CHART_MEANING = ("the test ran in variables where every trigonometric argument is integer-linear (each listed "
                 "variable as a function of the model's variables, prolonged to the jets; the other variables "
                 "unchanged): an equivalent system, so its verdict is the model's")


def _check_implicit(model: Model, options: CheckOptions, oracle: GenericOracle, deadline: float) -> CheckResult:
    variables = tuple(model.variables)
    eqs = tuple(sympy.sympify(e) for e in model.implicit)
    n, k = len(variables), len(eqs)
    theorem = THEOREM_5
    if k == 0 or k >= n:
        return CheckResult(TEST, "not_applicable", theorem,
                           reason=f"{k} equations in {n} variables: the criterion needs 0 < n - m < n",
                           assumptions=assumptions(options, model))
    order = jet_orders(variables, eqs)
    r = max(order.values())
    if r == 0:
        return CheckResult(TEST, "not_applicable", theorem, reason="no derivative in the equations",
                           assumptions=assumptions(options, model))
    theorem = THEOREM_5 if r == 1 else THEOREM_6
    top = [jet_symbol(v, r) for v in variables]
    jac = [[sympy.diff(e, p) for p in top] for e in eqs]
    if oracle.rank(jac) < k:
        main = CheckResult(TEST, "not_applicable", theorem,
                           reason=f"∂F/∂x^({r}) has generic rank < {k} (number of equations): the hypothesis "
                                  f"of Theorem {5 if r == 1 else 6} fails (index > 1 or mixed orders)",
                           assumptions=assumptions(options, model))
    else:
        problem = ImplicitProblem(variables, eqs, r, order)
        try:
            main = _bounded(deadline, f"Theorem {5 if r == 1 else 6} on the order-{r} form", model, options,
                            oracle, problem, {"form": "implicit"})
        except Unsupported as exc:
            main = CheckResult(TEST, "inconclusive", theorem, reason=f"the exact procedure does not apply: {exc}",
                               evidence={"form": "implicit", "order": r}, assumptions=assumptions(options, model))
    if r == 1 or main.verdict == "not_flat":
        return main
    # Theorem 5 on the first-order form can be stronger than Theorem 6 on the order-r form when the
    # variables have different orders relative to a flat output (e.g. x1'' = (x2')**2).
    first = first_order_form(variables, eqs, order)
    fvars, feqs, names = first
    fproblem = ImplicitProblem(fvars, feqs, 1, jet_orders(fvars, feqs))
    ftop = fproblem.jets(1)
    if oracle.rank([[sympy.diff(e, p) for p in ftop] for e in feqs]) < len(feqs):
        return main.with_evidence(first_order_form="not applicable: ∂F/∂x' of the first-order form has deficient rank")
    try:
        res5 = _bounded(deadline, "Theorem 5 on the first-order form", model, options, oracle, fproblem,
                        {"form": "implicit, first-order form", "first_order_variables": names})
    except Unsupported as exc:
        return main.with_evidence(first_order_form=f"Theorem 5 not applied: {exc}")
    if res5.verdict == "not_flat" or (main.verdict == "not_applicable" and res5.verdict != "not_applicable"):
        return res5.with_evidence(**{"theorem_6_on_order_%d_form" % r: {"verdict": main.verdict, "reason": main.reason},
                                     "decided_by": "Theorem 5 (order 1) on the first-order form"})
    return main.with_evidence(first_order_form={"verdict": res5.verdict, "reason": res5.reason, "variables": names})



def _bounded(deadline: float, what: str, model: Model, options: CheckOptions, oracle: GenericOracle,
             problem: ImplicitProblem, extra: dict) -> CheckResult:
    """:func:`.decide.decide` under the budget; a route out of time is ``inconclusive`` by name."""
    theorem = THEOREM_5 if problem.r == 1 else THEOREM_6
    real = real_points_allowed(model, problem.equations)
    try:
        try:
            return run_before(deadline, what, decide, model, options, oracle, problem,
                              lambda: ImplicitSampler(problem, oracle), extra, [], real)
        except Unsupported as exc:
            if problem.r != 1:
                raise
            # no exact rational points (:mod:`.modular`): the same theorem at points over GF(p)
            try:
                return run_before(deadline, what + " over GF(p)", decide_in_field, model, options, oracle,
                                  problem, extra, str(exc))
            except Unsupported as field_exc:
                raise Unsupported(f"{exc}; at points over GF(p): {field_exc}") from None
    except OutOfTime as exc:
        return CheckResult(TEST, "inconclusive", theorem, reason=f"{exc} of the ruled test",
                           evidence={**extra, "order": problem.r, "attempts": [{"method": what, "outcome": str(exc)}]},
                           assumptions=assumptions(options, model))
