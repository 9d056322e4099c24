"""Assembly of the JSON report v1 (``flatcli-report/1``, DESIGN §3) from test results.

A report is a dictionary: the header (:func:`report_header`), one entry per model
and point (:func:`model_entry`, combined by :func:`flatcli.checks.combined.combine`)
and the timing rows.  Its renderers are the format modules of :mod:`flatcli.report`.
"""
from __future__ import annotations

import json
import platform
from fractions import Fraction
from typing import Any, Dict, Mapping, Optional, Sequence, Tuple

import sympy

from .. import __version__
from ..checks.combined import EXPECT_JOB, combine, expectation_findings, failing
from ..checks.options import CheckOptions
from ..model import Expect
from ..result import SCHEMA_VERSION, canonical, point_value


def _expect_dict(e: Expect) -> Dict[str, Any]:
    return {
        "flat": e.flat,
        "flat_output": None if e.flat_output is None else [canonical(x) for x in e.flat_output],
        "tests": {k: list(v) for k, v in sorted(e.tests.items())},
        "when": {k: point_value(v) for k, v in sorted(e.when.items())},
    }


def _number(v: str) -> Fraction:
    try:
        return Fraction(v)
    except (ValueError, ZeroDivisionError):
        return Fraction(0)


def point_order(point: Mapping[str, str]) -> tuple:
    """Sort key of a report point: names, then values as exact rationals (a=-4 before a=-1)."""
    return tuple((k, _number(v), v) for k, v in sorted(point.items()))


def model_entry(model, point: Mapping[str, str], tests: Mapping[str, Dict],
                expect_certificate: Optional[Dict] = None) -> Dict[str, Any]:
    """The report entry of one model at one point from its test results (and the
    certificate of its expected flat output): combined verdict and findings."""
    entry: Dict[str, Any] = {"name": model.name, "path": model.path, "sha256": model.sha256, "point": dict(point),
                             "kind": model.kind, "tests": dict(tests), "expect": _expect_dict(model.expect)}
    if expect_certificate is not None:
        entry["expect_certificate"] = expect_certificate
    verdict, decided_by, flat_output = combine(entry["tests"])
    findings = expectation_findings(model.expect, verdict, entry["tests"], entry["point"], expect_certificate)
    entry.update(verdict=verdict, decided_by=decided_by, flat_output=flat_output,
                 findings=findings, expect_ok=not failing(findings))
    return entry


def entry_of_units(units) -> Tuple[Dict[str, Any], Dict[str, float]]:
    """(report entry, timing rows) of the units of one model and point."""
    tests: Dict[str, Dict] = {}
    certificate = None
    seconds: Dict[str, float] = {}
    for unit in units:
        # the typed results become report data here, and only here
        if unit.test == EXPECT_JOB:
            certificate = unit.result.to_dict()
        else:
            tests[unit.test] = unit.result.to_dict()
        point = dict(unit.point)
        for family, s in sorted(unit.seconds.items()):
            name = unit.test + (f"/{family}" if family else "")
            seconds["|".join([unit.model.name, json.dumps(point, sort_keys=True), name])] = round(s, 4)
    first = units[0]
    return model_entry(first.model, dict(first.point), tests, certificate), seconds


def report_header(load_errors: Sequence[Mapping[str, str]], options: CheckOptions, complete: bool = True,
                  timing: bool = False, total_seconds: float = 0.0,
                  interrupted: Optional[str] = None) -> Dict[str, Any]:
    """Everything of a report but its ``models`` (empty here) and ``timing.jobs``
    (empty): see :func:`build_report`."""
    report: Dict[str, Any] = {
        "schema": SCHEMA_VERSION,
        "tool": {"name": "flatcli", "version": __version__, "sympy": sympy.__version__,
                 "python": platform.python_version()},
        "seed": options.seed,
        "complete": complete,
        "options": report_options(options),
        "models": [],
        "errors": sorted(load_errors, key=lambda e: (e["path"], e["message"])),
    }
    if not complete:
        report["interrupted"] = interrupted or "interrupted"
    if timing:
        report["timing"] = {"total_seconds": round(total_seconds, 3), "jobs": {}}
    return report


def build_report(units, load_errors: Sequence[Mapping[str, str]], options: CheckOptions,
                 complete: bool = True, timing: bool = False, total_seconds: float = 0.0,
                 interrupted: Optional[str] = None) -> Dict[str, Any]:
    """Assemble the report from per-(model, point, test) results
    (:class:`flatcli.merge.Unit`, already merged over candidate families).

    The certificate of an expected flat output (job ``expect``) is recorded
    under ``expect_certificate``, next to ``expect``.
    ``complete`` is true for a run that finished every job; an interrupted run
    has ``complete: false``, the finished tests only, and ``interrupted`` says
    why: ``SIGINT`` (Ctrl-C), ``SIGTERM``, or a one-line reason (a worker
    died, the Dask scheduler went away).  ``flatcli check`` streams the same
    report through :mod:`flatcli.report.spool`.
    """
    groups: Dict[tuple, list] = {}
    for unit in units:
        groups.setdefault((unit.model.path, unit.model.name, point_order(dict(unit.point))), []).append(unit)
    report = report_header(load_errors, options, complete, timing, total_seconds, interrupted)
    for key in sorted(groups):
        entry, seconds = entry_of_units(groups[key])
        report["models"].append(entry)
        if timing:
            report["timing"]["jobs"].update(seconds)
    return report


def report_options(options: CheckOptions) -> Dict[str, Any]:
    """The options a report records (a resumed run must use the same)."""
    return {"points": options.points, "smith_max_order": options.smith_max_order,
            "certificate_max_order": options.certificate_max_order}
