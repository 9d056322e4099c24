"""Random strict-feedback systems with elementary functions (issue 19): decided share and seconds.

usage: python benchmarks/bench_tower.py [--count 20] [--seed 0] [--min-states 6] [--max-states 10]
                                        [--timeout 60] [--out benchmarks/results/tower.json]

Single-input systems x_i' = x_(i+1) + φ_i(x_1..x_i), x_n' = u + φ_n(x), with φ_i random sums of
terms c·x_j², c·x_j·x_k, c·sin x_j, c·cos x_j, c·exp(±x_j), c·atan x_j, c·log(1 + x_j²),
c·sqrt(1 + x_j²), c·x_k·exp(−x_j), c·log x_j, c·sqrt x_j, c·exp(x_j x_k), c·atan(x_j x_k),
c·x_k·atan x_j, and pairs of dependent atoms c·(atan x_j + c'·atan(1/x_j)),
c·(atan x_j + atan x_k + c'·atan((x_j + x_k)/(1 − x_j x_k))), c·(log(x_j²) + c'·log x_j),
c·sqrt(x_j)·sqrt(x_j x_k), c·(exp(x_j)·exp(2 x_j) + c'·x_k·exp(x_j)), cube roots c·(1 + x_j²)^(1/3) and
c·(x_j x_k)^(2/3), exponentials of atans c·exp(±atan x_j), c·x_k·exp(atan(x_j)/2), and roots of constants
that are not residues mod p (exact in GF(p⁶), kernel/extension.py; the certificate's series in GF(p^L),
kernel/series_ext.py): c·sqrt(3)·x_j, c·sqrt(7)·x_j·x_k, c·5^(1/3)·x_j, c·5^(2/3)·atan x_j,
c·sqrt(3)·(1 + x_j²)^(1/3), and such constants in phases, c·sin(sqrt(3)·x_j), c·x_k·exp(−sqrt(7)·x_j), and
roots of orders not dividing 6 of non-residues (GF(p^K), K | p − 1): c·3^(1/4)·x_j·x_k, c·7^(1/8)·atan x_j,
c·5^(1/9)·x_j, c·3^(1/5)·x_j², c·x_k·exp(−7^(1/12)·x_j), and atan and log of arguments over such constants
(primitives over E = Q(√3, ...), kernel/tower_ext.py): c·atan(sqrt(3)·x_j), c·x_k·log(1 + sqrt(3)·x_j²),
c·atan(x_j + 5^(1/3)) (j, k ≤ i; issue 19 items 1-3): strict-feedback form, flat with flat output x1
(Krstic-Kanellakopoulos-Kokotovic 1995, Ch. 2: backstepping; the output x1 has relative degree
n).  Every third system gets a free coupling c·x_(i+2)² in one equation i ≤ n − 2: the input
distribution span{g, ad_f g} is then not involutive at generic points, so the system is not
static feedback linearizable and, with one input, not flat (Charlet-Lévine-Marino 1989).

Runs ``flatcli``'s derived test on each, one at a time in a child process (``--timeout`` seconds
each; the seconds are the test's own, up to its verdict and certified flat output) and records per system: states, expected verdict, verdict, seconds, certified flat output, and the
numeric fallbacks of the genericity block; then the decided share and the largest time.
"""
from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import random
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.dirname(os.path.abspath(__file__))))

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
TERMS = ["sq", "prod", "sin", "cos", "exp", "atan", "log", "sqrt", "xexp", "logx", "sqrtx", "expprod", "atanprod",
         "xatan", "atanrecip", "atansum", "logsq", "sqrtprod", "expsq", "cbrt", "cbrtprod", "expatan", "xexpatan",
         "sqrt3", "sqrt7", "cbrt5", "cbrt25atan", "sqrt3cbrt", "sinsqrt3", "xexpsqrt7", "qrt3", "oct7atan", "nonic5",
         "quint3", "xexpdod7", "atansqrt3", "xlogsqrt3", "atancbrt5"]
ELEMENTARY = ("exp", "atan", "log", "sqrt", "xexp", "logx", "sqrtx", "expprod", "atanprod", "xatan", "atanrecip",
              "atansum", "logsq", "sqrtprod", "expsq", "cbrt", "cbrtprod", "expatan", "xexpatan")
#: terms that bring dependent atoms into one system (kernel/tower_args.py merges them)
DEPENDENT = ("atanrecip", "atansum", "logsq", "sqrtprod", "expsq")


def term(rng: random.Random, kind: str, i: int) -> str:
    """One term of φ_i in the states x_1..x_i."""
    j, k = rng.randint(1, i), rng.randint(1, i)
    c = rng.choice([1, 2, 3, -1, -2])
    c2 = rng.choice([2, 3, -1, -3]) if kind in DEPENDENT else 0
    x, y = f"x{j}", f"x{k}"
    body = {"sq": f"{x}**2", "prod": f"{x}*{y}", "sin": f"sin({x})", "cos": f"cos({x})",
            "exp": f"exp({rng.choice(['', '-'])}{x})", "atan": f"atan({x})", "log": f"log(1 + {x}**2)",
            "sqrt": f"sqrt(1 + {x}**2)", "xexp": f"{y}*exp(-{x})", "logx": f"log({x})", "sqrtx": f"sqrt({x})",
            "expprod": f"exp({x}*{y})", "atanprod": f"atan({x}*{y})", "xatan": f"{y}*atan({x})",
            "atanrecip": f"(atan({x}) + {c2}*atan(1/{x}))", "atansum": f"(atan({x}) + atan({y}) + {c2}*atan(({x} + {y})/(1 - {x}*{y})))",
            "logsq": f"(log({x}**2) + {c2}*log({x}))", "sqrtprod": f"sqrt({x})*sqrt({x}*{y})",
            "expsq": f"exp({x})*exp(2*{x}) + {c2}*{y}*exp({x})", "cbrt": f"(1 + {x}**2)**(1/3)",
            "cbrtprod": f"({x}*{y})**(2/3)", "expatan": f"exp({rng.choice(['', '-'])}atan({x}))",
            "xexpatan": f"{y}*exp(atan({x})/2)", "sqrt3": f"sqrt(3)*{x}", "sqrt7": f"sqrt(7)*{x}*{y}",
            "cbrt5": f"5**(1/3)*{x}", "cbrt25atan": f"5**(2/3)*atan({x})", "sqrt3cbrt": f"sqrt(3)*(1 + {x}**2)**(1/3)",
            "sinsqrt3": f"sin(sqrt(3)*{x})", "xexpsqrt7": f"{y}*exp(-sqrt(7)*{x})", "qrt3": f"3**(1/4)*{x}*{y}",
            "oct7atan": f"7**(1/8)*atan({x})", "nonic5": f"5**(1/9)*{x}", "quint3": f"3**(1/5)*{x}**2",
            "xexpdod7": f"{y}*exp(-7**(1/12)*{x})", "atansqrt3": f"atan(sqrt(3)*{x})",
            "xlogsqrt3": f"{y}*log(1 + sqrt(3)*{x}**2)", "atancbrt5": f"atan({x} + 5**(1/3))"}[kind]
    return f"{c}*{body}"


def system(rng: random.Random, index: int, n: int, coupled: bool) -> dict:
    """A model dictionary (format v1) of one random system; every system has at least one
    elementary term (exp, atan, log, sqrt)."""
    eqs = {}
    kinds_used = []
    for i in range(1, n + 1):
        nxt = f"x{i + 1}" if i < n else "u"
        kinds = [rng.choice(TERMS) for _ in range(rng.randint(1, 2))]
        kinds_used += kinds
        eqs[f"x{i}"] = " + ".join([nxt] + [term(rng, kd, i) for kd in kinds])
    if not any(k in ELEMENTARY for k in kinds_used):
        i = rng.randint(1, n)
        eqs[f"x{i}"] += " + " + term(rng, rng.choice(ELEMENTARY), i)
    if coupled:
        i = rng.randint(1, n - 2)
        eqs[f"x{i}"] += f" + {rng.choice([1, 2, -1])}*x{i + 2}**2"
    return {"flatcli": 1, "name": f"tower_{index:03d}_{'coupled' if coupled else 'sf'}_{n}",
            "states": [f"x{i}" for i in range(1, n + 1)], "inputs": ["u"], "equations": eqs,
            "expect": {"flat": not coupled}}


def write_yaml(model: dict, path: str) -> None:
    lines = [f"flatcli: 1", f"name: {model['name']}", f"states: [{', '.join(model['states'])}]",
             "inputs: [u]", "equations:"]
    lines += [f"  {k}: {v}" for k, v in model["equations"].items()]
    lines += ["expect:", f"  flat: {'true' if model['expect']['flat'] else 'false'}"]
    with open(path, "w") as fh:
        fh.write("\n".join(lines) + "\n")


def _check_one(path: str, queue) -> None:
    from flatcli.checks.derived import check
    from flatcli.checks.options import CheckOptions
    from flatcli.loader import load_model
    model = load_model(path)
    t0 = time.perf_counter()
    result = check(model, CheckOptions())
    queue.put((result.to_dict(), round(time.perf_counter() - t0, 3)))


def run_one(path: str, timeout: float):
    """(result dictionary, seconds) of the derived test on one model in a child process (the
    test's own verdict: the parameterization the CLI attaches afterwards is not timed), or a
    ``timeout`` result."""
    q = multiprocessing.Queue()
    p = multiprocessing.Process(target=_check_one, args=(path, q))
    p.start()
    p.join(timeout)
    if p.is_alive():
        p.terminate()
        p.join()
        return {"verdict": "timeout", "reason": f"over {timeout} s"}, timeout
    try:
        return q.get(timeout=5)
    except Exception:  # the child died: recorded, never fatal
        return {"verdict": "error", "reason": f"child exit code {p.exitcode}"}, 0.0


def run(models, a):
    """{name: (result dictionary, seconds)}, one model after the other."""
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        for m in models:
            path = os.path.join(tmp, m["name"] + ".yaml")
            write_yaml(m, path)
            out[m["name"]] = run_one(path, a.timeout)
            print(f"  {m['name']}: {out[m['name']][0]['verdict']} {out[m['name']][1]} s", file=sys.stderr, flush=True)
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--count", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--min-states", type=int, default=6)
    p.add_argument("--max-states", type=int, default=10)
    p.add_argument("--timeout", type=float, default=60)
    p.add_argument("--out", default=os.path.join(ROOT, "benchmarks", "results", "tower.json"))
    a = p.parse_args(argv)
    rng = random.Random(a.seed)
    models = [system(rng, i, rng.randint(a.min_states, a.max_states), i % 3 == 2) for i in range(a.count)]
    t0 = time.perf_counter()
    table = run(models, a)
    wall = time.perf_counter() - t0
    rows = []
    for m in models:
        d, secs = table[m["name"]]
        gen = ((d.get("assumptions") or {}).get("genericity") or {})
        want = "flat" if m["expect"]["flat"] else "not_flat"
        rows.append({"name": m["name"], "states": len(m["states"]), "equations": m["equations"],
                     "expected": want, "verdict": d["verdict"], "seconds": secs,
                     "flat_output": d.get("flat_output"), "numeric_fallbacks": gen.get("numeric_fallbacks"),
                     "reason": (d.get("reason") or "")[:300]})
    decided = [r for r in rows if r["verdict"] == r["expected"]]
    wrong = [r["name"] for r in rows if r["verdict"] in ("flat", "not_flat") and r["verdict"] != r["expected"]]
    small = [r for r in rows if r["states"] <= 8]
    summary = {"systems": len(rows), "decided": len(decided), "decided_share": round(len(decided) / len(rows), 3),
               "wrong": wrong, "flat_certified": sum(1 for r in rows if r["verdict"] == "flat" and r["flat_output"]),
               "max_seconds": max(r["seconds"] for r in rows),
               "max_seconds_6_to_8_states": max((r["seconds"] for r in small), default=None),
               "decided_6_to_8_states_within_10s": sum(1 for r in small if r in decided and r["seconds"] <= 10),
               "systems_6_to_8_states": len(small),
               "numeric_fallbacks": sum(r["numeric_fallbacks"] or 0 for r in rows),
               "wall_seconds": round(wall, 1), "seed": a.seed, "timeout": a.timeout}
    out = {"summary": summary, "systems": rows}
    os.makedirs(os.path.dirname(a.out), exist_ok=True)
    with open(a.out, "w") as fh:
        json.dump(out, fh, indent=1, sort_keys=True)
        fh.write("\n")
    print(json.dumps(summary, indent=1, sort_keys=True))
    return 0


if __name__ == "__main__":
    sys.exit(main())
