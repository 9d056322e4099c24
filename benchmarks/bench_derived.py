"""Derived-system test benchmarks; prints JSON (seconds per case, ratios, the numeric limit).

usage: python benchmarks/bench_derived.py [--max-chain 14] [--max-trailers 10] [--quick]
                                          [--case-timeout 120]

* single input: nonlinear integrator chains n = 2..14, full ``single_input_check``
  (targets: n = 10 under 2 s, n = 14 under 10 s); baseline: plain sympy Theorem 9 on n = 6
  (target ratio ≥ 20); and the full derived check (with certificate) on every single-input
  model of models/ (``single_input_models``: seconds and verdict per model and grid point);
* multi input: car with n trailers, full ``multi_input_check`` (flag, Goursat decision,
  flat-output search and certificate; targets n = 3 under 1 s, n = 8 under 5 s, n = 10 under
  30 s) and the flag + decision alone; growth exponents: the slope of log t against log n fitted
  over n = 4..10 (goal ≤ 4); baseline: symbolic brackets with random-substitution ranks at n = 2, 3;
* the numeric limit (issue 15 item 2, :mod:`numeric_limit`): the same brackets ad_A^k B of each
  flag evaluated at one point in floating point by forward (Taylor) mode, per size, and the ratio
  of flatcli's time to it (``*_limit``, ``*_limit_ratio_*``).

Each case runs in a child process with a time limit (``--case-timeout``); a case over
the limit is reported as ``"timeout"`` and the larger sizes of that family are skipped.  The
output records the core count and the load average before and after the run.

Measured on 2 cores shared with two other engineers' jobs (2026-12-17).  Same conditions, one
process after the other, in-process ``multi_input_check`` (before: a worktree of 01ba5cd; load
average 6.1–6.5 during both):

===============================================  ===========  ==========
car with n trailers, full derived check          before       after
===============================================  ===========  ==========
n = 8: total (flag, decision, ansatz, cert.)     27.4 s       8.1 s
       flag + decision                            1.95 s       0.83 s
       flat-output ansatz                        19.2 s       5.1 s
n = 9: total                                     79.1 s      14.7 s
       flag + decision                           12.9 s        1.1 s
===============================================  ===========  ==========

At load 3.3: n = 8 4.5 s and n = 10 9.3 s (after).  This script's run committed in
benchmarks/results/derived.json (load 3.9 before, 5.0 after): trailers n = 8 9.4 s, n = 9 17.7 s,
n = 10 19.4 s (before: 15.6 s idle, 46 s, over 60 s), growth exponent over n = 4..10 2.70 (flag +
decision 3.31); chain n = 14 2.5 s (the chain was already under 2 s at 01ba5cd: the certificate's
series had been sped up before this change); numeric limit (flag brackets at one point in
floats) 0.055 s at n = 10, flatcli's full check 350 times that, its flag + decision 38 times.
The certificate's share (1.8 s of 8.1 s at n = 8) comes from kernel/series.py, not changed here.

Where the time went before (cProfile of the car with 8 trailers, 25 s under the profiler): the
flat-output search's ansatz, a dense GF(p) elimination of ~480 columns in pure Python (11.7 s,
O(n⁶)); the certificate's Taylor series (6.4 s); and the flag and decision (1.8 s at n = 8 but
18.5 s at n = 9: ad_A^k B multiplied out has 4.5 times the terms of ad_A^(k-1) B — 48 575 terms at
k = 12 for 9 trailers — and its Jacobian is differentiated from them).  After: the brackets'
values and Jacobians at points come from Taylor series along the flow of A
(flatcli/kernel/ring_flows.py, polynomial), the coefficients of the kernel of dh stay lazy, and
the ansatz's elimination packs each row into one integer (flatcli/kernel/packed_echelon.py).

The derived jobs of models/ (issue 15 item 1, 2026-12-18; ``benchmarks/results/derived_jobs.json``):
CPU seconds per job in process, the check and the parameterization of its flat output apart (each
job as the runner runs it: ``derived.check`` then ``with_parameterization``), worktrees of cd98098
(before) and 43028b9 (after) one after the other at load 8-9.5:

=======================================  ==========  ==========
51 derived jobs of models/               before      after
=======================================  ==========  ==========
check                                    26.4 s      14.1 s
parameterization (not changed here)      27.5 s      26.2 s
the 6 points of r92_double_inv._sweep    14.5 s       5.0 s
mech_double_inverted_pendulum             4.3 s       2.6 s
mi_crane_3d                               1.8 s       1.4 s
=======================================  ==========  ==========

The parameterization (checks/parameterization.py) is half of a derived job's time (27.5 of 53.9 s
before): the total falls by 25 %, the check by 47 %.  Bisect (c19b0a1 -> e280c66, same script, load
2.8-6.9): check 19.0 -> 25.6 s, all of it in the inconclusive double pendulums (r92 sweep 1.1-1.5 ->
2.0-3.0 s per point): the velocity-input route (54f4818) runs after every other route has failed and,
on the r92 pendulum, its only subset is the inputs themselves (f_I = u), a replay of the whole
prolongation search.  What changed: that subset is skipped (derived_velocity._scaled_inputs); the
flow series of a bracket chain is computed to the order asked for, at least 2 (it was at least 4:
the trials ask k = 1, 2); the ring's generator scan is one cached traversal per expression; a ring
whose expressions needed QQ is not tried over ZZ again for their prolongations; the x-flat search's
kernel is computed within the far rows' echelon form.  The JSON report of ``flatcli check models/
--test derived`` is identical to cd98098's (benchmarks/compare_reports.py, PYTHONHASHSEED 0 and 1),
the golden report byte-identical.  The car with trailers in the same conditions: n = 8 2.9 -> 2.5 s,
n = 10 5.0-5.4 -> 5.6-5.8 s (full multi_input_check, noise of this load).

The 3D crane's rewrites (issue 12 item 6, issue 20 line 3): the x-flat search's dictionary of the
factors the equations divide by (r, sin θ; a rewrite's r = cos(2 z7/3) − z2 or z8) times the circle
functions and their pairs finds the load position, certified: mi_crane_3d rw0, rw0-state, rw1,
rw1-state inconclusive (timeout) -> flat, 7.7 / 4.5 / 10.8 / 5.5 CPU s in process at load 6-7
(mech_crane_2d rw1: 10.2 -> 9.2 s).  ``bench_invariance.py --tests derived --seeds 0,1 --timeout 20
--jobs 2 --only mi_crane_3d mech_crane_2d mi_crane_2d reduction_crane`` at 43028b9, load 8-9.5
(``results/invariance_cranes_derived.json``): the 2D cranes' 18 rewrites flat (mech_crane_2d's at
11-19.6 s wall), the 3D crane's four still over 20 s wall at that load (2 cores, 9 runnable
processes: about 3-4 wall seconds per CPU second), its two feedback rewrites flat.

Rewritten implicit models (issue 15 item 3, 2026-12-18): ``PYTHONPATH=. python
benchmarks/bench_invariance.py --no-cores --only si_second_order_example
r92_double_inverted_pendulum_sweep mech_double_inverted_pendulum --tests derived --seeds 0,1
--timeout 20 --jobs 1`` (16 rewritten pairs: the state maps of the three implicit models at their
8 grid points), a worktree of fd2681d (before) and the working tree at 4ecd5a6 (after; the other
engineers' uncommitted files are listed in the JSON, none of them in the derived test) one after the
other, load average 3.3-3.8 (``results/invariance_implicit_derived_before.json``, ``..._derived.json``):

=====================================  ==============  ==============
derived test, 16 rewritten pairs       before          after
=====================================  ==============  ==============
same verdict as the original           13 / 16         16 / 16
timeouts (20 s)                        3               0
slowest rewritten job                  20.0 s          6.5 s (8.4 s in a second run, load 3.8)
all 16 rewritten jobs                  129.4 s         22.8 s
the 8 original jobs                    15.1 s          6.1 s
wall time of the benchmark             144.9 s         29.3 s
=====================================  ==============  ==============

(At the previous session's load of 9, --jobs 2: 8 of 16 timeouts, ``results/invariance_implicit.json``.)
Where the time went (py-spy on the double pendulum's rewrite rw0, state map): the explicit form
the implicit equations give after a change of coordinates is a rational expression of 158 000
characters (70 000 operations as a tree; the models' own are at most 1 686); converting it into the
differential ring took 12 s per flag (again for every prolongation trial), and the series of its
600-term numerators along the drift's flow 50 s.  After: the drift is read through its equations
A h + r = 0 (kernel/ring_implicit.py, kernel/ring_fields.py ``ImplicitField``: values, Jacobians
and flow series at points mod p, the series kept and extended from K = 2 to 4 instead of
recomputed, one run of the drift's series for all input fields), never converted.  What still needs
the solved form as an expression (a pair bracket of chains multiplied out, the affine form of the
feedback classes, the x-flat search, the velocity forms, the printed explicit form) is not run when
it is over ``jets.SOLVED_FORM_BOUND`` (5000 operations) and the result names the bound: the
rewrite rw0 of the double pendulum and the r92 sweep's rw1 at I2 = 0.5, n1 = 14 stop in their
derived flags that way (inconclusive, as the originals), the others run the flag and the whole
prolongation search (r92's rw0 has no branch-free explicit form: inconclusive, as before).  The models/ report of
``--test derived`` is identical (compare_reports, PYTHONHASHSEED 0 and 1), the golden report
byte-identical.

Session 14 (2026-12-18, ``results/derived_speed.json``; load 1.8-4.8, in-process CPU, worktrees of
56d2813 before and 38d0074 after, alternated): the 51 derived jobs of models/ 33.8 / 29.0 -> 29.1 /
27.4 CPU s (check 14.7 / 12.9 -> 12.1 / 11.4, parameterization 19.1 / 16.1 -> 17.0 / 16.0: the
parameterization, checks/param*.py, is over half of a derived job), reports identical.  What changed:
the x-flat search's exact second brackets in gmpy2 integers and rationals (kernel/ring_second.py),
the velocity route's "det B free of the states" by the GF(p) gradient of det (derived_velocity), ∂f/∂u
of the affine form differentiating only the terms holding u (derived_multi.partial_of_terms).  Rewritten
jobs (check + parameterization, A/B job by job): mech_crane_2d rw1 9.2 -> 5.9 s, rw0-state 6.7 -> 5.7,
mi_crane_3d rw1 19.0 -> 14.9, rw0 12.8 -> 11.8 (10 states; still over 10 s: its x-flat search, 5 dictionaries
of up to 465 functions, and 12 prolongation trials), the double pendulum's rw1-state 5.7 -> 4.9.
"""
from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import sys
import time

import sympy

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from baseline_sympy import driftless_flag_plain, single_input_flat_plain  # noqa: E402
from numeric_limit import timed_limit  # noqa: E402
from systems import car_with_trailers, nonlinear_chain  # noqa: E402

from flatcli.checks.derived import single_input_check  # noqa: E402
from flatcli.checks.derived_multi import decided_class, multi_input_check  # noqa: E402
from flatcli.checks.options import CheckOptions  # noqa: E402
from flatcli.kernel.distributions import derived_flag, system_distribution, system_manifold  # noqa: E402


def timed(fn, *a):
    t = time.perf_counter()
    out = fn(*a)
    return time.perf_counter() - t, out


def _run_case(kind, n, queue):
    opt = CheckOptions()
    if kind == "chain":
        s, r = timed(single_input_check, nonlinear_chain(n), opt.oracle(), opt)
        ok = r.verdict == "flat"
    elif kind == "trailers_full":
        s, r = timed(multi_input_check, car_with_trailers(n), opt.oracle(), opt)
        ok = r.verdict == "flat" and bool(r.flat_output)
    elif kind == "trailers_flag":
        sysn = car_with_trailers(n)

        def flag_and_class():
            o = opt.oracle()
            M = system_manifold(sysn)
            X0, V = system_distribution(sysn, M)
            derived_flag(M, X0, V, o)
            return decided_class(sysn, o, {})
        s, dec = timed(flag_and_class)
        ok = bool(dec) and dec[0] == "flat"
    elif kind == "chain_baseline":
        s, ok = timed(single_input_flat_plain, nonlinear_chain(n))
    else:
        s, _ = timed(driftless_flag_plain, car_with_trailers(n))
        ok = True
    queue.put((round(s, 3), ok))


def case(kind, n, limit):
    """Seconds of one case in a child process, or "timeout"."""
    q = multiprocessing.Queue()
    p = multiprocessing.Process(target=_run_case, args=(kind, n, q))
    p.start()
    p.join(limit)
    if p.is_alive():
        p.terminate()
        p.join()
        return "timeout"
    s, ok = q.get()
    assert ok, (kind, n)
    return s


def growth_exponent(times, lo: int = 4, hi: int = 10):
    """Least-squares slope of log t against log n over the measured sizes lo..hi (None with fewer
    than three)."""
    ns = sorted(n for n, t in times.items() if isinstance(t, float) and lo <= n <= hi)
    if len(ns) < 3:
        return None
    x = [math.log(n) for n in ns]
    y = [math.log(max(times[n], 1e-6)) for n in ns]
    mx, my = sum(x) / len(x), sum(y) / len(y)
    return round(sum((a - mx) * (b - my) for a, b in zip(x, y)) / sum((a - mx) ** 2 for a in x), 2)


def numeric_limit(kind: str, n: int) -> float:
    """Seconds (best of three) to evaluate the flag's brackets ad_A^k B at one point in floating
    point by forward mode (:mod:`numeric_limit`), building the series program from the sympy
    expressions included: the car's drive and steering fields (k ≤ n + 1), the chain's drift and
    ∂u (k ≤ n)."""
    if kind == "trailers":
        s = car_with_trailers(n)
        v, w = s.inputs
        variables = list(s.states)
        A, B, K = [sympy.diff(e, v) for e in s.f], [sympy.diff(e, w) for e in s.f], n + 1
    else:
        s = nonlinear_chain(n)
        variables = list(s.states) + list(s.inputs)
        A, B, K = list(s.f) + [0], [0] * n + [1], n
    point = [0.1 + 0.37 * i for i in range(len(variables))]
    return round(min(timed_limit(variables, A, B, point, K)[0] for _ in range(3)), 4)     # best of 3


def limits(kind: str, times: dict, label: str, out: dict) -> None:
    """The numeric limit per measured size and flatcli's time over it, into ``out``."""
    lim = {n: numeric_limit(kind, n) for n, t in times.items() if isinstance(t, float) and n >= 2}
    out[f"{label}_limit"] = lim
    out[f"{label}_limit_ratio"] = {n: ratio(times[n], lim[n]) for n in lim}


def family(kind, sizes, limit):
    out = {}
    for n in sizes:
        out[n] = case(kind, n, limit)
        if out[n] == "timeout":
            break
    return out


def single_input_models(root: str):
    """Seconds of the derived check on each single-input model of ``root`` (every grid point)."""
    from flatcli.checks import get_check
    from flatcli.loader import discover, load_model
    from flatcli.runner import grid_points, point_values
    out = {}
    for path in discover([root]):
        model = load_model(path)
        if not model.is_explicit or len(model.inputs) != 1:
            continue
        for point in grid_points(model):
            at = model.substitute(point_values(model, point))
            label = model.name + "".join(f" {k}={v}" for k, v in point)
            s, r = timed(get_check("derived"), at, CheckOptions())
            out[label] = {"seconds": round(s, 3), "verdict": r.verdict}
    return out


def ratio(base, ours):
    if isinstance(base, float) and isinstance(ours, float) and ours > 0:
        return round(base / ours, 1)
    return None


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--max-chain", type=int, default=14)
    ap.add_argument("--max-trailers", type=int, default=10)
    ap.add_argument("--case-timeout", type=float, default=120.0)
    ap.add_argument("--baseline-timeout", type=float, default=600.0)
    ap.add_argument("--quick", action="store_true", help="small sizes only (smoke test)")
    a = ap.parse_args()
    if a.quick:
        a.max_chain, a.max_trailers = 6, 3
    out = {"machine": {"cores": os.cpu_count(), "load_average_before": [round(x, 2) for x in os.getloadavg()]},
           "machine_note": "2 cores shared with other jobs: timings are noisy",
           "targets": {"chain_n10_s": 2, "chain_n14_s": 10, "chain_ratio_n6": 20, "trailers_full_n3_s": 1,
                       "trailers_full_n8_s": 5, "trailers_full_n10_s": 30, "growth_exponent_n4_10": 4}}
    out["chain"] = family("chain", range(2, a.max_chain + 1), a.case_timeout)
    limits("chain", out["chain"], "chain", out)
    out["chain_growth_exponent"] = growth_exponent(out["chain"])
    out["single_input_models"] = single_input_models(os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                                                  "..", "models"))
    out["chain_baseline_plain_sympy_n6"] = case("chain_baseline", 6, a.baseline_timeout)
    out["chain_ratio_n6"] = ratio(out["chain_baseline_plain_sympy_n6"], out["chain"].get(6))
    out["trailers_full"] = family("trailers_full", range(1, a.max_trailers + 1), a.case_timeout)
    out["trailers_full_growth_exponent"] = growth_exponent(out["trailers_full"])
    out["trailers_flag"] = family("trailers_flag", range(1, a.max_trailers + 1), a.case_timeout)
    out["trailers_flag_growth_exponent"] = growth_exponent(out["trailers_flag"])
    limits("trailers", out["trailers_full"], "trailers_full", out)
    out["trailers_flag_limit_ratio"] = {n: ratio(out["trailers_flag"].get(n), out["trailers_full_limit"][n])
                                        for n in out["trailers_full_limit"]}
    for n in (2, 3):
        if n <= a.max_trailers:
            b = case("trailers_baseline", n, a.baseline_timeout)
            out[f"trailers_baseline_plain_sympy_n{n}"] = b
            out[f"trailers_ratio_full_n{n}"] = ratio(b, out["trailers_full"].get(n))
            out[f"trailers_ratio_flag_n{n}"] = ratio(b, out["trailers_flag"].get(n))
    out["machine"]["load_average_after"] = [round(x, 2) for x in os.getloadavg()]
    print(json.dumps(out, indent=2, sort_keys=True))


if __name__ == "__main__":
    main()
