"""Seconds per model for the ruled-manifold test (Rouchon 1992 Thms 5, 6).

usage: PYTHONPATH=. python benchmarks/bench_ruled.py [--acceptance] [--repeat N] [--seed S] [MODEL.yaml ...]

Loads every model of ``models/`` (``--acceptance``: of ../shared/acceptance; or the given
files) with ``flatcli.loader.load_model``, runs ``flatcli.checks.ruled.check`` at every grid
point of the model's ``sweep`` (file values elsewhere) and prints one JSON object: per model and
point the best wall-clock time over the repeats, the verdict, and the 5 s target of issue 5.
Timing lives here, never in the tests.
"""
from __future__ import annotations

import argparse
import glob
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
MODELS = os.path.join(HERE, "..", "models")
ACCEPTANCE = os.path.join(HERE, "..", "..", "shared", "acceptance")
TARGET_SECONDS = 5.0


def _timed(fn, *args):
    """(wall-clock seconds, result) of one call."""
    t0 = time.perf_counter()
    result = fn(*args)
    return time.perf_counter() - t0, result


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--acceptance", action="store_true", help="the acceptance models instead of models/")
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("models", nargs="*")
    a = ap.parse_args(argv)
    sys.path.insert(0, os.path.join(HERE, ".."))
    from flatcli.checks.options import CheckOptions
    from flatcli.checks.ruled import check
    from flatcli.loader import load_model
    from flatcli.runner import grid_points, point_values

    paths = a.models or sorted(glob.glob(os.path.join(ACCEPTANCE if a.acceptance else MODELS, "*.yaml")))
    options = CheckOptions(seed=a.seed)
    out = {}
    for path in paths:
        model = load_model(path)
        for point in grid_points(model):
            key = model.name + "".join(f" {k}={v}" for k, v in point)
            instance = model.substitute(point_values(model, point))
            runs = [_timed(check, instance, options) for _ in range(max(1, a.repeat))]
            best = min(seconds for seconds, _ in runs)
            out[key] = {"seconds": round(best, 4), "verdict": runs[-1][1].verdict,
                        "within_target": best < TARGET_SECONDS}
    summary = {"models": out, "target_seconds": TARGET_SECONDS,
               "total_seconds": round(sum(v["seconds"] for v in out.values()), 4),
               "max_seconds": round(max((v["seconds"] for v in out.values()), default=0.0), 4)}
    print(json.dumps(summary, indent=2, sort_keys=True))
    return 0 if all(v["within_target"] for v in out.values()) else 1


if __name__ == "__main__":
    sys.exit(main())
