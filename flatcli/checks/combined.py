"""Combined verdict of a model at one grid point (DESIGN §2.5).

``not_flat`` if some test proves it, ``flat`` if some test gives a certified
flat output or proves flatness by a complete criterion (Gardner-Shadwick,
Theorem 9, Rouchon Thm 2/3, Goursat, Martin-Rouchon: then its ``flat_output``
is null), ``inconsistent`` if both (a bug: shown loudly, exit 1), else
``inconclusive``.  Then the comparison with the model's ``expect`` block,
whose ``flat_output`` goes through the same certificate as a flat output a
test found (:func:`certify_expected`).
"""
from __future__ import annotations

from fractions import Fraction
from typing import Dict, List, Mapping, Optional, Tuple

from ..kernel.jets import ConversionError, model_to_explicit
from ..model import TEST_NAMES, Expect, Model
from ..result import EXPECT_JOB, CheckResult, canonical
from .certificate import POINT_BOUND, certify_flat_output
from .common import genericity
from ..kernel.deadline import stopped_by_time_budget
from .options import CheckOptions

CERTIFICATE = ("Fliess-Levine-Martin-Rouchon 1995, Def. 1 (Levine 2011, Def. 2.1): y is a flat output iff "
               "for some K the differentials of y, ..., y^(K) are independent and dx, du lie in their span")


def combine(tests: Mapping[str, Mapping]) -> Tuple[str, Optional[str], Optional[List[str]]]:
    """(verdict, deciding test(s), flat output) from the per-test result dicts.

    Among the tests that say ``flat``, one with a certified flat output decides
    (it is the one shown); a proof without an integrated output decides only
    when no test has an output.
    """
    flat = [t for t in TEST_NAMES if t in tests and tests[t]["verdict"] == "flat"]
    not_flat = [t for t in TEST_NAMES if t in tests and tests[t]["verdict"] == "not_flat"]
    if flat and not_flat:
        return "inconsistent", ",".join(flat + not_flat), None
    if not_flat:
        return "not_flat", not_flat[0], None
    if flat:
        shown = [t for t in flat if tests[t].get("flat_output")] or flat
        return "flat", shown[0], tests[shown[0]].get("flat_output") or None
    return "inconclusive", None, None


def expect_applies(expect: Expect, point: Mapping[str, str]) -> bool:
    """Whether the expectation holds at this grid point (its ``when`` matches)."""
    for k, v in expect.when.items():
        if k not in point or Fraction(str(point[k])) != Fraction(str(v)):
            return False
    return True


def certify_expected(model: Model, options: CheckOptions) -> CheckResult:
    """The certificate (DESIGN §2.5, :func:`~flatcli.checks.certificate.certify_flat_output`)
    of the model's ``expect.flat_output`` at the parameter values of ``model``.

    Verdict ``flat`` when the expected output is certified (it is then a flat
    output of the model), else ``inconclusive`` with the certificate's reason:
    the expectation is wrong, not the system shown non-flat.  The order bound
    is that of the multi-input derived test (``max(certificate_max_order, 2n)``).
    """
    expected = model.expect.flat_output
    if not expected:
        return CheckResult(EXPECT_JOB, "not_applicable", reason="the model expects no flat output")
    values = {p.symbol: p.value for p in model.parameters if p.value is not None}
    outputs = [e.xreplace(values) for e in expected]
    shown = [canonical(y) for y in outputs]
    oracle = options.oracle()
    try:
        system = model_to_explicit(model, oracle)
    except ConversionError as exc:
        return CheckResult(EXPECT_JOB, "inconclusive", CERTIFICATE,
                           f"cannot bring the model to explicit form: {exc}", None)
    cert = certify_flat_output(system, outputs, oracle, max(options.certificate_max_order, 2 * len(system.states)))
    evidence = {"certificate": cert.to_dict(), "expected": shown}
    assumptions = {"genericity": genericity(oracle, options)}
    if cert.ok:
        return CheckResult(EXPECT_JOB, "flat", CERTIFICATE, f"the expected flat output passes the certificate "
                           f"(K = {cert.order})", shown, evidence, assumptions)
    if cert.bound == POINT_BOUND:     # no regular point to decide at: a limit, not a wrong expectation
        assumptions["limit"] = {cert.bound: True}
    # the order bound stays a mismatch (issue 13: an expected output that is not certified fails);
    # its reason names the bound, so a genuine output of higher order is a matter of raising it
    return CheckResult(EXPECT_JOB, "inconclusive", CERTIFICATE, cert.reason, None, evidence, assumptions)


def expectation_findings(expect: Expect, verdict: str, tests: Mapping[str, Mapping],
                         point: Mapping[str, str],
                         certificate: Optional[Mapping] = None) -> List[Dict[str, str]]:
    """Differences from ``expect`` at this point (none where ``when`` does not match).

    kind ``contradiction``: a decided verdict that contradicts the expectation;
    ``mismatch``: a test verdict outside the expected list; ``undecided``: the
    combined verdict is inconclusive where the expectation decides, and
    ``limit``: a test stopped by --timeout/--memory where a verdict is expected
    (both reported, not failures: the summary and ``flatcli diff`` report limits).
    Each finding names the ``test`` it is about (a test, ``combined`` or
    ``expect`` for the expected flat output).
    ``certificate``: the result dict of :func:`certify_expected` (None when it
    did not run); an expected flat output that fails it is a ``mismatch``.
    """
    if not expect_applies(expect, point):
        return []
    out: List[Dict[str, str]] = []
    if verdict == "inconsistent":
        out.append({"kind": "contradiction", "test": "combined",
                    "message": "tests contradict each other (flat and not_flat)"})
    if expect.flat is not None:
        want = "flat" if expect.flat else "not_flat"
        other = "not_flat" if expect.flat else "flat"
        if verdict == other:
            out.append({"kind": "contradiction", "test": "combined",
                        "message": f"combined verdict {verdict}, expected {want}"})
        elif verdict != want and verdict != "inconsistent":
            out.append({"kind": "undecided", "test": "combined",
                        "message": f"combined verdict {verdict}, expected {want}"})
    for test, allowed in sorted(expect.tests.items()):
        if test not in tests:
            continue
        got = tests[test]["verdict"]
        limited = bool((tests[test].get("assumptions") or {}).get("limit"))
        if got not in allowed:
            # the user's --timeout/--memory, also when the test stopped itself at its time budget
            stopped = got == "timeout" or (got == "error" and limited) or stopped_by_time_budget(tests[test])
            kind = "limit" if stopped else "mismatch"
            out.append({"kind": kind, "test": test, "message": f"{test} gave {got}, expected {' or '.join(allowed)}"})
    if certificate is not None and certificate.get("verdict") != "flat" and expect.flat_output:
        shown = "[" + ", ".join(canonical(y) for y in expect.flat_output) + "]"
        got = certificate.get("verdict")
        kind = ("limit" if got == "timeout" or (certificate.get("assumptions") or {}).get("limit")
                or stopped_by_time_budget(certificate) else "mismatch")
        out.append({"kind": kind, "test": EXPECT_JOB, "message": f"expected flat output {shown} fails the "
                                                                 f"certificate: {certificate.get('reason', '')}"})
    return out


def failing(findings: List[Dict[str, str]]) -> bool:
    """Whether a comparison with the model's ``expect`` block found a contradiction or a mismatch."""
    return any(f["kind"] in ("contradiction", "mismatch") for f in findings)
