"""Terminal table of a report (rich).  Builds renderables; the CLI prints them."""
from __future__ import annotations

from typing import Any, Mapping

from rich.table import Table
from rich.text import Text

from ..model import TEST_NAMES

STYLE = {"flat": "bold green", "not_flat": "bold red", "inconclusive": "yellow", "not_applicable": "dim",
         "timeout": "magenta", "error": "bold white on red", "inconsistent": "bold white on red"}


def verdict_text(v: str) -> Text:
    return Text(v.replace("_", " ") if v != "not_applicable" else "n/a", style=STYLE.get(v, ""))


def report_table(report: Mapping[str, Any]) -> Table:
    tests = [t for t in TEST_NAMES if any(t in m["tests"] for m in report["models"])]
    table = Table(title="flatcli", show_lines=False)
    table.add_column("model", no_wrap=True)
    table.add_column("point")
    table.add_column("verdict")
    table.add_column("decided by")
    table.add_column("flat output")
    for t in tests:
        table.add_column(t)
    table.add_column("expect")
    for m in report["models"]:
        point = ", ".join(f"{k}={v}" for k, v in sorted(m["point"].items()))
        exp = Text("ok", style="green") if m["expect_ok"] else Text("MISMATCH", style="bold red")
        if m["expect_ok"] and any(f["kind"] == "limit" for f in m["findings"]):
            exp = Text("limit", style="yellow")
        elif m["expect_ok"] and any(f["kind"] == "undecided" for f in m["findings"]):
            exp = Text("undecided", style="yellow")
        row = [m["name"], point, verdict_text(m["verdict"]), m["decided_by"] or "",
               ", ".join(m["flat_output"] or [])]
        row += [verdict_text(m["tests"][t]["verdict"]) if t in m["tests"] else Text("") for t in tests]
        row.append(exp)
        table.add_row(*row)
    return table
