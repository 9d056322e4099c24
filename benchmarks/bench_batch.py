"""Batch engine benchmark (issue 7); prints JSON.

usage: python benchmarks/bench_batch.py [--models models/] [--glob 'si_*.yaml'] [--test derived --test ruled]
                                        [--trivial-points 200] [--timeout 120]

* speed-up: the same job list (the bundled models, by default the single-input
  ``si_*`` models with the derived and ruled tests) with ``--jobs 1`` and
  ``--jobs 2``, each as a fresh ``flatcli check`` process (what a user waits
  for, start of the worker processes included); target ≥ 1.7 on 2 cores.
  ``identical`` says whether the two JSON reports are byte-identical.
  ``speedup_warm_workers``: the same in this process with the two loky
  workers started beforehand (the engine's scaling without the ~1 s per
  worker of importing sympy and the checks).
* overhead per job: a trivial one-state model on a ``--trivial-points`` sweep
  (derived test only), in this process: wall time of ``run_jobs`` per job
  minus the time the checks themselves took (``seconds`` of each job), for
  the in-process runner and for 2 loky workers (there: wall × workers / jobs
  − mean check time); target < 50 ms.

Timings depend on the machine and its load (record both with the numbers):
``calibration_pure_python`` is the speed-up of a plain Python loop on 2 workers
measured in the same run, i.e. what the machine could give at that moment.
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, ROOT)

TRIVIAL = """flatcli: 1
name: trivial
description: One integrator (benchmark of the per-job overhead).
states: [x]
inputs: [u]
parameters:
  k: 1
equations:
  x: k*u
"""


def cli_run(files, tests, jobs, timeout, out):
    cmd = [sys.executable, "-m", "flatcli", "check", *files, "--format", "json", "-o", out, "--jobs", str(jobs),
           "--timeout", str(timeout), "--quiet"]
    for t in tests:
        cmd += ["--test", t]
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    if proc.returncode not in (0, 1):
        raise SystemExit(f"flatcli check failed ({proc.returncode}): {proc.stderr[-2000:]}")
    return wall


def speedup(files, tests, timeout):
    with tempfile.TemporaryDirectory() as tmp:
        walls, texts = {}, {}
        for jobs in (1, 2):
            out = os.path.join(tmp, f"r{jobs}.json")
            walls[jobs] = cli_run(files, tests, jobs, timeout, out)
            with open(out, encoding="utf-8") as fh:
                texts[jobs] = fh.read()
    rep = json.loads(texts[1])
    n_jobs = sum(len(m["tests"]) for m in rep["models"])
    return {"models": len({m["name"] for m in rep["models"]}), "model_points": len(rep["models"]),
            "tests": list(tests), "test_results": n_jobs,
            "wall_seconds_jobs1": round(walls[1], 2), "wall_seconds_jobs2": round(walls[2], 2),
            "speedup": round(walls[1] / walls[2], 2), "target_speedup": 1.7,
            "identical": texts[1] == texts[2],
            "verdicts": {v: sum(1 for m in rep["models"] if m["verdict"] == v)
                         for v in sorted({m["verdict"] for m in rep["models"]})}}


def _spin(n):
    t = time.perf_counter()
    s = 0
    for i in range(n):
        s += i * i
    return time.perf_counter() - t


def calibration(tasks=8, n=3_000_000):
    """Speed-up of a pure-Python loop on 2 loky workers vs 1 process, measured now:
    what the machine can give (a shared machine under load gives less than 2)."""
    from joblib import Parallel, delayed
    list(Parallel(n_jobs=2, backend="loky")(delayed(_spin)(10) for _ in range(2)))
    t0 = time.perf_counter()
    for _ in range(tasks):
        _spin(n)
    t1 = time.perf_counter() - t0
    t0 = time.perf_counter()
    list(Parallel(n_jobs=2, backend="loky")(delayed(_spin)(n) for _ in range(tasks)))
    t2 = time.perf_counter() - t0
    return {"seconds_serial": round(t1, 2), "seconds_2_workers": round(t2, 2), "speedup": round(t1 / t2, 2)}


def speedup_warm(files, tests, timeout, trivial_jobs):
    """The same jobs in this process: in-process runner vs 2 loky workers that are
    already started (worker start-up excluded: the scaling of the engine itself)."""
    from flatcli.checks.options import CheckOptions
    from flatcli.loader import load_model
    from flatcli.merge import collect
    from flatcli.runner import build_jobs, run_jobs
    models = [load_model(f) for f in files]
    jobs = build_jobs(models, tests)
    opts = CheckOptions()
    t0 = time.perf_counter()
    r1 = run_jobs(jobs, opts, 1, timeout)
    t1 = time.perf_counter() - t0
    run_jobs(trivial_jobs, opts, 2)  # start the workers and import the checks there
    t0 = time.perf_counter()
    r2 = run_jobs(jobs, opts, 2, timeout)
    t2 = time.perf_counter() - t0
    same = [u.result.to_dict() for u in collect(jobs, r1)] == [u.result.to_dict() for u in collect(jobs, r2)]
    return {"jobs": len(jobs), "seconds_jobs1": round(t1, 2), "seconds_jobs2": round(t2, 2),
            "speedup": round(t1 / t2, 2), "identical": same}


def trivial_jobs(points):
    import sympy
    from flatcli.loader import load_model
    from flatcli.runner import build_jobs
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "trivial.yaml")
        with open(path, "w") as fh:
            fh.write(TRIVIAL)
        model = load_model(path)
    return build_jobs([model], ["derived"], {"k": [sympy.Integer(i) for i in range(1, points + 1)]})


def overhead(points):
    from flatcli.checks.options import CheckOptions
    from flatcli.runner import run_jobs
    jobs = trivial_jobs(points)
    opts = CheckOptions()
    run_jobs(jobs[:5], opts, 1)  # import the check and warm its caches
    out = {"jobs": len(jobs)}
    for workers in (1, 2):
        if workers == 2:
            run_jobs(jobs[:4], opts, 2)  # start the loky workers (reused below)
        t0 = time.perf_counter()
        res = run_jobs(jobs, opts, workers)
        wall = time.perf_counter() - t0
        check = sum(r["seconds"] for r in res) / len(res)
        out[f"jobs{workers}"] = {"wall_ms_per_job": round(1000 * wall / len(jobs), 2),
                                 "check_ms_per_job": round(1000 * check, 2),
                                 "overhead_ms_per_job": round(1000 * (wall * workers / len(jobs) - check), 2)}
    out["target_overhead_ms"] = 50
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--models", default=os.path.join(ROOT, "models"))
    ap.add_argument("--glob", default="si_*.yaml", help="model files of --models to run ('*.yaml': all)")
    ap.add_argument("--test", action="append", dest="tests", default=None)
    ap.add_argument("--trivial-points", type=int, default=200)
    ap.add_argument("--timeout", type=float, default=120)
    a = ap.parse_args()
    tests = a.tests or ["derived", "ruled"]
    files = sorted(glob.glob(os.path.join(a.models, a.glob)))
    result = {"cores": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count(),
              "load_average_1min_before": round(os.getloadavg()[0], 2),
              "speedup": speedup(files, tests, a.timeout),
              "calibration_pure_python": calibration(),
              "speedup_warm_workers": speedup_warm(files, tests, a.timeout, trivial_jobs(8)),
              "overhead": overhead(a.trivial_points)}
    result["load_average_1min_after"] = round(os.getloadavg()[0], 2)
    # the engine's share of what the machine could give (1.0: as good as a plain Python loop)
    result["speedup_over_calibration"] = round(result["speedup"]["speedup"] /
                                               result["calibration_pure_python"]["speedup"], 2)
    print(json.dumps(result, indent=2, sort_keys=True))


if __name__ == "__main__":
    main()
