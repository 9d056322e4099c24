"""``flatcli diff``: two JSON reports compared (:mod:`flatcli.diff`) and the changes written."""
from __future__ import annotations

from .. import diff as d
from ..report import renderer
from . import EXIT_USAGE, CommandError, Ui


def diff(old: str, new: str, fmt: str, fail_on: str, ui: Ui) -> int:
    """The changes from report ``old`` to report ``new`` in format ``fmt`` on stdout; the exit
    code of :func:`flatcli.diff.exit_code` under ``fail_on``.  An unreadable report is an
    error (exit 2)."""
    try:
        a, b = d.load_report(old), d.load_report(new)
    except d.ReportError as exc:
        raise CommandError(str(exc), EXIT_USAGE) from None
    result = d.diff_reports(a, b)
    ui.write(renderer("diff", fmt), result)
    return d.exit_code(result, fail_on)
