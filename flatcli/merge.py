"""Merging job results back per (model, point, test).

The reduction test (Rathinam-Sluis 1995 §3) runs each ``candidates:`` family
as its own job (:mod:`flatcli.runner`); :func:`merge_families` joins them into
one test result, so a report does not depend on how the jobs were cut.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, Iterable, List, Optional, Sequence, Tuple

from .kernel.deadline import stopped_by_time_budget
from .model import Model


@dataclass(frozen=True)
class Unit:
    """The result of one test on one model at one point (merged over families)."""
    model: Model
    point: Tuple[Tuple[str, str], ...]
    test: str
    result: Dict
    seconds: Dict[str, float]   # per family ("" for a test without families)


def _union_sorted(lists: Iterable[Sequence]) -> List:
    return sorted({x for lst in lists for x in lst})


def merge_families(test: str, parts: Sequence[Tuple[str, Dict]]) -> Dict:
    """One result of the reduction test from its per-family results (in family order).

    Rathinam-Sluis 1995 §3 treats each family of candidate outputs on its own;
    the test is ``flat`` if some family has a certified flat leaf (Prop. 15),
    the flat family whose name sorts first supplies verdict, reason and flat
    output, as in the single-run check.  A family that ended in ``error`` or
    ``timeout``, or was stopped by its job's time budget, stays visible under
    ``evidence.families``; without a flat family the test takes that verdict
    (error before timeout before the budget's ``inconclusive``).  Otherwise the
    families' findings (Prop. 16) are joined into one ``inconclusive``.
    """
    if len(parts) == 1 and (parts[0][0] == "" or not stopped_by_time_budget(parts[0][1])):
        return parts[0][1]      # one test result, or one family that finished
    results = dict(parts)
    families: Dict[str, Dict] = {}
    flat_leaves: List[Dict] = []
    findings: List[str] = []
    singular: List[Sequence[str]] = []
    genericity: Dict = {}
    base: Dict = {}
    for name, r in parts:
        ev = r.get("evidence") or {}
        if r["verdict"] in ("timeout", "error") or stopped_by_time_budget(r):
            families[name] = {"verdict": r["verdict"], "reason": r["reason"], "assumptions": r["assumptions"]}
            continue
        families.update(ev.get("families") or {})
        flat_leaves += ev.get("flat_leaves") or []
        findings += ev.get("findings") or []
        a = r.get("assumptions") or {}
        singular.append(a.get("singular_set") or [])
        for k, v in (a.get("genericity") or {}).items():
            genericity[k] = genericity.get(k, 0) + v if k in ("skipped_points", "numeric_fallbacks") else v
        base = base or r
    flat = sorted(n for n, r in parts if r["verdict"] == "flat")
    failed = [v for v in ("error", "timeout") if any(r["verdict"] == v for _, r in parts)]
    stopped = [n for n, r in parts if stopped_by_time_budget(r)]
    if not base:  # every family failed or was stopped
        first = (next(r for _, r in parts if r["verdict"] == failed[0]) if failed else results[stopped[0]])
        return {**first, "reason": f"families {', '.join(sorted(results))}: {first['reason']}",
                "evidence": {"families": families}}
    if all(r["verdict"] == "not_applicable" for _, r in parts):
        return parts[0][1]
    head = results[flat[0]] if flat else base
    evidence = {k: v for k, v in (head.get("evidence") or {}).items()
                if k not in ("families", "flat_leaves", "findings")}
    evidence["families"] = families
    if flat_leaves:
        evidence["flat_leaves"] = sorted(flat_leaves, key=lambda f: (not f.get("generic"), f.get("family", ""),
                                                                    len(f.get("conditions", [])),
                                                                    f.get("conditions", [])))
    if findings:
        evidence["findings"] = findings
    assumptions = dict(base.get("assumptions") or {})
    assumptions["singular_set"] = _union_sorted(singular)
    if genericity:
        assumptions["genericity"] = genericity
    if flat:
        return {**head, "evidence": evidence, "assumptions": assumptions}
    if failed:
        first = next(r for _, r in parts if r["verdict"] == failed[0])
        bad = sorted(n for n, r in parts if r["verdict"] in failed)
        return {**base, "verdict": failed[0], "reason": f"families {', '.join(bad)}: {first['reason']}",
                "flat_output": None, "evidence": evidence,
                "assumptions": {**assumptions, **({"limit": first["assumptions"]["limit"]}
                                                  if "limit" in first.get("assumptions", {}) else {})}}
    if stopped:
        first = results[stopped[0]]["assumptions"]
        return {**base, "verdict": "inconclusive", "flat_output": None, "evidence": evidence,
                "reason": f"families {', '.join(stopped)}: {results[stopped[0]]['reason']}",
                "assumptions": {**assumptions, "limit": first["limit"], "time_budget": first["time_budget"]}}
    reason = ("no candidate family extends to a flat output" +
              (": " + "; ".join(findings) if findings else " (some cases are undecided)") +
              "; other flat outputs may exist")
    return {**base, "verdict": "inconclusive", "reason": reason, "flat_output": None,
            "evidence": evidence, "assumptions": assumptions}


def collect(jobs: Sequence[Job], results: Sequence[Optional[Dict]]) -> List[Unit]:
    """Merge job results per (model, point, test), in job order.  A test of
    which some family job did not finish is left out (it is not a result)."""
    groups: Dict[tuple, List[Job]] = {}
    for job in jobs:
        groups.setdefault(job.unit_key, []).append(job)
    units = []
    for key, group in groups.items():
        if any(results[j.index] is None for j in group):
            continue
        parts = [(j.family, results[j.index]["result"]) for j in group]
        first = group[0]
        units.append(Unit(first.model, first.point_strings, first.test, merge_families(first.test, parts),
                          {j.family: results[j.index]["seconds"] for j in group}))
    return units
