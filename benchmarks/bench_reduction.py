"""Seconds of the reduction test (Rathinam-Sluis 1995 §3) on the worked examples.

usage: PYTHONPATH=. python benchmarks/bench_reduction.py [--repeat N] [--seed S] [--skip-slow] [MODEL.yaml ...]

Runs ``flatcli.checks.reduction.check`` (in process, after one warm-up import
of sympy) on example (4) of the paper (both forms), the pendulum of Lévine
§5.3, the coupled rigid bodies of §4.1, and the models/reduction_*.yaml files
(PVTOL, car with two trailers, crane, 3D rigid body of §4.2), and prints one
JSON object: per model the best wall-clock time over the repeats, the verdict,
the number of cases of the tree, and the target where the issue sets one
(targets apply to the default model list only; the 1-minute load average is
printed because the machine is shared and wall-clock times scale with it)
(example (4) under 0.5 s, coupled rigid bodies under 60 s; for reference, a
plain sympy derived-flag script with ``simplify`` took 11 s on example (4),
and one on the pendulum family did not finish in 10 minutes).  Exit 1 if a
target is missed.

Measured 2026-12-13 (seed 0, shared 2-core machine, 1-minute load 2.5; the 3D
rigid body at load about 5): example (4) implicit 0.106 s, explicit 0.084 s;
pendulum family 0.20 s; coupled rigid bodies 2.77 s; PVTOL 0.48 s; crane 0.50 s;
car with two trailers 4.8 s; 3D rigid body about 200 s (41 case nodes, the
paper's cases 1-6 at the root; `--skip-slow` leaves it out).
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..")
ACCEPTANCE = os.path.join(ROOT, "..", "shared", "acceptance")

MODELS = [
    (os.path.join(ACCEPTANCE, "rs95_example4_implicit.yaml"), 0.5),
    (os.path.join(ACCEPTANCE, "rs95_example4_explicit.yaml"), 0.5),
    (os.path.join(ACCEPTANCE, "l11_pendulum.yaml"), None),
    (os.path.join(ACCEPTANCE, "rs95_coupled_rigid_bodies.yaml"), 60.0),
    (os.path.join(ROOT, "models", "reduction_pvtol.yaml"), None),
    (os.path.join(ROOT, "models", "reduction_crane.yaml"), None),
    (os.path.join(ROOT, "models", "reduction_car_2_trailers.yaml"), None),
    (os.path.join(ROOT, "models", "reduction_rigid_body_3d.yaml"), None),
]
SLOW = {"reduction_rigid_body_3d"}


def _cases(node) -> int:
    return 1 + sum(_cases(c) for c in node.get("cases", []))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--skip-slow", action="store_true", help="leave out the 3D rigid body (minutes)")
    ap.add_argument("models", nargs="*")
    a = ap.parse_args(argv)
    sys.path.insert(0, ROOT)
    from flatcli.checks.options import CheckOptions
    from flatcli.checks.reduction import check
    from flatcli.loader import load_model

    todo = [(p, None) for p in a.models] if a.models else MODELS
    options = CheckOptions(seed=a.seed)
    out = {}
    ok = True
    for path, target in todo:
        if not os.path.exists(path):
            continue
        model = load_model(path)
        if a.skip_slow and model.name in SLOW:
            continue
        model = model.substitute(model.default_point())
        best = None
        result = None
        for _ in range(max(1, a.repeat)):
            t0 = time.perf_counter()
            result = check(model, options)
            dt = time.perf_counter() - t0
            best = dt if best is None else min(best, dt)
        fams = result.evidence.get("families", {})
        entry = {"seconds": round(best, 3), "verdict": result.verdict,
                 "families": {k: v["verdict"] for k, v in sorted(fams.items())},
                 "cases": sum(_cases(f["cases"][0]) for f in fams.values())}
        if target is not None:
            entry["target_seconds"] = target
            entry["within_target"] = best < target
            ok = ok and best < target
        out[model.name] = entry
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    print(json.dumps({"models": out, "seed": a.seed, "load_average_1min": load}, indent=2, sort_keys=True))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
