"""``flatcli explain``: the results of a model file (the tests run here) or of a JSON report,
written by an ``explain`` renderer of :mod:`flatcli.report`."""
from __future__ import annotations

from typing import Mapping, Optional, Sequence

from ..checks.options import CheckOptions
from ..diff import ReportError, load_report
from ..explain import select_entries
from ..report import renderer
from . import EXIT_OK, EXIT_USAGE, CommandError, Ui
from .inprocess import report_of_models


def explain(path: str, model_name: Optional[str], point: Mapping[str, str], fmt: str, selected: Sequence[str],
            overrides: Optional[Mapping[str, list]], timeout, seed: int, output: Optional[str], ui: Ui) -> int:
    """The explanation of the entries of model ``model_name`` at ``point`` (both optional) to
    ``output`` or stdout.  ``path`` ending in ``.json`` is a report; otherwise a model file, on
    which the ``selected`` tests run (with ``overrides``: the point's values).  No matching
    entry, or an unreadable report, is an error (exit 2)."""
    if path.endswith(".json"):
        try:
            report = load_report(path)
        except ReportError as exc:
            raise CommandError(str(exc), EXIT_USAGE) from None
    else:
        _, report = report_of_models([path], selected, overrides or {}, CheckOptions(seed=seed), timeout, ui)
    entries = select_entries(report, model_name, point)
    if not entries:
        what = " ".join(x for x in (model_name and f"model {model_name}", point and f"point {point}") if x)
        raise CommandError(f"{path}: no result{' for ' + what if what else ''}", EXIT_USAGE)
    ui.write(renderer("explain", fmt), entries, output)
    return EXIT_OK
