"""JUnit XML of a report (``flatcli check --format junit``), the format CI
services (GitHub Actions reporters, GitLab, Jenkins, Azure) show natively.

One ``testcase`` per model, grid point and test (``classname`` = model name,
``name`` = ``test [point]``), plus ``combined`` (the combined verdict) and
``expect.flat_output`` (the certificate of an expected flat output).  A
finding of kind ``contradiction`` or ``mismatch`` is a ``failure`` of the
testcase it names, ``undecided`` (an inconclusive verdict where the
expectation decides) and ``limit`` (stopped by --timeout/--memory) are
``skipped``; a file that failed to load is an ``error``.  So the failures are
exactly what makes ``check`` exit 1, the errors what makes it exit 3.
Deterministic: report order, no timestamps.
"""
from __future__ import annotations

import xml.etree.ElementTree as ET
from typing import Any, Dict, Iterator, List, Mapping

from ..checks.combined import EXPECT_JOB
from ..model import TEST_NAMES

FAILING = ("contradiction", "mismatch")
SKIPPING = ("undecided", "limit")


def _point_text(point: Mapping[str, str]) -> str:
    return ", ".join(f"{k}={v}" for k, v in sorted(point.items()))


def _case(suite: ET.Element, classname: str, name: str, verdict: str, reason: str,
          findings: List[Mapping[str, str]], counts: Dict[str, int]) -> None:
    case = ET.SubElement(suite, "testcase", {"classname": classname, "name": name})
    failing = [f for f in findings if f["kind"] in FAILING]
    skipping = [f for f in findings if f["kind"] in SKIPPING]
    if failing:
        msg = "; ".join(f["message"] for f in failing)
        el = ET.SubElement(case, "failure", {"message": msg, "type": failing[0]["kind"]})
        el.text = msg + (f"\nreason: {reason}" if reason else "")
        counts["failures"] += 1
    elif skipping:
        ET.SubElement(case, "skipped", {"message": "; ".join(f["message"] for f in skipping)})
        counts["skipped"] += 1
    out = ET.SubElement(case, "system-out")
    out.text = f"verdict: {verdict}" + (f"\nreason: {reason}" if reason else "")
    counts["tests"] += 1


def _model_cases(suite: ET.Element, m: Mapping[str, Any], counts: Dict[str, int]) -> None:
    point = _point_text(m.get("point") or {})
    suffix = f" [{point}]" if point else ""
    findings = m.get("findings") or []

    def about(test: str) -> List[Mapping[str, str]]:
        return [f for f in findings if f.get("test", "combined") == test]

    tests = m.get("tests") or {}
    for test in [t for t in TEST_NAMES if t in tests]:
        res = tests[test]
        _case(suite, m["name"], test + suffix, res.get("verdict", ""), res.get("reason", ""), about(test), counts)
    decided = f"decided by {m['decided_by']}" if m.get("decided_by") else ""
    _case(suite, m["name"], "combined" + suffix, m.get("verdict", ""), decided, about("combined"), counts)
    cert = m.get("expect_certificate")
    if isinstance(cert, dict):
        _case(suite, m["name"], "expect.flat_output" + suffix, cert.get("verdict", ""), cert.get("reason", ""),
              about(EXPECT_JOB), counts)


def render_report(document) -> Iterator[str]:
    """The JUnit XML of a check report (a :class:`flatcli.report.spool.SpooledReport`)."""
    yield render_junit(document.report())


def render_junit(report: Mapping[str, Any]) -> str:
    """The report as a JUnit XML document (one ``testsuite`` named ``flatcli``)."""
    counts = {"tests": 0, "failures": 0, "errors": 0, "skipped": 0}
    suite = ET.Element("testsuite", {"name": "flatcli"})
    for m in report.get("models") or []:
        _model_cases(suite, m, counts)
    for e in report.get("errors") or []:
        case = ET.SubElement(suite, "testcase", {"classname": str(e["path"]), "name": "load"})
        el = ET.SubElement(case, "error", {"message": str(e["message"]), "type": "model error"})
        el.text = str(e["message"])
        counts["tests"] += 1
        counts["errors"] += 1
    if not report.get("complete", True):
        case = ET.SubElement(suite, "testcase", {"classname": "flatcli", "name": "complete"})
        why = str(report.get("interrupted", "interrupted"))
        ET.SubElement(case, "failure", {"message": f"incomplete run: {why}", "type": "interrupted"})
        counts["tests"] += 1
        counts["failures"] += 1
    for k in ("tests", "failures", "errors", "skipped"):
        suite.set(k, str(counts[k]))
    root = ET.Element("testsuites", {"name": "flatcli", **{k: str(counts[k]) for k in ("tests", "failures",
                                                                                        "errors", "skipped")}})
    root.append(suite)
    ET.indent(root)
    return '<?xml version="1.0" encoding="utf-8"?>\n' + ET.tostring(root, encoding="unicode") + "\n"
