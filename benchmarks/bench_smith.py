"""Seconds per model for the Smith / moving-frame test, printed as JSON.

usage: PYTHONPATH=. python benchmarks/bench_smith.py [--repeat N] [--all] [--item5] [--rewrites SEEDS] [FILE ...]

Targets (issue 6): car < 2 s, pendulum < 10 s, car with one trailer < 30 s.
``--all`` adds the car with two trailers and the remaining acceptance models.
``--item5`` adds the model files of issue 6, item 5 (car explicit and implicit,
pendulum, quadratic non-flat example, averaged Kapitsa pendulum and ball and
beam, PVTOL, car with one and two trailers, the uncontrollable systems) and the
ones that used to time out (crane, Kapitsa pendulum, 3D rigid body); FILE
arguments add model files.  A model file is checked at every grid point of its
sweep (name ``model@a=2``).  Each model is checked ``--repeat`` times (default
1) in this process; the best time is reported.  ``--rewrites 0,1`` adds, for every explicit
model, its rewrites by :func:`flatcli.rewrite.rewrite_model` (state map and feedback) with those
seeds (name ``model~rw0``): the in-process view of ``bench_invariance.py --tests smith``.

Invariance of the test on rewritten models (issue 12, item 6), ``bench_invariance.py --tests smith
--kinds both --seeds 0,1 --timeout 10 --jobs 1`` on the 59 explicit models and cores (61 points, 122
rewrites), see ``benchmarks/results/invariance_smith.json``, measured on the shared 2-core machine
(1-minute load 4-5 during both runs, so the seconds are inflated), before (6cb9265) -> after
(1e31240): smith decided on 46 -> 50 of 61 originals; kept its verdict on 57 of 92 -> 73 of 100
decided (original, rewrite) pairs; timeouts 11 -> 0 on originals and 42 -> 4 on rewrites (left: the
12-state 3D rigid body x2, and one rewrite each of core_exp_surface_drift and
core_no_real_line_3_drift, which land on either side of 10 s from run to run); no contradiction, no
wrong verdict. Gained (none lost): on rewrites the single-input models decided by values (cart-pole
in both model files, ball and beam, Kapitsa pendulum: not_flat; nonlinear chain, DC motor: flat) and
PVTOL seed 0 (core, mi_, mech_, reduction_), the extended unicycle seed 1; on originals
mech_cart_pole, mi_pvtol, mech_pvtol, mi_car_3_trailers (timeouts before). Still lost (Smith
decomposition abandoned at a coefficient derivative above 5000 operations, or the 8 s budget): the
multi-input rewrites of the cars with trailers, chained 5, satellite, PVTOL seed 1. Seconds per job
(mean, original -> rewritten): before 4.1 -> 6.4, after 2.2 -> 3.9 (the before/after JSON:
``invariance_smith_before.json``, ``invariance_smith.json``).

Speed (issue 15 items 1 and 3, issue 12 item 6; ``benchmarks/results/smith_speed.json``), before 01ba5cd,
after 6a8d267, on the shared 2-core machine under loads of 2 to 6 from the other sessions: compare CPU
seconds; wall seconds only within one run.  ``flatcli check models/ --test smith --jobs 1`` (51 jobs),
back to back at a load of 3 -> 1.5: job seconds 96.8 -> 63.2 (mi_satellite 14.1 -> 14.4 of them, its
parameterization), CPU 86.4 -> 64.1 s (89.5 -> 68.7 s at a load of 4 earlier); the report is
byte-identical to 01ba5cd's (made at a load of 1.8), so are the acceptance suite's and the golden
report.  A smith job also parameterizes a flat output (checks/parameterization.py, not this test):
mi_satellite is 1.2 s of test and 12.2 s of parameterization; over 35 points 53 s of test, 30 s of it.
This script, ``--rewrites 0,1 models/*.yaml``: before (load 2 to 3.9) the 90 rewrites took 4.1 s on
average, at most 21.2 s, 5 over 10 s (reduction_rigid_body_3d rw0 and rw1, mi_hilbert_monge rw1,
si_nonlinear_chain5 rw1, mech_rolling_disk rw1); after, at most 6.0 CPU s each (mean 1.5), none
over the 8 s budget, so on an idle machine all end within 10 s; at a load of 4 the wall clock
showed 2 over 10 s (max 12.4), at a load of 3 to 6.5 it showed 13 (max 18.3): the CPU is shared.
What made it faster, with every zero/rank decision and every bound unchanged: ``normalize``
memoised; ``count_ops`` memoised per subexpression (kernel/opcount.py, the same count); the series'
Picard iteration runs each step at the truncation it makes exact, products as one convolution,
values-only series for the tangent ranks; the search's series certificate reused for the display.
What bounds the rewrites: the test's 8 s budget counts CPU seconds (with the wall clock, reports
changed with the load: at a load of 4, 01ba5cd stopped a DIP point, mi_pvtol and mi_chained_4 rw0 on
the clock); it is checked before every new derivative, between the partial derivatives of a total
one and at every candidate of the search; P(F) is normalised during half of it and described, not
printed, once it is spent; one input: ω ∧ dω = 0 decided at the seeded points is not rebuilt
symbolically (a rewritten DC motor spent its clock in one cancel of dω: flat with a certified output
now, flat without one before).

Where a smith job's time goes (issue 15 item 1; ``smith_speed.json``, ``issue15_item1_profile``), at
c19b0a1 in process over models/ (51 jobs), CPU seconds at a load of 6-8 from the other sessions:
52.1 in all, the check 36.1, the parameterization of the flat output 16.0 (31 %:
checks/parameterization.py, not this test; reduction_car_2_trailers 2.0-3.8, mi_satellite 2.2,
mi_car_2_trailers 1.3); in the check, the Smith decomposition of P(F) 17.5, the search of M 6.9, U
for the report 6.0, P(F) 4.0.  By kind of work: ``sympy.cancel`` in ``normalize`` about 43 % (of which
its rewriting passes ``factor_terms`` and ``signsimp`` half), the total derivatives (``sympy.diff``,
kernel/jets.py) about 30 %.  23 of the 36 s are jobs that end inconclusive at a deterministic bound
(the six double inverted pendulum points, the cranes, the 3D rigid body, the rolling disk): their
reports show P(F) only, but the bound is reached by the same symbolic steps.  No fixed cost
dominates the small jobs (4-16 ms in process, 11-28 ms in the runner).  A prototype that reduces
p/q in Q[generators] directly (the same expression as ``sympy.cancel`` on all 2490 + 997 calls of
models/ and the acceptance suite: cancel 14.1 -> 4.0 CPU s; smith job seconds 235 -> 142 at loads
6.1-6.7 -> 4.6-5.2, not back to back) was not landed: it hangs on a sum of many fractions in
tests/test_ore.py::test_pendulum_section_5_3 (no gcd while combining denominators), and it changes
the acceptance batch's l11_pendulum parameterization text (that parameterization depends on what
the process computed before: alone the same bytes).

Session 11 (issue 15 item 1, issue 12 item 6; ``smith_speed.json``, ``issue15_item1_session11``), CPU
seconds in process per smith job of models/ (51 jobs: the check, the certificate, the
parameterization; /tmp script of ``flatcli.checks.run_check`` with a ``before_parameterization``
mark), clean worktrees run at the same time.  Bisect: c19b0a1 61.35 (check 42.9, parameterization
18.4) vs e280c66 61.04 (41.9, 19.1) at a load of 2-5: no growth in CPU; the growth of the runner's
job seconds is the machine's load.  The one job that grew is si_dc_motor_field_controlled's
parameterization, 0.71 -> 1.37 s (si_flexible_joint 0.33 -> 0.50): ``_depends`` decides at points
whose radicals are now evaluated by kernel/tower.power_mod, radical_parts and
tower_roots.residue_root (the tower's q-th roots, 0ce1626 / a24ffd6), not the re-solving of 14f70a3.
Faster by method, every expression unchanged: ``normalize``'s cancel computed in Q[generators]
(kernel/ore_cancel.py: the very result of ``sympy.cancel``, checked on all 2575 + 1006 calls of
models/ and the acceptance suite; a sum's denominators brought to their lcm, which the smith10
prototype lacked), and every partial derivative of the total derivatives, the parameterization
and the forms by one memoized walk that applies each node's own sympy rule (kernel/ore_diff.py:
``sympy.diff`` builds a Derivative per node, walks each subtree for its free symbols and asks
``is_zero`` of every result; the same expression on all 2382 + 813 calls, 11.8 -> 2.4 CPU s).  e280c66 -> after, both
at once at a load of 7-9: 58.4 -> 34.2 CPU s (-41 %; check 38.2 -> 17.0, certificate 1.7 -> 1.6,
parameterization 18.5 -> 15.6), 48 of 51 jobs faster, the 22 jobs under 0.5 s 4.05 -> 3.24 s.  The
smith JSON report of models/ is identical (benchmarks/compare_reports.py) and the same bytes for
PYTHONHASHSEED 0 and 1.  The runner, ``flatcli check models/ --test smith --jobs 1`` (both at once, load
7.8-10): CPU (user + sys) 72.5 -> 42.7 s, smith job seconds 541.6 -> 322.9 (wall: about 8x the idle
machine's 54.2 s at that load; the ratio, 0.60, is what carries over).  The rewritten ball and beam (``rewrite_model(mi_ball_and_beam_averaged,
1)``): its flag order eliminates the inputs into each other, and back-substituted the solutions are
DAGs of ~900 nodes and trees of over 10^6; sympy's ``free_symbols`` and ``xreplace`` walked them as
trees (57 CPU s, then the job's time limit); with DAG walks (param_solvers.dag_free_symbols,
dag_xreplace) and the bound ABSTRACT_MAX_OPS = 20000 tree nodes on the back-substituted solutions,
named in the reason, its parameterization gives up in 1.2 s (no solution of models/ or the
acceptance suite reaches 311 nodes there).

Session 14 (issue 15 item 1; ``smith_speed.json``, ``issue15_item1_session14``): every smith job of
models/ in a forked child, CPU seconds (``benchmarks/bench_smith_jobs.py``), 56d2813 -> 59bc2a1
alternated at a load of 3.7-4.0: 69.1 / 56.8 -> 44.7 / 43.2 (the check 47.3 / 39.3 -> 29.1 / 27.6; the
parameterization of the flat outputs, not this test, about 15 s of the rest); the sums of per-job minima
56.3 -> 41.9 (check 39.2 -> 26.5).  By method, every report identical: the value route evaluates the
series of P(F) at a point once for all column preferences; the Pythagorean reduction of ``normalize``
on exponent vectors in Q[generators]; Cauchy products of dual-number series by Kronecker substitution
(``kernel/dual_pack.py``); the Picard trajectory remembered per system and point objects; one walk of
``cancel``'s generators and sympy's generator order from each generator's key; and sympy.physics.units
(imported by ``sympy.simplify`` at its first call, 0.2 s) imported with the test before the runner forks.
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import sys
import time

import sympy as sp

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))

from flatcli.checks import smith  # noqa: E402
from flatcli.checks.options import CheckOptions  # noqa: E402
from flatcli.model import Model, jet_symbol  # noqa: E402

ACCEPTANCE = os.path.join(os.path.dirname(os.path.dirname(HERE)), "shared", "acceptance")
TARGETS = {"car": 2.0, "car_implicit": 2.0, "pendulum": 10.0, "car_1_trailer": 30.0}
MODELS = os.path.join(os.path.dirname(HERE), "models")
ITEM5 = [os.path.join(ACCEPTANCE, n + ".yaml") for n in
         ("al08_car", "al08_car_implicit", "l11_pendulum", "l11_nonflat_quadratic", "r92_kapitsa_averaged",
          "r92_ball_and_beam_averaged", "r92_uncontrollable_3x2")] + \
        [os.path.join(MODELS, n + ".yaml") for n in
         ("mi_pvtol", "reduction_pvtol", "mi_car_1_trailer", "mi_car_2_trailers", "mi_uncontrollable_3x2",
          "mi_uncontrollable_integrators", "si_uncontrollable", "mi_crane_2d", "si_kapitsa_pendulum",
          "reduction_rigid_body_3d")]


def car_with_trailers(n: int) -> Model:
    """Kinematic car (speed v, steering rate w, steering angle ph) with n trailers hitched on the rear axle.

    States (x, y) = the last trailer's axle, th0 = car heading, th_i trailer headings, unit lengths
    (Rouchon, Fliess, Lévine, Martin 1993).  Flat output: (x, y).
    """
    x, y, ph, v, w = sp.symbols("x y ph v w")
    th = sp.symbols(f"th0:{n + 1}")
    # speed of trailer i: v_i = v_{i-1} cos(th_{i-1} - th_i)
    speeds = [v]
    for i in range(1, n + 1):
        speeds.append(speeds[-1] * sp.cos(th[i - 1] - th[i]))
    rhs = [speeds[n] * sp.cos(th[n]), speeds[n] * sp.sin(th[n]), v * sp.tan(ph)]
    for i in range(1, n + 1):
        rhs.append(speeds[i - 1] * sp.sin(th[i - 1] - th[i]))
    rhs.append(w)
    states = (x, y) + tuple(th) + (ph,)
    return Model(name=f"car_{n}_trailer", path="", sha256="", kind="explicit", states=states, inputs=(v, w),
                 equations=tuple(rhs))


def builtin_models():
    x, y, th, u, phi, z = sp.symbols("x y theta u phi z")
    a = sp.Symbol("a", positive=True)
    from flatcli.model import Parameter
    yield "car", Model(name="car", path="", sha256="", kind="explicit", states=(x, y, th), inputs=(u, phi),
                       equations=(u * sp.cos(th), u * sp.sin(th), u * sp.tan(phi)))
    yield "car_implicit", Model(name="car_implicit", path="", sha256="", kind="implicit", variables=(x, y, th),
                                implicit=(jet_symbol(x, 1) * sp.sin(th) - jet_symbol(y, 1) * sp.cos(th),))
    yield "pendulum", Model(name="pendulum", path="", sha256="", kind="implicit", variables=(x, z, th),
                            implicit=(a * jet_symbol(th, 2) + jet_symbol(x, 2) * sp.cos(th)
                                      - (jet_symbol(z, 2) + 1) * sp.sin(th),),
                            parameters=(Parameter("a", a, None, ("positive",)),))
    yield "car_1_trailer", car_with_trailers(1)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--all", action="store_true")
    ap.add_argument("--item5", action="store_true")
    ap.add_argument("--rewrites", default="", help="comma-separated rewrite seeds (state map and feedback)")
    ap.add_argument("files", nargs="*")
    args = ap.parse_args(argv)
    models = list(builtin_models())
    files = list(args.files) + ([f for f in ITEM5 if os.path.exists(f)] if args.item5 else [])
    if files:
        from flatcli.loader import load_model
        from flatcli.runner import grid_points, point_values
        for path in files:
            m = load_model(path)
            for point in grid_points(m):
                tag = m.name + "".join(f"@{k}={v}" for k, v in point)
                models.append((tag, m.substitute(point_values(m, point))))
    if args.all:
        models.append(("car_2_trailers", car_with_trailers(2)))
        if os.path.isdir(ACCEPTANCE):
            from flatcli.loader import load_model
            for path in sorted(glob.glob(os.path.join(ACCEPTANCE, "*.yaml"))):
                m = load_model(path)
                models.append((m.name, m.substitute(m.default_point())))
    if args.rewrites:
        from flatcli.rewrite import rewrite_model
        seeds = [int(s) for s in args.rewrites.split(",")]
        models += [(f"{name}~rw{s}", rewrite_model(m, s)) for name, m in list(models) if m.kind == "explicit"
                   for s in seeds]
    out = {"test": "smith", "seconds": {}, "cpu_seconds": {}, "verdicts": {}, "reasons": {}, "targets": TARGETS,
           "within_target": {}, "load_before": os.getloadavg(), "cores": os.cpu_count()}
    for name, model in models:
        best = cpu = None
        for _ in range(max(1, args.repeat)):
            t0, c0 = time.perf_counter(), time.process_time()
            res = smith.check(model, CheckOptions())
            dt, dc = time.perf_counter() - t0, time.process_time() - c0
            best = dt if best is None else min(best, dt)
            cpu = dc if cpu is None else min(cpu, dc)
        out["seconds"][name] = round(best, 3)
        out["cpu_seconds"][name] = round(cpu, 3)
        out["verdicts"][name] = res.verdict
        if res.verdict != "flat":
            out["reasons"][name] = res.reason
        print(f"{name}: {best:.2f} s {res.verdict}", file=sys.stderr, flush=True)
        if name in TARGETS:
            out["within_target"][name] = best < TARGETS[name]
    out["load_after"] = os.getloadavg()
    out["summary"] = summary(out)
    print(json.dumps(out, indent=2, sort_keys=True))
    return 0 if all(out["within_target"].values()) else 1


def summary(out: dict, limit: float = 10.0) -> dict:
    """Totals of a run: seconds over the models as written and over their rewrites (``~rw``), the
    rewrites' mean and max, and those over ``limit`` seconds (issue 12, item 6)."""
    def part(rewritten: bool, key: str) -> dict:
        return {k: v for k, v in out[key].items() if ("~rw" in k) == rewritten}
    orig, rw, rw_cpu = part(False, "seconds"), part(True, "seconds"), part(True, "cpu_seconds")
    return {"originals": len(orig), "originals_seconds": round(sum(orig.values()), 1),
            "originals_cpu_seconds": round(sum(part(False, "cpu_seconds").values()), 1),
            "rewrites": len(rw), "rewrites_seconds": round(sum(rw.values()), 1),
            "rewrites_cpu_seconds": round(sum(rw_cpu.values()), 1),
            "rewrites_mean_seconds": round(sum(rw.values()) / len(rw), 2) if rw else None,
            "rewrites_max_seconds": max(rw.values(), default=None),
            f"rewrites_over_{limit:g}_s": sorted(k for k, v in rw.items() if v > limit)}


if __name__ == "__main__":
    sys.exit(main())
