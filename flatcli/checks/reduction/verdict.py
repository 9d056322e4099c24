"""The reduction test's entry point: the families' case trees summarized into one verdict
(Rathinam-Sluis 1995 §3; Prop. 16 for the negative findings).
"""
from __future__ import annotations

from typing import Dict, List, Optional, Tuple

import sympy

from ...kernel.jets import ConversionError, model_to_explicit
from ...kernel.restrict import prolong
from ...model import Model
from ...result import CheckResult, canonical, singular_set
from ...kernel.deadline import phase
from ..common import genericity
from ..options import CheckOptions
from .angles import family_chart, in_model_chart
from .cases import MAX_CASES, Family
from .collector import collector_paused
from .conditions import Solver, nonzero_symbols, positive_symbols
from .lam import PointStore
from .merge import leaf_order, no_flat_family_reason
from .points import needs_phases
from ...kernel.dag_oracle import DagOracle


THEOREM = ("Rathinam-Sluis 1995, §3 and Proposition 11 (restriction to {h = Y(t)}), Theorem 9 on the "
           "codimension-2 restricted system, Proposition 16 (a failed restriction is part of no flat output)")
PROP16 = "no member of this family is part of a flat output of any order (Rathinam-Sluis Prop. 16)"

CONDITION_POINTS = 4      # coordinate points at which obstructions are expanded in λ
REDUCTION_RULE = ("ranks and zero tests of the restricted system are decided by exact evaluation mod p at "
                  "seeded random points of the coordinates and of λ; a case's obstruction conditions are "
                  "expanded in λ exactly at the search's condition_points coordinate points")


def _time_function_names(model: Model, count: int) -> Tuple[str, ...]:
    used = {s.name for s in model.states + model.inputs + model.variables}
    used |= {p.name for p in model.parameters}
    for c in model.candidates:
        used |= {u.name for u in c.unknowns}
    names = []
    for k in range(1, count + 1):
        nm = f"Y{k}"
        while nm in used:
            nm = "_" + nm
        names.append(nm)
    return tuple(names)


def case_leaves(root: dict) -> List[dict]:
    """The leaves (nodes with a verdict) of a case tree, depth first."""
    out = []

    def walk(nd):
        if "verdict" in nd:
            out.append(nd)
        for c in nd.get("cases", []):
            walk(c)

    walk(root)
    return out


def _family_summary(root: dict) -> Tuple[str, List[List[str]], List[dict]]:
    """(verdict, conditions of the flat generic leaves, special-parameter leaves).

    A leaf that fixes a model parameter (a relation among the parameters) says
    nothing about the model at generic parameter values: it is listed apart.
    """
    leaves = case_leaves(root)
    generic = [lf for lf in leaves if not lf.get("fixes_parameters")]
    special = [{"conditions": lf["conditions"], "verdict": lf["verdict"],
                **({"flat_output": lf["flat_output"]} if lf.get("flat_output") else {})}
               for lf in leaves if lf.get("fixes_parameters")]
    special.sort(key=lambda d: d["conditions"])
    flat = [lf["conditions"] for lf in generic if lf.get("verdict") == "flat"]
    if flat:
        return "flat", sorted(flat), special
    if generic and all(lf.get("verdict") == "not_flat" for lf in generic):
        return "not_flat", [], special
    return "inconclusive", [], special


def _undecided_cases(root: dict) -> Optional[List[str]]:
    """Conditions of the undecided generic leaves, when every other generic leaf is not flat
    (and there is at least one such): the family fails wherever the test decided."""
    generic = [lf for lf in case_leaves(root) if not lf.get("fixes_parameters")]
    failed = [lf for lf in generic if lf.get("verdict") == "not_flat"]
    others = [lf for lf in generic if lf.get("verdict") != "not_flat"]
    if not failed or not others or any(lf.get("verdict") == "flat" for lf in others):
        return None
    return sorted(" and ".join(lf["conditions"]) + f" ({lf.get('reason', '')})" for lf in others)


def _family_entry(cand, root: dict, unknowns) -> Tuple[dict, Optional[str]]:
    """The report entry of one family's case tree, and its finding (Prop. 16, whole or partial) or None."""
    verdict, conds, special = _family_summary(root)
    entry = {"verdict": verdict, "conditions": conds, "cases": [root], "prolong": cand.prolong,
             "special_parameter_cases": special,
             "unknowns": [str(u) for u in cand.unknowns], "outputs": [canonical(h) for h in cand.outputs]}
    if verdict == "not_flat":
        # special parameter values (below the root) are listed apart: the finding is for
        # generic values of the model's parameters when there are any
        fam_params = sorted(str(u) for u in unknowns if u not in cand.unknowns)
        undecided = sum(1 for c in special if c["verdict"] != "not_flat")
        entry["finding"] = PROP16 + (
            f", for generic values of {', '.join(fam_params)}"
            + (f" ({undecided} case(s) of special parameter values undecided: special_parameter_cases)"
               if undecided else "") if fam_params and special else "")
        return entry, entry["finding"]
    if verdict == "inconclusive":
        undecided = _undecided_cases(root)
        if undecided is not None:
            entry["undecided_cases"] = undecided
            entry["partial_finding"] = (f"{PROP16}, outside the {len(undecided)} undecided case(s) "
                                        f"(Prop. 16 holds in every decided case)")
            return entry, entry["partial_finding"]
    return entry, None


def check(model: Model, options: CheckOptions) -> CheckResult:
    """The reduction test of a model (Rathinam–Sluis 1995 §3, Prop. 11, Theorem 9): flat when a candidate
    family has a generic flat leaf with a certified flat output (h, z), else inconclusive with the findings.
    """
    if not model.candidates:
        return CheckResult("reduction", "not_applicable",
                           reason="the model has no candidate families (candidates:) for the reduction test")
    oracle = DagOracle(seed=options.seed, points=options.points)
    try:
        original = model_to_explicit(model, oracle)
    except ConversionError as exc:
        return CheckResult("reduction", "inconclusive", reason=f"cannot bring the model to explicit form: {exc}")
    if original.m < 2:
        return CheckResult("reduction", "not_applicable",
                           reason="single-input system: use the derived-system test (Theorem 9) directly")
    params = tuple(model.symbolic_parameters())
    solver_order_params = params
    positive = frozenset(positive_symbols(model))
    nonzero = frozenset(nonzero_symbols(model))
    families: Dict[str, dict] = {}
    flat_leaves: List[dict] = []
    leaf_outputs: Dict = {}
    findings: List[str] = []
    names = _time_function_names(model, original.m - 1)
    for model_cand in model.candidates:
        # a compound angle of the outputs becomes a coordinate (angles.py); None: the model's chart
        chart, cand, fam_original = family_chart(model, model_cand, original, names, oracle)
        base = prolong(fam_original, cand.prolong)
        unknowns = tuple(cand.unknowns) + tuple(p for p in solver_order_params
                                                 if any(f.has(p) for f in base.f) or
                                                 any(sympy.sympify(h).has(p) for h in cand.outputs))
        solver = Solver(unknowns, positive, nonzero, frozenset(cand.unknowns))
        fam = Family(model, cand, base, fam_original, names, unknowns, options, oracle, solver,
                     points=PointStore(needs_phases(list(base.f) + list(cand.outputs))))
        with phase(f"family {cand.name}"), collector_paused(keep=(fam, oracle)):
            root = fam.explore({})
            fam.release()        # the caches go before the collector resumes (it would traverse them)
        entry, finding = _family_entry(cand, root, unknowns)
        if chart:
            entry["chart"] = chart.evidence()
        if finding:
            findings.append(f"{cand.name}: {finding}")
        families[cand.name] = entry
        flat_leaves += fam.flat_leaves
        leaf_outputs.update({k: in_model_chart(chart, v, original, oracle, options) if chart else v
                             for k, v in fam.leaf_outputs.items()})
    evidence = {"families": families, "time_functions": list(names)}
    assumptions = {"singular_set": singular_set(original.singular),
                   "genericity": genericity(oracle, options, REDUCTION_RULE),
                   "search": {"max_cases_per_family": MAX_CASES, "condition_points": CONDITION_POINTS,
                              "outputs": "flat outputs of the form (h, z(t, coordinates)); "
                                         "prolong a family for higher-order outputs"}}
    if flat_leaves:
        # the model's own families before the automatic ones (--auto-candidates): merge.leaf_order
        flat_leaves.sort(key=leaf_order)
        evidence["flat_leaves"] = flat_leaves
    generic_flat = [f for f in flat_leaves if f["generic"]]
    if generic_flat:
        best = generic_flat[0]
        conds = " and ".join(best["conditions"]) or "all values of the unknowns"
        outputs = leaf_outputs[tuple(best["flat_output"])]
        if outputs is None:         # found in a compound-angle chart, refused in the model's (angles.py)
            return CheckResult("reduction", "inconclusive", THEOREM,
                               f"family {best['family']} ({conds}): the flat output found in the chart of "
                               f"evidence.families.{best['family']}.chart fails the certificate in the model's "
                               f"coordinates", None, evidence, assumptions)
        return CheckResult.certified_flat(
            "reduction", THEOREM, f"family {best['family']} ({conds}): the restricted system is flat and (h, z) "
            f"is a certified flat output", outputs, original, evidence, assumptions)
    if flat_leaves:
        findings.append("flat only for special parameter values: " +
                        "; ".join(" and ".join(f["conditions"]) for f in flat_leaves))
    if findings:
        evidence["findings"] = findings
    return CheckResult("reduction", "inconclusive", THEOREM, no_flat_family_reason(findings), None, evidence,
                       assumptions)
