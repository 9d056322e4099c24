"""Command-line interface: the only module that prints or exits.

Each command parses its options and calls its body in :mod:`flatcli.commands` once,
with a :class:`_ClickUi` to write through (stdout, stderr, files, the progress of a
batch); a :class:`flatcli.commands.CommandError` is said here and ends the command.

Exit codes: 0 ran and matched expectations, 1 findings (an ``expect``
mismatch or contradiction, an inconsistent model, a diff regression),
2 usage error, 3 model error (a file failed to load; the others still ran).
"""
from __future__ import annotations

import os
import sys
import time
from fractions import Fraction
from typing import Callable, Dict, List, Optional, Sequence

import click
import sympy

from . import __version__
from .cache import write_atomic, write_atomic_stream
from .commands import (EXIT_FINDINGS, EXIT_MODEL, EXIT_OK, EXIT_USAGE, MAX_JOBS_DEFAULT, CommandError,
                       OptionError)
from .model import TEST_NAMES
from .report import formats

__all__ = ["EXIT_FINDINGS", "EXIT_MODEL", "EXIT_OK", "EXIT_USAGE", "main"]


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


class _ClickUi:
    """The :class:`flatcli.commands.Ui` of the commands: click's stdout and stderr, rich for a
    terminal format, atomic files; ``progress`` is the ``--progress`` mode of ``check``."""

    def __init__(self, progress: str = "none"):
        self.mode = progress

    def note(self, line: str) -> None:
        """Write a note line to stderr."""
        click.echo(line, err=True)

    def out(self, line: str) -> None:
        """Write a line to stdout."""
        click.echo(line)

    def write(self, renderer, document, output: Optional[str] = None) -> None:
        """Render ``document``: printed by rich on a terminal renderer, else streamed to ``output``
        (atomic) or to stdout.
        """
        rendered = renderer.render(document)
        if renderer.terminal:
            from rich.console import Console
            Console(file=sys.stdout, width=None if sys.stdout.isatty() else renderer.width).print(rendered)
        elif output:
            def produce(write):
                for piece in rendered:
                    write(piece)
            write_atomic_stream(output, produce)
        else:
            for piece in rendered:
                click.echo(piece, nl=False)

    def write_text(self, text: str, output: Optional[str] = None) -> None:
        """Write ``text`` to ``output`` (atomic) or to stdout as it is."""
        if output:
            write_atomic(output, text)
        else:
            click.echo(text, nl=False)

    def progress(self, total: int, per_model: Dict[tuple, int]):
        """The progress display of a batch of ``total`` jobs, in this UI's mode."""
        return _progress(total, per_model, self.mode)


def _run(body: Callable[..., int], *args, **kwargs) -> None:
    """Call a command body and exit with its code; its :class:`CommandError` is one ``error:``
    line (and that exit code), its :class:`OptionError` a usage error."""
    try:
        code = body(*args, **kwargs)
    except CommandError as exc:
        if str(exc):
            click.echo(f"error: {exc}", err=True)
        sys.exit(exc.code)
    except OptionError as exc:
        raise click.BadParameter(str(exc), param_hint=exc.param_hint) from None
    sys.exit(code)


def _selected(tests: Sequence[str]) -> List[str]:
    """The tests of ``--test`` values in :data:`flatcli.model.TEST_NAMES` order (``all``: every test)."""
    return list(TEST_NAMES) if "all" in tests else [t for t in TEST_NAMES if t in tests]


def _numbers(text: str, what: str) -> List[float]:
    """A comma-separated list of numbers (exact rationals read, as floats)."""
    try:
        return [float(Fraction(v.strip())) for v in text.split(",") if v.strip()]
    except (ValueError, ZeroDivisionError):
        raise click.BadParameter(f"{text!r} is not a comma-separated list of numbers", param_hint=what)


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
@click.option("--format", "fmt", type=click.Choice(formats("report")), default=formats("report")[0],
              show_default=True,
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
    from .checks.options import CheckOptions
    from .commands.check import CheckRun, check as check_body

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
    run = CheckRun(paths=paths, selected=_selected(tests), fmt=fmt, output=output, overrides=overrides,
                   options=CheckOptions(seed=seed, points=points, smith_max_order=smith_max_order),
                   n_jobs=n_jobs or _cpu_count(), timeout=timeout, memory_mb=memory_mb, backend=backend,
                   scheduler=scheduler, cache_dir=cache_dir, resume=resume, timing=timing, quiet=quiet,
                   max_jobs=max_jobs, auto_candidates=auto_candidates)
    _run(check_body, run, _ClickUi("none" if quiet else progress))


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
        """Nothing (no progress shown)."""
        pass

    def close(self):
        """Nothing (no progress shown)."""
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
        """Advance the bar by one job and show its model and test."""
        what = f"{job.test}/{job.family}" if job.family else job.test
        self.bar.update(self.task, advance=1, description=f"{job.model.name} {what}")

    def close(self):
        """Stop the bar."""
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
        """Count a finished job; a line on stderr when the last job of its model is done."""
        with self.lock:
            self.done += 1
            key = (job.model.path, job.model.name)
            self.left[key] -= 1
            if self.left[key] == 0:
                click.echo(f"{self._status()} {job.model.name}: done", err=True)

    def close(self):
        """Stop the heartbeat thread and wait for it."""
        self.stop.set()
        self.thread.join()


@main.command()
@click.argument("path", type=click.Path())
@click.option("--model", "model_name", default=None, metavar="NAME", help="Only the model of this name.")
@click.option("--point", "points_", multiple=True, metavar="K=V",
              help="Only this parameter point (repeatable; with a model file the tests run there).")
@click.option("--format", "fmt", type=click.Choice(formats("explain")), default=formats("explain")[0],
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
    from .commands.explain import explain as explain_body
    point = {}
    for item in points_:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise click.BadParameter(f"{item!r} is not K=V", param_hint="--point")
        point[name.strip()] = value.strip()
    overrides = None if path.endswith(".json") else _overrides((), [f"{k}={v}" for k, v in point.items()])
    _run(explain_body, path, model_name, point, fmt, _selected(tests), overrides, timeout, seed, output, _ClickUi())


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
    from .commands.export import export as export_body
    _run(export_body, path, target, output, model_name, _selected(tests), _overrides((), params), timeout,
         report_path, _ClickUi())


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
        from .commands.plan import plan as plan_body
    except ImportError as exc:
        click.echo(f"error: flatcli plan needs the plan extra (pip install 'flatcli[plan]'): {exc}", err=True)
        sys.exit(EXIT_USAGE)
    overrides = _overrides((), params)
    start, end = _numbers(x0, "--from"), _numbers(xf, "--to")
    inputs = _numbers(ends, "--inputs-at-ends") if ends else None
    _run(plan_body, path, start, end, T, inputs, plot_path, output, model_name, _selected(tests), overrides,
         timeout, report_path, _ClickUi())


@main.command()
@click.argument("paths", nargs=-1, required=True, type=click.Path())
@click.option("--equations", is_flag=True, help="Show every model's equations (mechanics models always show theirs).")
def validate(paths, equations):
    """Check model files against format v1 only (no analysis).  The equations a `mechanics:`
    block derives are shown (and its momenta form, when it has one); --equations shows every
    model's."""
    from .commands.validate import validate as validate_body
    _run(validate_body, paths, equations, _ClickUi())


@main.command()
@click.argument("old", type=click.Path())
@click.argument("new", type=click.Path())
@click.option("--format", "fmt", type=click.Choice(formats("diff")), default=formats("diff")[0],
              show_default=True,
              help="table (full width, folded; 200 columns when stdout is not a terminal), json, or markdown "
                   "(a pull-request comment).")
@click.option("--fail-on", type=click.Choice(["regression", "change", "never"]), default="regression",
              show_default=True, help="Exit 1 on a regression, on any difference (results or inputs), or never.")
def diff(old, new, fmt, fail_on):
    """Compare two JSON reports (keyed by model, point, test, family; timing ignored)."""
    from .commands.diff import diff as diff_body
    _run(diff_body, old, new, fmt, fail_on, _ClickUi())


if __name__ == "__main__":  # pragma: no cover
    main()
