"""Memory of a huge sweep (issue 18, item 3): independent of the number of finished jobs.

Two measurements, written as JSON to ``benchmarks/results/sweep_memory.json``:

* ``pipeline``: job building, result collection and report writing alone, in
  this process under tracemalloc, with a trivial job function (an
  ``inconclusive`` result per job, no symbolic work) for N jobs: the streaming
  path of ``flatcli check`` (``iter_jobs`` -> ``stream_jobs`` ->
  ``EntryCollector`` -> ``ReportSpool`` -> ``write_json``) against the list
  path (``build_jobs`` -> ``run_jobs`` -> ``collect`` -> ``build_report`` ->
  ``render_json``), which holds every job and result.
* ``cli``: a real ``flatcli check --test derived --jobs 1 --max-jobs N`` on a
  trivial model (x' = a u) swept over N/100 values of ``a`` in 100 files, with
  the resident size (VmRSS) of the process sampled each time a model finishes
  (``--progress plain``), and its peak (``ru_maxrss`` from ``wait4``).

Run from the repository root: ``python benchmarks/bench_sweep_memory.py [--cli N ...]``.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
import tracemalloc
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
MODEL = """flatcli: 1
name: trivial_{index:03d}
states: [x1]
inputs: [u]
parameters:
  a: 1
equations:
  x1: a*u
sweep:
  a: [{values}]
"""


def _write_models(folder: Path, files: int, points: int) -> None:
    values = ", ".join(str(i) for i in range(1, points + 1))
    for i in range(files):
        (folder / f"trivial_{i:03d}.yaml").write_text(MODEL.format(index=i, values=values))


def _trivial(job, options, limits):
    from flatcli.result import CheckResult
    return {"index": job.index, "result": CheckResult(job.test, "inconclusive", reason="trivial").to_dict(),
            "seconds": 0.0}


def _streaming(models, n_tests):
    from flatcli.checks.options import CheckOptions
    from flatcli.report import report_header
    from flatcli.report.spool import EntryCollector, ReportSpool
    from flatcli.runner import iter_jobs, job_families, stream_jobs
    spool = ReportSpool()
    collector = EntryCollector(spool, job_families)
    stream_jobs(iter_jobs(models, ["derived", "ruled"][:n_tests]), CheckOptions(), collector.add, func=_trivial)
    with open(os.devnull, "w") as fh:
        spool.write_json(report_header([], CheckOptions()), fh.write)
    spool.close()


def _listed(models, n_tests):
    from flatcli.checks.options import CheckOptions
    from flatcli.report import build_report, render_json
    from flatcli.merge import collect
    from flatcli.runner import build_jobs, run_jobs
    jobs = build_jobs(models, ["derived", "ruled"][:n_tests])
    units = collect(jobs, run_jobs(jobs, CheckOptions(), 1, func=_trivial))
    with open(os.devnull, "w") as fh:
        fh.write(render_json(build_report(units, [], CheckOptions())))


def pipeline(sizes):
    from flatcli.loader import load_model
    out = []
    for n in sizes:
        with tempfile.TemporaryDirectory() as tmp:
            _write_models(Path(tmp), 10, n // 10)
            models = [load_model(str(p)) for p in sorted(Path(tmp).glob("*.yaml"))]
            for name, fn in (("streaming", _streaming), ("list", _listed)):
                tracemalloc.start()
                start = time.perf_counter()
                fn(models, 1)
                seconds = time.perf_counter() - start
                peak = tracemalloc.get_traced_memory()[1]
                tracemalloc.stop()
                out.append({"jobs": n, "path": name, "peak_traced_mib": round(peak / 2 ** 20, 2),
                            "seconds": round(seconds, 1)})
                print(json.dumps(out[-1]), flush=True)
    return out


def _rss_kib(pid: int) -> int:
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith("VmRSS:"):
                    return int(line.split()[1])
    except OSError:
        pass
    return 0


def cli(n: int):
    files = 100
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp) / "models"
        folder.mkdir()
        _write_models(folder, files, n // files)
        cmd = [sys.executable, "-m", "flatcli", "check", str(folder), "--test", "derived", "--jobs", "1",
               "--max-jobs", str(n), "--format", "json", "-o", str(Path(tmp) / "r.json"), "--progress", "plain"]
        start = time.perf_counter()
        proc = subprocess.Popen(cmd, cwd=ROOT, stderr=subprocess.PIPE, text=True)
        samples = []
        for line in proc.stderr:
            if line.startswith("[") and line.rstrip().endswith(": done"):
                done = int(line[1:].split("/", 1)[0])
                samples.append({"jobs_done": done, "rss_mib": round(_rss_kib(proc.pid) / 1024, 1)})
        _, status, usage = os.wait4(proc.pid, 0)
        proc.returncode = os.waitstatus_to_exitcode(status)
        models = len(json.loads((Path(tmp) / "r.json").read_text())["models"])
    every = max(1, len(samples) // 10)
    result = {"jobs": n, "exit_code": proc.returncode, "report_models": models,
              "seconds": round(time.perf_counter() - start, 1), "peak_rss_mib": round(usage.ru_maxrss / 1024, 1),
              "rss_while_running": samples[::every] + samples[-1:]}
    print(json.dumps(result), flush=True)
    return result


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pipeline", type=int, nargs="*", default=[2000, 20000, 100000])
    ap.add_argument("--cli", type=int, nargs="*", default=[2000, 20000])
    ap.add_argument("-o", "--output", default=str(ROOT / "benchmarks" / "results" / "sweep_memory.json"))
    args = ap.parse_args()
    result = {"machine": {"cpus": os.cpu_count(), "python": sys.version.split()[0]},
              "pipeline": pipeline(args.pipeline), "cli": [cli(n) for n in args.cli]}
    Path(args.output).write_text(json.dumps(result, indent=2, sort_keys=True) + "\n")


if __name__ == "__main__":
    main()
