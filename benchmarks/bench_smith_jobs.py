"""CPU seconds of every smith job of a model directory, each job in a forked child as the runner runs it.

usage: python benchmarks/bench_smith_jobs.py [--models DIR] [--only SUBSTRING] [-o OUT.json]

For each job of ``flatcli check DIR --test smith`` (the test at each grid point, then the certificate
of an expected flat output), a child process runs :func:`flatcli.checks.run_check` (the check, then
the parameterization of a flat output) and reports its own processor time (``time.process_time``)
with the part before the parameterization (``check``).  Processor time, not the runner's wall-clock
job seconds: on the shared machine the load of other sessions moves the wall clock, much less this.
A before/after comparison runs a clean worktree of the other commit through ``PYTHONPATH`` (the script
from a directory other than that worktree's, e.g. ``PYTHONPATH=/tmp/wt python
/work/main/benchmarks/bench_smith_jobs.py``), alternated with this one.
"""
from __future__ import annotations

import argparse
import glob
import importlib
import json
import os
import sys
import time


def _child(job, options, wfd: int) -> None:
    from flatcli.checks import run_check
    from flatcli.checks.combined import EXPECT_JOB, certify_expected
    marks = {}
    c0 = time.process_time()
    model = job.job_model()
    if job.test == EXPECT_JOB:
        result = certify_expected(model, options)
    else:
        result = run_check(job.test, model, options,
                           lambda res: marks.setdefault("check", time.process_time() - c0))
    total = time.process_time() - c0
    os.write(wfd, json.dumps({"total": total, "check": marks.get("check", total),
                              "verdict": result.verdict}).encode())


def run(models_dir: str, only: str = "") -> dict:
    """{job key: {"total", "check", "verdict"}} over the smith jobs of ``models_dir``."""
    sys.setrecursionlimit(10000)
    from flatcli.checks.options import CheckOptions
    from flatcli.loader import load_model
    from flatcli.runner import build_jobs
    importlib.import_module("flatcli.checks.smith")      # imported once, before the children, as the runner does
    options = CheckOptions()
    jobs = build_jobs([load_model(p) for p in sorted(glob.glob(os.path.join(models_dir, "*.yaml")))], ["smith"])
    out = {}
    for job in jobs:
        key = f"{job.model.name}|{json.dumps(dict(job.point_strings), sort_keys=True)}|{job.test}"
        if only and only not in key:
            continue
        r, w = os.pipe()
        pid = os.fork()
        if pid == 0:
            os.close(r)
            try:
                _child(job, options, w)
            finally:
                os._exit(0)
        os.close(w)
        data = b""
        while True:
            chunk = os.read(r, 65536)
            if not chunk:
                break
            data += chunk
        os.close(r)
        os.waitpid(pid, 0)
        out[key] = json.loads(data)
        print(f"{out[key]['total']:6.2f} {out[key]['check']:6.2f} {out[key]['verdict']:13s} {key}",
              file=sys.stderr, flush=True)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--models", default=os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
                                                     "models"))
    ap.add_argument("--only", default="")
    ap.add_argument("-o", "--output")
    args = ap.parse_args(argv)
    load = os.getloadavg()[0]
    jobs = run(args.models, args.only)
    summary = {"jobs": len(jobs), "cpu_seconds": round(sum(j["total"] for j in jobs.values()), 2),
               "check_cpu_seconds": round(sum(j["check"] for j in jobs.values()), 2),
               "load_1min": [round(load, 1), round(os.getloadavg()[0], 1)]}
    print(json.dumps(summary))
    if args.output:
        with open(args.output, "w") as fh:
            json.dump({"summary": summary, "jobs": jobs}, fh, indent=1, sort_keys=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
