"""``flatcli plan``: a point-to-point motion from the flat maps (issue 17, item 4).

With a flat output y and its parameterization x = A(y, ..., y^(L-1)), u = B(...)
(:mod:`flatcli.export`), every curve t -> y(t) gives a trajectory of the system
(Fliess-Levine-Martin-Rouchon 1995, §3; Levine 2009, Ch. 6).  The end conditions
(x0, u0) and (xf, uf) fix the flag of y at both ends (``forward``, input derivatives
zero there); each y_i is the polynomial of degree 2L-1 matching its L derivatives at
t = 0 and t = T (Hermite interpolation: a 2L x 2L linear system in scaled time, the same
linear algebra as python-control's ``point_to_point`` with a polynomial basis of 2L terms).
The planned input u(t) = B(y(t), ...) is then applied open loop to the model's equations
(scipy ``solve_ivp``) and the end-state error is reported.  A plan that meets the singular
set of the parameterization (a denominator vanishes, a radicand is negative, a value is not
finite) is refused with the time and the expression.

Needs the ``[plan]`` extra (numpy, scipy, matplotlib); nothing else in flatcli imports it.
"""
from __future__ import annotations

import math
import types
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence

import numpy
from scipy.integrate import solve_ivp

#: Samples of the plan (report, singular-set check, figure).
SAMPLES = 201
#: |denominator| below this (relative to the largest sample) counts as hitting the singular set.
SINGULAR_TOL = 1e-9


class PlanError(Exception):
    """The plan cannot be made (singular set hit, wrong sizes): one line."""


@dataclass
class Plan:
    t: numpy.ndarray
    x: numpy.ndarray          # states x samples (n x N)
    u: numpy.ndarray          # inputs (m x N)
    x_sim: numpy.ndarray      # simulated states at the sample times
    end_error: float          # relative end-state error of the simulation
    x0: List[float]
    xf: List[float]
    u0: List[float]
    uf: List[float]


def load_generated(text: str, name: str = "flatcli_generated") -> types.ModuleType:
    """The module of ``text`` (made by :func:`flatcli.export.generate_module`), without a file."""
    module = types.ModuleType(name)
    exec(compile(text, f"<{name}>", "exec"), module.__dict__)  # noqa: S102 - our own generated code
    return module


def hermite_coefficients(start: Sequence[float], end: Sequence[float], T: float) -> numpy.ndarray:
    """Coefficients c_j (in s = t/T) of the polynomial of degree 2L-1 whose derivatives
    0..L-1 in t are ``start`` at t = 0 and ``end`` at t = T."""
    L = len(start)
    N = 2 * L
    M = numpy.zeros((N, N))
    rhs = numpy.zeros(N)
    for k in range(L):
        for j in range(k, N):
            fall = math.perm(j, k)
            M[k, j] = fall * (1.0 if j == k else 0.0)
            M[L + k, j] = fall
        rhs[k] = start[k] * T ** k
        rhs[L + k] = end[k] * T ** k
    return numpy.linalg.solve(M, rhs)


def derivative_tables(coeffs: Sequence[numpy.ndarray], L: int, T: float) -> List[List[numpy.ndarray]]:
    """Coefficients (in s = t/T) of d^k y_i/dt^k, k < L, for :func:`flag_at`."""
    P = numpy.polynomial.polynomial
    return [[P.polyder(c, k) / T ** k if k else c for k in range(L)] for c in coeffs]


def flag_at(tables: Sequence[Sequence[numpy.ndarray]], T: float, t: float) -> List[numpy.ndarray]:
    """zflag of the planned flat output at time t."""
    s = t / T
    P = numpy.polynomial.polynomial
    return [numpy.array([P.polyval(s, d) for d in row]) for row in tables]


def _check_regular(mod, zflags, times, params) -> None:
    """PlanError naming the first sample where the parameterization is singular."""
    values = []
    for z in zflags:
        with numpy.errstate(all="ignore"):
            values.append(mod.singular_values(z, params))
    values = numpy.array(values)
    if values.size == 0:
        return
    scale = numpy.maximum(numpy.nanmax(numpy.abs(values), axis=0), 1.0)
    for i, row in enumerate(values):
        for j, (kind, expr) in enumerate(mod.SINGULAR):
            v = row[j]
            crossed = i > 0 and kind == "denominator" and numpy.sign(v) * numpy.sign(values[i - 1, j]) < 0
            bad = (not numpy.isfinite(v) or crossed or (kind == "denominator" and abs(v) <= SINGULAR_TOL * scale[j])
                   or (kind == "radicand" and v < -SINGULAR_TOL * scale[j]))
            if bad:
                what = ("changes sign" if crossed else "vanishes") if kind == "denominator" else "is negative"
                what = what if numpy.isfinite(v) else "is not defined (a division by zero)"
                raise PlanError(f"the plan meets the singular set of the parameterization at t = {times[i]:.6g}: "
                                f"{expr} {what} there ({v:.3g})")


def make_plan(mod, x0: Sequence[float], xf: Sequence[float], T: float, u0: Sequence[float],
              uf: Sequence[float], params: Optional[Dict[str, float]] = None, samples: int = SAMPLES) -> Plan:
    """Plan from (x0, u0) to (xf, uf) in time T with the generated module ``mod``, then simulate."""
    n, m, L = len(mod.STATES), len(mod.INPUTS), mod.FLAG_LENGTH
    if len(x0) != n or len(xf) != n or len(u0) != m or len(uf) != m:
        raise PlanError(f"{n} state and {m} input values expected at each end")
    with numpy.errstate(all="ignore"):
        z0 = mod.forward(numpy.array(x0, float), numpy.array(u0, float), params)
        zf = mod.forward(numpy.array(xf, float), numpy.array(uf, float), params)
    tables = derivative_tables([hermite_coefficients(z0[i], zf[i], T) for i in range(m)], L, T)
    t = numpy.linspace(0.0, T, samples)
    zflags = [flag_at(tables, T, ti) for ti in t]
    _check_regular(mod, zflags, t, params)
    xs, us = zip(*(mod.reverse(z, params) for z in zflags))
    x, u = numpy.array(xs).T, numpy.array(us).T
    start_error = numpy.max(numpy.abs(x[:, 0] - numpy.array(x0)) / (1.0 + numpy.abs(x0)))
    if start_error > 1e-6:
        raise PlanError(f"the start state is not on the branch of the parameterization (the flat output gives "
                        f"x(0) = {[round(float(v), 6) for v in x[:, 0]]}, not {list(x0)})")

    def rhs(ti, xi):
        _, ui = mod.reverse(flag_at(tables, T, ti), params)
        return mod.updfcn(ti, xi, ui, params)

    sim = solve_ivp(rhs, (0.0, T), numpy.array(x0, float), t_eval=t, rtol=1e-11, atol=1e-12, method="DOP853")
    if not sim.success:
        raise PlanError(f"the simulation failed: {sim.message}")
    xf_arr = numpy.array(xf, float)
    end_error = float(numpy.max(numpy.abs(sim.y[:, -1] - xf_arr)) / max(1.0, float(numpy.max(numpy.abs(xf_arr)))))
    return Plan(t, x, u, sim.y, end_error, list(map(float, x0)), list(map(float, xf)),
                list(map(float, u0)), list(map(float, uf)))


def _r(v: float) -> float:
    return float(f"{float(v):.12g}")


def plan_json(mod, plan: Plan, T: float) -> Dict:
    """The plan as JSON-ready samples (12 significant digits: same inputs, same bytes)."""
    return {
        "model": mod.MODEL, "flat_output": list(mod.FLAT_OUTPUT), "time": _r(T),
        "from": {"x": dict(zip(mod.STATES, map(_r, plan.x0))), "u": dict(zip(mod.INPUTS, map(_r, plan.u0)))},
        "to": {"x": dict(zip(mod.STATES, map(_r, plan.xf))), "u": dict(zip(mod.INPUTS, map(_r, plan.uf)))},
        "simulated_end_state": dict(zip(mod.STATES, map(_r, plan.x_sim[:, -1]))),
        "end_state_error": float(f"{plan.end_error:.3g}"),
        "end_state_error_meaning": "max |x_sim(T) - x_f| / max(1, max |x_f|), open-loop simulation (solve_ivp, "
                                   "DOP853, rtol 1e-11) of the model's equations under the planned input",
        "samples": {"t": [_r(v) for v in plan.t],
                    "x": {s: [_r(v) for v in plan.x[i]] for i, s in enumerate(mod.STATES)},
                    "u": {s: [_r(v) for v in plan.u[i]] for i, s in enumerate(mod.INPUTS)}},
    }


def plot_plan(mod, plan: Plan, path: str) -> None:
    """States (planned and simulated) and inputs against time, to ``path`` (matplotlib, Agg)."""
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib import pyplot
    fig, (ax_x, ax_u) = pyplot.subplots(2, 1, figsize=(7, 6), sharex=True)
    for i, s in enumerate(mod.STATES):
        line, = ax_x.plot(plan.t, plan.x[i], label=s)
        ax_x.plot(plan.t, plan.x_sim[i], ls="--", color=line.get_color())
    ax_x.set_ylabel("states (dashed: simulated)")
    ax_x.legend(loc="best", fontsize="small")
    for i, s in enumerate(mod.INPUTS):
        ax_u.plot(plan.t, plan.u[i], label=s)
    ax_u.set_ylabel("inputs")
    ax_u.set_xlabel("t")
    ax_u.legend(loc="best", fontsize="small")
    fig.suptitle(f"{mod.MODEL}: flat output {', '.join(mod.FLAT_OUTPUT)}; end error {plan.end_error:.2g}")
    fig.tight_layout()
    fig.savefig(path, dpi=80, metadata={"Software": None})
    pyplot.close(fig)
