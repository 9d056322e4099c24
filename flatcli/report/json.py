"""The JSON format: a report (``flatcli-report/1``, DESIGN §3) and a diff (``flatcli-diff/1``).

Sorted keys, indent 2, a trailing newline: the same results give the same bytes.  A
check report is written entry by entry from its spool (:class:`flatcli.report.spool.SpooledReport`),
byte-identical to :func:`render_json` of the whole report, so that a sweep of 10^5 points is
never held in memory (issue 18, item 3).
"""
from __future__ import annotations

import json
from typing import Any, Iterator, Mapping


def render_json(report: Mapping[str, Any]) -> str:
    """A report dictionary as JSON text."""
    return json.dumps(report, sort_keys=True, indent=2, ensure_ascii=False) + "\n"


def render_report(document) -> Iterator[str]:
    """The pieces of the JSON text of a spooled report (:func:`render_json` of ``document.report()``).

    ``document.header`` is :func:`flatcli.report.assemble.report_header` (empty ``models`` and
    ``timing.jobs``); the empty containers of its rendering are replaced by the spooled entries
    (``document.entries()``: each entry's JSON text at indent 2) and timing rows
    (``document.timing()``).  A key of a JSON object cannot contain the text ``"models": []``
    unescaped, so the split is unambiguous."""
    text = render_json(document.header)
    head, sep, tail = text.partition('\n  "models": []')
    assert sep, "report header without models"
    yield head + '\n  "models": '
    first = True
    for body in document.entries():
        yield ("[\n" if first else ",\n") + "\n".join("    " + line for line in body.split("\n"))
        first = False
    yield "[]" if first else "\n  ]"
    head, sep, rest = tail.partition('\n    "jobs": {}')
    if not sep:
        yield tail
        return
    yield head + '\n    "jobs": '
    first = True
    for key, seconds in document.timing():
        yield ("{\n" if first else ",\n") + f"      {json.dumps(key, ensure_ascii=False)}: {json.dumps(seconds)}"
        first = False
    yield "{}" if first else "\n    }"
    yield rest


def render_diff(result) -> Iterator[str]:
    """A :class:`flatcli.diff.DiffResult` as JSON (``result.to_dict()``: sorted keys, indent 2)."""
    yield json.dumps(result.to_dict(), sort_keys=True, indent=2) + "\n"
