"""Scheduling of a batch's jobs over workers (issue 15): long jobs first, and the short tests of one
(model, point) as one task so that they share a worker's per-process memos.

Nothing here changes a result: the report places each result by its job's index
(:mod:`flatcli.runner`).
"""
from __future__ import annotations

from typing import TYPE_CHECKING, Callable, Dict, Iterable, Iterator, List, Sequence, Tuple

from .checks.combined import EXPECT_JOB
from .checks.options import CheckOptions

if TYPE_CHECKING:          # annotations only: the runner imports this module
    from .runner import Job, Limits


#: relative cost of a job by test (the reduction's case trees are the long ones: the 3D rigid
#: body's takes minutes), times the square of the model's size
TEST_COST = {"reduction": 20, "smith": 5, "derived": 2, "ruled": 1}
LONGEST_FIRST_WINDOW = 256


def job_cost(job: Job) -> int:
    """The estimated cost of a job: the test's weight times (1 + model size)², for scheduling."""
    m = job.model
    size = len(m.states) + len(m.inputs) if m.is_explicit else len(m.variables)
    return TEST_COST.get(job.test, 1) * (1 + size) ** 2


def longest_first(jobs: Iterable[Job], window: int = LONGEST_FIRST_WINDOW) -> Iterator[Job]:
    """The jobs, each window of ``window`` of them reordered by decreasing :func:`job_cost` (ties
    in their order): with several workers the long jobs start first, so that no single job is
    left as the critical path at the end (issue 15).  Results are placed by job index, so the
    report does not depend on the order; the window keeps the memory bounded on huge sweeps."""
    buf: List[Job] = []
    for job in jobs:
        buf.append(job)
        if len(buf) >= window:
            yield from sorted(buf, key=lambda j: -job_cost(j))
            buf = []
    yield from sorted(buf, key=lambda j: -job_cost(j))


#: tests whose jobs of one (model, point) run as one task in a worker when the jobs run in the
#: worker's own process (no limits): the derived and Smith tests parameterize outputs of the same
#: system and share the per-process memos of :mod:`flatcli.checks.param_values` and the kernel
#: (since session 15 for outputs in another order and states with other assumptions too, through
#: :mod:`flatcli.checks.param_affine`: before, the two tests' systems never matched); since session
#: 16 the reduction's family jobs too, whose flat leaves parameterize the same outputs again
#: (reduction_crane: (R sin th + x, R cos th), derived's in the other order; about 4 CPU s over
#: models/ in separate processes).  The 3D rigid body's task is then its reduction plus ~4 s, still
#: far under half the batch (the critical path stays the total over the workers)
BUNDLED_TESTS = frozenset({"derived", "reduction", "ruled", "smith", EXPECT_JOB})


def model_point_tasks(jobs: Iterable[Job], n_jobs: int, window: int = LONGEST_FIRST_WINDOW) -> Iterator[List[Job]]:
    """The jobs as tasks, longest first within each window (as :func:`longest_first`): the jobs
    of :data:`BUNDLED_TESTS` of one (model, point) form one task, in job order, every other job
    is a task of its own — unless a window would then have fewer than 2·``n_jobs`` tasks (a few
    models keep every worker busy only job by job).  Results are placed by job index: the report
    does not depend on it."""
    buf: List[Job] = []

    def flush() -> Iterator[List[Job]]:
        groups: Dict[Tuple, List[Job]] = {}
        for job in buf:
            key = ("bundle", job.entry) if job.test in BUNDLED_TESTS else ("job", job.index)
            groups.setdefault(key, []).append(job)
        tasks = list(groups.values()) if len(groups) >= 2 * n_jobs else [[job] for job in buf]
        buf.clear()
        yield from sorted(tasks, key=lambda t: (-sum(job_cost(j) for j in t), t[0].index))

    for job in jobs:
        buf.append(job)
        if len(buf) >= window:
            yield from flush()
    yield from flush()


def run_task(task: Sequence["Job"], func: Callable[["Job", CheckOptions, "Limits"], Dict], options: CheckOptions,
             limits: "Limits") -> List[Dict]:
    """The results of the task's jobs, run one after the other in this process (:func:`model_point_tasks`)."""
    return [func(job, options, limits) for job in task]
