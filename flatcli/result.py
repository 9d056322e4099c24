"""Results of the checks and of a whole model, as plain data.

``to_dict()`` gives the JSON-ready structure of report schema
``flatcli-report/1`` (DESIGN §3); serialisation itself lives in
:mod:`flatcli.report`.  Everything here is deterministic: lists are sorted by
the producer or here, expressions are canonical strings (:func:`canonical`).
"""
from __future__ import annotations

from dataclasses import dataclass, field, replace
from decimal import Decimal
from typing import Any, Dict, List, Optional, Sequence, Tuple

import sympy

SCHEMA_VERSION = "flatcli-report/1"
#: Name of the job (and of the report entry ``expect_certificate``) that
#: certifies a model's ``expect.flat_output`` (:mod:`flatcli.checks.combined`).
EXPECT_JOB = "expect"


def canonical(expr) -> str:
    """Canonical, hash-seed independent string of an expression."""
    return sympy.sstr(sympy.sympify(expr), order="lex")


@dataclass(frozen=True)
class CheckResult:
    """The outcome of one test on one model at one parameter point (frozen: a step of the pipeline
    that adds to a result makes a new one with ``dataclasses.replace``).

    verdict: flat | not_flat | inconclusive | not_applicable | timeout | error.
    theorem: the result that justifies the verdict (paper and statement).
    reason: one sentence a user reads first.
    flat_output: canonical strings, only with verdict ``flat`` (certified).
    evidence: JSON-ready data (str/int/bool/list/dict) shown in the report.
    assumptions: the singular set (factored expressions assumed nonzero),
    genericity (seed, number of points) and search bounds.
    """
    test: str
    verdict: str
    theorem: str = ""
    reason: str = ""
    flat_output: Optional[List[str]] = None
    evidence: Dict[str, Any] = field(default_factory=dict)
    assumptions: Dict[str, Any] = field(default_factory=dict)
    seconds: float = 0.0
    #: the flat output and the explicit system as the check computed them (sympy objects), for the
    #: pipeline's next step, the parameterization (issue 14); never reported, and dropped by
    #: :meth:`for_transport` before a result leaves its job
    flat_output_exprs: Optional[Tuple[Any, ...]] = field(default=None, compare=False, repr=False)
    system: Any = field(default=None, compare=False, repr=False)

    @classmethod
    def certified_flat(cls, test: str, theorem: str, reason: str, outputs: Sequence[Any], system: Any,
                       evidence: Dict[str, Any], assumptions: Dict[str, Any],
                       shown: Optional[Sequence[Any]] = None) -> "CheckResult":
        """A ``flat`` result with a certified flat output: the output's canonical strings for the
        report, and the sympy ``outputs`` and explicit ``system`` for the parameterization step.
        ``shown`` (default ``outputs``) is the output the report shows, when it differs in form."""
        shown = list(outputs if shown is None else shown)
        return cls(test, "flat", theorem, reason, [canonical(y) for y in shown], evidence, assumptions,
                   flat_output_exprs=tuple(sympy.sympify(y) for y in shown), system=system)

    def for_transport(self) -> "CheckResult":
        """This result without its sympy objects (what a job hands back to the runner)."""
        if self.flat_output_exprs is None and self.system is None:
            return self
        return replace(self, flat_output_exprs=None, system=None)

    def to_dict(self) -> Dict[str, Any]:
        """The result as plain data: verdict, theorem, reason, flat output, evidence and assumptions."""
        return {
            "verdict": self.verdict,
            "theorem": self.theorem,
            "reason": self.reason,
            "flat_output": self.flat_output,
            "evidence": self.evidence,
            "assumptions": self.assumptions,
        }

    @classmethod
    def from_dict(cls, test: str, data: Dict[str, Any]) -> "CheckResult":
        """The result of :meth:`to_dict` (a job's record, a cache file, a report read back) as a
        typed result again (``to_dict(from_dict(t, d)) == d`` for every ``d`` made by to_dict)."""
        return cls(test, data["verdict"], data.get("theorem", ""), data.get("reason", ""),
                   data.get("flat_output"), dict(data.get("evidence") or {}), dict(data.get("assumptions") or {}))

    def with_evidence(self, **entries: Any) -> "CheckResult":
        """A new result whose evidence also holds ``entries`` (this one is left as it is)."""
        return replace(self, evidence={**self.evidence, **entries})


def singular_set(exprs: Sequence[str]) -> List[str]:
    """Sorted, de-duplicated list of factored nonzero-assumptions (drops constants)."""
    out = set()
    for e in exprs:
        try:
            if sympy.sympify(e).is_number:
                continue
        except (sympy.SympifyError, TypeError):
            pass
        out.add(e)
    return sorted(out)


def point_value(v: sympy.Rational) -> str:
    """A parameter value as a canonical string: decimal when exact ("1.5"), else "p/q"."""
    v = sympy.Rational(v)
    if v.q == 1:
        return str(v.p)
    q = v.q
    for f in (2, 5):
        while q % f == 0:
            q //= f
    if q == 1:
        return str(Decimal(int(v.p)) / Decimal(int(v.q)))
    return f"{v.p}/{v.q}"
