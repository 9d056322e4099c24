"""``flatcli explain``: what an explanation of a report shows (issue 17, item 1).

For every model point and test: the verdict, the theorem that justifies it (DESIGN §2),
the reason or obstruction, the singular set the verdict holds off, the certified flat
output and its parameterization x = A(y, ..., y^(K)), u = B(y, ..., y^(K+1))
(:mod:`flatcli.checks.parameterization`; Fliess-Levine-Martin-Rouchon 1995, Def. 1).

Pure functions of a JSON report (the ``flatcli-report/1`` dictionary): no printing,
no click, no rich.  The explanation is written as text, markdown or LaTeX by the
``explain`` renderers of :mod:`flatcli.report` (modules ``text``, ``markdown``, ``latex``),
which take the entries :func:`select_entries` picks.
"""
from __future__ import annotations

from fractions import Fraction
from typing import Any, Callable, Dict, List, Mapping, Optional, Sequence

from .model import TEST_NAMES

#: Characters of the short reason shown in ``check``'s table (cut at a word boundary).
SHORT_REASON_CHARS = 80


def select_entries(report: Mapping[str, Any], model: Optional[str] = None,
                   point: Optional[Mapping[str, str]] = None) -> List[Mapping[str, Any]]:
    """The report's model points, of model ``model`` and at ``point`` (a subset of its
    parameter values, compared as exact strings or numbers) when given; report order."""
    def same(a: str, b: str) -> bool:
        try:
            return Fraction(str(a)) == Fraction(str(b))
        except (ValueError, ZeroDivisionError):
            return str(a) == str(b)

    out = []
    for entry in report.get("models", []):
        if model is not None and entry.get("name") != model:
            continue
        if point and not all(k in entry.get("point", {}) and same(entry["point"][k], v) for k, v in point.items()):
            continue
        out.append(entry)
    return out


def deciding_result(entry: Mapping[str, Any]) -> Optional[Mapping[str, Any]]:
    """The test result that says why the combined verdict is what it is: the deciding test,
    else the first test (in TEST_NAMES order) with the combined verdict, else the first test run."""
    tests = entry.get("tests", {})
    if entry.get("decided_by") in tests:
        return tests[entry["decided_by"]]
    ordered = ordered_tests(entry)
    for t in ordered:
        if tests[t].get("verdict") == entry.get("verdict"):
            return tests[t]
    return tests[ordered[0]] if ordered else None


def short_reason(entry: Mapping[str, Any], limit: int = SHORT_REASON_CHARS) -> str:
    """The reason of :func:`deciding_result`, cut after whole words to at most ``limit``
    characters (an ellipsis says so); empty when no test ran."""
    result = deciding_result(entry)
    text = " ".join(str((result or {}).get("reason") or "").split())
    if len(text) <= limit:
        return text
    cut = text[:limit + 1]
    cut = cut[:cut.rfind(" ")] if " " in cut else text[:limit]
    return cut.rstrip(" ,;:(") + " \u2026"


def point_text(point: Mapping[str, str]) -> str:
    """``a=1, b=2``: a report point, names sorted."""
    return ", ".join(f"{k}={v}" for k, v in sorted(point.items()))


def facts(result: Mapping[str, Any]) -> Dict[str, Any]:
    """What the explain renderers show of one test result (missing parts are None)."""
    evidence = result.get("evidence") or {}
    assumptions = result.get("assumptions") or {}
    cert = evidence.get("certificate") if isinstance(evidence.get("certificate"), dict) else None
    limit = assumptions.get("limit") if isinstance(assumptions.get("limit"), dict) else None
    return {"verdict": result.get("verdict", ""), "theorem": result.get("theorem") or "",
            "reason": result.get("reason") or "", "singular_set": list(assumptions.get("singular_set") or []),
            "flat_output": result.get("flat_output"), "limit": limit,
            "certificate": cert.get("statement") if cert and cert.get("ok") else None,
            "parameterization": evidence.get("parameterization"),
            # a mechanics model: the form the test ran on and its derived equations (issue 16)
            "model_form": evidence.get("model_form"),
            "equations": (evidence.get("explicit_form") or evidence.get("equations") or None)
            if evidence.get("model_form") else None}


def ordered_tests(entry: Mapping[str, Any]) -> List[str]:
    """The tests of a report entry: those of :data:`flatcli.model.TEST_NAMES` in that order, then the others sorted."""
    tests = entry.get("tests", {})
    return [t for t in TEST_NAMES if t in tests] + sorted(t for t in tests if t not in TEST_NAMES)


def parameterization_rows(p: Mapping[str, Any]) -> List[tuple]:
    """(kind, name, formula) of a found parameterization: flat symbols, then states, then inputs."""
    rows = [("y", k, v) for k, v in sorted((p.get("flat_symbols") or {}).items())]
    rows += [("where", k, v) for k, v in p.get("where") or []]
    rows += [("x", k, v) for k, v in (p.get("x") or {}).items()]
    rows += [("u", k, v) for k, v in (p.get("u") or {}).items()]
    return rows


def explanation(entries: Sequence[Mapping[str, Any]], head: Callable[[Mapping[str, Any]], List[str]],
                test: Callable[[str, Dict[str, Any]], List[str]],
                finding: Callable[[Mapping[str, str]], List[str]] = lambda f: [],
                tail: Callable[[Mapping[str, Any]], List[str]] = lambda entry: []) -> str:
    """The lines of an explanation in one format, one block per entry: ``head(entry)``,
    ``finding(f)`` of each finding, ``test(name, facts(result))`` of each test
    (:func:`ordered_tests`), ``tail(entry)``, then an empty line."""
    lines: List[str] = []
    for entry in entries:
        lines += head(entry)
        for f in entry.get("findings") or []:
            lines += finding(f)
        for t in ordered_tests(entry):
            lines += test(t, facts(entry["tests"][t]))
        lines += tail(entry)
        lines.append("")
    return "\n".join(lines)
