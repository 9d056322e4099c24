"""Tests run in this process for one command (``explain``, ``export`` and ``plan`` on a model
file): the report as a dictionary, as ``flatcli check --jobs 1`` would write it."""
from __future__ import annotations

from typing import Dict, Mapping, Sequence, Tuple

from ..report.assemble import report_header
from ..report.spool import EntryCollector, ReportSpool
from .. import runner
from ..runner import iter_jobs, job_families
from . import EXIT_MODEL, CommandError, Ui
from .inputs import load_reporting


def report_of_models(paths: Sequence[str], selected: Sequence[str], overrides: Mapping[str, list], options,
                     timeout, ui: Ui) -> Tuple[list, Dict]:
    """Run ``selected`` tests on the models of ``paths`` in this process (one job at a time):
    the models and the JSON report as a dictionary; a load error ends the command (exit 3)."""
    models, errors = load_reporting(paths, ui)
    if errors:
        raise CommandError("", EXIT_MODEL)
    spool = ReportSpool()
    collector = EntryCollector(spool, job_families)
    runner.stream_jobs(iter_jobs(models, selected, overrides), options, collector.add, 1, timeout)
    report = spool.report(report_header([], options))
    spool.close()
    return models, report
