"""The Smith / moving-frame test of one model: P(F), its Smith decomposition, ω (Lévine 2011 eq. 22-25),
the search and the verdict (see the package docstring)."""
from __future__ import annotations
from dataclasses import replace
from typing import Dict, List, Optional, Sequence, Tuple
import time

import sympy

from ...kernel.generic import GenericOracle
from ...kernel.jets import TIME, ConversionError
from ...kernel.ore import (BudgetExhausted, OreMatrix, TooLarge, WorkBudget, normalize, normalize_light, right_product,
                           right_product_inverse, right_product_inverse_rows)
from ...kernel.ore import ops as expr_ops
from ...kernel.ore_smith import SmithDecomposition, smith
from ...kernel.series import plain_symbol
from ...model import Model
from ...result import CheckResult, canonical, singular_set
from ..certificate import Certificate, certify_flat_output
from ..common import genericity
from ...kernel.deadline import phase
from ..options import CheckOptions
from ..tangent import THEOREM as TANGENT_THEOREM
from ..tangent import TangentRanks, tangent_ranks
from .display import brief_matrix, cap, show_form, show_matrix
from .forms import Form
from .integrals import INTEGRAND_SIZE_LIMIT
from .single import THEOREM_VALUES, SingleInputForm, single_input_closedness
from .search import SEARCH_SIZE_LIMIT, UNIMODULAR_SIZE_LIMIT, Found, moving_frame_check, search_unimodular
from .variational import Variational, variational_system
from .values import THEOREM_FROBENIUS, THEOREM_NOT_HYPER_REGULAR, decide_on_values


TEST = "smith"


THEOREM_NOT_FLAT = ("Lévine 2011, Prop. 3: a flat system has a hyper-regular P(F) (its tangent system is "
                    "controllable); here the Smith form of P(F) is not (I, 0), so the variational module has torsion")


THEOREM_FLAT = ("Lévine 2011, Theorems 3-4 (Antritter–Lévine 2008, Thm 3): d(Mω) = 0 with M unimodular, "
                "so y with dy = Mω is a flat output; certified independently (DESIGN §2.5)")


THEOREM_SINGLE_INPUT = ("Lévine 2011, Corollary 5: with one input, flatness is equivalent to the closedness of Ω "
                        "in the ordinary sense (dω ∧ ω = 0), i.e. to static feedback linearizability")


THEOREM_INCONCLUSIVE = ("Lévine 2011, Theorem 4 / Sequential Procedures: no unimodular integrating factor M of "
                        "degree ≤ {k} was found; the procedure has no a priori degree bound (§5.4)")


def omega_from(V: Variational, dec: SmithDecomposition) -> Tuple[OreMatrix, List[Form]]:
    """Q̃₀ = (I_m, 0) Q₀ = the last m rows of U⁻¹ (eq. 22-23) and ω = Q̃₀ dz (eq. 25)."""
    p, q = V.P.shape
    Qt = right_product_inverse_rows(dec.right, q, V.R, list(range(p, q)))
    return Qt, V.forms_of(Qt)


def _actions_size(actions) -> int:
    return sum(expr_ops(c) for a in actions if a.p is not None for c in a.p.coeffs)


SMITH_SIZE_LIMIT = 4000     # a Smith pivot larger than this (sympy operations) stops the test (deterministic bound)


SMITH_DERIVATIVE_LIMIT = 5000    # ... and so does a coefficient derivative larger than this (the largest in a
#                                  completed decomposition of models/ and the acceptance suite is 1672, the crane)


EXPAND_LIMIT = 150          # U, Û, Q₀ are expanded for the report while every entry stays below this size


def _display_outputs(V: Variational, ys: Sequence[sympy.Expr], oracle: GenericOracle,
                     max_order: int, known: Optional[Certificate] = None) -> Tuple[List[sympy.Expr], Certificate]:
    """Simplified outputs when they still pass the certificate (display), else the raw ones.

    ``known``: the series certificate of ``ys`` at ``max_order`` from the search (what
    :func:`certify_flat_output` returns for the same outputs, so it is not computed twice)."""
    simp = []
    for y in ys:
        s = normalize(y)
        if expr_ops(s) <= 80:
            try:
                s2 = sympy.simplify(s)
                if expr_ops(s2) <= expr_ops(s):
                    s = s2
            except Exception:  # display only
                pass
        simp.append(s)
    same = all(a == b for a, b in zip(simp, ys))
    cert = known if same and known is not None else certify_flat_output(V.system, simp, oracle, max_order)
    if cert.ok or same:
        return simp, cert
    return list(ys), known or certify_flat_output(V.system, ys, oracle, max_order)


def _genericity(V: Variational, options: CheckOptions, points: Optional[int] = None, skipped: int = 0) -> Dict:
    """The genericity block (checks/common.py) of the oracle's decisions; ``points``/``skipped``: those of
    a value-based decision that counts its own points (the tangent ranks, ω ∧ dω)."""
    block = genericity(V.F.oracle, options)
    if points is not None:
        block["points"] = points
    block["skipped_points"] += skipped
    return block


def _decompose(V: Variational, options: CheckOptions, right_prefix=()):
    """The Smith decomposition of P(F) under its size bounds, or the ``inconclusive`` result naming them."""
    V.R.max_ops = SMITH_DERIVATIVE_LIMIT
    try:
        return smith(V.P, right_prefix=right_prefix, max_ops=SMITH_SIZE_LIMIT)
    except BudgetExhausted:          # the test's total work or time: named by the caller
        raise
    except TooLarge as exc:
        return CheckResult(TEST, "inconclusive", "",
                           f"the Smith decomposition of P(F) was abandoned: {exc} (deterministic size "
                           f"limit; expression swell)",
                           None, {"P": show_matrix(V.P), "variables": [v.name for v in V.variables]},
                           {"genericity": _genericity(V, options),
                            "limits": {"smith_pivot_ops": SMITH_SIZE_LIMIT,
                                       "smith_derivative_ops": SMITH_DERIVATIVE_LIMIT}})
    finally:
        V.R.max_ops = None


def _u_evidence(V: Variational, dec: SmithDecomposition, evidence: Dict) -> None:
    """U, Û and Q₀ (eq. 22) for the report, expanded only while every entry stays below ``EXPAND_LIMIT``."""
    p, q = V.P.shape
    acts = [a.describe("right") for a in dec.right]
    evidence["U_factors"] = [cap(a) for a in acts[:40]] + ([f"... {len(acts) - 40} more"] if len(acts) > 40 else [])
    evidence["ord_U_factors"] = max((a.p.degree() for a in dec.right if a.p is not None), default=0)
    try:
        if _actions_size(dec.right) > 2 * EXPAND_LIMIT:     # display only: not worth the normalisations
            raise TooLarge(f"the elementary actions exceed {2 * EXPAND_LIMIT} operations")
        U = right_product(dec.right, q, V.R, max_ops=EXPAND_LIMIT)
        Ui = right_product_inverse(dec.right, q, V.R, max_ops=EXPAND_LIMIT)
    except TooLarge:
        evidence["U"] = f"<product of the {len(dec.right)} elementary actions in U_factors (too large to expand)>"
    else:
        evidence["U"] = show_matrix(U)
        evidence["U_hat"] = show_matrix(U.submatrix(range(q), range(p, q)))
        evidence["Q0"] = show_matrix(Ui.submatrix(list(range(p, q)) + list(range(p)), range(q)))
        evidence["ord_U"] = U.degree()


def _not_found(V: Variational, options: CheckOptions, log: List[dict], evidence: Dict,
               assumptions: Dict) -> CheckResult:
    """``inconclusive`` naming the degree searched and the bound that stopped the search."""
    if V.m == 1:
        return CheckResult(TEST, "inconclusive", THEOREM_SINGLE_INPUT,
                           "one input and ω ∧ dω = 0 (Ω is closed), but no integrating factor was found by the "
                           "quadrature heuristics, so no flat output can be shown", None, evidence, assumptions)
    k = options.smith_max_order
    done = [e["k"] for e in log if "stopped" not in e]
    skipped = sum(e.get("quadratures_skipped_size", 0) for e in log)
    note = (f" ({skipped} quadrature(s) of first integrals skipped: integrand above "
            f"{INTEGRAND_SIZE_LIMIT} operations)") if skipped else ""
    if len(done) < k + 1:
        k = max(done) if done else -1
        return CheckResult(TEST, "inconclusive", THEOREM_INCONCLUSIVE.format(k=k),
                           f"hyper-regular; no unimodular M of degree ≤ {k} with d(Mω) = 0 was found, and the "
                           f"search stopped at degree {k + 1} (size limit){note}", None, evidence, assumptions)
    return CheckResult(TEST, "inconclusive", THEOREM_INCONCLUSIVE.format(k=k),
                       f"hyper-regular, but no unimodular M of degree ≤ {k} with d(Mω) = 0 was found{note}",
                       None, evidence, assumptions)


def _found(V: Variational, options: CheckOptions, found: Found, omega: List[Form], evidence: Dict,
           assumptions: Dict) -> CheckResult:
    """Theorem 4's structure equations, then the certificate: ``flat`` with y, or ``error`` (never flat)."""
    evidence["M"] = show_matrix(found.M, True)
    evidence["ord_M"] = found.M.degree()
    mf = moving_frame_check(V, omega, found.M, found.Mdec)
    evidence["moving_frame"] = mf
    ys, cert = _display_outputs(V, found.y, V.F.oracle, options.certificate_max_order, found.certificate)
    evidence["y"] = [canonical(y) for y in ys]
    if mf["ok"] is False or not cert.ok:
        what = (f"the certificate rejected it ({cert.reason})" if not cert.ok
                else "the structure equations of Theorem 4 failed")
        return CheckResult(TEST, "error", "", f"internal error: a flat output was derived but {what}",
                           None, evidence, assumptions)
    evidence["certificate"] = cert.to_dict()
    return CheckResult.certified_flat(TEST, THEOREM_FLAT,
                                      f"hyper-regular; M unimodular of degree {found.M.degree()} with d(Mω) = 0 "
                                      f"(searched W_{found.order}); y certified at order {cert.order}",
                                      ys, V.system, evidence, assumptions)


def analyse(V: Variational, options: CheckOptions, dec: Optional[SmithDecomposition] = None,
            right_prefix=(), closed_by_values: bool = False) -> CheckResult:
    """The test on a prepared variational system (optionally from a given decomposition):
    Lévine 2011 Prop. 3 (hyper-regularity), eq. (22)-(25) (ω), Corollary 5 (one input),
    Theorems 3-4 (the search of M).  ``closed_by_values``: one input and ω ∧ dω = 0 already
    decided at the seeded points (:mod:`.single`), so dω is not built symbolically."""
    p, q = V.P.shape
    if dec is None:
        with phase("the Smith decomposition of P(F)"):
            dec = _decompose(V, options, right_prefix)
        if isinstance(dec, CheckResult):
            return dec
    evidence: Dict = {"P": show_matrix(V.P), "variables": [v.name for v in V.variables],
                      "smith_form": show_matrix(dec.form), "operator_symbol": "D = d/dt"}
    assumptions: Dict = {"genericity": _genericity(V, options),
                         "singular": singular_set(list(V.system.singular) + dec.singular_set())}
    if dec.rank < p:
        return CheckResult(TEST, "not_applicable", "", "P(F) does not have full row rank: the equations are "
                           "dependent", None, evidence, assumptions)
    if not dec.hyper_regular:
        evidence["torsion_degrees"] = dec.torsion_degrees()
        return CheckResult(TEST, "not_flat", THEOREM_NOT_FLAT,
                           "P(F) is not hyper-regular: the Smith form has a diagonal entry of degree "
                           f"{max(dec.torsion_degrees())} (the tangent system is not controllable)",
                           None, evidence, assumptions)
    Qt, omega = omega_from(V, dec)
    _u_evidence(V, dec, evidence)
    evidence["Q0_tilde"] = show_matrix(Qt)
    evidence["ord_Q0_tilde"] = Qt.degree()
    evidence["omega"] = [show_form(V.F, w) for w in omega]
    log: List[dict] = []
    if V.m == 1:
        # Lévine 2011, Corollary 5: for one input, flat ⇔ Ω closed in the ordinary sense
        w = omega[0]
        closed = closed_by_values or V.F.is_zero(V.F.wedge(w, V.F.dform(w)))
        evidence["omega_wedge_d_omega_zero"] = bool(closed)
        if not closed:
            assumptions["search_bound"] = {"max_degree_M": 0}
            return CheckResult(TEST, "not_flat", THEOREM_SINGLE_INPUT,
                               "one input and ω ∧ dω ≠ 0: the ideal Ω is not closed, so no integrating factor "
                               "(a 1×1 unimodular M is a function) exists",
                               None, evidence, assumptions)
    with phase("the search of a unimodular M with d(Mω) = 0 (Theorems 3-4)"):
        found = search_unimodular(V, omega, 0 if V.m == 1 else options.smith_max_order, log,
                                  options.certificate_max_order)
    evidence["search"] = log
    assumptions["search_bound"] = {"max_degree_M": options.smith_max_order,
                                   "certificate_max_order": options.certificate_max_order,
                                   "search_size_limit": SEARCH_SIZE_LIMIT,
                                   "unimodular_size_limit": UNIMODULAR_SIZE_LIMIT,
                                   "integrand_size_limit": INTEGRAND_SIZE_LIMIT}
    if found is None:
        return _not_found(V, options, log, evidence, assumptions)
    return _found(V, options, found, omega, evidence, assumptions)


def plain_model(model: Model) -> Model:
    """The model with assumption-free coordinate symbols (same names; parameters untouched).

    Names are what reports show and what the oracle keys its values on, so
    nothing visible changes; sympy is several times faster without
    assumption queries on ``real=True`` symbols.
    """
    params = {p.symbol for p in model.parameters}
    rep: Dict[sympy.Symbol, sympy.Symbol] = {}
    for e in list(model.equations) + list(model.implicit):
        for sym in sympy.sympify(e).free_symbols:
            if isinstance(sym, sympy.Symbol) and sym not in params:
                rep[sym] = plain_symbol(sym)
    for sym in list(model.states) + list(model.inputs) + list(model.variables):
        rep[sym] = plain_symbol(sym)

    def r(seq):
        return tuple(sympy.sympify(e).xreplace(rep) for e in seq)

    return replace(model, states=r(model.states), inputs=r(model.inputs), variables=r(model.variables),
                   equations=r(model.equations), implicit=r(model.implicit))


WORK_LIMIT = 700000          # total sympy operations handed to the simplifier in one test (deterministic bound)


WORK_LIMIT_UNCONTROLLABLE = 50000   # ... when the tangent system is already known not to be controllable
BUDGET_SECONDS = 8.0         # CPU seconds of one smith test (the runner's timeout is 10 s in the invariance runs)


def _budget_result(exc: TooLarge, V: Variational, options: CheckOptions, budget: WorkBudget) -> CheckResult:
    """``inconclusive`` naming the work or time bound that was reached (never flat / not_flat)."""
    timed = exc.timed if isinstance(exc, BudgetExhausted) else budget.out_of_time()
    what = "bound on the test's processor time" if timed else "deterministic bound on the symbolic work"
    # printing a large P(F) takes seconds: past the clock it is described, not printed
    shown = brief_matrix(V.P, "the time budget was spent") if budget.out_of_time() else show_matrix(V.P)
    return CheckResult(TEST, "inconclusive", "",
                       f"stopped: {exc} ({what}; expression swell)", None,
                       {"P": shown, "variables": [v.name for v in V.variables]},
                       {"genericity": _genericity(V, options),
                        "limits": {"work_ops": budget.limit, "seconds": budget.seconds}})


def _single_input_result(V: Variational, options: CheckOptions, ranks: TangentRanks,
                         form: SingleInputForm) -> CheckResult:
    """``not_flat`` by Corollary 5 decided on values: ω ∧ dω ≠ 0 at a seeded point (:mod:`.single`)."""
    return CheckResult(TEST, "not_flat", THEOREM_VALUES,
                       "one input and ω ∧ dω ≠ 0 (exact value in GF(p) at a seeded point): the ideal Ω is not "
                       "closed, so no integrating factor (a 1×1 unimodular M is a function) exists",
                       None, {"variables": [v.name for v in V.variables],
                              "tangent_controllability_ranks": list(ranks.ranks),
                              "omega_wedge_d_omega_zero": False, "omega": "λ·dx with λ·B_j = 0, j ≤ n−2",
                              "witness_point": form.witness},
                       {"genericity": _genericity(V, options, form.points)})


def _proved_by_values(res: CheckResult, V: Variational, options: CheckOptions, ranks: TangentRanks,
                      form: SingleInputForm) -> CheckResult:
    """Corollary 5 proves flatness (ω ∧ dω = 0 at every seeded point) but the symbolic search found no
    integrating factor: ``flat`` without a flat output, the reason naming why none is shown."""
    evidence = dict(res.evidence)
    evidence.update({"tangent_controllability_ranks": list(ranks.ranks), "omega_wedge_d_omega_zero": True})
    assumptions = dict(res.assumptions)
    assumptions["genericity"] = _genericity(V, options, form.points)
    return CheckResult(TEST, "flat", THEOREM_VALUES,
                       f"one input and ω ∧ dω = 0 at {form.points} seeded points: Ω is closed, so a flat output "
                       f"exists (Corollary 5), but it was not integrated in closed form ({res.reason})",
                       None, evidence, assumptions)


def _tangent_result(V: Variational, ranks: TangentRanks, options: CheckOptions) -> CheckResult:
    """``not_flat``: the tangent system is not controllable (P(F) not hyper-regular), decided by values."""
    n = len(V.system.states)
    return CheckResult(TEST, "not_flat", TANGENT_THEOREM,
                       f"P(F) is not hyper-regular: the tangent system is not controllable, rank (B_0, …, B_{n - 1}) "
                       f"= {ranks.ranks[-1]} < {n} at every one of {ranks.points} random points, so the "
                       f"variational module has torsion of dimension {n - ranks.ranks[-1]}",
                       None, {"variables": [v.name for v in V.variables],
                              "tangent_controllability_ranks": list(ranks.ranks)},
                       {"genericity": _genericity(V, options, ranks.points, ranks.skipped)})


def _value_result(res: CheckResult, V: Variational, options: CheckOptions,
                  ranks: Optional[TangentRanks]) -> CheckResult:
    """An ``inconclusive`` symbolic result decided on values (:mod:`.values`): ``flat`` when W_0 = span ω
    is integrable (Frobenius, Theorems 3-4), ``not_flat`` when the Smith form of P(F) is not (I, 0) at
    every seeded point and no tangent ranks decided it; otherwise ``res`` unchanged."""
    try:                # under the test's clock (checked between points): past it, ``res`` stands
        with phase("the Smith decomposition of P(F) on values (Frobenius on W_0)"):
            dec = decide_on_values(V, V.budget)
    except BudgetExhausted:
        return replace(res, evidence={**res.evidence, "values": "not decided: the time budget of the test was reached"})
    if dec is None:
        return res
    hr = dec.hyper_regular
    block = {"points": dec.points, "smith_degrees": dec.degrees, "series_order": dec.order,
             "w0_integrable": dec.integrable, "column_preferences_tried": dec.preferences_tried}
    free = ""
    if dec.preference is not None:
        block["free_columns"] = [V.variables[j].name for j in dec.preference]
        free = f" (the decomposition leaving the columns of {', '.join(block['free_columns'])} free)"
    if dec.preferences_skipped:
        block["column_preferences_skipped"] = dec.preferences_skipped
    evidence = {**res.evidence, "values": block}
    assumptions = {**res.assumptions, "genericity": _genericity(V, options, dec.points, dec.skipped)}
    if hr is False and ranks is None:
        return CheckResult(TEST, "not_flat", THEOREM_NOT_HYPER_REGULAR,
                           f"P(F) is not hyper-regular: its Smith form on exact GF(p) values has diagonal degrees "
                           f"{dec.degrees[0]} at every one of {dec.points} seeded points (the symbolic "
                           f"decomposition stopped: {res.reason})", None, evidence, assumptions)
    if hr and dec.integrable and (ranks is None or ranks.controllable):
        return CheckResult(TEST, "flat", THEOREM_FROBENIUS,
                           f"hyper-regular, and W_0 = span ω is integrable (dω ≡ 0 mod ω) at {dec.points} seeded "
                           f"points in GF(p){free}: a flat output exists with M of degree 0, but it "
                           f"was not integrated in closed form ({res.reason})", None, evidence, assumptions)
    return replace(res, evidence=evidence)


def _analyse_bounded(V: Variational, options: CheckOptions, ranks: Optional[TangentRanks],
                     closed_by_values: bool = False) -> CheckResult:
    """:func:`analyse` under the work budget; the value-based tangent ranks (explicit models)
    decide hyper-regularity when the symbolic Smith form does not (bound reached), and a
    Smith form contradicting a proved controllability is an error, never a verdict."""
    uncontrollable = ranks is not None and not ranks.controllable
    budget = V.budget
    if uncontrollable:
        budget.limit = min(budget.limit, WORK_LIMIT_UNCONTROLLABLE)
    try:
        res = analyse(V, options, closed_by_values=closed_by_values)
    except BudgetExhausted as exc:
        res = _budget_result(exc, V, options, budget)
    if res.verdict == "inconclusive" and uncontrollable:
        return _tangent_result(V, ranks, options)
    if res.verdict == "inconclusive" and not (V.m == 1 and ranks is not None):   # one input: Corollary 5
        res = _value_result(res, V, options, ranks)
    if ranks is not None and res.verdict == "not_flat" and res.theorem == THEOREM_NOT_FLAT and ranks.controllable:
        return CheckResult(TEST, "error", "", "internal error: the Smith form of P(F) is not hyper-regular but the "
                           "tangent system is controllable at a random point", None, res.evidence, res.assumptions)
    if ranks is not None and uncontrollable and res.verdict == "flat":
        return CheckResult(TEST, "error", "", "internal error: a flat output was certified but the tangent system "
                           "is not controllable at the random points", None, res.evidence, res.assumptions)
    if ranks is not None:
        res = replace(res, evidence={**res.evidence, "tangent_controllability_ranks": list(ranks.ranks)})
    return res


def check(model: Model, options: CheckOptions) -> CheckResult:
    """The Smith / moving-frame test of one model (see the module docstring)."""
    t0 = time.perf_counter()
    oracle = options.oracle()
    exprs = list(model.equations) + list(model.implicit)
    if any(TIME in sympy.sympify(e).free_symbols for e in exprs):
        return CheckResult(TEST, "not_applicable", "", "time-varying systems are not supported by this test")
    model = plain_model(model)
    budget = WorkBudget(None, BUDGET_SECONDS)    # P(F) itself is always built; the work bound starts after it
    budget.start_clock()

    try:
        # P(F): the cheap normalisation (its size bound is deterministic: the entries shown never
        # depend on how fast the machine is; the clock still stops the build at its safe points)
        V = variational_system(model, oracle, budget.simplifier(normalize_light))
    except ConversionError as exc:
        return CheckResult(TEST, "not_applicable", "", f"cannot build the jet space: {exc}")
    V.F.simp = V.R.simplify = budget.simplifier()     # the full normalisation from here on
    V.F.checkpoint = V.R.checkpoint = V.F.D.checkpoint = budget.check_clock    # no derivative past the clock
    V.budget = budget
    budget.limit = WORK_LIMIT
    if V.m <= 0:
        return CheckResult(TEST, "not_applicable", "", "no free variables (m = 0)")
    ranks = tangent_ranks(V.system, oracle) if V.model_kind == "explicit" else None
    form = None
    if ranks is not None and ranks.controllable and V.m == 1:
        form = single_input_closedness(V.F)
        if form is not None and not form.closed:
            res = _single_input_result(V, options, ranks, form)
            res = replace(res, seconds=time.perf_counter() - t0)
            return res
    res = _analyse_bounded(V, options, ranks, form is not None and form.closed)
    if form is not None and res.verdict == "not_flat":
        res = CheckResult(TEST, "error", "", "internal error: ω ∧ dω = 0 at the seeded points but the symbolic "
                          f"test says not flat ({res.reason})", None, res.evidence, res.assumptions)
    elif form is not None and res.verdict == "inconclusive":
        res = _proved_by_values(res, V, options, ranks, form)
    return replace(res, seconds=time.perf_counter() - t0)
