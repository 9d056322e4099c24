"""All benchmarks in one command, each headline figure against its target (issue 15 item 4).

usage: python -m benchmarks [--quick] [--only derived,scale,...] [--out DIR] [--list]

Runs every benchmark of this folder as a child process (``PYTHONPATH`` set to the checkout),
stores its JSON result in ``DIR`` (default ``benchmarks/results``; with ``--quick`` a temporary
folder, so that a CI smoke run never overwrites the measured results), and prints one table:
benchmark, figure, value, target, and whether the target is met.  ``summary.json`` in ``DIR``
records the table with the machine's core count and load before and after, the python and
sympy versions and the commit.  Exit 1 when a benchmark fails or reports a contradiction or a
wrong verdict; a missed *speed* target is shown (``no``), not an error: timings depend on the
machine.

``--quick`` runs small sizes of each (a smoke test of the code paths, about two minutes on two
cores); the figures it prints are not the measured ones.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from typing import Callable, List, Optional, Sequence

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)


@dataclass(frozen=True)
class Figure:
    """One headline number of a benchmark result: ``read(result)`` and its target."""
    label: str
    read: Callable[[dict], object]
    target: str                     # shown as is, e.g. "< 10 s"
    met: Callable[[object], Optional[bool]]


@dataclass(frozen=True)
class Bench:
    name: str
    script: str
    full: Sequence[str]
    quick: Sequence[str]
    out_flag: Optional[str]         # the script's option naming its output file (None: JSON on stdout)
    figures: Sequence[Figure]
    failed: Callable[[dict], bool] = lambda r: False


def _get(*path):
    def read(d):
        for p in path:
            if not isinstance(d, dict) or p not in d:
                return None
            d = d[p]
        return d
    return read


def _below(limit):
    return lambda v: (v < limit) if isinstance(v, (int, float)) else (False if v == "timeout" else None)


def _at_least(limit):
    return lambda v: (v >= limit) if isinstance(v, (int, float)) else None


def _seconds(*path):
    inner = _get(*path)

    def read(d):
        v = inner(d)
        return v.get("seconds") if isinstance(v, dict) else v
    return read


def _decided_share(d):
    s = d.get("summary") if isinstance(d, dict) else None
    return s.get("decided_share") if isinstance(s, dict) else None


def _certified_share(d):
    ms = (d.get("models") or {}) if isinstance(d, dict) else {}
    return round(sum(1 for m in ms.values() if m.get("certified")) / len(ms), 3) if ms else None


BENCHES: List[Bench] = [
    Bench("derived", "bench_derived.py", [], ["--quick"], None, [
        Figure("chain n = 14, full derived check (s)", _get("chain", "14"), "< 10 s", _below(10)),
        Figure("car with 8 trailers (s)", _get("trailers_full", "8"), "< 5 s", _below(5)),
        Figure("car with 10 trailers (s)", _get("trailers_full", "10"), "< 30 s", _below(30)),
        Figure("trailers growth exponent", _get("trailers_full_growth_exponent"), "<= 4", _below(4.0001)),
        Figure("chain n = 6 vs plain sympy (ratio)", _get("chain_ratio_n6"), ">= 20", _at_least(20)),
    ]),
    Bench("scale", "bench_scale.py", [], ["--quick"], "--out", [
        Figure("chain, 200 states (s)", _seconds("families", "chain", "cases", "200"), "< 10 s", _below(10)),
        Figure("Brunovsky 4 chains, 200 states (s)", _seconds("families", "brunovsky", "cases", "200"),
               "< 10 s", _below(10)),
        Figure("chain growth exponent", _get("families", "chain", "growth_exponent"), "<= 2.5", _below(2.5001)),
    ]),
    Bench("invariance", "bench_invariance.py",
          ["--seeds", "0,1", "--timeout", "20", "--jobs", "2"],
          ["--no-models", "--seeds", "0", "--kinds", "both", "--tests", "derived,ruled", "--timeout", "10",
           "--only", "core_brunovsky_3_1", "core_chained_4", "core_no_real_line_2"],
          "--out", [
              Figure("combined verdict kept under rewrites", _get("summary", "combined", "kept_rate"), ">= 0.95",
                     _at_least(0.95)),
              Figure("contradictions", lambda d: len(d.get("contradictions", [])), "0", lambda v: v == 0),
          ], failed=lambda d: bool(d.get("contradictions")) or bool(d.get("wrong_verdicts"))),
    Bench("auto_outputs", "bench_auto_outputs.py", [], ["--only", "mi_car_1_trailer", "--timeout", "30"], "--out", [
        Figure("models with a certified flat output found without a guess (share)", _certified_share, ">= 1.0",
               _at_least(1.0)),
    ]),
    Bench("tower", "bench_tower.py", [], ["--count", "3", "--min-states", "4", "--max-states", "5"], "--out", [
        Figure("random elementary systems decided (share)", _decided_share, ">= 1.0", _at_least(1.0)),
    ], failed=lambda d: bool((d.get("summary") or {}).get("wrong"))),
]


def _run(bench: Bench, quick: bool, out_dir: str, timeout: float):
    """(result dict or None, seconds, error text or None)."""
    path = os.path.join(out_dir, bench.name + ".json")
    args = [sys.executable, os.path.join(HERE, bench.script)] + list(bench.quick if quick else bench.full)
    if bench.out_flag:
        args += [bench.out_flag, path]
    env = dict(os.environ, PYTHONPATH=ROOT + os.pathsep + os.environ.get("PYTHONPATH", ""))
    t = time.perf_counter()
    try:
        proc = subprocess.run(args, cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None, time.perf_counter() - t, f"over {timeout:g} s"
    seconds = time.perf_counter() - t
    try:
        if bench.out_flag and os.path.exists(path):
            with open(path) as fh:
                result = json.load(fh)
        else:
            result = json.loads(proc.stdout)
            with open(path, "w") as fh:
                json.dump(result, fh, indent=2, sort_keys=True)
                fh.write("\n")
    except (ValueError, OSError):
        tail = (proc.stderr or proc.stdout).strip().splitlines()[-1:] or ["no output"]
        return None, seconds, f"exit {proc.returncode}: {tail[0][:160]}"
    return result, seconds, None


def _commit() -> str:
    try:
        return subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=ROOT, capture_output=True,
                              text=True, timeout=10).stdout.strip() or "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def _table(rows) -> str:
    widths = [max(len(str(r[i])) for r in rows) for i in range(len(rows[0]))]
    return "\n".join("  ".join(str(c).ljust(w) for c, w in zip(r, widths)).rstrip() for r in rows)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="small sizes: a smoke test of every benchmark")
    ap.add_argument("--only", default="", help="comma-separated benchmark names")
    ap.add_argument("--out", default=None, help="result folder (default benchmarks/results; --quick: a temporary one)")
    ap.add_argument("--timeout", type=float, default=None, help="seconds per benchmark (default 600 quick, 7200 full)")
    ap.add_argument("--list", action="store_true", help="list the benchmarks and their figures")
    a = ap.parse_args(argv)
    if a.list:
        for b in BENCHES:
            print(f"{b.name}: {b.script} " + "; ".join(f"{f.label} {f.target}" for f in b.figures))
        return 0
    chosen = [b for b in BENCHES if not a.only or b.name in a.only.split(",")]
    out_dir = a.out or (tempfile.mkdtemp(prefix="flatcli-bench-") if a.quick else os.path.join(HERE, "results"))
    os.makedirs(out_dir, exist_ok=True)
    timeout = a.timeout or (600.0 if a.quick else 7200.0)
    import sympy
    summary = {"cores": os.cpu_count(), "load_average_1min_before": round(os.getloadavg()[0], 2),
               "python": platform.python_version(), "sympy": sympy.__version__, "commit": _commit(),
               "quick": a.quick, "benchmarks": {}}
    rows, status = [("benchmark", "figure", "value", "target", "met")], 0
    for b in chosen:
        print(f"running {b.name} ...", file=sys.stderr, flush=True)
        result, seconds, error = _run(b, a.quick, out_dir, timeout)
        entry = {"seconds": round(seconds, 1), "error": error, "figures": {}}
        if error or result is None:
            rows.append((b.name, "(failed)", error, "", "no"))
            status = 1
        else:
            if b.failed(result):
                status = 1
            for f in b.figures:
                v = f.read(result)
                ok = f.met(v) if v is not None else None
                entry["figures"][f.label] = {"value": v, "target": f.target, "met": ok}
                rows.append((b.name, f.label, "n/a" if v is None else v, f.target,
                             {True: "yes", False: "no", None: "-"}[ok]))
        summary["benchmarks"][b.name] = entry
    summary["load_average_1min_after"] = round(os.getloadavg()[0], 2)
    with open(os.path.join(out_dir, "summary.json"), "w") as fh:
        json.dump(summary, fh, indent=2, sort_keys=True)
        fh.write("\n")
    print(_table(rows))
    print(f"results in {out_dir} ({os.cpu_count()} cores, load {summary['load_average_1min_before']} -> "
          f"{summary['load_average_1min_after']}){'; quick mode: not the measured figures' if a.quick else ''}")
    return status


if __name__ == "__main__":
    sys.exit(main())
