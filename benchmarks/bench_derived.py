"""Derived-system test benchmarks; prints JSON (seconds per case and ratios).

usage: python benchmarks/bench_derived.py [--max-chain 14] [--max-trailers 10] [--quick]
                                          [--case-timeout 120]

* single input: nonlinear integrator chains n = 2..14, full ``single_input_check``
  (target: n = 10 under 2 s); baseline: plain sympy Theorem 9 on n = 6 (target ratio ≥ 20);
  and the full derived check (with certificate) on every single-input model of models/
  (``single_input_models``: seconds and verdict per model and grid point);
* multi input: car with n trailers, full ``multi_input_check`` (flag, Goursat decision,
  flat-output search and certificate; targets n = 3 under 1 s, n = 8 under 30 s) and
  the flag + decision alone; growth exponent of the full check over the last three
  sizes; baseline: symbolic brackets with random-substitution ranks at n = 2, 3.

Each case runs in a child process with a time limit (``--case-timeout``); a case over
the limit is reported as ``"timeout"`` and the larger sizes of that family are skipped.
"""
from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

from baseline_sympy import driftless_flag_plain, single_input_flat_plain  # noqa: E402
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


def growth_exponent(times):
    """Slope of log t against log n over the last three measured sizes."""
    ns = sorted(n for n, t in times.items() if isinstance(t, float))
    if len(ns) < 3:
        return None
    x = [math.log(n) for n in ns[-3:]]
    y = [math.log(max(times[n], 1e-6)) for n in ns[-3:]]
    return round((y[-1] - y[0]) / (x[-1] - x[0]), 2)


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
    out = {"machine_note": "2 cores shared with other jobs: timings are noisy",
           "targets": {"chain_n10_s": 2, "chain_ratio_n6": 20, "trailers_full_n3_s": 1, "trailers_full_n8_s": 30}}
    out["chain"] = family("chain", range(2, a.max_chain + 1), a.case_timeout)
    out["single_input_models"] = single_input_models(os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                                                  "..", "models"))
    out["chain_baseline_plain_sympy_n6"] = case("chain_baseline", 6, a.baseline_timeout)
    out["chain_ratio_n6"] = ratio(out["chain_baseline_plain_sympy_n6"], out["chain"].get(6))
    out["trailers_full"] = family("trailers_full", range(1, a.max_trailers + 1), a.case_timeout)
    out["trailers_full_growth_exponent"] = growth_exponent(out["trailers_full"])
    out["trailers_flag"] = family("trailers_flag", range(1, a.max_trailers + 1), a.case_timeout)
    out["trailers_flag_growth_exponent"] = growth_exponent(out["trailers_flag"])
    for n in (2, 3):
        if n <= a.max_trailers:
            b = case("trailers_baseline", n, a.baseline_timeout)
            out[f"trailers_baseline_plain_sympy_n{n}"] = b
            out[f"trailers_ratio_full_n{n}"] = ratio(b, out["trailers_full"].get(n))
            out[f"trailers_ratio_flag_n{n}"] = ratio(b, out["trailers_flag"].get(n))
    print(json.dumps(out, indent=2, sort_keys=True))


if __name__ == "__main__":
    main()
