"""Parameterization coverage (issue 17 item 2); writes JSON.

usage: python benchmarks/bench_parameterization.py [--paths models/ ../shared/acceptance]
           [--test derived --test reduction --test smith] [--timeout 60] [-o results/parameterization.json]

Runs ``flatcli check`` (``--jobs 1``, one fresh process per path, so that model names
of different folders never collide) with the tests that can find a flat output, then
counts, over every (model, point, test) with verdict ``flat`` and a certified flat
output, how often ``evidence.parameterization.found`` is true (x = A(Y, ...), u = B(Y, ...)
found and checked by substitution), and lists the others with their reason, and the size of
each parameterization (``chars``: the characters of its x, u and `where` formulas).  Timings
depend on the machine and its load (recorded with the core count in the output).

Measured in session 8 (compact chains, :mod:`flatcli.checks.param_chain`: solved angles and
radicands stay named placeholders differentiated by the chain rule, each value reduced on the
circles of its angles), before = 79bd6f0, after = this commit, same machine (2 cores shared by
4 sessions), ``parameterize`` alone (CPU seconds, chars of the JSON evidence):

* mi_satellite (order 4): 11.8 s, 869 797 chars (W2 alone 705 KB) -> 1.97 s, 3 543 chars (load 1.3);
* mi_car_3_trailers (order 5): 2.1 s, 38 891 -> 1.3 s, 9 337; reduction_car_2_trailers: 2.4 s,
  37 640 -> 1.8 s, 9 181 (load 1.0-1.3);
* rewritten flat models (``flatcli.rewrite.rewrite_model`` seeds 0, 1 of mi_crane_2d, mech_crane_2d,
  mi_pvtol, mi_satellite; the flat outputs their derived/smith tests find): the crane rewrites ran
  past 70 s before (numeric fallbacks of ``_depends`` on 1000-node trees, sympy evalf, 0.4 s each),
  now every one gives up by name in 0.6-3.8 s CPU (a trigonometric function of a nonlinear argument
  is evaluated numerically once per shared subexpression, ``param_chain.mp_value``).

This benchmark (``--paths models/ /work/shared/acceptance --test derived --test reduction --test smith
--timeout 60``): the same 82 of 85 flat results found before and after, no ``found`` changed
(models/ 58/60, acceptance 24/25: mech_crane_2d's and mi_crane_3d's derived outputs, the coupled rigid
bodies' th2); chars of all parameterizations 4 602 461 -> 102 347 (largest 869 195 -> 8 308, the car
with 3 trailers); CPU seconds of the flatcli processes models/ 206.7 -> 169.5, acceptance 83.3 -> 37.8
(the after run also holds other sessions' uncommitted kernel changes; wall seconds 209 -> 350 and
85 -> 56 at load 1-2.7 before, 4-6 after, so CPU is the figure to compare).

Session 9 (angles from two equations at once, :mod:`flatcli.checks.param_pairs`; multiple angles
written in sin θ, cos θ before solving), before = 996d720 (the results above), after = this commit:
84 of 85 found (models/ 60/60, acceptance 24/25): mi_crane_3d's derived output (3D crane, 2 639
chars, flag order) and mech_crane_2d's (Lagrangian 2D crane, 2 050 chars) now found; the coupled
rigid bodies' th2 still not, same reason (transcendental in th2).  No other ``found`` changed; chars
102 347 -> 106 542 (the two cranes; r92_driftless_4x2's smith result 1 115 -> 621, not from this
change: its parameterization at the same order is identical before and after it); CPU seconds of
the flatcli processes models/ 169.5 -> 178.5, acceptance 37.8 -> 39.5 (other sessions' kernel
commits in between), wall 220 s and 61 s at load 3.4-4.2.

Session smith11 (issue 15 item 1: the parameterization's partial derivatives by kernel/ore_diff.diff
and its cancels by kernel/ore_cancel.cancel, both the very expressions of sympy.diff/sympy.cancel;
DAG walks of back-substituted solutions and ABSTRACT_MAX_OPS named on them), this benchmark with
the same arguments, e280c66 and e280c66 + e10a5d8 at once (load 4.4-7.3 / 5.4-7.5): every row the
same (84 of 85 found, chars 103 974 both); CPU seconds models/ 157.5 -> 132.9, acceptance 44.1 ->
42.9.  results/parameterization.json is the after run.

Session smith12 (issue 15 item 1: the parameterization's decisions by values,
:mod:`flatcli.checks.param_values`: a dependence or a coefficient nonzero mod p at the oracle's first
point decided there, a dependence asked again answered from a memo and charged to WORK_LIMIT as the
first time, on_circle_zero from the unexpanded coefficients, kernel/ore_diff.diff for sympy.diff; per
process, the display form of each expression and the parameterization of each system, output and
order), c5d4a9c and c5d4a9c + ff1ecc0 (clean worktrees, one after the other):

* this benchmark with the same arguments (load 2.5-2.6 before, 2.3-4.0 after): every row the same (84 of 85 found,
  chars 103 974 both); CPU seconds models/ 128.2 -> 123.9, acceptance 32.4 -> 29.4.  Its jobs run
  with --timeout, each in a forked child, so the per-process memos help only within a job;
* in process (``flatcli.checks.run_check`` over the derived and Smith jobs of models/, one process,
  load 1.9-2.6): the parameterization step 31.4 -> 22.4 CPU s (derived 18.7 -> 14.0, Smith 12.7 ->
  8.3; the memos shared across jobs about 6 s of it, the decisions by values about 3 s); whole jobs
  57.6 -> 49.2 CPU s.  Where the rest goes (cProfile): sympy.simplify for the displayed forms ~8 s,
  sympy.factor/together in circle_reduced (the `where` values) ~5 s, the equations' derivatives
  (ore_diff) ~2.5 s, dependences ~3 s (one radical decision of the dc motor's Smith output skips
  2 560 points, 0.7 s); the oracle's substitution checks ~1 s.  Both displayed and `where` forms are
  shown in the report, which must stay byte-identical, so they are still built by sympy.
* JSON report of ``flatcli check models/ --test derived --test smith --format json --jobs 1`` identical
  (benchmarks/compare_reports.py), PYTHONHASHSEED 0 and 1; golden report identical.
results/parameterization.json is the after run.

Session 15 (issue 15 item 1: one solution per representative output, :mod:`flatcli.checks.param_affine`:
outputs in another order, and the derived test's real states against the Smith test's plain ones,
solved once and renamed, checked by substitution on each output; the derived and Smith jobs of one
model had shared no solution, their systems' symbols differ), 7767b60 -> de60ce2, in process
(/work/notes/param_times.py: derived, Smith and reduction jobs of models/ in one process, the rigid
body's reduction left out; CPU s of the parameterization step), three alternated pairs at load
2.2-4.0: 31.1 / 37.0 / 32.2 -> 26.0 / 23.6 / 27.0 (mean 33.4 -> 25.5).  The report of models/: verdicts,
outputs and every derived text identical, 31 Smith lines renamed (count_ops equal, or smaller: the
kinematic car's w 665 -> 568, a `where` value of the rewritten car 136 -> 126); golden identical,
acceptance 48 ok.  Not used: outputs related by a scale or an offset (y = A z + b), exact as well,
but their texts through z were longer than the ones solved for y (the DC motor's u 336 -> 1171
operations, the PVTOL's z 9 -> 11).  This benchmark runs every job in a forked child (--timeout):
nothing is shared there, and its figures are unchanged.  Left: sympy.simplify of the displayed
forms, 10.5 CPU s over models/ and the acceptance models (153 calls; 3.4 s of them return their
input or a longer form, no cheap test found that predicts it), and the solve (circle_reduced,
dependences, derivatives).

Session 16 (helper param16, issue 15 item 1), faed445 -> fa39e2b, clean worktrees: (1) within the
step an Integer compared with a Python dict is False at once (:func:`flatcli.checks.param_factor.dict_comparisons`):
sympy's ``Factors(d)`` (factor_terms, gcd_terms, cancel: every simplify) asks ``d in (None, S.One)``,
and sympify turned each dict or defaultdict into a sympy ``Dict`` of its sorted items to answer False
(Integer.__eq__ ~20 % of the display simplify under cProfile); (2) the output's derivatives D^k y
computed once for the two routes (:class:`flatcli.checks.param_values.OutputDerivatives`; before, the
flag order recomputed those of the output equations); (3) count_ops of a displayed input once.  The
same expressions everywhere: the 349 display simplify calls of models/ (derived, Smith, reduction
jobs, one process each) replayed in fresh processes give srepr-identical results, 15.8-16.1 ->
13.2-13.7 CPU s; the report of ``flatcli check models/ --jobs 2 --format json`` (all four tests)
identical (compare_reports).  Parameterization CPU s (load 3-5): /work/notes/param_times.py (one
process, memos shared) 21.3 / 19.7 -> 16.4 / 17.6 (alternated pairs); forked per job (nothing shared,
as the reduction's jobs run) 37.2 / 41.5 -> 33.1 / 37.2.  Left, as measured per job: the display
simplify ~12 s (cancel, factor_terms, trigsimp inside sympy; 260 of 349 calls return their input),
the flag order ~8 s (circle_reduced's factor and together, the chain rule's derivatives by
kernel/ore_diff), dependences ~4 s (dag_xreplace and the subtraction e(u) - e(u*), the oracle's
zero tests at 3 points: 115 calls 3 s under cProfile).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time


def _run(path: str, tests, timeout: float) -> dict:
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "report.json")
        cmd = [sys.executable, "-m", "flatcli", "check", path, "--format", "json", "-o", out, "--jobs", "1",
               "--timeout", str(timeout), "--quiet"] + [a for t in tests for a in ("--test", t)]
        start, cpu = time.perf_counter(), os.times()
        subprocess.run(cmd, check=False)
        seconds = time.perf_counter() - start
        after = os.times()
        report_cpu = (after.children_user + after.children_system) - (cpu.children_user + cpu.children_system)
        with open(out, encoding="utf-8") as fh:
            report = json.load(fh)
    report["_seconds"], report["_cpu"] = seconds, report_cpu
    return report


def summarize(report: dict, path: str) -> dict:
    rows = []
    for m in report["models"]:
        for test, r in sorted(m["tests"].items()):
            if r["verdict"] != "flat" or not r.get("flat_output"):
                continue
            p = (r.get("evidence") or {}).get("parameterization") or {}
            rows.append({"model": m["name"], "point": m["point"], "test": test, "flat_output": r["flat_output"],
                         "found": bool(p.get("found")), "route": "flag order" if p.get("where") or p.get("branches")
                         else ("output equations" if p.get("found") else None),
                         "reason": None if p.get("found") else p.get("reason"),
                         "chars": _chars(p)})
    found = sum(r["found"] for r in rows)
    return {"path": path, "flat_results": len(rows), "found": found,
            "ratio": round(found / len(rows), 3) if rows else None,
            "distinct_models_flat": len({r["model"] for r in rows}),
            "distinct_models_found": len({r["model"] for r in rows if r["found"]}),
            "seconds": round(report["_seconds"], 1), "cpu_seconds": round(report["_cpu"], 1),
            "chars": sum(r["chars"] for r in rows), "max_chars": max((r["chars"] for r in rows), default=0),
            "results": rows}


def _chars(p: dict) -> int:
    """Characters of the formulas shown (x, u and the `where` list): the size of the parameterization."""
    texts = list((p.get("x") or {}).values()) + list((p.get("u") or {}).values())
    texts += [e for _, e in p.get("where") or []]
    return sum(len(t) for t in texts)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--paths", nargs="+", default=["models/", "../shared/acceptance"])
    ap.add_argument("--test", action="append", dest="tests")
    ap.add_argument("--timeout", type=float, default=60.0)
    ap.add_argument("-o", "--output", default="benchmarks/results/parameterization.json")
    args = ap.parse_args()
    tests = args.tests or ["derived", "reduction", "smith"]
    parts = [summarize(_run(p, tests, args.timeout), p) for p in args.paths]
    flat = sum(p["flat_results"] for p in parts)
    found = sum(p["found"] for p in parts)
    out = {"load_average": [round(x, 2) for x in os.getloadavg()], "cores": os.cpu_count(),
           "chars": sum(p["chars"] for p in parts), "command": f"python benchmarks/bench_parameterization.py --paths {' '.join(args.paths)} "
                      + " ".join(f"--test {t}" for t in tests) + f" --timeout {args.timeout:g}",
           "tests": tests, "timeout_seconds": args.timeout, "flat_results": flat, "found": found,
           "ratio": round(found / flat, 3) if flat else None, "parts": parts}
    text = json.dumps(out, indent=1, sort_keys=True, ensure_ascii=False) + "\n"
    with open(args.output, "w", encoding="utf-8") as fh:
        fh.write(text)
    print(json.dumps({k: out[k] for k in ("flat_results", "found", "ratio", "chars", "load_average")}))


if __name__ == "__main__":
    main()
