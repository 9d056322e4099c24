"""Streaming report assembly: memory independent of the number of finished jobs.

A sweep of 10^5 grid points must not keep 10^5 results in memory (issue 18,
item 3).  :class:`EntryCollector` receives job results as they arrive (in
completion order), holds only the (model, point) entries that still wait for
a job, and hands each finished entry, merged over candidate families
(:func:`flatcli.checks.reduction.merge.merge_families`) and combined
(:func:`flatcli.report.assemble.model_entry`), to a :class:`ReportSpool`: a temporary
on-disk SQLite table keyed by the entry's number in report order.  The JSON
report is then written from the spool entry by entry, byte-identical to
:func:`flatcli.report.json.render_json` of the whole report (:class:`SpooledReport`, the
document that the ``report`` renderers of :mod:`flatcli.report` take).
"""
from __future__ import annotations

import json
import sqlite3
from collections import Counter
from typing import Any, Callable, Dict, Iterator, List, Mapping, Tuple

from ..checks.combined import EXPECT_JOB
from ..checks.reduction.merge import merge_families
from ..merge import Unit
from ..result import CheckResult
from .assemble import entry_of_units
from .json import render_report

#: Mismatch messages kept for the summary on stderr (the report has them all).
MAX_SUMMARY_MESSAGES = 50


def _dumps(value: Any) -> str:
    return json.dumps(value, sort_keys=True, indent=2, ensure_ascii=False)


class ReportSpool:
    """Finished report entries on disk (SQLite's private temporary database),
    with the counts the summary line needs."""

    def __init__(self) -> None:
        self.db = sqlite3.connect("")        # "": a temporary on-disk database, deleted on close
        self.db.execute("CREATE TABLE entry (seq INTEGER PRIMARY KEY, body TEXT NOT NULL)")
        self.db.execute("CREATE TABLE timing (key TEXT PRIMARY KEY, seconds REAL NOT NULL)")
        self.verdicts: Counter = Counter()
        self.limits: Counter = Counter()
        self.mismatches = 0
        self.inconsistent = 0
        self.messages: List[str] = []
        self.findings_total = 0

    def add(self, seq: int, entry: Mapping[str, Any], seconds: Mapping[str, float] = ()) -> None:
        """Store the entry numbered ``seq`` (its place in the report) and its job times."""
        self.db.execute("INSERT INTO entry VALUES (?, ?)", (seq, _dumps(entry)))
        self.db.executemany("INSERT OR REPLACE INTO timing VALUES (?, ?)", sorted(dict(seconds).items()))
        self.verdicts[entry["verdict"]] += 1
        self.inconsistent += entry["verdict"] == "inconsistent"
        self.limits.update(k for t in entry["tests"].values() for k in (t.get("assumptions") or {}).get("limit", {}))
        if not entry["expect_ok"]:
            self.mismatches += 1
            for f in entry["findings"]:
                if f["kind"] != "undecided":
                    self.findings_total += 1
                    if len(self.messages) < MAX_SUMMARY_MESSAGES:
                        self.messages.append(f"{entry['name']}: {f['message']}")

    def __len__(self) -> int:
        return self.db.execute("SELECT COUNT(*) FROM entry").fetchone()[0]

    def entries(self) -> Iterator[str]:
        """The stored entries as JSON text (:func:`_dumps`), in report order."""
        for (body,) in self.db.execute("SELECT body FROM entry ORDER BY seq"):
            yield body

    def timing(self) -> Iterator[Tuple[str, float]]:
        """The stored job times, sorted by key."""
        # SQLite compares TEXT as UTF-8 bytes: the order of code points, as json's sort_keys
        yield from self.db.execute("SELECT key, seconds FROM timing ORDER BY key")

    def report(self, header: Mapping[str, Any]) -> Dict[str, Any]:
        """The whole report in memory (for the table and JUnit renderers)."""
        report = json.loads(json.dumps(header))
        report["models"] = [json.loads(body) for body in self.entries()]
        if "timing" in report:
            report["timing"]["jobs"] = dict(self.timing())
        return report

    def write_json(self, header: Mapping[str, Any], write: Callable[[str], Any]) -> None:
        """Write the report as :func:`flatcli.report.json.render_json` would, piece by piece."""
        for piece in render_report(SpooledReport(self, header)):
            write(piece)

    def close(self) -> None:
        """Close (and so delete) the temporary database."""
        self.db.close()


class SpooledReport:
    """A check report as its renderers take it: the ``header``
    (:func:`flatcli.report.assemble.report_header`) and the entries of a spool, streamed
    (:meth:`entries`, :meth:`timing`: the JSON renderer) or whole (:meth:`report`)."""

    def __init__(self, spool: ReportSpool, header: Mapping[str, Any]) -> None:
        self.spool, self.header = spool, header

    def entries(self) -> Iterator[str]:
        """The entries' JSON text, in report order."""
        return self.spool.entries()

    def timing(self) -> Iterator[Tuple[str, float]]:
        """The job times, sorted by key."""
        return self.spool.timing()

    def report(self) -> Dict[str, Any]:
        """The whole report as a dictionary."""
        return self.spool.report(self.header)


class EntryCollector:
    """Merges job results into report entries as they arrive (DESIGN §5).

    A job carries ``entry`` (its model point's number in report order) and
    ``entry_size`` (that point's number of jobs in this run).  When the last
    job of an entry arrives, the entry goes to the spool and is forgotten here;
    :meth:`flush_partial` (an interrupted run) stores the tests of the waiting
    entries whose every family job finished."""

    def __init__(self, spool: ReportSpool, families: Callable[[Any, str], List[str]]):
        self.spool = spool
        self.families = families
        self.waiting: Dict[int, Dict[str, Any]] = {}

    def _slot(self, seq: int, model, point) -> Dict[str, Any]:
        return self.waiting.setdefault(seq, {"model": model, "point": point, "parts": {}, "units": [], "got": 0})

    def preload(self, seq: int, units: List[Unit], remaining: int) -> None:
        """Units taken over from an earlier report (``--resume``) for entry ``seq``,
        which still waits for ``remaining`` jobs (0: store it now)."""
        if not units and not remaining:
            return
        slot = self._slot(seq, units[0].model if units else None, units[0].point if units else ())
        slot["units"] += units
        slot["need"] = remaining
        if remaining == 0:
            self._store(seq)

    def add(self, job, result: Dict) -> None:
        """One finished job (``result``: ``{"index", "result", "seconds"}``)."""
        slot = self._slot(job.entry, job.model, job.point_strings)
        slot["model"], slot["point"] = job.model, job.point_strings
        slot.setdefault("need", job.entry_size)
        slot["parts"].setdefault(job.test, {})[job.family] = (CheckResult.from_dict(job.test, result["result"]),
                                                              result["seconds"])
        slot["got"] += 1
        if slot["got"] >= slot["need"]:
            self._store(job.entry)

    def _units(self, slot: Dict[str, Any]) -> List[Unit]:
        """The slot's tests whose every family job finished, merged (family order)."""
        units = list(slot["units"])
        for test, parts in slot["parts"].items():
            names = [""] if test == EXPECT_JOB else list(self.families(slot["model"], test))
            if any(n not in parts for n in names):
                continue
            merged = merge_families(test, [(n, parts[n][0]) for n in names])
            units.append(Unit(slot["model"], slot["point"], test, merged, {n: parts[n][1] for n in names}))
        return units

    def _store(self, seq: int) -> None:
        slot = self.waiting.pop(seq)
        units = self._units(slot)
        if units:
            entry, seconds = entry_of_units(units)
            self.spool.add(seq, entry, seconds)

    def flush_partial(self) -> None:
        """An interrupted run: store what the waiting entries hold (finished tests only)."""
        for seq in sorted(self.waiting):
            self._store(seq)

    @property
    def held(self) -> int:
        """Entries waiting for jobs (bounded by the jobs in flight)."""
        return len(self.waiting)

