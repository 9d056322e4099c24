"""Command-line interface: the only module that prints or exits.

Exit codes: 0 ran and matched expectations, 1 findings (an ``expect``
mismatch or contradiction, an inconsistent model, a diff regression),
2 usage error, 3 model error (a file failed to load; the others still ran).
"""
from __future__ import annotations

import os
import re
import sys
import time
from fractions import Fraction
from typing import Dict, List, Sequence, Tuple

import click

from . import __version__
from .cache import write_atomic, write_atomic_stream
from .model import TEST_NAMES, ModelError

EXIT_OK, EXIT_FINDINGS, EXIT_USAGE, EXIT_MODEL = 0, 1, 2, 3
#: Columns of the ``flatcli diff`` table when stdout is not a terminal (CI logs).
DIFF_WIDTH = 200
#: Default of ``check --max-jobs``: a bigger sweep is refused unless asked for (issue 18).
MAX_JOBS_DEFAULT = 10_000


class InputError(Exception):
    """A path that names no model (missing, or a folder without model files): one line, exit 3."""


def _discover(paths: Sequence[str]) -> List[str]:
    """The model files of ``paths``; :class:`InputError` for a path that does not
    exist or contains no model file."""
    from .loader import discover
    files: List[str] = []
    for path in paths:
        if not os.path.exists(path):
            raise InputError(f"{path}: no such file or directory")
        found = discover([path])
        if not found:
            raise InputError(f"{path}: no model file (*.yaml, *.yml) in this folder")
        files += [f for f in found if f not in files]
    return files


def _name_location(path: str) -> str:
    """``path:line:col`` of the top-level ``name:`` value of a model file (``path`` if not found)."""
    try:
        with open(path, encoding="utf-8") as fh:
            for number, line in enumerate(fh, 1):
                match = re.match(r"name\s*:\s*", line)
                if match:
                    return f"{path}:{number}:{match.end() + 1}"
    except (OSError, UnicodeDecodeError):
        pass
    return path


def _load_all(paths: Sequence[str]) -> Tuple[list, List[Dict[str, str]]]:
    """Loaded models and load errors.  Of two files with the same model name the
    first (in discovery order) is kept and the other is a load error naming both."""
    from .loader import load_model
    models, errors = [], []
    by_name: Dict[str, str] = {}
    for f in _discover(paths):
        try:
            model = load_model(f)
        except ModelError as exc:
            errors.append({"path": f, "message": str(exc)})
            continue
        if model.name in by_name:
            errors.append({"path": f, "message": f"{_name_location(f)}: duplicate model name {model.name!r}, "
                                                 f"already used by {_name_location(by_name[model.name])}"})
            continue
        by_name[model.name] = f
        models.append(model)
    return models, errors


def _load_reporting(paths):
    """(models, errors) of :func:`_load_all`, each load error printed on its own line; a path that
    does not exist ends the command (exit 3)."""
    try:
        models, errors = _load_all(paths)
    except InputError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(EXIT_MODEL)
    for e in errors:
        click.echo(e["message"], err=True)
    return models, errors


def _parse_assignments(values: Sequence[str], what: str) -> Dict[str, list]:
    """``NAME=V1,V2`` options as {name: sorted distinct exact values}; a repeated
    NAME merges its values."""
    out: Dict[str, list] = {}
    for item in values:
        name, sep, rhs = item.partition("=")
        if not sep or not name.strip() or not rhs.strip():
            raise click.BadParameter(f"expected name=value, got {item!r}", param_hint=what)
        vals = out.setdefault(name.strip(), [])
        for v in rhs.split(","):
            try:
                fr = Fraction(v.strip())
            except (ValueError, ZeroDivisionError):
                raise click.BadParameter(f"{v.strip()!r} is not a number", param_hint=what)
            if fr not in vals:
                vals.append(fr)
    import sympy
    return {k: [sympy.Rational(f.numerator, f.denominator) for f in sorted(v)] for k, v in out.items()}


def _overrides(grids: Sequence[str], params: Sequence[str]) -> Dict[str, list]:
    """--grid and --param values; a name given to both, or --param twice with
    different values, is a usage error."""
    overrides = _parse_assignments(grids, "--grid")
    for name, vals in _parse_assignments(params, "--param").items():
        if len(vals) != 1:
            raise click.BadParameter(f"{name}: one value expected", param_hint="--param")
        if name in overrides:
            raise click.BadParameter(f"{name} is also swept by --grid", param_hint="--param")
        overrides[name] = vals
    return overrides


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(__version__, prog_name="flatcli")
def main():
    """flatcli: check differential flatness of nonlinear control systems."""


def _cpu_count() -> int:
    try:
        return len(os.sched_getaffinity(0)) or 1
    except (AttributeError, OSError):
        return os.cpu_count() or 1


@main.command()
@click.argument("paths", nargs=-1, required=True, type=click.Path())
@click.option("--test", "tests", multiple=True, type=click.Choice(list(TEST_NAMES) + ["all"]), default=("all",),
              show_default=True, help="Tests to run (repeatable).")
@click.option("--format", "fmt", type=click.Choice(["table", "json", "junit"]), default="table", show_default=True,
              help="table: a table on stdout (with -o, the JSON report goes to the file); json: the JSON report; "
                   "junit: JUnit XML (one testcase per model, point and test).")
@click.option("-o", "--output", type=click.Path(dir_okay=False),
              help="Write the report here (atomically; JSON with --format table).")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the generic random points.")
@click.option("--points", type=click.IntRange(1, 50), default=3, show_default=True,
              help="Independent random points per generic decision.")
@click.option("--jobs", "n_jobs", type=click.IntRange(1, 512), default=None,
              help="Worker processes (default: number of cores; 1 runs in-process).")
@click.option("--timeout", type=click.FloatRange(min=0, min_open=True), default=None,
              help="Wall-clock limit per job in seconds (verdict `timeout`).")
@click.option("--memory", "memory_mb", type=click.IntRange(min=1), default=None, metavar="MB",
              help="Memory limit per job: MiB of address space above the worker's size (verdict `error`).")
@click.option("--backend", type=click.Choice(["loky", "dask"]), default="loky", show_default=True,
              help="Local worker processes (loky) or a Dask cluster.")
@click.option("--scheduler", metavar="tcp://HOST:PORT", default=None,
              help="Dask scheduler address (with --backend dask; default: a local cluster).")
@click.option("--cache", "cache_dir", type=click.Path(file_okay=False), default=None,
              help="Reuse job results stored in this folder (content-addressed) and store new ones.")
@click.option("--resume", type=click.Path(dir_okay=False), default=None, metavar="REPORT",
              help="Take over the tests an earlier (partial) report holds; run the rest.")
@click.option("--smith-max-order", type=click.IntRange(0, 10), default=2, show_default=True,
              help="Degree bound of the unimodular integrating factor of the Smith test.")
@click.option("--param", "params", multiple=True, metavar="NAME=VALUE",
              help="Set a parameter (one point); NAME must be a parameter of some model (usage error otherwise).")
@click.option("--grid", "grids", multiple=True, metavar="NAME=V1,V2,...",
              help="Sweep a parameter (replaces the model's sweep of NAME; models without NAME keep their "
                   "points); NAME must be a parameter of some model (usage error otherwise); a repeated "
                   "--grid NAME merges the values.")
@click.option("--timing", is_flag=True, help="Add wall-clock times (field `timing`) to the JSON report.")
@click.option("--progress", type=click.Choice(["auto", "bar", "plain", "none"]), default="auto", show_default=True,
              help="Progress on stderr: bar (a terminal), plain (one line per finished model, and every 10 s), "
                   "none; auto: bar on a terminal, else plain when the environment variable CI is set, else none.")
@click.option("-q", "--quiet", is_flag=True, help="No progress, job count or summary on stderr.")
@click.option("--max-jobs", type=click.IntRange(min=1), default=MAX_JOBS_DEFAULT, show_default=True, metavar="N",
              help="Refuse (exit 2) a run of more than N jobs; the job count is stated before running.")
@click.option("--auto-candidates", is_flag=True,
              help="Add body-point families (positions and angles of the model) as reduction candidates.")
def check(paths, tests, fmt, output, seed, points, n_jobs, timeout, memory_mb, backend, scheduler, cache_dir,
          resume, smith_max_order, params, grids, timing, progress, quiet, max_jobs, auto_candidates):
    """Run the flatness tests on model files or folders of them."""
    from .cache import JobCache
    from .checks.options import CheckOptions
    from .report import report_header
    from .report.spool import ReportSpool
    from .runner import BackendError, BatchInterrupted, check_overrides, stream_jobs

    overrides = _overrides(grids, params)
    if output and not os.path.isdir(os.path.dirname(os.path.abspath(output))):
        raise click.BadParameter(f"no folder {os.path.dirname(os.path.abspath(output))!r} to write {output!r} in",
                                 param_hint="-o/--output")
    if scheduler and backend != "dask":
        raise click.BadParameter("needs --backend dask", param_hint="--scheduler")
    if backend == "dask":
        try:
            import distributed  # noqa: F401
        except ImportError:
            raise click.UsageError("--backend dask needs the dask extra: pip install 'flatcli[dask]'")
    selected = list(TEST_NAMES) if "all" in tests else [t for t in TEST_NAMES if t in tests]
    options = CheckOptions(seed=seed, points=points, smith_max_order=smith_max_order)
    start = time.perf_counter()
    models, errors = _load_reporting(paths)
    if auto_candidates:
        from .candidates import with_auto_candidates
        models = [with_auto_candidates(m) for m in models]
    unknown = check_overrides(models, overrides)
    if unknown:                     # a usage error, on one line (the other options were fine)
        click.echo(f"error: --grid/--param: {unknown}", err=True)
        sys.exit(EXIT_USAGE)
    spool = ReportSpool()
    plan = _plan(models, selected, overrides, options, spool, resume, max_jobs, quiet)
    cache = JobCache(cache_dir) if cache_dir else None
    progress = _progress(plan.total, plan.per_model, "none" if quiet else progress)
    interrupted = None

    def finished(job, result):
        plan.collector.add(job, result)
        progress.update(job, result)

    try:
        stream_jobs(plan.jobs, options, finished, n_jobs or _cpu_count(), timeout, memory_mb=memory_mb,
                    backend=backend, scheduler=scheduler, cache=cache)
    except BatchInterrupted as exc:
        interrupted = exc.reason
        plan.collector.flush_partial()
        click.echo(f"interrupted ({exc.reason}): writing the partial report", err=True)
    except BackendError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(EXIT_USAGE)
    finally:
        progress.close()
    header = report_header(errors, options, complete=interrupted is None, timing=timing,
                           total_seconds=time.perf_counter() - start, interrupted=interrupted)
    _write_output(spool, header, fmt, output)
    if not quiet:
        _summary(spool, header)
        if resume:
            click.echo(f"resumed: {plan.resumed} job(s) taken from {resume}", err=True)
        if cache is not None:
            click.echo(f"cache: {cache.hits} hit(s), {cache.stored} stored", err=True)
    failed = spool.mismatches or spool.inconsistent
    spool.close()
    if errors:
        sys.exit(EXIT_MODEL)
    sys.exit(EXIT_FINDINGS if failed or interrupted is not None else EXIT_OK)


class _Plan:
    """The jobs to run (an iterator), their count, and the collector of their results."""

    def __init__(self, jobs, total: int, per_model: Dict[tuple, int], collector, resumed: int = 0):
        self.jobs, self.total, self.per_model, self.collector, self.resumed = jobs, total, per_model, collector, resumed


def _plan(models, selected, overrides, options, spool, resume, max_jobs: int, quiet: bool) -> _Plan:
    """Count the jobs and say so (stderr), refuse more than ``max_jobs`` (exit 2),
    and build them lazily; with ``--resume`` the job list is built to match the
    earlier report against it."""
    from .report.spool import EntryCollector
    from .runner import iter_jobs, job_families, model_job_count
    per_model = {(m.path, m.name): model_job_count(m, selected, overrides) for m in models}
    total = sum(per_model.values())
    points = "" if not models else f" for {len(models)} model(s)"
    if total > max_jobs:
        click.echo(f"error: {total} jobs{points} exceed the limit of {max_jobs}; "
                   f"to run them, pass --max-jobs {total}", err=True)
        sys.exit(EXIT_USAGE)
    if not quiet:
        click.echo(f"{total} job(s){points}, tests: {', '.join(selected)}", err=True)
    collector = EntryCollector(spool, job_families)
    if not resume:
        return _Plan(iter_jobs(models, selected, overrides), total, per_model, collector)
    from .cache import ResumeError, resumed_units
    from .diff import ReportError, load_report
    from .report import report_options
    jobs = list(iter_jobs(models, selected, overrides))
    try:
        units, skip = resumed_units(resume, load_report(resume), jobs, options, report_options(options))
    except (ReportError, ResumeError) as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(EXIT_USAGE)
    todo = _renumber([j for j in jobs if j.index not in skip])
    left: Dict[int, int] = {}
    for j in todo:
        left[j.entry] = left.get(j.entry, 0) + 1
    entry_of = {(j.model.path, j.model.name, j.point_strings): j.entry for j in jobs}
    by_entry: Dict[int, list] = {}
    for unit in units:
        by_entry.setdefault(entry_of[(unit.model.path, unit.model.name, unit.point)], []).append(unit)
    for seq in sorted(set(by_entry) | set(left)):
        collector.preload(seq, by_entry.get(seq, []), left.get(seq, 0))
    per_model = {}
    for j in todo:
        per_model[(j.model.path, j.model.name)] = per_model.get((j.model.path, j.model.name), 0) + 1
    from dataclasses import replace
    todo = [replace(j, entry_size=left[j.entry]) for j in todo]
    return _Plan(iter(todo), len(todo), per_model, collector, len(skip))


def _write_output(spool, header, fmt: str, output) -> None:
    """The report in ``fmt`` to ``output`` (JSON with ``table``) or stdout; the table always to stdout.
    JSON is written entry by entry from the spool (never the whole report in memory)."""
    if fmt == "junit":
        from .report.junit import render_junit
        text = render_junit(spool.report(header))
        if output:
            write_atomic(output, text)
        else:
            click.echo(text, nl=False)
        return
    if output:
        write_atomic_stream(output, lambda write: spool.write_json(header, write))
    elif fmt == "json":
        spool.write_json(header, lambda piece: click.echo(piece, nl=False))
    if fmt == "table":
        from rich.console import Console
        from .report.table import report_table
        Console(file=sys.stdout, width=None if sys.stdout.isatty() else 160).print(report_table(spool.report(header)))


def _renumber(jobs):
    """The jobs with indices 0..n-1 (after resume dropped some), order kept."""
    from dataclasses import replace
    return [replace(j, index=i) for i, j in enumerate(jobs)]


def _stderr_console():
    from rich.console import Console
    return Console(stderr=True)


def _progress(total: int, per_model: Dict[tuple, int], mode: str):
    """The progress reporter of ``--progress`` (never in the kernel) for ``total``
    jobs, ``per_model[(path, name)]`` of them for each model."""
    if mode == "none" or total == 0:
        return _Silent()
    if mode in ("auto", "bar"):
        try:
            console = _stderr_console()
        except ImportError:             # rich absent (a bare interpreter on the checkout): no bar
            console = None
        if console is not None and (console.is_terminal or mode == "bar"):
            return _Bar(total, console) if total > 1 else _Silent()
        if mode == "auto" and not os.environ.get("CI"):
            return _Silent()
    return _Plain(total, per_model)


class _Silent:
    def update(self, job, result):
        pass

    def close(self):
        pass


class _Bar:
    """A rich progress bar on stderr."""

    def __init__(self, total: int, console):
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn
        self.bar = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                            TimeRemainingColumn(), console=console, transient=True)
        self.bar.start()
        self.task = self.bar.add_task("checking", total=total)

    def update(self, job, result):
        what = f"{job.test}/{job.family}" if job.family else job.test
        self.bar.update(self.task, advance=1, description=f"{job.model.name} {what}")

    def close(self):
        self.bar.stop()


class _Plain:
    """Plain lines on stderr for logs: one per finished model, and one every
    ``HEARTBEAT`` seconds while jobs run, each with an estimate of the time left."""
    HEARTBEAT = 10.0

    def __init__(self, total: int, per_model: Dict[tuple, int]):
        import threading
        self.total, self.done = total, 0
        self.left: Dict[tuple, int] = dict(per_model)
        self.start = time.perf_counter()
        self.lock = threading.Lock()
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._beat, daemon=True)
        self.thread.start()

    def _status(self) -> str:
        elapsed = time.perf_counter() - self.start
        eta = f", about {elapsed / self.done * (self.total - self.done):.0f} s left" if self.done else ""
        return f"[{self.done}/{self.total} jobs, {elapsed:.0f} s{eta}]"

    def _beat(self):
        while not self.stop.wait(self.HEARTBEAT):
            with self.lock:
                click.echo(f"{self._status()} running", err=True)

    def update(self, job, result):
        with self.lock:
            self.done += 1
            key = (job.model.path, job.model.name)
            self.left[key] -= 1
            if self.left[key] == 0:
                click.echo(f"{self._status()} {job.model.name}: done", err=True)

    def close(self):
        self.stop.set()
        self.thread.join()


def _summary(spool, header) -> None:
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
    click.echo(line, err=True)
    for message in spool.messages:
        click.echo(f"  {message}", err=True)
    if spool.findings_total > len(spool.messages):
        click.echo(f"  ... and {spool.findings_total - len(spool.messages)} more (see the report)", err=True)


def _report_of_models(paths: Sequence[str], selected: Sequence[str], overrides, options, timeout) -> Tuple[list, Dict]:
    """Run ``selected`` tests on the models of ``paths`` in this process (one job at a time):
    the models and the JSON report as a dictionary; load errors print and exit 3."""
    from .report import report_header
    from .report.spool import EntryCollector, ReportSpool
    from .runner import iter_jobs, job_families, stream_jobs
    models, errors = _load_reporting(paths)
    if errors:
        sys.exit(EXIT_MODEL)
    spool = ReportSpool()
    collector = EntryCollector(spool, job_families)
    stream_jobs(iter_jobs(models, selected, overrides), options, collector.add, 1, timeout)
    report = spool.report(report_header([], options))
    spool.close()
    return models, report


@main.command()
@click.argument("path", type=click.Path())
@click.option("--model", "model_name", default=None, metavar="NAME", help="Only the model of this name.")
@click.option("--point", "points_", multiple=True, metavar="K=V",
              help="Only this parameter point (repeatable; with a model file the tests run there).")
@click.option("--format", "fmt", type=click.Choice(["text", "markdown", "latex"]), default="text",
              show_default=True, help="text, markdown (pull-request comments, $$ math), or a LaTeX fragment.")
@click.option("--test", "tests", multiple=True, type=click.Choice(list(TEST_NAMES) + ["all"]), default=("all",),
              show_default=True, help="Tests to run when PATH is a model file (repeatable).")
@click.option("--timeout", type=click.FloatRange(min=0, min_open=True), default=None,
              help="Wall-clock limit per test in seconds, when PATH is a model file.")
@click.option("--seed", type=int, default=0, show_default=True, help="Seed of the generic random points.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="Write the explanation here (atomically).")
def explain(path, model_name, points_, fmt, tests, timeout, seed, output):
    """Explain the results of a model file (runs the tests) or of a JSON report: per test the
    verdict, theorem, reason, singular set, flat output and parameterization."""
    from . import explain as ex
    point = {}
    for item in points_:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise click.BadParameter(f"{item!r} is not K=V", param_hint="--point")
        point[name.strip()] = value.strip()
    if path.endswith(".json"):
        from .diff import ReportError, load_report
        try:
            report = load_report(path)
        except ReportError as exc:
            click.echo(f"error: {exc}", err=True)
            sys.exit(EXIT_USAGE)
    else:
        from .checks.options import CheckOptions
        selected = list(TEST_NAMES) if "all" in tests else [t for t in TEST_NAMES if t in tests]
        overrides = _overrides((), [f"{k}={v}" for k, v in point.items()])
        _, report = _report_of_models([path], selected, overrides, CheckOptions(seed=seed), timeout)
    entries = ex.select_entries(report, model_name, point)
    if not entries:
        what = " ".join(x for x in (model_name and f"model {model_name}", point and f"point {point}") if x)
        click.echo(f"error: {path}: no result{' for ' + what if what else ''}", err=True)
        sys.exit(EXIT_USAGE)
    text = ex.render(entries, fmt)
    if output:
        write_atomic(output, text)
    else:
        click.echo(text, nl=False)
    sys.exit(EXIT_OK)


def _numbers(text: str, what: str) -> List[float]:
    try:
        return [float(Fraction(v.strip())) for v in text.split(",") if v.strip()]
    except (ValueError, ZeroDivisionError):
        raise click.BadParameter(f"{text!r} is not a comma-separated list of numbers", param_hint=what)


def _generated_module(path: str, model_name, tests, params, timeout, report_path, target: str):
    """(model, FlatMaps, module text) of the flat output the tests find (or ``report_path`` holds);
    a model that is not flat or has no parameterization is a one-line error, exit 1."""
    from .checks.options import CheckOptions
    from .explain import select_entries
    from .export import ExportError, flat_maps, generate_module
    selected = list(TEST_NAMES) if "all" in tests else [t for t in TEST_NAMES if t in tests]
    overrides = _overrides((), params)
    options = CheckOptions()
    if report_path:
        from .diff import ReportError, load_report
        try:
            models, _ = _load_all([path])
            report = load_report(report_path)
        except (InputError, ReportError) as exc:
            click.echo(f"error: {exc}", err=True)
            sys.exit(EXIT_USAGE)
    else:
        models, report = _report_of_models([path], selected, overrides, options, timeout)
    models = [m for m in models if model_name in (None, m.name)]
    entries = select_entries(report, models[0].name if models else model_name) if models else []
    if not entries:
        click.echo(f"error: {path}: no model{' ' + model_name if model_name else ''} with results", err=True)
        sys.exit(EXIT_USAGE)
    entry = entries[0]
    expected = entry.get("expect_certificate") or {}
    if entry["verdict"] != "flat" and expected.get("verdict") == "flat" and expected.get("flat_output"):
        click.echo(f"note: {entry['name']}: verdict {entry['verdict']}; using the model's expected flat output "
                   f"{', '.join(expected['flat_output'])}, which passes the certificate", err=True)
        entry = dict(entry, verdict="flat", flat_output=expected["flat_output"])
    if entry["verdict"] != "flat" or not entry.get("flat_output"):
        click.echo(f"error: {entry['name']}: verdict {entry['verdict']}, no certified flat output "
                   f"(tests: {', '.join(sorted(entry['tests']))}); nothing to export", err=True)
        sys.exit(EXIT_FINDINGS)
    values = {k: float(v[0]) for k, v in overrides.items()}
    import sympy
    point = dict(models[0].default_point())
    point.update({k: sympy.Rational(v) for k, v in entry["point"].items()})
    point.update({k: v[0] for k, v in overrides.items()})
    try:
        maps = flat_maps(models[0], entry["flat_output"], options.oracle(), options.certificate_max_order, values,
                         point)
    except ExportError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(EXIT_FINDINGS)
    return models[0], maps, generate_module(maps, target)


_FLAT_TESTS = ("derived", "reduction", "smith")
_flat_source_options = [
    click.option("--model", "model_name", default=None, metavar="NAME", help="The model of this name (a folder or "
                 "file with several)."),
    click.option("--test", "tests", multiple=True, type=click.Choice(list(TEST_NAMES) + ["all"]),
                 default=_FLAT_TESTS, show_default=True, help="Tests that may find the flat output (repeatable)."),
    click.option("--param", "params", multiple=True, metavar="NAME=VALUE",
                 help="A parameter value (the default of `params` in the generated maps)."),
    click.option("--timeout", type=click.FloatRange(min=0, min_open=True), default=None,
                 help="Wall-clock limit per test in seconds."),
    click.option("--report", "report_path", type=click.Path(dir_okay=False), default=None,
                 help="Take the flat output from this JSON report instead of running the tests."),
]


def _flat_source(func):
    for option in reversed(_flat_source_options):
        func = option(func)
    return func


@main.command()
@click.argument("path", type=click.Path())
@click.option("--to", "target", type=click.Choice(["python-control", "python"]), default="python-control",
              show_default=True, help="python-control: also a control.flatsys.FlatSystem; python: numpy only.")
@click.option("-o", "--output", type=click.Path(dir_okay=False), help="Write the module here (default stdout).")
@_flat_source
def export(path, target, output, model_name, tests, params, timeout, report_path):
    """Write the flat maps (forward, reverse, state update, self-test) as a Python module."""
    _, _, text = _generated_module(path, model_name, tests, params, timeout, report_path, target)
    if output:
        write_atomic(output, text)
    else:
        click.echo(text, nl=False)
    sys.exit(EXIT_OK)


@main.command()
@click.argument("path", type=click.Path())
@click.option("--from", "x0", required=True, metavar="X0", help="Start state, comma-separated (missing trailing "
              "states are 0).")
@click.option("--to", "xf", required=True, metavar="XF", help="End state, comma-separated (missing trailing states "
              "are 0).")
@click.option("--time", "T", required=True, type=click.FloatRange(min=0, min_open=True), help="Duration.")
@click.option("--inputs-at-ends", "ends", default=None, metavar="U0,UF",
              help="Inputs at the start and the end (2m numbers, or m for both); default 0 (rest to rest).")
@click.option("--plot", "plot_path", type=click.Path(dir_okay=False), default=None, help="Figure of the plan (PNG).")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None, help="The plan as JSON samples.")
@_flat_source
def plan(path, x0, xf, T, ends, plot_path, output, model_name, tests, params, timeout, report_path):
    """Plan a motion from X0 to XF in time T by polynomials in the flat output, then simulate it."""
    try:
        from . import plan as planner
    except ImportError as exc:
        click.echo(f"error: flatcli plan needs the plan extra (pip install 'flatcli[plan]'): {exc}", err=True)
        sys.exit(EXIT_USAGE)
    _, maps, text = _generated_module(path, model_name, tests, params, timeout, report_path, "python")
    n, m = len(maps.states), len(maps.inputs)
    start, end = _numbers(x0, "--from"), _numbers(xf, "--to")
    if len(start) > n or len(end) > n:
        raise click.BadParameter(f"at most {n} states ({', '.join(s.name for s in maps.states)})")
    inputs = _numbers(ends, "--inputs-at-ends") if ends else [0.0] * m
    if len(inputs) == m:
        inputs = inputs * 2
    if len(inputs) != 2 * m:
        raise click.BadParameter(f"{m} or {2 * m} numbers expected", param_hint="--inputs-at-ends")
    mod = planner.load_generated(text)
    start += [0.0] * (n - len(start))
    end += [0.0] * (n - len(end))
    try:
        result = planner.make_plan(mod, start, end, T, inputs[:m], inputs[m:])
    except planner.PlanError as exc:
        click.echo(f"error: {maps.name}: {exc}", err=True)
        sys.exit(EXIT_FINDINGS)
    data = planner.plan_json(mod, result, T)
    if output:
        import json
        write_atomic(output, json.dumps(data, sort_keys=True, indent=1) + "\n")
    if plot_path:
        planner.plot_plan(mod, result, plot_path)
    click.echo(f"{maps.name}: flat output {', '.join(mod.FLAT_OUTPUT)}; planned {T:g} s from "
               f"{_pairs(mod.STATES, start)} to {_pairs(mod.STATES, end)}; simulated end-state error "
               f"{result.end_error:.3g} (relative)")
    sys.exit(EXIT_OK)


def _pairs(names, values) -> str:
    return "(" + ", ".join(f"{k}={v:g}" for k, v in zip(names, values)) + ")"


@main.command()
@click.argument("paths", nargs=-1, required=True, type=click.Path())
@click.option("--equations", is_flag=True, help="Show every model's equations (mechanics models always show theirs).")
def validate(paths, equations):
    """Check model files against format v1 only (no analysis).  The equations a `mechanics:`
    block derives are shown (and its momenta form, when it has one); --equations shows every
    model's."""
    models, errors = _load_reporting(paths)
    for m in models:
        click.echo(f"{m.path}: ok ({m.name}, {m.kind})")
        for form in [m] + ([m.reduced] if m.reduced is not None else []):
            if equations or form.form:
                if form.form:
                    click.echo(f"  {form.form}:")
                for line in form.equation_lines():
                    click.echo(f"    {line}")
    sys.exit(EXIT_MODEL if errors else EXIT_OK)


@main.command()
@click.argument("old", type=click.Path())
@click.argument("new", type=click.Path())
@click.option("--format", "fmt", type=click.Choice(["table", "json", "markdown"]), default="table", show_default=True,
              help="table (full width, folded; 200 columns when stdout is not a terminal), json, or markdown "
                   "(a pull-request comment).")
@click.option("--fail-on", type=click.Choice(["regression", "change", "never"]), default="regression",
              show_default=True, help="Exit 1 on a regression, on any difference (results or inputs), or never.")
def diff(old, new, fmt, fail_on):
    """Compare two JSON reports (keyed by model, point, test, family; timing ignored)."""
    from . import diff as d
    try:
        a, b = d.load_report(old), d.load_report(new)
    except d.ReportError as exc:
        click.echo(f"error: {exc}", err=True)
        sys.exit(EXIT_USAGE)
    result = d.diff_reports(a, b)
    if fmt == "json":
        click.echo(d.render_json(result), nl=False)
    elif fmt == "markdown":
        click.echo(d.render_markdown(result), nl=False)
    else:
        from rich.console import Console
        from .report.table import diff_table
        if not result.has_changes:
            click.echo("No changes.")
        else:
            Console(file=sys.stdout, width=None if sys.stdout.isatty() else DIFF_WIDTH).print(
                diff_table(d.TABLE_COLUMNS, d.table_rows(result)))
    sys.exit(d.exit_code(result, fail_on))


if __name__ == "__main__":  # pragma: no cover
    main()
