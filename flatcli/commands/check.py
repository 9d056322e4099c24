"""``flatcli check``: the batch of a run (models × grid points × tests × families, DESIGN §5),
resumed and cached, run by :mod:`flatcli.runner`, and its report written by a ``report``
renderer of :mod:`flatcli.report`."""
from __future__ import annotations

import time
from dataclasses import dataclass, replace
from typing import Dict, List, Mapping, Optional, Sequence

from ..cache import JobCache, ResumeError, resumed_units
from ..candidates import with_auto_candidates
from ..checks.options import CheckOptions
from ..diff import ReportError, load_report
from ..report import renderer
from ..report.assemble import report_header, report_options
from ..report.spool import EntryCollector, ReportSpool, SpooledReport
from .. import runner
from ..runner import BackendError, BatchInterrupted, check_overrides, iter_jobs, job_families, model_job_count
from . import EXIT_FINDINGS, EXIT_MODEL, EXIT_OK, EXIT_USAGE, MAX_JOBS_DEFAULT, CommandError, Ui
from .inputs import load_reporting


@dataclass(frozen=True)
class CheckRun:
    """The parsed options of one ``flatcli check`` (see its ``--help``)."""
    paths: Sequence[str]
    selected: Sequence[str]
    options: CheckOptions
    overrides: Mapping[str, list]
    fmt: str = "table"
    output: Optional[str] = None
    n_jobs: int = 1
    timeout: Optional[float] = None
    memory_mb: Optional[int] = None
    backend: str = "loky"
    scheduler: Optional[str] = None
    cache_dir: Optional[str] = None
    resume: Optional[str] = None
    timing: bool = False
    quiet: bool = False
    max_jobs: int = MAX_JOBS_DEFAULT
    auto_candidates: bool = False


class JobPlan:
    """The jobs to run (an iterator), their count, and the collector of their results."""

    def __init__(self, jobs, total: int, per_model: Dict[tuple, int], collector, resumed: int = 0):
        self.jobs, self.total, self.per_model, self.collector, self.resumed = jobs, total, per_model, collector, resumed


def check(run: CheckRun, ui: Ui) -> int:
    """Run the batch, write its report, say the summary; the exit code: 3 when a file failed to
    load, else 1 on a mismatch, an inconsistent model or an interrupted run, else 0."""
    start = time.perf_counter()
    models, errors = load_reporting(run.paths, ui)
    if run.auto_candidates:
        models = [with_auto_candidates(m) for m in models]
    unknown = check_overrides(models, run.overrides)
    if unknown:                     # a usage error, on one line (the other options were fine)
        raise CommandError(f"--grid/--param: {unknown}", EXIT_USAGE)
    spool = ReportSpool()
    plan = plan_jobs(models, run, spool, ui)
    cache = JobCache(run.cache_dir) if run.cache_dir else None
    progress = ui.progress(plan.total, plan.per_model)
    interrupted = None

    def finished(job, result):
        plan.collector.add(job, result)
        progress.update(job, result)

    try:
        runner.stream_jobs(plan.jobs, run.options, finished, run.n_jobs, run.timeout, memory_mb=run.memory_mb,
                    backend=run.backend, scheduler=run.scheduler, cache=cache)
    except BatchInterrupted as exc:
        interrupted = exc.reason
        plan.collector.flush_partial()
        ui.note(f"interrupted ({exc.reason}): writing the partial report")
    except BackendError as exc:
        raise CommandError(str(exc), EXIT_USAGE) from None
    finally:
        progress.close()
    header = report_header(errors, run.options, complete=interrupted is None, timing=run.timing,
                           total_seconds=time.perf_counter() - start, interrupted=interrupted)
    write_report(SpooledReport(spool, header), run.fmt, run.output, ui)
    if not run.quiet:
        for line in summary_lines(spool, header):
            ui.note(line)
        if run.resume:
            ui.note(f"resumed: {plan.resumed} job(s) taken from {run.resume}")
        if cache is not None:
            ui.note(f"cache: {cache.hits} hit(s), {cache.stored} stored")
    failed = spool.mismatches or spool.inconsistent
    spool.close()
    if errors:
        return EXIT_MODEL
    return EXIT_FINDINGS if failed or interrupted is not None else EXIT_OK


def write_report(document: SpooledReport, fmt: str, output: Optional[str], ui: Ui) -> None:
    """The report in ``fmt`` to ``output`` or stdout; a terminal format (the table) always goes
    to stdout, and then ``output`` gets the JSON report."""
    chosen = renderer("report", fmt)
    if chosen.terminal:
        if output:
            ui.write(renderer("report", "json"), document, output)
        ui.write(chosen, document)
    else:
        ui.write(chosen, document, output)


def plan_jobs(models, run: CheckRun, spool: ReportSpool, ui: Ui) -> JobPlan:
    """Count the jobs and say so (stderr), refuse more than ``run.max_jobs`` (exit 2),
    and build them lazily; with ``--resume`` the job list is built to match the
    earlier report against it."""
    per_model = {(m.path, m.name): model_job_count(m, run.selected, run.overrides) for m in models}
    total = sum(per_model.values())
    points = "" if not models else f" for {len(models)} model(s)"
    if total > run.max_jobs:
        raise CommandError(f"{total} jobs{points} exceed the limit of {run.max_jobs}; "
                           f"to run them, pass --max-jobs {total}", EXIT_USAGE)
    if not run.quiet:
        ui.note(f"{total} job(s){points}, tests: {', '.join(run.selected)}")
    collector = EntryCollector(spool, job_families)
    if not run.resume:
        return JobPlan(iter_jobs(models, run.selected, run.overrides), total, per_model, collector)
    return _resumed_plan(models, run, collector)


def _resumed_plan(models, run: CheckRun, collector: EntryCollector) -> JobPlan:
    """The jobs the report ``run.resume`` does not hold; the units it holds go to the collector."""
    jobs = list(iter_jobs(models, run.selected, run.overrides))
    try:
        units, skip = resumed_units(run.resume, load_report(run.resume), jobs, run.options,
                                    report_options(run.options))
    except (ReportError, ResumeError) as exc:
        raise CommandError(str(exc), EXIT_USAGE) from None
    todo = [replace(j, index=i) for i, j in enumerate(j for j in jobs if j.index not in skip)]
    left: Dict[int, int] = {}
    for j in todo:
        left[j.entry] = left.get(j.entry, 0) + 1
    entry_of = {(j.model.path, j.model.name, j.point_strings): j.entry for j in jobs}
    by_entry: Dict[int, list] = {}
    for unit in units:
        by_entry.setdefault(entry_of[(unit.model.path, unit.model.name, unit.point)], []).append(unit)
    for seq in sorted(set(by_entry) | set(left)):
        collector.preload(seq, by_entry.get(seq, []), left.get(seq, 0))
    per_model: Dict[tuple, int] = {}
    for j in todo:
        per_model[(j.model.path, j.model.name)] = per_model.get((j.model.path, j.model.name), 0) + 1
    todo = [replace(j, entry_size=left[j.entry]) for j in todo]
    return JobPlan(iter(todo), len(todo), per_model, collector, len(skip))


def summary_lines(spool: ReportSpool, header: Mapping) -> List[str]:
    """One line of counts (from the spool, not the report), then the mismatches."""
    counts = spool.verdicts
    parts = [f"{counts[v]} {v}" for v in sorted(counts)]
    line = f"{sum(counts.values())} model point(s)" + (": " + ", ".join(parts) if parts else "")
    if header["errors"]:
        line += f"; {len(header['errors'])} file(s) failed to load"
    if spool.mismatches:
        line += f"; {spool.mismatches} expectation mismatch(es)"
    limits = spool.limits
    if limits:
        names = {"timeout_seconds": "--timeout", "memory_mb": "--memory"}
        line += "; limit reached by " + ", ".join(f"{limits[k]} test(s) ({names.get(k, k)})" for k in sorted(limits))
    if not header["complete"]:
        line += f"; incomplete: {header.get('interrupted', 'interrupted')}"
    lines = [line] + [f"  {message}" for message in spool.messages]
    if spool.findings_total > len(spool.messages):
        lines.append(f"  ... and {spool.findings_total - len(spool.messages)} more (see the report)")
    return lines
