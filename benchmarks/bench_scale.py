"""Scale benchmark (issue 18 item 2): the derived test on sparse systems of hundreds of states.

usage: PYTHONPATH=. python benchmarks/bench_scale.py [--sizes 10,15,...,1000] [--case-timeout 120]
                                                     [--quick] [--out benchmarks/results/scale.json]

Generated families (no files), each flat with a known flat output, decided by the full derived
check (flag, first integral, certificate) in a child process with a time limit and its peak
memory (``ru_maxrss``):

* ``chain``: x_i' = x_{i+1}, x_n' = u (flat output x_1);
* ``brunovsky``: four chains of n/4 integrators (flat output the heads; Gardner–Shadwick);
* ``triangular``: strict feedback form x_i' = x_{i+1} + x_{i-1} x_i / 2, x_n' = u (flat output x_1);
* ``blocks``: four such strict-feedback blocks of n/4 states (block triangular; flat output the heads).

The growth exponent of each family is the least-squares slope of log(seconds) over log(n) for
the sizes that finished above 0.2 s (``growth_exponent_cpu``: the same with the child's CPU
seconds, steadier on a shared machine).  Targets (issue 18): 200 states under 10 s, 1000 under
60 s and 4 GB, exponent ≤ 2.5 for sparse systems.  Each case records the 1-minute load when it
started (the machine is shared).

Measured (results/scale.json, at 440ac79 + the cpu column, 2 cores, load 5.6-5.9), seconds wall
(CPU) at 200 / 1000 states: chain 0.33 (0.13) / 2.7 (1.1) s, 123 MB, exponent 1.27; four
Brunovsky chains 0.69 (0.27) / 6.9 (2.7) s, 245 MB, 1.16; four strict-feedback blocks
0.88 (0.36) / 9.4 (3.7) s, 264 MB, 1.21; the single strict-feedback chain 0.57 (0.23) /
4.75 (1.9) s, 153 MB, 1.24.  Before, at 22e4c88 in the same session (load 4.1-5.7): chain 0.63 /
11.3 (5.5) s, exponent 1.65; Brunovsky 1.0 / 52.6 (22.9) s, 1.87; blocks 200 states 7.9 (3.2) s,
300 states 26 (11) s, 500 over 120 s, 2.38; the strict-feedback chain 100 states 13.5 (6.7) s,
150 states 61 (31) s, 200 over 120 s, 3.64.  What changed: the certificate carries a reduced
basis of span(dy, ..., dy^(K)) by the cotangent recursion (flatcli/kernel/reduced_jets.py: for
these families O(n) per order, no series beyond the values at the point, instead of the O(n⁴)
gradients of every Taylor coefficient), reads condition (b) without appending n + m unit rows,
and the flag's brackets of coordinate fields and the ansatz's elimination are sparse.  Earlier
(at 2024ef4, load 2.6-4.2): chain 1000 states 5.4 s, Brunovsky 5.0 s, blocks 500 states 78 s;
at 0a962cb (load about 5) chain 200 states 20 s, Brunovsky 300 states 56.5 s / 0.8 GB, the
strict-feedback chain over 120 s at 20 states.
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


def blocks(n: int, m: int = 4):
    """m strict-feedback blocks c_i' = c_(i+1) + c_(i-1) c_i / 2 of n/m states (block triangular)."""
    us = sp.symbols(f"u1:{m + 1}", real=True)
    states, eqs, heads = [], [], []
    for j in range(m):
        k = n // m + (1 if j < n % m else 0)
        c = sp.symbols(f"b{j + 1}_1:{k + 1}", real=True)
        states += c
        eqs += [c[i + 1] + (c[i - 1] * c[i] / 2 if i else 0) for i in range(k - 1)] + [us[j]]
        heads.append(c[0])
    return explicit_model(f"blocks_{n}", states, us, eqs, flat=True, flat_output=heads)


FAMILIES = {"chain": chain, "brunovsky": brunovsky, "triangular": triangular, "blocks": blocks}


def _run(kind: str, n: int, queue) -> None:
    model = FAMILIES[kind](n)
    t, c = time.perf_counter(), time.process_time()
    res = derived_check(model, CheckOptions())
    seconds, cpu = time.perf_counter() - t, time.process_time() - c
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    queue.put({"seconds": round(seconds, 2), "cpu_seconds": round(cpu, 2), "verdict": res.verdict,
               "rss_mb": round(rss),
               "certified": bool(res.flat_output) and bool(res.evidence.get("certificate", {}).get("ok"))})


def case(kind: str, n: int, limit: float):
    """The result of one size (with the 1-minute load average when it started: the machine is
    shared), or "timeout" / "error"."""
    load = round(os.getloadavg()[0], 2)
    q = multiprocessing.Queue()
    p = multiprocessing.Process(target=_run, args=(kind, n, q))
    p.start()
    p.join(limit)
    if p.is_alive():
        p.kill()
        p.join()
        return "timeout"
    if q.empty():
        return "error"
    return dict(q.get(), load_1min=load)


def growth_exponent(rows, key: str = "seconds"):
    """The least-squares slope of log(r[key]) over log(n), sizes above 0.2 s only."""
    pts = [(math.log(n), math.log(r[key])) for n, r in rows.items()
           if isinstance(r, dict) and r.get(key, 0) > 0.2]
    if len(pts) < 2:
        return None
    mx = sum(a for a, _ in pts) / len(pts)
    my = sum(b for _, b in pts) / len(pts)
    den = sum((a - mx) ** 2 for a, _ in pts)
    return round(sum((a - mx) * (b - my) for a, b in pts) / den, 2) if den else None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", default="10,15,20,25,50,100,150,200,300,500,1000")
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
                                 "growth_exponent": growth_exponent(rows),
                                 "growth_exponent_cpu": growth_exponent(rows, "cpu_seconds")}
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
