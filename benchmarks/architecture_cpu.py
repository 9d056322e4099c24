"""CPU seconds of given (model, test) jobs, in process (issue 14: "benchmarks within 10 % of
before" the refactor).

usage: PYTHONPATH=TREE python benchmarks/architecture_cpu.py JOBS.json OUT.json

JOBS.json is a list of [model path, test]; each job runs as the runner would run it (its grid
points' models, ``get_check(test)``, the parameterization step included) and its
``time.process_time`` is written to OUT.json.  Run it from a worktree of each commit at the same
time (the machine is shared), on the jobs whose results agree in both.  Measured 2026-12-17
(``benchmarks/results/architecture_cpu.json``): 99 jobs of models/, 27.02 CPU s before (9766ea2)
and 27.99 s after (07c6f79): ratio 1.036.
"""
from __future__ import annotations

import json
import sys
import time

from flatcli.checks import get_check
from flatcli.checks.options import CheckOptions
from flatcli.loader import load_model
from flatcli.runner import build_jobs


def main(jobs_path: str, out_path: str) -> None:
    """Time each job of ``jobs_path`` and write {"path|test": seconds} to ``out_path``."""
    out = {}
    for path, test in json.load(open(jobs_path)):
        jobs = [j for j in build_jobs([load_model(path)], [test]) if j.test == test]
        t = time.process_time()
        for job in jobs:
            get_check(test)(job.job_model(), CheckOptions())
        out[f"{path}|{test}"] = round(time.process_time() - t, 3)
    with open(out_path, "w") as fh:
        json.dump(out, fh, indent=1, sort_keys=True)
    print(round(sum(out.values()), 2))


if __name__ == "__main__":
    main(*sys.argv[1:3])
