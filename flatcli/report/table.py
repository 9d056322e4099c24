"""The table format (rich): ``flatcli check`` and ``flatcli diff`` on a terminal.

Its renderers build rich renderables, not text; the CLI prints them at the terminal's
width (the registry's ``width`` when stdout is not a terminal).  Only this module imports rich.
"""
from __future__ import annotations

from fractions import Fraction
from typing import Any, Mapping, Union

from rich.table import Table
from rich.text import Text

from .. import diff
from ..explain import short_reason
from ..model import TEST_NAMES

STYLE = {"flat": "bold green", "not_flat": "bold red", "inconclusive": "yellow", "not_applicable": "dim",
         "timeout": "magenta", "error": "bold white on red", "inconsistent": "bold white on red"}


def verdict_text(v: str) -> Text:
    """A verdict as styled text (``not flat``, ``n/a``)."""
    return Text(v.replace("_", " ") if v != "not_applicable" else "n/a", style=STYLE.get(v, ""))


def expects_something(expect: Mapping[str, Any], point: Mapping[str, str]) -> bool:
    """Whether a report's ``expect`` entry holds an expectation (the model has an
    ``expect`` block) that applies at ``point`` (its ``when`` matches)."""
    if expect.get("flat") is None and expect.get("flat_output") is None and not expect.get("tests"):
        return False
    try:
        return all(k in point and Fraction(str(point[k])) == Fraction(str(v))
                   for k, v in (expect.get("when") or {}).items())
    except (ValueError, ZeroDivisionError):
        return True


def render_report(document) -> Table:
    """The table of a check report (a :class:`flatcli.report.spool.SpooledReport`)."""
    return report_table(document.report())


def report_table(report: Mapping[str, Any]) -> Table:
    """One row per model point: verdict, deciding test, flat output, each test's verdict, reason, expectation."""
    tests = [t for t in TEST_NAMES if any(t in m["tests"] for m in report["models"])]
    table = Table(title="flatcli", show_lines=False)
    table.add_column("model", no_wrap=True)
    table.add_column("point")
    table.add_column("verdict")
    table.add_column("decided by")
    table.add_column("flat output")
    for t in tests:
        table.add_column(t)
    reasons = [short_reason(m) for m in report["models"]]
    longest_word = max((len(w) for r in reasons for w in r.split()), default=0)
    # wrapped at spaces only: the column is never narrower than its longest word
    table.add_column("reason", min_width=min(max(longest_word, 6), 40), overflow="fold")
    table.add_column("expect")
    for m, reason in zip(report["models"], reasons):
        point = ", ".join(f"{k}={v}" for k, v in sorted(m["point"].items()))
        exp = Text("ok", style="green") if m["expect_ok"] else Text("MISMATCH", style="bold red")
        if m["expect_ok"] and not expects_something(m.get("expect") or {}, m["point"]):
            exp = Text("\u2013", style="dim")
        elif m["expect_ok"] and any(f["kind"] == "limit" for f in m["findings"]):
            exp = Text("limit", style="yellow")
        elif m["expect_ok"] and any(f["kind"] == "undecided" for f in m["findings"]):
            exp = Text("undecided", style="yellow")
        row = [m["name"], point, verdict_text(m["verdict"]), m["decided_by"] or "",
               ", ".join(m["flat_output"] or [])]
        row += [verdict_text(m["tests"][t]["verdict"]) if t in m["tests"] else Text("") for t in tests]
        row.append(Text(reason))
        row.append(exp)
        table.add_row(*row)
    return table


def render_diff(result) -> Union[Table, Text]:
    """The table of ``flatcli diff`` (a :class:`flatcli.diff.DiffResult`), or ``No changes.``.
    Cells are plain text (``[y, x]`` is no markup) and fold instead of being cut."""
    if not result.has_changes:
        return Text("No changes.")
    table = Table(title="flatcli diff")
    for c in diff.TABLE_COLUMNS:
        table.add_column(c, overflow="fold")
    for row in diff.table_rows(result):
        table.add_row(*(Text(str(x)) for x in row))
    return table
