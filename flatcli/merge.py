"""Job results back per (model, point, test), as typed results.

A job hands its result back as plain data (it crosses a process boundary or a cache file);
here it becomes a :class:`~flatcli.result.CheckResult` again.  The reduction test (Rathinam-Sluis
1995 §3) runs each ``candidates:`` family as its own job (:mod:`flatcli.runner`);
:func:`flatcli.checks.reduction.merge.merge_families` joins them into one test result, so a
report does not depend on how the jobs were cut.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Dict, List, Optional, Sequence, Tuple

from .checks.reduction.merge import merge_families
from .model import Model
from .result import CheckResult

if TYPE_CHECKING:      # annotations only: the runner imports this module
    from .runner import Job


@dataclass(frozen=True)
class Unit:
    """The result of one test on one model at one point (merged over families)."""
    model: Model
    point: Tuple[Tuple[str, str], ...]
    test: str
    result: CheckResult
    seconds: Dict[str, float]   # per family ("" for a test without families)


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
        parts = [(j.family, CheckResult.from_dict(j.test, results[j.index]["result"])) for j in group]
        first = group[0]
        units.append(Unit(first.model, first.point_strings, first.test, merge_families(first.test, parts),
                          {j.family: results[j.index]["seconds"] for j in group}))
    return units
