"""Flat outputs found without a guess (issue 20 line 4): the seconds each model takes.

usage: PYTHONPATH=. python benchmarks/bench_auto_outputs.py [--timeout S] [--jobs N] [--out PATH]
       [--only NAME ...] [--rewrites SEEDS] [--tests TEST ...]

Every model below is stripped of what a user could have guessed — its ``candidates:`` families
and its ``expect:`` block (so the expected-output job certifies nothing) — and given only the
automatic body-point families of ``--auto-candidates`` (:mod:`flatcli.candidates`).  Then the
derived test (with its x-flat output search, Nicolau-Respondek / Gstöttner-Kolar-Schöberl, see
``checks/derived_xflat.py``), the reduction test on the automatic families (Rathinam-Sluis §3)
and the Smith test run as the runner's jobs, each with ``--timeout`` (default 120 s).  Recorded
per model: the combined verdict, the test that decided it, the flat output shown and whether it
passes the certificate again, run here independently of the test that found it (DESIGN §2.5), the
seconds of each test's job (the reduction's: the sum over
its families, and per family), and the verdicts of the families.  With ``--rewrites 0,1`` each
model's rewrites by :func:`flatcli.rewrite.rewrite_model` (state map and feedback) are run too
(issue 20 line 3).

The models: the 2D crane with trolley and rope length (accelerations as inputs,
``models/mi_crane_2d.yaml``; forces, ``models/mech_crane_2d.yaml``), the 3D crane
(``models/mi_crane_3d.yaml``), PVTOL (``models/mi_pvtol.yaml``, ``models/mech_pvtol.yaml``), the
ducted fan (``benchmarks/heldout_cores.py``), the car with 1-3 trailers (``models/mi_car_*``)
and the planar coupled rigid bodies of Rathinam-Sluis §4.1 eq. (8) (written below, without the
paper's candidate family).

Writes ``benchmarks/results/auto_outputs.json`` (sorted keys; ``seconds`` depend on the
machine, the rest is deterministic) and prints one line per model.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from dataclasses import replace

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.path.insert(0, HERE)
sys.path.insert(0, ROOT)

#: Rathinam-Sluis 1995 §4.1, eq. (8) with the inputs eliminated (sum of its last three
#: equations): two planar bodies hinged at O, body-fixed forces on body 1, a torque between them
COUPLED_RIGID_BODIES = """\
flatcli: 1
name: coupled_rigid_bodies
description: Rathinam-Sluis 1995 section 4.1, eq. (8), inputs eliminated; no candidate family.
variables: [x, y, th1, th2]
parameters:
  mu: {assume: [positive]}
  r1: {assume: [positive]}
  r2: {assume: [positive]}
  s1: {assume: [positive]}
  s2: {assume: [positive]}
  g: {assume: [positive]}
implicit:
  - "(r1**2 + s1**2)*th1'' - r1*cos(th1)*x'' - r1*sin(th1)*y'' - g*r1*sin(th1) + (r2**2 + s2**2)*th2'' - r2*cos(th2)*x'' - r2*sin(th2)*y'' - g*r2*sin(th2) + (1 + mu)*(x''*cos(th1) + y''*sin(th1) + g*sin(th1)) - r1*th1'' - mu*r2*cos(th2 - th1)*th2'' + mu*r2*sin(th2 - th1)*th2'**2"
"""

MODEL_FILES = ("mi_crane_2d", "mech_crane_2d", "mi_crane_3d", "mi_pvtol", "mech_pvtol",
               "mi_car_1_trailer", "mi_car_2_trailers", "mi_car_3_trailers")
TESTS = ("derived", "reduction", "smith")


def models():
    """The models of the module doc, stripped of candidates and expectations, with the automatic
    families added."""
    from flatcli.candidates import with_auto_candidates
    from flatcli.loader import load_model
    from flatcli.model import Expect
    from heldout_cores import CORES
    found = [load_model(os.path.join(ROOT, "models", f"{name}.yaml")) for name in MODEL_FILES]
    found.append(CORES["heldout_ducted_fan"]())
    with tempfile.TemporaryDirectory() as tmp:
        path = os.path.join(tmp, "coupled_rigid_bodies.yaml")
        with open(path, "w") as fh:
            fh.write(COUPLED_RIGID_BODIES)
        found.append(load_model(path))
    return [with_auto_candidates(replace(m, candidates=(), expect=Expect())) for m in found]


def rewrites(ms, seeds):
    """Each explicit model's rewrites (state map and static feedback) for ``seeds``; an implicit
    one's state-map rewrites."""
    from flatcli.rewrite import rewrite_model
    from flatcli.candidates import with_auto_candidates
    out = []
    for m in ms:
        base = replace(m, candidates=tuple(c for c in m.candidates if not c.name.startswith("auto_")))
        for seed in seeds:
            # the automatic families are offered for the rewritten angles, as a user would get them
            out.append(with_auto_candidates(rewrite_model(base, seed)))
    return out


def independent_certificate(model, outputs) -> bool:
    """Whether the flat output shown passes the certificate again, run here on the model as the
    expected-output job runs it (:func:`flatcli.checks.combined.certify_expected`, DESIGN §2.5),
    from the report's strings read back by the whitelist parser."""
    from flatcli.checks.combined import certify_expected
    from flatcli.checks.options import CheckOptions
    from flatcli.model import Expect, Location
    from flatcli.parser import parse_expression
    table = {s.name: s for s in model.states + model.inputs + model.variables}
    table.update({p.name: p.symbol for p in model.parameters})
    where = Location(model.path, 1, 1)
    exprs = tuple(parse_expression(o, table, where, allow_derivatives=not model.is_explicit,
                                   bases={q.name for q in model.variables} or None, shift_columns=False)
                  for o in outputs)
    return certify_expected(replace(model, expect=Expect(flat_output=exprs)), CheckOptions()).verdict == "flat"


def run(ms, timeout, jobs, tests=TESTS):
    """{model name: record} (module doc) for the models ``ms`` and the ``tests``."""
    from flatcli.checks.combined import combine
    from flatcli.checks.options import CheckOptions
    from flatcli.merge import collect
    from flatcli.runner import build_jobs, run_jobs
    job_list = [j for j in build_jobs(ms, list(tests)) if j.test in tests]
    job_list = [replace(j, index=i) for i, j in enumerate(job_list)]
    results = run_jobs(job_list, CheckOptions(), n_jobs=jobs, timeout=timeout)
    family_seconds = {}
    for job, r in zip(job_list, results):
        if job.test == "reduction" and job.family:
            family_seconds.setdefault(job.model.name, {})[job.family] = round((r or {}).get("seconds") or 0, 2)
    table = {}
    for unit in collect(job_list, results):
        table.setdefault(unit.model.name, {})[unit.test] = (unit.result.to_dict(), sum(unit.seconds.values()))
    out = {}
    for m in ms:
        entry = table.get(m.name, {})
        results_by_test = {t: entry[t][0] for t in tests if t in entry}
        verdict, decided_by, flat_output = combine(results_by_test)
        families = ((results_by_test.get("reduction") or {}).get("evidence") or {}).get("families") or {}
        out[m.name] = {
            "verdict": verdict, "decided_by": decided_by, "flat_output": flat_output,
            "certified": independent_certificate(m, flat_output) if flat_output else None,
            "tests": {t: results_by_test[t]["verdict"] for t in sorted(results_by_test)},
            "flat_outputs": {t: r["flat_output"] for t, r in sorted(results_by_test.items()) if r.get("flat_output")},
            "seconds": {t: round(entry[t][1], 2) for t in sorted(entry)},
            "family_verdicts": {n: f.get("verdict") for n, f in sorted(families.items())},
            "family_seconds": dict(sorted(family_seconds.get(m.name, {}).items())),
        }
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--timeout", type=float, default=120.0)
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", nargs="*")
    ap.add_argument("--rewrites", default="", help="rewrite seeds, comma-separated (default: none)")
    ap.add_argument("--tests", nargs="*", default=list(TESTS), help="the tests to run (default: all three)")
    ap.add_argument("--out", default=os.path.join(HERE, "results", "auto_outputs.json"))
    a = ap.parse_args(argv)
    ms = models()
    if a.only:
        ms = [m for m in ms if m.name in a.only]
    seeds = [int(s) for s in a.rewrites.split(",") if s]
    if seeds:
        ms = ms + rewrites(ms, seeds)
    load = os.getloadavg()[0]
    t0 = time.perf_counter()
    records = run(ms, a.timeout, a.jobs, tuple(a.tests))
    wall = time.perf_counter() - t0
    for name, r in records.items():
        out = ", ".join(r["flat_output"] or []) or "-"
        print(f"{name:<34} {r['verdict']:<12} {r['decided_by'] or '-':<9} certified={r['certified']} "
              f"{' '.join(f'{t}={s:.1f}s' for t, s in r['seconds'].items())}  {out[:80]}")
    doc = {"config": {"timeout_seconds": a.timeout, "jobs": a.jobs, "tests": list(a.tests), "rewrite_seeds": seeds},
           "machine": {"cores": os.cpu_count(), "load_1min_before": round(load, 2),
                       "load_1min_after": round(os.getloadavg()[0], 2)},
           "wall_seconds": round(wall, 1), "models": records}
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    with open(a.out, "w") as fh:
        json.dump(doc, fh, indent=1, sort_keys=True, ensure_ascii=False)
        fh.write("\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
