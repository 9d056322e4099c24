"""Combined verdict of a model at one grid point (DESIGN §2.5).

``not_flat`` if some test proves it, ``flat`` if some test gives a certified
flat output, ``inconsistent`` if both (a bug: shown loudly, exit 1), else
``inconclusive``.  Then the comparison with the model's ``expect`` block.
"""
from __future__ import annotations

from typing import Dict, List, Mapping, Optional, Tuple

from ..model import TEST_NAMES, Expect


def combine(tests: Mapping[str, Mapping]) -> Tuple[str, Optional[str], Optional[List[str]]]:
    """(verdict, deciding test(s), flat output) from the per-test result dicts."""
    flat = [t for t in TEST_NAMES if t in tests and tests[t]["verdict"] == "flat" and tests[t].get("flat_output")]
    not_flat = [t for t in TEST_NAMES if t in tests and tests[t]["verdict"] == "not_flat"]
    if flat and not_flat:
        return "inconsistent", ",".join(flat + not_flat), None
    if not_flat:
        return "not_flat", not_flat[0], None
    if flat:
        return "flat", flat[0], tests[flat[0]]["flat_output"]
    return "inconclusive", None, None


def expectation_findings(expect: Expect, verdict: str, tests: Mapping[str, Mapping],
                         point: Mapping[str, str]) -> List[Dict[str, str]]:
    """Differences from ``expect`` at this point (none where ``when`` does not match).

    kind ``contradiction``: a decided verdict that contradicts the expectation;
    ``mismatch``: a test verdict outside the expected list; ``undecided``: the
    combined verdict is inconclusive where the expectation decides, and
    ``limit``: a test stopped by --timeout/--memory where a verdict is expected
    (both reported, not failures: the summary and ``flatcli diff`` report limits).
    """
    from fractions import Fraction
    for k, v in expect.when.items():
        if k not in point or Fraction(str(point[k])) != Fraction(str(v)):
            return []
    out: List[Dict[str, str]] = []
    if verdict == "inconsistent":
        out.append({"kind": "contradiction", "message": "tests contradict each other (flat and not_flat)"})
    if expect.flat is not None:
        want = "flat" if expect.flat else "not_flat"
        other = "not_flat" if expect.flat else "flat"
        if verdict == other:
            out.append({"kind": "contradiction", "message": f"combined verdict {verdict}, expected {want}"})
        elif verdict != want and verdict != "inconsistent":
            out.append({"kind": "undecided", "message": f"combined verdict {verdict}, expected {want}"})
    for test, allowed in sorted(expect.tests.items()):
        if test not in tests:
            continue
        got = tests[test]["verdict"]
        limited = bool((tests[test].get("assumptions") or {}).get("limit"))
        if got not in allowed:
            kind = "limit" if got == "timeout" or (got == "error" and limited) else "mismatch"
            out.append({"kind": kind, "message": f"{test} gave {got}, expected {' or '.join(allowed)}"})
    return out


def failing(findings: List[Dict[str, str]]) -> bool:
    return any(f["kind"] in ("contradiction", "mismatch") for f in findings)
