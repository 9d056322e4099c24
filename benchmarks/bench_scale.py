"""Scale benchmark (issue 18 item 2): the derived test on sparse systems of hundreds of states.

usage: PYTHONPATH=. python benchmarks/bench_scale.py [--sizes 10,15,...,300] [--case-timeout 120]
                                                     [--quick] [--out benchmarks/results/scale.json]

Generated families (no files), each flat with a known flat output, decided by the full derived
check (flag, first integral, certificate) in a child process with a time limit and its peak
memory (``ru_maxrss``):

* ``chain``: x_i' = x_{i+1}, x_n' = u (flat output x_1);
* ``brunovsky``: four chains of n/4 integrators (flat output the heads; Gardner–Shadwick);
* ``triangular``: strict feedback form x_i' = x_{i+1} + x_{i-1} x_i / 2, x_n' = u (flat output x_1).

The growth exponent of each family is the least-squares slope of log(seconds) over log(n) for
the sizes that finished above 0.2 s.  Targets (issue 18): 200 states under 10 s, 1000 under
60 s and 4 GB, exponent ≤ 2.5 for sparse systems.
"""
from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import resource
import sys
import time

import sympy as sp

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from flatcli.checks.derived import check as derived_check  # noqa: E402
from flatcli.checks.options import CheckOptions  # noqa: E402
from flatcli.rewrite import explicit_model  # noqa: E402

OUT = os.path.join(HERE, "results", "scale.json")
TARGETS = {"n200_seconds": 10, "n1000_seconds": 60, "n1000_rss_mb": 4096, "growth_exponent": 2.5}


def chain(n: int):
    x = sp.symbols(f"x1:{n + 1}", real=True)
    u = sp.Symbol("u", real=True)
    return explicit_model(f"chain_{n}", x, (u,), list(x[1:]) + [u], flat=True, flat_output=(x[0],))


def brunovsky(n: int, m: int = 4):
    us = sp.symbols(f"u1:{m + 1}", real=True)
    states, eqs, heads = [], [], []
    for j in range(m):
        k = n // m + (1 if j < n % m else 0)
        c = sp.symbols(f"c{j + 1}_1:{k + 1}", real=True)
        states += c
        eqs += list(c[1:]) + [us[j]]
        heads.append(c[0])
    return explicit_model(f"brunovsky_{n}", states, us, eqs, flat=True, flat_output=heads)


def triangular(n: int):
    x = sp.symbols(f"x1:{n + 1}", real=True)
    u = sp.Symbol("u", real=True)
    eqs = [x[i + 1] + (x[i - 1] * x[i] / 2 if i else 0) for i in range(n - 1)] + [u]
    return explicit_model(f"triangular_{n}", x, (u,), eqs, flat=True, flat_output=(x[0],))


FAMILIES = {"chain": chain, "brunovsky": brunovsky, "triangular": triangular}


def _run(kind: str, n: int, queue) -> None:
    model = FAMILIES[kind](n)
    t = time.perf_counter()
    res = derived_check(model, CheckOptions())
    seconds = time.perf_counter() - t
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    queue.put({"seconds": round(seconds, 2), "verdict": res.verdict, "rss_mb": round(rss),
               "certified": bool(res.flat_output) and bool(res.evidence.get("certificate", {}).get("ok"))})


def case(kind: str, n: int, limit: float):
    q = multiprocessing.Queue()
    p = multiprocessing.Process(target=_run, args=(kind, n, q))
    p.start()
    p.join(limit)
    if p.is_alive():
        p.kill()
        p.join()
        return "timeout"
    return q.get() if not q.empty() else "error"


def growth_exponent(rows):
    pts = [(math.log(n), math.log(r["seconds"])) for n, r in rows.items()
           if isinstance(r, dict) and r["seconds"] > 0.2]
    if len(pts) < 2:
        return None
    mx = sum(a for a, _ in pts) / len(pts)
    my = sum(b for _, b in pts) / len(pts)
    den = sum((a - mx) ** 2 for a, _ in pts)
    return round(sum((a - mx) * (b - my) for a, b in pts) / den, 2) if den else None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="10,15,20,25,50,100,150,200,300")
    ap.add_argument("--families", default=",".join(FAMILIES))
    ap.add_argument("--case-timeout", type=float, default=120.0)
    ap.add_argument("--quick", action="store_true", help="sizes 25 and 50 only (smoke test)")
    ap.add_argument("--out", default=OUT)
    a = ap.parse_args()
    sizes = [25, 50] if a.quick else [int(s) for s in a.sizes.split(",") if s]
    out = {"targets": TARGETS, "cores": os.cpu_count(), "load_average_1min": round(os.getloadavg()[0], 2),
           "families": {}}
    for kind in [k for k in a.families.split(",") if k]:
        rows = {}
        for n in sizes:
            r = case(kind, n, a.case_timeout)
            rows[n] = r
            print(f"{kind:11s} n={n:5d}: {r}", file=sys.stderr)
            if not isinstance(r, dict):
                break                   # larger sizes of this family would time out too
        out["families"][kind] = {"cases": {str(n): r for n, r in rows.items()},
                                 "growth_exponent": growth_exponent(rows)}
    if not a.quick:
        os.makedirs(os.path.dirname(a.out), exist_ok=True)
        with open(a.out, "w") as fh:
            json.dump(out, fh, indent=2, sort_keys=True)
            fh.write("\n")
    print(json.dumps(out, indent=2, sort_keys=True))
    bad = [k for k, f in out["families"].items()
           for r in f["cases"].values() if isinstance(r, dict) and not r["certified"]]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
