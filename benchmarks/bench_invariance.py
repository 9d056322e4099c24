"""Metamorphic invariance benchmark (DESIGN §2.6): do the verdicts survive a change of coordinates?

usage: PYTHONPATH=. python benchmarks/bench_invariance.py [--timeout S] [--jobs N] [--seeds 0,1]
       [--kinds both,state,feedback] [--tests derived,reduction,ruled,smith] [--memory MB]
       [--no-models] [--no-cores] [--only NAME ...] [--out PATH]

Every model of ``models/`` (an implicit one gets the state map only: it has no inputs to feed
back, so each seed gives one ``-state`` variant) and every core of ``tests/invariance_cores.py`` (imported by path) is
rewritten by :func:`flatcli.rewrite.rewrite_model` with each seed and each kind
(``both``: state map and static feedback; ``state``; ``feedback``).  Each test runs on the
original and on every rewrite at every grid point, as one job of :mod:`flatcli.runner` with
the ``--timeout`` (default 60 s) and ``--memory`` limits.  Recorded per test and for the
combined verdict (:func:`flatcli.checks.combined.combine`):

* ``decided_rate``: share of original (model, point)s with verdict flat or not_flat;
* ``same_rate``: share of (rewrite, point)s whose verdict equals the original's, and
  ``kept_rate`` the same among decided originals (``lost``: decided -> undecided,
  ``gained``: undecided -> decided);
* ``contradictions``: flat vs not_flat between an original and a rewrite (and the list,
  which also holds the reduction test's candidate families, ``reduction:<family>``: a family
  with a flat member on the original that the rewrite reports as having none, Prop. 16),
  ``wrong``: a decided verdict against the model's known ``expect.flat``;
* ``timeouts`` (and ``errors``) on originals and on rewrites;
* ``lost_combined``: every rewrite whose combined verdict is undecided where the
  original's is decided (the cases the invariance work should turn green);
* the seconds per test (mean, median, max, total), only under ``timings``, and the jobs on rewritten
  models of at most 8 states that took over 10 s (issue 12 item 6), ``timings.rewritten_small_over_10s``.

Writes ``benchmarks/results/invariance.json`` (sorted keys; everything but ``timings`` is
deterministic for a given machine speed: a job near its timeout can land on either side)
and prints a short summary.  Exit 1 if a contradiction or a wrong verdict was found.

Measured again (``benchmarks/results/invariance.json``) in session 7 at b746514 (the derived test's x-flat
output search, ``checks/derived_xflat.py``), ``--seeds 0,1 --timeout 20 --jobs 2``, 1042 s, load about 2: 63
models (mech_rolling_disk is new), originals decided 62 of 63 (the 2D cranes and the 3D crane are decided
now); combined verdict kept on 359 of 372 decided pairs (96.5 %; both 96.0 %, state map 95.2 %, feedback
98.4 %), no contradiction, no wrong verdict, no timeout of a combined verdict.  Every PVTOL, satellite (but
one) and reduction_crane rewrite is kept now (18 lost before).  Lost (13): mech_rolling_disk 6 (decided by
prolonging u2 twice: the prolongation of the given inputs is not feedback invariant), mi_crane_3d 4 (a
factor of Q is found, the outputs are not in the dictionaries), mech_crane_2d rw1 and rw1-state (the
derived job reaches its 20 s), mi_satellite rw0-state 1.  Per test, kept among decided: derived 323/336.

Measured before (``benchmarks/results/invariance.json``) at 9c5c697 (session 5: odd-denominator
phases, the exact tower, smith on values for one input), ``--seeds 0,1 --timeout 20 --jobs 2``,
1-minute load 2-4, 1393 s: combined verdict kept on 330 of 348 decided pairs (94.8 %; both
93.1 %, state map 92.2 %, feedback 99.1 %), 18 lost (PVTOL x4 models: 9, reduction_crane: 5,
satellite: 4), no contradiction, no wrong verdict, no timeout of a combined verdict.  Per test,
kept among decided: derived 276/276, smith 243/300 (was 223/294), ruled 48/54 (the 6 lost are
mech_cart_pole's rewrites: its momenta form, on which the ruled test decides, belongs to the
mechanics block, and a rewritten model is written equations), reduction 4/18.

Measured before (session 4): commit e289fc8 exported with ``git archive``
(the shared checkout's uncommitted edits had broken an earlier run), ``--seeds 0,1 --timeout 20
--jobs 2`` on the shared 2-core machine (1-minute load 2-3), 59 models (39 explicit bundled +
20 cores), 354 rewrites, 1722 jobs, 1021 s.  Combined verdict: decided on 58 of 61 original
points; kept on 328 of 348 decided pairs (94.3%; both 90.5%, state map only 93.1%, feedback
only 99.1%), 20 lost (PVTOL x4 models, satellite, crane: smith or reduction), no
contradiction and no wrong verdict.  Per test, kept among decided: derived 276/276, ruled
48/48, smith 223/294 (state maps: 126/196, feedback 97/98), reduction 4/18.  Seconds per
job, original -> rewritten (mean): derived 0.44 -> 1.06, smith 1.9 -> 3.4, ruled 0.03 -> 0.05.
(The run before, at 0c5ef9e, also found 12 contradictions of reduction families, Prop. 16 on
rewrites of reduction_pvtol and reduction_crane; fixed by 7295002.)
"""
from __future__ import annotations

import argparse
import glob
import importlib.util
import json
import os
import statistics
import sys
import time
from dataclasses import replace
from fractions import Fraction

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..")
MODELS = os.path.join(ROOT, "models")
CORES = os.path.join(ROOT, "tests", "invariance_cores.py")
OUT = os.path.join(HERE, "results", "invariance.json")
KINDS = {"both": (True, True), "state": (True, False), "feedback": (False, True)}
DECIDED = ("flat", "not_flat")


def load_cores(path: str = CORES):
    """The core models of ``path`` (default tests/invariance_cores.py), imported by path."""
    spec = importlib.util.spec_from_file_location("invariance_cores", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.core_models()


def variant_name(seed: int, kind: str) -> str:
    return f"rw{seed}" + ("" if kind == "both" else f"-{kind}")


def point_label(point) -> str:
    """A grid point as the runner writes it (``k=0.01``), "" for the file values."""
    from flatcli.result import point_value
    return ",".join(f"{k}={point_value(v)}" for k, v in point)


def expect_applies(expect, point) -> bool:
    """Whether the model's ``expect`` (its ``when`` condition) holds at this point."""
    values = dict(point)
    return all(k in values and Fraction(str(values[k])) == Fraction(str(v)) for k, v in expect.when.items())


def known_verdict(model, point):
    if model.expect.flat is None or not expect_applies(model.expect, point):
        return None
    return "flat" if model.expect.flat else "not_flat"


def contradicts(a: str, b: str) -> bool:
    return {a, b} == set(DECIDED) or "inconsistent" in (a, b)


def build_variants(models, seeds, kinds):
    """[(original, [(variant name, rewritten model or None, error)])], and rewrite seconds."""
    from flatcli.rewrite import rewrite_model
    out, seconds = [], {}
    for model in models:
        rewrites = []
        for seed in seeds:
            for kind in (kinds if model.is_explicit else ["state"] if any(KINDS[k][0] for k in kinds) else []):
                name = variant_name(seed, kind)
                t0 = time.perf_counter()
                try:
                    rewrites.append((name, rewrite_model(model, seed, *KINDS[kind]), None))
                except Exception as exc:  # recorded, never fatal: the benchmark measures the checks
                    rewrites.append((name, None, f"{type(exc).__name__}: {exc}".splitlines()[0][:200]))
                seconds[f"{model.name} {name}"] = round(time.perf_counter() - t0, 3)
        out.append((model, rewrites))
    return out, seconds


def run(variants, tests, a):
    """{(model name, point label): {test: (verdict, seconds, has flat output)}} over all models."""
    from flatcli.checks.options import CheckOptions
    from flatcli.merge import collect
    from flatcli.runner import build_jobs, run_jobs
    models = [m for orig, rws in variants for m in [orig] + [r for _, r, _ in rws if r is not None]]
    jobs = [j for j in build_jobs(models, tests) if j.test in tests]
    jobs = [replace(j, index=i) for i, j in enumerate(jobs)]
    done = [0]
    t0 = time.perf_counter()

    def progress(job, r):
        done[0] += 1
        if done[0] % 25 == 0 or done[0] == len(jobs):
            print(f"  {done[0]}/{len(jobs)} jobs, {time.perf_counter() - t0:.0f} s", file=sys.stderr, flush=True)

    results = run_jobs(jobs, CheckOptions(seed=a.check_seed), n_jobs=a.jobs, timeout=a.timeout,
                       memory_mb=a.memory or None, progress=progress)
    table = {}
    for unit in collect(jobs, results):
        key = (unit.model.name, ",".join(f"{k}={v}" for k, v in unit.point))
        table.setdefault(key, {})[unit.test] = unit.result.to_dict(), round(sum(unit.seconds.values()), 3)
    return table, time.perf_counter() - t0


def verdicts(entry, tests):
    """Per-test verdicts and the combined verdict of one (model, point)."""
    from flatcli.checks.combined import combine
    from flatcli.kernel.deadline import stopped_by_time_budget
    # a test stopped by the job's time budget (just before --timeout) counts as a timeout here
    got = {t: "timeout" if stopped_by_time_budget(entry[t][0]) else entry[t][0]["verdict"]
           for t in tests if t in entry}
    got["combined"] = combine({t: entry[t][0] for t in tests if t in entry})[0]
    families = ((entry.get("reduction") or ({},))[0].get("evidence") or {}).get("families") or {}
    if families:   # Rathinam-Sluis §3: flat = a member completes, not_flat = Prop. 16, no member does
        got["reduction_families"] = {n: f.get("verdict") for n, f in sorted(families.items())}
    return got


def new_counter():
    return {"originals": 0, "decided_originals": 0, "pairs": 0, "same": 0, "decided_pairs": 0, "kept": 0,
            "lost": 0, "gained": 0, "changed": 0, "contradictions": 0, "wrong_originals": 0,
            "wrong_rewritten": 0, "timeouts_original": 0, "timeouts_rewritten": 0,
            "errors_original": 0, "errors_rewritten": 0}


def count_pair(c, orig, new, known):
    c["pairs"] += 1
    c["same"] += orig == new
    if orig in DECIDED:
        c["decided_pairs"] += 1
        c["kept"] += orig == new
        c["lost"] += new not in DECIDED
    elif new in DECIDED:
        c["gained"] += 1
    c["changed"] += orig != new and orig in DECIDED and new in DECIDED
    c["contradictions"] += contradicts(orig, new)
    c["wrong_rewritten"] += known is not None and contradicts(new, known)
    c["timeouts_rewritten"] += new == "timeout"
    c["errors_rewritten"] += new == "error"


def rates(c):
    def rate(num, den):
        return round(num / den, 4) if den else None
    return {**c, "decided_rate": rate(c["decided_originals"], c["originals"]),
            "same_rate": rate(c["same"], c["pairs"]), "kept_rate": rate(c["kept"], c["decided_pairs"])}


def analyse(variants, table, tests):
    """(summary, per-model records, contradictions, wrong verdicts)."""
    from flatcli.runner import grid_points
    names = list(tests) + ["combined"]
    total = {t: new_counter() for t in names}
    by_kind = {}
    records, contradictions, wrong, lost = {}, [], [], []
    for orig, rewrites in variants:
        rec = {"known": orig.expect.flat, "points": {}, "rewrite_errors": {n: e for n, _, e in rewrites if e}}
        for point in grid_points(orig):
            label = point_label(point)
            known = known_verdict(orig, point)
            base = verdicts(table.get((orig.name, label), {}), tests)
            prec = {"original": base, "rewritten": {}}
            for t in names:
                c = total[t]
                c["originals"] += 1
                c["decided_originals"] += base.get(t) in DECIDED
                c["timeouts_original"] += base.get(t) == "timeout"
                c["errors_original"] += base.get(t) == "error"
                if known is not None and contradicts(base.get(t, ""), known):
                    c["wrong_originals"] += 1
                    wrong.append({"model": orig.name, "point": label, "variant": "original", "test": t,
                                  "verdict": base[t], "known": known})
            for vname, new_model, _ in rewrites:
                if new_model is None:
                    continue
                got = verdicts(table.get((new_model.name, label), {}), tests)
                prec["rewritten"][vname] = got
                kind = vname.split("-")[1] if "-" in vname else "both"
                for t in names:
                    if t not in base or t not in got:
                        continue
                    for c in (total[t], by_kind.setdefault(kind, {}).setdefault(t, new_counter())):
                        count_pair(c, base[t], got[t], known)
                    if contradicts(base[t], got[t]):
                        contradictions.append({"model": orig.name, "point": label, "variant": vname, "test": t,
                                               "original": base[t], "rewritten": got[t]})
                    if t == "combined" and base[t] in DECIDED and got[t] not in DECIDED:
                        lost.append({"model": orig.name, "point": label, "variant": vname,
                                     "original": base[t], "rewritten": got[t]})
                    if known is not None and contradicts(got[t], known):
                        wrong.append({"model": orig.name, "point": label, "variant": vname, "test": t,
                                      "verdict": got[t], "known": known})
                for family, v in base.get("reduction_families", {}).items():
                    w = got.get("reduction_families", {}).get(family)
                    if w is not None and contradicts(v, w):
                        contradictions.append({"model": orig.name, "point": label, "variant": vname,
                                               "test": f"reduction:{family}", "original": v, "rewritten": w})
            rec["points"][label] = prec
        records[orig.name] = rec
    summary = {t: rates(c) for t, c in total.items()}
    kinds = {k: {t: {key: v for key, v in rates(c).items() if key not in ("originals", "decided_originals",
                                                                          "decided_rate", "wrong_originals",
                                                                          "timeouts_original", "errors_original")}
                     for t, c in per.items()} for k, per in by_kind.items()}
    return summary, kinds, records, contradictions, wrong, lost


def timings(variants, table, tests, wall, rewrite_seconds, code):
    per_test = {}
    for t in tests:
        for label, group in (("original", "o"), ("rewritten", "r")):
            secs = []
            for orig, rewrites in variants:
                names = [orig.name] if group == "o" else [m.name for _, m, _ in rewrites if m is not None]
                secs += [e[t][1] for (n, _), e in table.items() if n in names and t in e]
            if secs:
                per_test.setdefault(t, {})[label] = {
                    "jobs": len(secs), "mean": round(statistics.mean(secs), 3),
                    "median": round(statistics.median(secs), 3), "max": round(max(secs), 3),
                    "total": round(sum(secs), 1)}
    try:
        load = os.getloadavg()[0]
    except OSError:  # pragma: no cover
        load = None
    return {"per_test_seconds": per_test, "wall_seconds": round(wall, 1), "rewrite_seconds": rewrite_seconds,
            "load_average_1min_after": load, "code_at_start": code,
            "rewritten_small_over_10s": slow_small_jobs(variants, table, tests)}


SMALL_STATES = 8          # issue 12 item 6: every test on a rewritten model of up to 8 states within 10 s
SLOW_SECONDS = 10.0


def slow_small_jobs(variants, table, tests):
    """The jobs on rewritten models of at most SMALL_STATES states that took over SLOW_SECONDS: count per
    test and the list (model, point, test, seconds, verdict), sorted."""
    small = {m.name for _, rewrites in variants for _, m, _ in rewrites
             if m is not None and 0 < len(getattr(m, "states", None) or ()) <= SMALL_STATES}
    slow = sorted((n, label, t, e[t][1], e[t][0]["verdict"]) for (n, label), e in table.items() if n in small
                  for t in tests if t in e and e[t][1] > SLOW_SECONDS)
    counts = {t: sum(1 for row in slow if row[2] == t) for t in tests}
    jobs = sum(1 for (n, _), e in table.items() if n in small for t in tests if t in e)
    return {"states_at_most": SMALL_STATES, "seconds_over": SLOW_SECONDS, "jobs": jobs, "count": counts,
            "slow": [{"model": n, "point": label, "test": t, "seconds": sec, "verdict": v}
                     for n, label, t, sec, v in slow]}


def output_classes(theorem: str) -> str:
    """The class of a derived ``flat`` by its theorem: static feedback linearizable, Goursat, Theorem 9
    (single input), or other (x-flat search, prolongations, driftless criteria)."""
    t = theorem.lower()
    for key, name in (("gardner", "static_feedback_linearizable"), ("goursat", "goursat"),
                      ("theorem 9", "theorem_9")):
        if key in t:
            return name
    return "other"


def derived_flat_outputs(variants, table):
    """Issue 12 item 3: of the derived test's ``flat`` results on rewritten models, how many show a
    certified flat output (not only the criterion's proof), per class of theorem."""
    rewritten = {m.name for _, rewrites in variants for _, m, _ in rewrites if m is not None}
    out = {}
    for (name, _), entry in sorted(table.items()):
        res = (entry.get("derived") or (None,))[0]
        if name not in rewritten or not res or res.get("verdict") != "flat":
            continue
        c = out.setdefault(output_classes(res.get("theorem") or ""), {"flat": 0, "with_output": 0})
        c["flat"] += 1
        c["with_output"] += bool(res.get("flat_output"))
    for c in out.values():
        c["share"] = round(c["with_output"] / c["flat"], 4)
    return out


def code_state(commit=None):
    """HEAD and the files of flatcli/ with uncommitted changes (the checks change under us);
    ``commit`` when the code is a snapshot outside git (``--commit``)."""
    import subprocess
    if commit:
        return {"head": commit, "uncommitted": []}
    try:
        head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=ROOT, capture_output=True, text=True,
                              timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", "flatcli"], cwd=ROOT, capture_output=True,
                               text=True, timeout=10).stdout.split("\n")
    except (OSError, subprocess.SubprocessError):
        return None
    return {"head": head, "uncommitted": sorted(line[3:] for line in dirty if line.strip())}


def print_summary(summary, kinds, contradictions, wrong, implicit, wall):
    cols = ("decided_rate", "same_rate", "kept_rate", "lost", "gained", "contradictions", "wrong_rewritten",
            "timeouts_original", "timeouts_rewritten", "errors_original", "errors_rewritten")
    print(f"{'test':<10}" + "".join(f"{c.replace('_original', '_orig').replace('_rewritten', '_rw'):>15}"
                                     for c in cols))
    for t, c in summary.items():
        print(f"{t:<10}" + "".join(f"{'-' if c[k] is None else c[k]:>15}" for k in cols))
    for kind, per in sorted(kinds.items()):
        c = per.get("combined", {})
        print(f"combined, {kind:<9}: same {c.get('same_rate')}, kept {c.get('kept_rate')}, "
              f"lost {c.get('lost')}, contradictions {c.get('contradictions')}")
    families = sum(1 for c in contradictions if c["test"].startswith("reduction:"))
    print(f"{len(contradictions)} contradiction(s) ({families} of reduction families), {len(wrong)} wrong "
          f"verdict(s); implicit (state map only): "
          f"{', '.join(implicit) or 'none'}; {wall:.0f} s")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--timeout", type=float, default=60.0, help="seconds per job (default 60)")
    ap.add_argument("--memory", type=int, default=4000, help="MiB per job (0: unlimited; default 4000)")
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--seeds", default="0,1,2", help="rewrite seeds, comma-separated (default 0,1,2)")
    ap.add_argument("--kinds", default="both,state,feedback")
    ap.add_argument("--tests", default="derived,reduction,ruled,smith")
    ap.add_argument("--check-seed", type=int, default=0, help="seed of the checks' generic points")
    ap.add_argument("--no-models", action="store_true", help="leave out models/")
    ap.add_argument("--no-cores", action="store_true", help="leave out the cores")
    ap.add_argument("--cores", default=CORES, help="file of cores with core_models() (default: tests/invariance_cores.py;"
                                                   " benchmarks/heldout_cores.py is the held-out set)")
    ap.add_argument("--only", nargs="*", default=None, help="only these model names")
    ap.add_argument("--out", default=OUT)
    ap.add_argument("--commit", default=None,
                    help="the commit the code was exported from, when it runs from a snapshot (git archive)")
    a = ap.parse_args(argv)
    sys.path.insert(0, ROOT)
    from flatcli.loader import load_model
    from flatcli.model import TEST_NAMES

    tests = [t for t in TEST_NAMES if t in a.tests.split(",")]
    seeds = [int(s) for s in a.seeds.split(",") if s]
    kinds = [k for k in a.kinds.split(",") if k]
    unknown = [k for k in kinds if k not in KINDS]
    if unknown:
        ap.error(f"unknown kind(s) {', '.join(unknown)} (kinds: {', '.join(KINDS)})")
    models = []
    if not a.no_models:
        for path in sorted(glob.glob(os.path.join(MODELS, "*.yaml"))):
            m = load_model(os.path.relpath(path, ROOT))
            models.append(m)
    if not a.no_cores:
        models += load_cores(a.cores)
    if a.only:
        models = [m for m in models if m.name in a.only]
    implicit = [m.name for m in models if not m.is_explicit]
    code = code_state(a.commit)
    variants, rewrite_seconds = build_variants(models, seeds, kinds)
    table, wall = run(variants, tests, a)
    summary, by_kind, records, contradictions, wrong, lost = analyse(variants, table, tests)
    out = {
        "config": {"timeout_seconds": a.timeout, "memory_mb": a.memory or None, "jobs": a.jobs,
                   "seeds": seeds, "kinds": kinds, "tests": tests, "check_seed": a.check_seed,
                   "models": len(models), "rewrites": sum(1 for _, rws in variants for _, m, _ in rws if m)},
        "summary": summary, "by_kind": by_kind, "models": records,
        "contradictions": contradictions, "wrong_verdicts": wrong, "lost_combined": lost,
        "implicit_state_map_only": implicit,
        "timings": timings(variants, table, tests, wall, rewrite_seconds, code),
        "derived_flat_outputs_rewritten": derived_flat_outputs(variants, table),
    }
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    with open(a.out, "w") as fh:
        json.dump(out, fh, indent=2, sort_keys=True)
        fh.write("\n")
    print_summary(summary, by_kind, contradictions, wrong, implicit, wall)
    slow = out["timings"]["rewritten_small_over_10s"]
    print(f"rewritten models with <= {SMALL_STATES} states, jobs over {SLOW_SECONDS:g} s: "
          + ", ".join(f"{t} {c}" for t, c in sorted(slow["count"].items())) + f" (of {slow['jobs']} jobs)")
    print("derived flat results on rewrites with a certified flat output: "
          + ", ".join(f"{k} {c['with_output']}/{c['flat']}"
                      for k, c in sorted(out["derived_flat_outputs_rewritten"].items())))
    return 1 if contradictions or wrong else 0


if __name__ == "__main__":
    sys.exit(main())
