"""The reduction test's result over several candidate families, from one result per family.

Rathinam-Sluis 1995 §3 treats each family of candidate outputs on its own: the test is ``flat``
if some family has a certified generic flat leaf (Prop. 15), and otherwise the families' findings
(Prop. 16, undecided cases) are joined.  The runner runs each family as its own job; the
single-run check (:func:`flatcli.checks.reduction.verdict.check`) and :func:`merge_families` order
leaves and families and word the joined reason through the same functions here, so a report does
not depend on how the jobs were cut.
"""
from __future__ import annotations

from dataclasses import replace
from typing import Dict, Iterable, List, Sequence, Tuple

from ...candidates import AUTO_PREFIX
from ...result import CheckResult
from ..common import merged_genericity


def family_order(name: str) -> Tuple[bool, str]:
    """The model's own families before the automatic ones (``--auto-candidates``), then by name."""
    return name.startswith(AUTO_PREFIX), name


def leaf_order(leaf: Dict) -> tuple:
    """Sort key of a flat leaf: generic ones first, then :func:`family_order`, then the fewest and
    the smallest conditions (the first generic leaf is the one the report shows)."""
    conditions = leaf.get("conditions", [])
    return (not leaf.get("generic"), *family_order(leaf.get("family", "")), len(conditions), conditions)


def no_flat_family_reason(findings: Sequence[str]) -> str:
    """The reason of an ``inconclusive`` reduction test: no family extends to a flat output."""
    return ("no candidate family extends to a flat output" +
            (": " + "; ".join(findings) if findings else " (some cases are undecided)") +
            "; other flat outputs may exist")


def stopped_by_time_budget(result: CheckResult) -> bool:
    """Whether a result was stopped by its job's time budget (it depends on the machine)."""
    return "time_budget" in result.assumptions


def _union_sorted(lists: Iterable[Sequence]) -> List:
    return sorted({x for lst in lists for x in lst})


def merge_families(test: str, parts: Sequence[Tuple[str, CheckResult]]) -> CheckResult:
    """One result of the test from its per-family results (in family order).

    The flat family first in :func:`family_order` supplies verdict, reason and flat output, as in
    the single-run check.  A family that ended in ``error`` or ``timeout``, or was stopped by its
    job's time budget, stays visible under ``evidence.families``; without a flat family the test
    takes that verdict (error before timeout before the budget's ``inconclusive``).  Otherwise the
    families' findings are joined into one ``inconclusive`` (:func:`no_flat_family_reason`).
    """
    if len(parts) == 1 and (parts[0][0] == "" or not stopped_by_time_budget(parts[0][1])):
        return parts[0][1]      # one test result, or one family that finished
    results = dict(parts)
    families: Dict[str, Dict] = {}
    flat_leaves: List[Dict] = []
    findings: List[str] = []
    singular: List[Sequence[str]] = []
    genericity: List[Dict] = []
    base = None
    for name, r in parts:
        if r.verdict in ("timeout", "error") or stopped_by_time_budget(r):
            families[name] = {"verdict": r.verdict, "reason": r.reason, "assumptions": r.assumptions}
            continue
        families.update(r.evidence.get("families") or {})
        flat_leaves += r.evidence.get("flat_leaves") or []
        findings += r.evidence.get("findings") or []
        singular.append(r.assumptions.get("singular_set") or [])
        if r.assumptions.get("genericity"):
            genericity.append(r.assumptions["genericity"])
        base = base or r
    flat = sorted((n for n, r in parts if r.verdict == "flat"), key=family_order)
    failed = [v for v in ("error", "timeout") if any(r.verdict == v for _, r in parts)]
    stopped = [n for n, r in parts if stopped_by_time_budget(r)]
    if base is None:  # every family failed or was stopped
        first = (next(r for _, r in parts if r.verdict == failed[0]) if failed else results[stopped[0]])
        return replace(first, test=test, reason=f"families {', '.join(sorted(results))}: {first.reason}",
                       evidence={"families": families})
    if all(r.verdict == "not_applicable" for _, r in parts):
        return parts[0][1]
    head = results[flat[0]] if flat else base
    evidence = {k: v for k, v in head.evidence.items() if k not in ("families", "flat_leaves", "findings")}
    evidence["families"] = families
    if flat_leaves:
        evidence["flat_leaves"] = sorted(flat_leaves, key=leaf_order)
    if findings:
        evidence["findings"] = findings
    assumptions = dict(base.assumptions)
    assumptions["singular_set"] = _union_sorted(singular)
    if genericity:
        assumptions["genericity"] = merged_genericity(genericity)
    if flat:
        return replace(head, evidence=evidence, assumptions=assumptions)
    if failed:
        first = next(r for _, r in parts if r.verdict == failed[0])
        bad = sorted(n for n, r in parts if r.verdict in failed)
        limit = {"limit": first.assumptions["limit"]} if "limit" in first.assumptions else {}
        return replace(base, verdict=failed[0], reason=f"families {', '.join(bad)}: {first.reason}",
                       flat_output=None, evidence=evidence, assumptions={**assumptions, **limit})
    if stopped:
        first = results[stopped[0]].assumptions
        return replace(base, verdict="inconclusive", flat_output=None, evidence=evidence,
                       reason=f"families {', '.join(stopped)}: {results[stopped[0]].reason}",
                       assumptions={**assumptions, "limit": first["limit"], "time_budget": first["time_budget"]})
    return replace(base, verdict="inconclusive", reason=no_flat_family_reason(findings), flat_output=None,
                   evidence=evidence, assumptions=assumptions)
