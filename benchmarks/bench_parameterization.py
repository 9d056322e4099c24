"""Parameterization coverage (issue 17 item 2); writes JSON.

usage: python benchmarks/bench_parameterization.py [--paths models/ ../shared/acceptance]
           [--test derived --test reduction --test smith] [--timeout 60] [-o results/parameterization.json]

Runs ``flatcli check`` (``--jobs 1``, one fresh process per path, so that model names
of different folders never collide) with the tests that can find a flat output, then
counts, over every (model, point, test) with verdict ``flat`` and a certified flat
output, how often ``evidence.parameterization.found`` is true (x = A(Y, ...), u = B(Y, ...)
found and checked by substitution), and lists the others with their reason.  Timings
depend on the machine and its load.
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
        start = time.perf_counter()
        subprocess.run(cmd, check=False)
        seconds = time.perf_counter() - start
        with open(out, encoding="utf-8") as fh:
            report = json.load(fh)
    report["_seconds"] = seconds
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
                         "reason": None if p.get("found") else p.get("reason")})
    found = sum(r["found"] for r in rows)
    return {"path": path, "flat_results": len(rows), "found": found,
            "ratio": round(found / len(rows), 3) if rows else None,
            "distinct_models_flat": len({r["model"] for r in rows}),
            "distinct_models_found": len({r["model"] for r in rows if r["found"]}),
            "seconds": round(report["_seconds"], 1), "results": rows}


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
    out = {"command": f"python benchmarks/bench_parameterization.py --paths {' '.join(args.paths)} "
                      + " ".join(f"--test {t}" for t in tests) + f" --timeout {args.timeout:g}",
           "tests": tests, "timeout_seconds": args.timeout, "flat_results": flat, "found": found,
           "ratio": round(found / flat, 3) if flat else None, "parts": parts}
    text = json.dumps(out, indent=1, sort_keys=True, ensure_ascii=False) + "\n"
    with open(args.output, "w", encoding="utf-8") as fh:
        fh.write(text)
    print(json.dumps({k: out[k] for k in ("flat_results", "found", "ratio")}))


if __name__ == "__main__":
    main()
