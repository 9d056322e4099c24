"""Job list and execution: one job per (model, grid point, test, candidate family).

DESIGN §5.  Jobs are built in a deterministic order (sorted paths, sorted
points, test order of ``TEST_NAMES``, candidate families in file order) and
run in-process (``jobs=1``), in joblib (loky) worker processes, or on a Dask
cluster through joblib's dask backend.  The reduction test (Rathinam-Sluis
1995 §3) treats each ``candidates:`` family independently, so each family is
its own job; :func:`collect` merges them back into one test result per
(model, point, test), so the report does not depend on how jobs were cut
or scheduled.

Limits a runaway symbolic computation cannot escape:

* ``timeout``: a job with a timeout runs in a forked child process, which its
  parent kills once the timeout has passed (a thread cannot stop sympy).  A little
  before that, at the soft deadline (:func:`flatcli.kernel.deadline.soft_deadline`),
  the kernel's next safe point raises :class:`~flatcli.kernel.deadline.TimeBudgetReached`
  (no signal, no asynchronous exception: a flag compared with the clock where the
  kernel's loops call :func:`flatcli.kernel.deadline.check`), and the job ends
  ``inconclusive`` naming the bound and the phase the test had reached instead of a
  bare ``timeout``.  A ``flat`` verdict reached in time is sent to the parent before
  its parameterization is attempted, so a job stopped during that evidence-only step
  keeps its verdict.
* ``memory_mb``: ``RLIMIT_AS`` of that child is set to its size at job start
  plus ``memory_mb`` MiB; the ``MemoryError`` becomes verdict ``error`` whose
  reason and ``assumptions.limit`` name the limit.  The limit never applies to
  the process that collects the results, and a job that dies of it (a C
  extension may abort where Python would raise) takes only itself down.

A child that dies without answering is reported as ``error``.  Where ``fork``
is missing (not POSIX) the limits are not enforced.

Besides the tests, a model whose ``expect`` block names a flat output has one
job per grid point (test :data:`~flatcli.result.EXPECT_JOB`) that
certifies it (:func:`flatcli.checks.combined.certify_expected`).

No printing here: progress is reported through the ``progress`` callback.
"""
from __future__ import annotations

import _thread
import contextlib
import dataclasses
import importlib
import itertools
import os
import pickle
import signal
import threading
import time
import traceback
from dataclasses import dataclass, replace
from fractions import Fraction
from typing import Callable, Dict, Iterable, Iterator, List, Mapping, Optional, Sequence, Tuple

import sympy

from .childproc import fork_and_read
from .checks import available_tests, run_check
from .checks.combined import EXPECT_JOB, certify_expected, expect_applies
from .kernel import deadline
from .kernel.deadline import TimeBudgetReached, soft_deadline
from .checks.options import CheckOptions
from .checks.parameterization import PARAMETERIZATION_CUT
from .model import TEST_NAMES, Model
from .result import CheckResult, point_value
from .schedule import longest_first, model_point_tasks, run_task

Point = Tuple[Tuple[str, sympy.Rational], ...]
BACKENDS = ("loky", "dask")
class BatchInterrupted(Exception):
    """The batch stopped early (Ctrl-C, a worker process that died, a lost
    cluster).  ``results`` holds the finished jobs (``None`` for the others)."""

    def __init__(self, reason: str, results: List[Optional[Dict]]):
        super().__init__(reason)
        self.reason = reason
        self.results = results


class BackendError(Exception):
    """The backend cannot start (e.g. no Dask scheduler at the address); one line."""


@dataclass(frozen=True)
class Limits:
    """Per-job limits: wall-clock seconds and address-space MiB (None: unlimited)."""
    timeout: Optional[float] = None
    memory_mb: Optional[int] = None

    @property
    def active(self) -> bool:
        """Whether a timeout or a memory limit is set."""
        return bool(self.timeout) or bool(self.memory_mb)


@dataclass(frozen=True)
class Job:
    """One unit of work.  ``family`` names the candidate family of a reduction
    job (the model's other families are left out when it runs), else ``""``;
    ``entry``/``entry_size`` let results be merged as they arrive
    (:class:`flatcli.report.spool.EntryCollector`)."""
    index: int
    model: Model
    point: Point
    test: str
    family: str = ""
    entry: int = 0          # the (model, point) of the job, numbered in report order
    entry_size: int = 1     # jobs of that (model, point) in this run

    @property
    def point_strings(self) -> Tuple[Tuple[str, str], ...]:
        """The grid point as (parameter, value string) pairs."""
        return tuple((k, point_value(v)) for k, v in self.point)

    @property
    def key(self) -> Tuple[str, str, Tuple[Tuple[str, str], ...], str, str]:
        """The key of the job: (model path, model name, point, test, family)."""
        return (self.model.path, self.model.name, self.point_strings, self.test, self.family)

    @property
    def unit_key(self) -> Tuple[str, str, Tuple[Tuple[str, str], ...], str]:
        """The (model, point, test) this job contributes to."""
        return self.key[:4]

    def job_model(self) -> Model:
        """The model this job analyses: parameters of the point substituted, one family only."""
        model = self.model
        if self.family:
            model = replace(model, candidates=tuple(c for c in model.candidates if c.name == self.family))
        return model.substitute(point_values(self.model, self.point))


def point_key(point: Point) -> Tuple:
    """Sort key of a grid point: names, then values as exact rationals (a=-4 before a=-1)."""
    return tuple((k, Fraction(int(sympy.Rational(v).p), int(sympy.Rational(v).q))) for k, v in point)


def _grid(model: Model, overrides: Mapping[str, Sequence[sympy.Rational]] = ()) -> List[Tuple[str, Tuple]]:
    """The swept parameters of ``model`` (its ``sweep``, replaced by command-line
    overrides of its parameters) by name, each with its values in numeric order."""
    grid = {name: tuple(values) for name, values in model.sweep}
    for name, values in dict(overrides).items():
        if any(p.name == name for p in model.parameters):
            grid[name] = tuple(sorted(set(values)))
    return [(name, tuple(sorted(grid[name], key=_fraction))) for name in sorted(grid)]


def _fraction(v) -> Fraction:
    v = sympy.Rational(v)
    return Fraction(int(v.p), int(v.q))


def iter_grid_points(model: Model, overrides: Mapping[str, Sequence[sympy.Rational]] = ()) -> Iterator[Point]:
    """The points of :func:`grid_points`, one at a time (a sweep of 10^6 points is
    never held in memory): the product of the sorted values of the sorted names
    is already in :func:`point_key` order."""
    dims = _grid(model, overrides)
    if not dims:
        yield ()
        return
    names = [name for name, _ in dims]
    for combo in itertools.product(*(values for _, values in dims)):
        yield tuple(zip(names, combo))


def grid_points(model: Model, overrides: Mapping[str, Sequence[sympy.Rational]] = ()) -> List[Point]:
    """Cartesian product of the model's ``sweep`` with command-line overrides,
    sorted numerically (:func:`point_key`).

    A model without sweep has the single empty point (file values are used).
    Overrides must name parameters of the model (:func:`check_overrides`).
    """
    return list(iter_grid_points(model, overrides))


def check_overrides(models: Sequence[Model], overrides: Mapping[str, Sequence]) -> Optional[str]:
    """A one-line message when an overridden name is a parameter of no model
    (naming the model and its parameters, or the first few models); None when
    every name is declared by some model (models without it keep their points)."""
    ordered = sorted(models, key=lambda m: (m.path, m.name))
    declared = {p.name for m in ordered for p in m.parameters}
    missing = sorted(n for n in overrides if n not in declared)
    if not missing or not ordered:
        return None

    def params(m: Model) -> str:
        return ", ".join(sorted(p.name for p in m.parameters)) or "none"

    what = ", ".join(missing)
    if len(ordered) == 1:
        m = ordered[0]
        return f"model {m.name} ({m.path}) has no parameter {what} (its parameters: {params(m)})"
    shown = "; ".join(f"{m.name}: {params(m)}" for m in ordered[:5]) + ("; ..." if len(ordered) > 5 else "")
    return f"no model has a parameter {what} (parameters of the models: {shown})"


def job_families(model: Model, test: str) -> Sequence[str]:
    """The family of each job of ``test`` on ``model`` at one point (``""``: one job)."""
    if test == "reduction" and model.candidates:
        return [c.name for c in model.candidates]
    return [""]


def _point_jobs(model: Model, point: Point, tests: Sequence[str]) -> List[Tuple[str, str]]:
    """(test, family) of the jobs of one model point, in job order."""
    out = [(test, family) for test in TEST_NAMES if test in tests for family in job_families(model, test)]
    if model.expect.flat_output and expect_applies(model.expect, {k: point_value(v) for k, v in point}):
        out.append((EXPECT_JOB, ""))
    return out


def iter_jobs(models: Sequence[Model], tests: Sequence[str],
              overrides: Mapping[str, Sequence[sympy.Rational]] = ()) -> Iterator[Job]:
    """The jobs of :func:`build_jobs`, built one at a time.  ``Job.entry`` numbers
    the (model, point) of the job in report order; ``Job.entry_size`` is the
    number of jobs of that entry."""
    index = entry = 0
    for model in sorted(models, key=lambda m: (m.path, m.name)):
        for point in iter_grid_points(model, overrides):
            cut = _point_jobs(model, point, tests)
            for test, family in cut:
                yield Job(index, model, point, test, family, entry, len(cut))
                index += 1
            entry += 1 if cut else 0


def build_jobs(models: Sequence[Model], tests: Sequence[str],
               overrides: Mapping[str, Sequence[sympy.Rational]] = ()) -> List[Job]:
    """Jobs in a deterministic order: models by (path, name), points sorted,
    tests in ``TEST_NAMES`` order, candidate families in file order, then the
    certificate of an expected flat output (where ``expect.when`` holds)."""
    return list(iter_jobs(models, tests, overrides))


def model_job_count(model: Model, tests: Sequence[str],
                    overrides: Mapping[str, Sequence[sympy.Rational]] = ()) -> int:
    """Number of jobs :func:`iter_jobs` gives ``model``, counted without building them."""
    dims = dict(_grid(model, overrides))
    points = 1
    for values in dims.values():
        points *= len(values)
    total = points * sum(len(job_families(model, t)) for t in TEST_NAMES if t in tests)
    if model.expect.flat_output:        # one certificate per point where ``expect.when`` holds
        matching = 1
        for name, values in dims.items():
            if name in model.expect.when:
                want = Fraction(str(model.expect.when[name]))
                matching *= sum(1 for v in values if Fraction(point_value(v)) == want)
            else:
                matching *= len(values)
        if all(name in dims for name in model.expect.when):
            total += matching
    return total


def count_jobs(models: Sequence[Model], tests: Sequence[str],
               overrides: Mapping[str, Sequence[sympy.Rational]] = ()) -> int:
    """Number of jobs of the batch (:func:`model_job_count` summed): stated before a run."""
    return sum(model_job_count(m, tests, overrides) for m in models)


def point_values(model: Model, point: Point) -> Dict[str, sympy.Rational]:
    """Parameter values of a grid point: the file's values, overridden by the point's."""
    values = dict(model.default_point())
    values.update(dict(point))
    return values


# --------------------------------------------------------------------------
# running one job

def _address_space() -> int:
    """Current virtual size of this process in bytes (Linux /proc; 0 elsewhere)."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


@dataclass(frozen=True)
class _MemoryLimit:
    old: Tuple[int, int]     # the RLIMIT_AS before the job
    limit: int               # bytes
    peak_at_start: int       # VmPeak when the limit was set (bytes)


def _peak_address_space() -> int:
    """VmPeak of this process in bytes (Linux /proc; 0 elsewhere)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmPeak:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    return 0


def _limit_memory(memory_mb: Optional[int]) -> Optional[_MemoryLimit]:
    """Lower RLIMIT_AS to the current size + ``memory_mb`` MiB; return what to restore."""
    if not memory_mb:
        return None
    try:
        import resource
    except ImportError:  # pragma: no cover - not POSIX
        return None
    old = resource.getrlimit(resource.RLIMIT_AS)
    limit = _address_space() + int(memory_mb) * 2 ** 20
    if old[1] != resource.RLIM_INFINITY:
        limit = min(limit, old[1])
    peak = _peak_address_space()
    resource.setrlimit(resource.RLIMIT_AS, (limit, old[1]))
    return _MemoryLimit(old, limit, peak)


def _at_memory_limit(mem: _MemoryLimit) -> bool:
    """Whether the job ran into its address-space limit.

    Called while the failed computation is still referenced by the traceback.
    Either 1 MiB (an obmalloc arena) cannot be allocated any more, or the
    peak size grew during the job to within 2 MiB of the limit (an allocation
    failed there; sympy or a C extension then raised something else than
    MemoryError, e.g. SystemError).
    """
    try:
        bytearray(1 << 20)
    except MemoryError:
        return True
    peak = _peak_address_space()
    return peak > mem.peak_at_start and peak >= mem.limit - 2 * 2 ** 20


def _restore_memory(mem: Optional[_MemoryLimit]) -> None:
    if mem is not None:
        import resource
        resource.setrlimit(resource.RLIMIT_AS, mem.old)


def timeout_result(test: str, timeout: float) -> CheckResult:
    """The result of a job stopped by the wall-clock limit (verdict ``timeout``, the limit named)."""
    return CheckResult(test, "timeout", reason=f"wall-clock limit of {timeout:g} s reached (--timeout)",
                       assumptions={"limit": {"timeout_seconds": timeout}})


def budget_result(test: str, timeout: float, phase: str) -> CheckResult:
    """``inconclusive``: the soft deadline of a job with ``--timeout`` passed before the test decided."""
    soft = round(soft_deadline(timeout), 3)
    where = f" in {phase}" if phase else ""
    return CheckResult(test, "inconclusive",
                       reason=f"stopped by the job's time budget{where}: {soft:g} s of the --timeout of "
                              f"{timeout:g} s had passed and no verdict was reached",
                       assumptions={"limit": {"timeout_seconds": timeout},
                                    "time_budget": {"soft_deadline_seconds": soft, "phase": phase}})


def memory_result(test: str, memory_mb: int) -> CheckResult:
    """The result of a job stopped by the memory limit (verdict ``error``, the limit named)."""
    return CheckResult(test, "error", reason=f"memory limit of {memory_mb} MiB reached (--memory)",
                       assumptions={"limit": {"memory_mb": memory_mb}})


def _run_here(job: Job, options: CheckOptions, limits: Limits,
              provisional: Optional[Callable[[Dict], None]] = None,
              stopped: Optional[Callable[[Dict], None]] = None) -> Dict:
    """Run one check in this process with its memory limit; never raises.

    ``provisional`` (the forked path) receives a ``flat`` result before its
    parameterization is attempted (:func:`_check`); ``stopped`` (the forked path)
    receives the result of a job stopped at its soft deadline while the stopped
    test's frames are still alive (:func:`_check_reporting_errors`).
    """
    start = time.perf_counter()
    mem = [None]
    try:
        result = _check_reporting_errors(job, options, limits, mem, provisional, start, stopped)
    finally:
        _restore_memory(mem[0])
    return {"index": job.index, "result": result.to_dict(), "seconds": time.perf_counter() - start}


def _check(job: Job, model: Model, options: CheckOptions, provisional, start: float) -> CheckResult:
    """The job's result: a test (its ``check`` and then, for ``flat``, the
    parameterization, as :func:`flatcli.checks.get_check` does) or the
    certificate of the expected flat output."""
    if job.test == EXPECT_JOB:
        return certify_expected(model, options)
    if provisional is None:
        return run_check(job.test, model, options)
    sent: List[CheckResult] = []

    def send_provisional(result: CheckResult) -> None:
        if result.verdict == "flat" and result.flat_output and "parameterization" not in result.evidence:
            cut = replace(result, evidence={**result.evidence, "parameterization": {
                "found": False, "reason": PARAMETERIZATION_CUT}})
            sent.append(cut)
            provisional({"index": job.index, "result": cut.to_dict(), "seconds": time.perf_counter() - start})
    try:
        return run_check(job.test, model, options, send_provisional)
    except TimeBudgetReached:
        if sent:                 # the verdict was reached in time; only its evidence is cut short
            return sent[-1]
        raise


def _check_reporting_errors(job: Job, options: CheckOptions, limits: Limits, mem: List,
                            provisional=None, start: float = 0.0, stopped=None) -> CheckResult:
    """The check's result, or an ``error`` result for an exception (``mem[0]``:
    the memory limit to restore, set here).

    A job stopped at its soft deadline hands its result to ``stopped`` inside the
    ``except`` clause: the traceback still holds the stopped test's frames, whose
    freeing (caches of millions of objects) can outlast the margin to the hard
    timeout; the forked child sends the result and exits without freeing them."""
    try:
        model = job.job_model()
        mem[0] = _limit_memory(limits.memory_mb)
        return _check(job, model, options, provisional, start)
    except TimeBudgetReached as exc:
        deadline.disarm()
        result = budget_result(job.test, limits.timeout, exc.phase)
        if stopped is not None:
            stopped({"index": job.index, "result": result.to_dict(), "seconds": time.perf_counter() - start})
        return result
    except MemoryError:
        _restore_memory(mem[0])
        mem[0] = None
        return (memory_result(job.test, limits.memory_mb) if limits.memory_mb else
                CheckResult(job.test, "error", reason="out of memory"))
    except RecursionError:
        return CheckResult(job.test, "error", reason="recursion limit reached in the symbolic computation")
    except Exception as exc:  # a check must never take the batch down: report it as `error`
        tb = traceback.extract_tb(exc.__traceback__)[-1]
        where = f"{tb.filename.rsplit('/', 1)[-1]}:{tb.lineno}"
        what = f"{type(exc).__name__}: {exc}".splitlines()[0][:200]
        if mem[0] is not None and _at_memory_limit(mem[0]):
            # a MemoryError swallowed by sympy/mpmath, or a failed allocation in C, came back as another error
            result = memory_result(job.test, limits.memory_mb)
            return dataclasses.replace(result, reason=result.reason + f"; the computation then failed with {what} "
                                                                      f"({where})")
        return CheckResult(job.test, "error", reason=f"internal error {what} ({where})")


def _import_checks() -> None:
    """Import every check module (once per process), so that forked children inherit them; and the
    sympy modules that ``sympy.simplify`` (sympy.physics.units) and ``sympy.integrate``
    (manualintegrate) import at their first call, 0.2 CPU s that every flat job's display and
    parameterization (derived and Smith tests) would otherwise pay again in its child."""
    for module in sorted(set(available_tests().values())):
        importlib.import_module(f"flatcli.checks.{module}")
    for module in ("sympy.physics.units", "sympy.integrals.manualintegrate"):
        importlib.import_module(module)


def _send(fh, message) -> None:
    """One length-prefixed pickled message on the child's pipe."""
    data = pickle.dumps(message)
    fh.write(len(data).to_bytes(8, "big") + data)
    fh.flush()


def _child(job: Job, options: CheckOptions, limits: Limits, wfd: int) -> None:
    """Body of the forked job process: never returns."""
    code = 0
    try:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)   # the parent's handler (_sigterm_raises) is not ours
        with os.fdopen(wfd, "wb") as fh:
            def provisional(r):
                try:
                    _send(fh, ("provisional", r))
                except (MemoryError, OSError):
                    pass
            def stopped(r):            # answer now and leave without unwinding the stopped test
                _send(fh, ("final", r))
                os._exit(0)
            deadline.arm(soft_deadline(limits.timeout) if limits.timeout else None)
            final = _run_here(job, options, limits, provisional, stopped)
            deadline.disarm()
            _send(fh, ("final", final))
    except BaseException:
        code = 1
    finally:
        os._exit(code)


def _messages(data: bytes) -> List[Tuple[str, Dict]]:
    """The complete messages of the bytes read from a child's pipe."""
    out, pos = [], 0
    while pos + 8 <= len(data):
        n = int.from_bytes(data[pos:pos + 8], "big")
        if pos + 8 + n > len(data):
            break
        out.append(pickle.loads(data[pos + 8:pos + 8 + n]))
        pos += 8 + n
    return out


def _run_forked(job: Job, options: CheckOptions, limits: Limits) -> Dict:
    """Run the job in a forked child; kill it when its timeout has passed.

    The child sends its result through a pipe (a provisional ``flat`` result
    first, see :func:`_check`); a child killed at the deadline gives verdict
    ``timeout``, or its provisional result.
    """
    _import_checks()
    start = time.perf_counter()
    deadline = None if not limits.timeout else time.monotonic() + limits.timeout
    data, killed, status = fork_and_read(lambda wfd: _child(job, options, limits, wfd), deadline)
    messages = _messages(data)
    if messages and (messages[-1][0] == "final" or killed):
        r = messages[-1][1]
        return {**r, "seconds": time.perf_counter() - start} if killed else r
    if killed:
        result = timeout_result(job.test, limits.timeout)
    else:
        how = (f"signal {os.WTERMSIG(status)}" if os.WIFSIGNALED(status) else f"exit code {os.WEXITSTATUS(status)}")
        limit = f" (memory limit {limits.memory_mb} MiB)" if limits.memory_mb else ""
        result = CheckResult(job.test, "error", reason=f"the job process died with {how}{limit}",
                             assumptions={"limit": {"memory_mb": limits.memory_mb}} if limits.memory_mb else {})
    return {"index": job.index, "result": result.to_dict(), "seconds": time.perf_counter() - start}


def run_job(job: Job, options: CheckOptions, limits: Optional[Limits] = None) -> Dict:
    """Run one check with its limits; always returns ``{"index", "result", "seconds"}``.

    A job with a limit runs in a forked child process (module docstring)."""
    limits = limits or Limits()
    if hasattr(os, "fork") and limits.active:
        return _run_forked(job, options, limits)
    return _run_here(job, options, limits)


# --------------------------------------------------------------------------
# running a batch


def have_joblib() -> bool:
    """Whether joblib can be imported (parallel jobs)."""
    import importlib.util
    return importlib.util.find_spec("joblib") is not None


def _parallel(backend: str, n_jobs: int, scheduler: Optional[str]):
    """(context manager, joblib.Parallel, the Dask client or None) for a backend."""
    from joblib import Parallel
    if backend == "loky":
        # one job per task: symbolic jobs differ in length by orders of magnitude, and
        # joblib's automatic batching would queue short jobs behind a long one
        return contextlib.nullcontext(), Parallel(n_jobs=n_jobs, backend="loky", return_as="generator_unordered",
                                                  batch_size=1), None
    if backend != "dask":
        raise ValueError(f"unknown backend {backend!r} (expected one of {', '.join(BACKENDS)})")
    from joblib import parallel_config
    from distributed import Client
    stack = contextlib.ExitStack()
    try:
        client = (Client(scheduler) if scheduler else
                  Client(n_workers=n_jobs, threads_per_worker=1, processes=True, dashboard_address=None))
    except (OSError, TimeoutError, ValueError) as exc:
        where = f"the Dask scheduler at {scheduler}" if scheduler else "a local Dask cluster"
        raise BackendError(f"cannot connect to {where}: {type(exc).__name__}: {exc}".splitlines()[0]) from None
    stack.enter_context(client)
    stack.enter_context(parallel_config(backend="dask"))
    return stack, Parallel(n_jobs=-1, return_as="generator_unordered", batch_size=1), client


class Terminated(BaseException):
    """SIGTERM arrived while a batch ran (raised by the handler of :func:`_sigterm_raises`,
    like KeyboardInterrupt for SIGINT)."""


@contextlib.contextmanager
def _sigterm_raises(seen: Dict[str, object]):
    """While the batch runs, SIGTERM (what ``timeout``, CI services and cluster
    managers send) interrupts it like Ctrl-C: the handler raises :class:`Terminated`
    once (a second SIGTERM only sets ``seen``) and the previous handler comes back
    afterwards.  Only in the main thread (where Python runs signal handlers)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum, frame):
        if not seen.get("SIGTERM"):
            seen["SIGTERM"] = True
            raise Terminated()

    old = signal.signal(signal.SIGTERM, handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def _interruption(exc: BaseException, seen: Dict[str, object]) -> str:
    """The ``interrupted`` value of a report: ``SIGINT``, ``SIGTERM``, else one line."""
    if seen.get("lost"):
        return str(seen["lost"])
    if seen.get("SIGTERM") or isinstance(exc, Terminated):
        return "SIGTERM"        # a worker killed by the same SIGTERM (a process group) is not the cause
    if isinstance(exc, KeyboardInterrupt):
        return "SIGINT"
    return f"batch aborted: {type(exc).__name__}: {exc}".splitlines()[0]


def stream_jobs(jobs: Iterable[Job], options: CheckOptions, on_result: Callable[[Job, Dict], None],
                n_jobs: int = 1, timeout: Optional[float] = None, *, memory_mb: Optional[int] = None,
                backend: str = "loky", scheduler: Optional[str] = None, cache=None,
                func: Optional[Callable[[Job, CheckOptions, Limits], Dict]] = None) -> None:
    """Run the jobs as they come from ``jobs`` (an iterator is consumed lazily:
    joblib dispatches a few jobs ahead) and hand each result to ``on_result``
    (in this process, one call at a time, in completion order).  Only the jobs
    in flight are held here.

    ``cache`` (a :class:`flatcli.cache.JobCache`) answers jobs it holds without
    running them and stores the new results.  ``func`` replaces :func:`run_job`
    (same signature; it must be picklable for worker processes).  Raises
    :class:`BatchInterrupted` on SIGINT (``reason`` ``"SIGINT"``), SIGTERM
    (``"SIGTERM"``), or when a worker dies or the cluster goes away; the
    workers are stopped first (joblib's generator is closed, the Dask client
    shut down).
    """
    limits = Limits(timeout, memory_mb)
    func = func or run_job
    lock = threading.Lock()          # joblib may pull jobs (and so cache hits) from another thread
    inflight: Dict[int, Job] = {}

    def done(job: Job, r: Dict, fresh: bool) -> None:
        with lock:
            if fresh and cache is not None:
                cache.put(job, options, r)
            on_result(job, r)

    def pending() -> Iterator[List[Job]]:
        for task in tasks:
            todo = []
            for job in task:
                hit = cache.get(job, options) if cache is not None else None
                if hit is not None:
                    done(job, hit, False)
                    continue
                with lock:
                    inflight[job.index] = job
                todo.append(job)
            if todo:
                yield todo

    seen: Dict[str, object] = {}
    if n_jobs == 1:
        tasks: Iterable[List[Job]] = ([job] for job in jobs)
    elif limits.active:              # each job forks its own child: nothing is shared, keep them apart
        tasks = ([job] for job in longest_first(jobs))
    else:
        tasks = model_point_tasks(jobs, n_jobs)
    try:
        with _sigterm_raises(seen):
            _dispatch(pending(), func, options, limits, n_jobs, backend, scheduler,
                      lambda r: done(inflight.pop(r["index"]), r, True), seen)
    except BackendError:
        raise
    except (Exception, KeyboardInterrupt, Terminated) as exc:
        raise BatchInterrupted(_interruption(exc, seen), []) from None


def _dispatch(pending: Iterator[List[Job]], func, options: CheckOptions, limits: Limits, n_jobs: int,
              backend: str, scheduler: Optional[str], finished: Callable[[Dict], None], seen: Dict) -> None:
    """Run the pending tasks (lists of jobs, :func:`run_task`) in process or on the backend;
    ``finished`` gets each job's result."""
    # without joblib (a declared dependency, but e.g. a bare interpreter running the
    # checkout with ``python -m flatcli``) the loky backend degrades to in-process runs
    head = list(itertools.islice(pending, 2))
    if not head:
        return
    if backend == "loky" and (n_jobs == 1 or (len(head) <= 1 and len(head[0]) <= 1) or not have_joblib()):
        for task in itertools.chain(head, pending):
            for job in task:
                finished(func(job, options, limits))
        return
    pending = itertools.chain(head, pending)
    from joblib import delayed
    ctx, par, client = _parallel(backend, n_jobs, scheduler)
    with ctx, _watch_client(client, seen):
        out = par(delayed(run_task)(task, func, options, limits) for task in pending)
        try:
            for rs in out:
                for r in rs:
                    finished(r)
        finally:
            out.close()          # on an interruption: joblib stops the workers and removes its folders


#: Seconds between two looks at the Dask client's status (:func:`_watch_client`).
CLIENT_POLL = 0.5


@contextlib.contextmanager
def _watch_client(client, seen: Dict[str, object]):
    """A Dask client whose scheduler went away closes itself after its reconnect
    timeout, but joblib's dask backend would wait for the lost futures forever: a
    watcher thread notices the closed client, records why in ``seen`` and
    interrupts the main thread (which then stops the batch like Ctrl-C, but
    reports ``batch aborted: ...``)."""
    if client is None or threading.current_thread() is not threading.main_thread():
        yield
        return
    stop = threading.Event()

    def watch():
        while not stop.wait(CLIENT_POLL):
            status = str(getattr(client, "status", "running"))
            if status in ("closing", "closed", "failed"):
                seen["lost"] = f"batch aborted: the Dask scheduler went away (client {status})"
                _thread.interrupt_main()
                return

    thread = threading.Thread(target=watch, daemon=True, name="flatcli-dask-watch")
    thread.start()
    try:
        yield
    finally:
        stop.set()
        thread.join()


def run_jobs(jobs: Sequence[Job], options: CheckOptions, n_jobs: int = 1, timeout: Optional[float] = None,
             progress: Optional[Callable[[Job, Dict], None]] = None, *, memory_mb: Optional[int] = None,
             backend: str = "loky", scheduler: Optional[str] = None, cache=None,
             func: Optional[Callable[[Job, CheckOptions, Limits], Dict]] = None) -> List[Optional[Dict]]:
    """Run every job (:func:`stream_jobs`); results in job order, whatever the worker
    count or backend.  Raises :class:`BatchInterrupted` with the finished results
    (``None`` for the others) on SIGINT/SIGTERM or when a worker dies."""
    results: List[Optional[Dict]] = [None] * len(jobs)

    def record(job: Job, r: Dict) -> None:
        results[job.index] = r
        if progress:
            progress(job, r)

    try:
        stream_jobs(jobs, options, record, n_jobs, timeout, memory_mb=memory_mb, backend=backend,
                    scheduler=scheduler, cache=cache, func=func)
    except BatchInterrupted as exc:
        raise BatchInterrupted(exc.reason, results) from None
    return results
