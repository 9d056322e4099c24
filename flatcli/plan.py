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

Rest to rest, a flat output's parameterization is often singular (the kinematic car's heading
atan2(y', x') is 0/0 when the car stands still).  A driftless model (``DRIFTLESS`` of the
generated module, decided at random points by :func:`flatcli.export.is_driftless`) is then
planned as a **path + time scaling** (:func:`path_plan`): a geometric path of the flat output
between the end states moving at unit input speed, followed with a time law that starts and
ends at rest.  Models with drift, and plans with nonzero end inputs, keep the polynomials.

Needs the ``[plan]`` extra (numpy, scipy, matplotlib); nothing else in flatcli imports it.
"""
from __future__ import annotations

import math
import types
from dataclasses import dataclass
from typing import Dict, List, Optional, Sequence, Tuple

import numpy
from scipy.integrate import solve_ivp

#: The two methods (the ``method`` of the JSON).
POLYNOMIAL = "polynomials in the flat output"
PATH = "path + time scaling (driftless)"
#: Samples of the plan (report, singular-set check, figure).
SAMPLES = 201
#: |denominator| below this (relative to the largest sample) counts as hitting the singular set.
SINGULAR_TOL = 1e-9


class PlanError(Exception):
    """The plan cannot be made (singular set hit, wrong sizes): one line."""


@dataclass
class Plan:
    """A planned motion: sample times, states and inputs from the flat maps, the simulated states and the
    relative end-state error, the end points, and the method (polynomials, or path + time scaling).
    """
    t: numpy.ndarray
    x: numpy.ndarray          # states x samples (n x N)
    u: numpy.ndarray          # inputs (m x N)
    x_sim: numpy.ndarray      # simulated states at the sample times
    end_error: float          # relative end-state error of the simulation
    x0: List[float]
    xf: List[float]
    u0: List[float]
    uf: List[float]
    method: str = POLYNOMIAL
    path: Optional[Dict] = None   # path + time scaling: the unit inputs at the ends of the path, the time law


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


def first_singular(mod, zflags, params) -> Optional[Tuple[int, str]]:
    """(index, what) of the first flag in ``zflags`` (in order) where the parameterization is singular:
    a value of ``SINGULAR`` not finite, a denominator that vanishes (relative to its largest value
    along the list) or changes sign from the previous flag, a negative radicand; None if regular."""
    values = []
    for z in zflags:
        with numpy.errstate(all="ignore"):
            values.append(mod.singular_values(z, params))
    values = numpy.array(values)
    if values.size == 0:
        return None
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
                return i, f"{expr} {what} there ({v:.3g})"
    return None


def _check_regular(mod, zflags, labels: Sequence[str], params) -> None:
    """PlanError naming (by ``labels[i]``) the first sample where the parameterization is singular."""
    hit = first_singular(mod, zflags, params)
    if hit is not None:
        raise PlanError(f"the plan meets the singular set of the parameterization at {labels[hit[0]]}: {hit[1]}")


def make_plan(mod, x0: Sequence[float], xf: Sequence[float], T: float, u0: Sequence[float],
              uf: Sequence[float], params: Optional[Dict[str, float]] = None, samples: int = SAMPLES) -> Plan:
    """Plan from (x0, u0) to (xf, uf) in time T with the generated module ``mod``, then simulate.
    A driftless model (``mod.DRIFTLESS``) planned rest to rest takes a path and a time scaling
    (:func:`path_plan`); every other plan is polynomial in the flat output."""
    n, m = len(mod.STATES), len(mod.INPUTS)
    if len(x0) != n or len(xf) != n or len(u0) != m or len(uf) != m:
        raise PlanError(f"{n} state and {m} input values expected at each end")
    if getattr(mod, "DRIFTLESS", False) and not any(u0) and not any(uf):
        return path_plan(mod, x0, xf, T, params, samples)
    return polynomial_plan(mod, x0, xf, T, u0, uf, params, samples)


def polynomial_plan(mod, x0: Sequence[float], xf: Sequence[float], T: float, u0: Sequence[float],
                    uf: Sequence[float], params: Optional[Dict[str, float]] = None, samples: int = SAMPLES) -> Plan:
    """Each flat output the Hermite polynomial between the flags of (x0, u0) and (xf, uf) (module docstring)."""
    m, L = len(mod.INPUTS), mod.FLAG_LENGTH
    with numpy.errstate(all="ignore"):
        z0 = mod.forward(numpy.array(x0, float), numpy.array(u0, float), params)
        zf = mod.forward(numpy.array(xf, float), numpy.array(uf, float), params)
    for label, z in (("start", z0), ("end", zf)):
        if not all(numpy.all(numpy.isfinite(row)) for row in z):
            raise PlanError(f"the flat flag of the {label} state is not defined (forward(x, u) is not finite: the "
                            f"model's equations are singular there)")
    tables = derivative_tables([hermite_coefficients(z0[i], zf[i], T) for i in range(m)], L, T)
    t = numpy.linspace(0.0, T, samples)
    zflags = [flag_at(tables, T, ti) for ti in t]
    _check_regular(mod, zflags, [f"t = {v:.6g}" for v in t], params)
    xs, us = zip(*(mod.reverse(z, params) for z in zflags))
    x, u = numpy.array(xs).T, numpy.array(us).T
    check_start(x[:, 0], x0)

    def control(ti):
        return mod.reverse(flag_at(tables, T, ti), params)[1]

    x_sim, end_error = simulate(mod, control, x0, xf, t, params)
    return Plan(t, x, u, x_sim, end_error, list(map(float, x0)), list(map(float, xf)),
                list(map(float, u0)), list(map(float, uf)))


def unit_directions(m: int) -> List[numpy.ndarray]:
    """The unit inputs a path may start or end with, in the order tried: e_1, -e_1, e_2, -e_2, ..."""
    eye = numpy.eye(m)
    return [sign * eye[i] + 0.0 for i in range(m) for sign in (1.0, -1.0)]  # + 0.0: no -0.0


def regular_flag(mod, x: Sequence[float], direction: numpy.ndarray, params) -> Optional[List[numpy.ndarray]]:
    """The flag of the state x moving with the unit input ``direction`` (``forward``), if the
    parameterization is regular there (every value of SINGULAR finite, denominators away from 0,
    radicands >= 0) and gives back (x, direction) (x is on its branch); else None."""
    with numpy.errstate(all="ignore"):
        z = mod.forward(numpy.array(x, float), direction, params)
        values = numpy.asarray(mod.singular_values(z, params), float)
        if not numpy.all(numpy.isfinite(values)):
            return None
        for (kind, _), v in zip(mod.SINGULAR, values):
            if (kind == "denominator" and abs(v) <= SINGULAR_TOL) or (kind == "radicand" and v < -SINGULAR_TOL):
                return None
        xr, ur = mod.reverse(z, params)
    back = numpy.concatenate([xr, ur]) - numpy.concatenate([numpy.array(x, float), direction])
    scale = 1.0 + numpy.abs(numpy.concatenate([numpy.array(x, float), direction]))
    return z if numpy.all(numpy.isfinite(back)) and numpy.max(numpy.abs(back) / scale) <= 1e-9 else None


def time_law(T: float, L: int):
    """The function t -> (sigma(t), sigma'(t)) of the time law: sigma' = c (t/T)^(L-1) (1 - t/T)^(L-1),
    sigma(0) = 0, sigma(T) = 1 (the polynomial of degree 2L-1 with sigma^(k) = 0 at both ends for
    1 <= k < L).  sigma increases, and the flat output gamma(sigma(t)) is at rest at both ends to the
    order the flag of a rest state has; sigma' is evaluated in this product form, so the inputs
    sigma' u are exactly 0 at t = 0 and t = T."""
    P = numpy.polynomial.polynomial
    bump = P.polymul(P.polypow([0.0, 1.0], L - 1), P.polypow([1.0, -1.0], L - 1))
    total = float(P.polyval(1.0, P.polyint(bump)))
    integral = P.polyint(bump) / total

    def law(t: float) -> Tuple[float, float]:
        tau = min(max(t / T, 0.0), 1.0)
        sigma = 1.0 if tau == 1.0 else float(P.polyval(tau, integral))
        return sigma, tau ** (L - 1) * (1.0 - tau) ** (L - 1) / (total * T)
    return law


def path_plan(mod, x0: Sequence[float], xf: Sequence[float], T: float,
              params: Optional[Dict[str, float]] = None, samples: int = SAMPLES) -> Plan:
    """Rest to rest for a driftless system (Rouchon-Fliess-Levine-Martin 1993, the car with n trailers:
    a path of the flat output, then a time law).  A driftless system is invariant under time
    reparameterization (:func:`flatcli.export.is_driftless`): for a trajectory (x(s), u(s)) of the
    path, x(sigma(t)), sigma'(t) u(sigma(t)) is a trajectory.  The path gamma(s), s in [0, 1], is
    the Hermite polynomial between the flags of the end states moving at unit input speed (regular
    where the state is: the car's heading gives gamma'(0) = (cos th0, sin th0)); the pairs of unit
    end inputs are tried in the order of :func:`unit_directions`, the first whose path is regular
    is taken.  sigma is :func:`time_law`; the parameterization is evaluated on the path only, never
    at rest, where it is singular whenever n > m: at rest the flag of a driftless system is
    (y, 0, ..., 0), which cannot determine n > m states (the car's heading atan(y'/x') is 0/0)."""
    m, L = len(mod.INPUTS), mod.FLAG_LENGTH
    starts = [(d, z) for d in unit_directions(m) for z in [regular_flag(mod, x0, d, params)] if z is not None]
    ends = [(d, z) for d in unit_directions(m) for z in [regular_flag(mod, xf, d, params)] if z is not None]
    for which, found, x in (("start", starts, x0), ("end", ends, xf)):
        if not found:
            raise PlanError(f"the {which} state {list(map(float, x))} is on the singular set of the "
                            f"parameterization for every unit input (+-e_i) it could move with")
    law = time_law(T, L)
    t = numpy.linspace(0.0, T, samples)
    s = numpy.array([law(ti)[0] for ti in t])
    s_check = numpy.unique(numpy.concatenate([s, numpy.linspace(0.0, 1.0, samples)]))
    labels = [f"t = {numpy.interp(v, s, t):.6g} (path s = {v:.6g})" for v in s_check]
    first = None
    for (d0, z0), (d1, z1) in ((a, b) for a in starts for b in ends):
        path = derivative_tables([hermite_coefficients(z0[i], z1[i], 1.0) for i in range(m)], L, 1.0)
        hit = first_singular(mod, [flag_at(path, 1.0, v) for v in s_check], params)
        if hit is None:
            break
        if first is None:
            first = PlanError(f"the path meets the singular set of the parameterization at {labels[hit[0]]}: "
                              f"{hit[1]} (so does every other pair of unit inputs at the ends)")
    else:
        raise first

    def state_input(ti):
        sigma, speed = law(ti)
        x, u = mod.reverse(flag_at(path, 1.0, sigma), params)
        return x, speed * u

    xs, us = zip(*(state_input(ti) for ti in t))
    x, u = numpy.array(xs).T, numpy.array(us).T
    check_start(x[:, 0], x0)
    x_sim, end_error = simulate(mod, lambda ti: state_input(ti)[1], x0, xf, t, params)
    zero = [0.0] * m
    info = {"inputs_at_path_ends": [list(map(float, d0)), list(map(float, d1))], "time_law_degree": 2 * L - 1}
    return Plan(t, x, u, x_sim, end_error, list(map(float, x0)), list(map(float, xf)), zero, zero, PATH, info)


def check_start(x_start, x0: Sequence[float]) -> None:
    """PlanError when the planned start state is not x0 (x0 is on another branch of the parameterization)."""
    start_error = numpy.max(numpy.abs(x_start - numpy.array(x0)) / (1.0 + numpy.abs(x0)))
    if not start_error <= 1e-6:
        raise PlanError(f"the start state is not on the branch of the parameterization (the flat output gives "
                        f"x(0) = {[round(float(v), 6) for v in x_start]}, not {list(x0)})")


def simulate(mod, control, x0: Sequence[float], xf: Sequence[float], t: numpy.ndarray, params):
    """(states at the times ``t``, relative end-state error) of x' = f(x, control(t)) from x0 (solve_ivp,
    DOP853, rtol 1e-11, atol 1e-12): the open-loop check of a plan."""
    def rhs(ti, xi):
        return mod.updfcn(ti, xi, control(ti), params)

    sim = solve_ivp(rhs, (0.0, float(t[-1])), numpy.array(x0, float), t_eval=t, rtol=1e-11, atol=1e-12,
                    method="DOP853")
    if not sim.success:
        raise PlanError(f"the simulation failed: {sim.message}")
    xf_arr = numpy.array(xf, float)
    miss = sim.y[:, -1] - xf_arr
    for i in angle_states(mod, params):         # x_i and x_i + 2 pi are one state of the model
        miss[i] = math.remainder(float(miss[i]), 2 * math.pi)
    end_error = float(numpy.max(numpy.abs(miss)) / max(1.0, float(numpy.max(numpy.abs(xf_arr)))))
    return sim.y, end_error


def angle_states(mod, params, points: int = 3, seed: int = 0) -> List[int]:
    """The states x_i that are angles: x' = f(x, u) and the flat flag ``forward(x, u)`` take the same
    values at x and x + 2 pi e_i (at seeded standard normal points, relative 1e-9), so that no plan can
    tell them apart (the 3D crane's azimuth: a plan whose load turns once around ends at ph + 2 pi)."""
    rng = numpy.random.default_rng(seed)
    n, m = len(mod.STATES), len(mod.INPUTS)
    pts = [(rng.standard_normal(n), rng.standard_normal(m)) for _ in range(points)]
    out = []
    with numpy.errstate(all="ignore"):
        for i in range(n):
            shift = 2 * math.pi * numpy.eye(n)[i]
            same = True
            for x, u in pts:
                a = numpy.concatenate([mod.updfcn(0.0, x, u, params)] + list(mod.forward(x, u, params)))
                b = numpy.concatenate([mod.updfcn(0.0, x + shift, u, params)] + list(mod.forward(x + shift, u, params)))
                same = same and bool(numpy.all(numpy.abs(a - b) <= 1e-9 * (1.0 + numpy.abs(a))))
            if same:
                out.append(i)
    return out


def _r(v: float) -> float:
    return float(f"{float(v):.12g}")


def plan_json(mod, plan: Plan, T: float) -> Dict:
    """The plan as JSON-ready samples (12 significant digits: same inputs, same bytes)."""
    out = {
        "model": mod.MODEL, "flat_output": list(mod.FLAT_OUTPUT), "time": _r(T), "method": plan.method,
        "from": {"x": dict(zip(mod.STATES, map(_r, plan.x0))), "u": dict(zip(mod.INPUTS, map(_r, plan.u0)))},
        "to": {"x": dict(zip(mod.STATES, map(_r, plan.xf))), "u": dict(zip(mod.INPUTS, map(_r, plan.uf)))},
        "simulated_end_state": dict(zip(mod.STATES, map(_r, plan.x_sim[:, -1]))),
        "end_state_error": float(f"{plan.end_error:.3g}"),
        "end_state_error_meaning": "max |x_sim(T) - x_f| / max(1, max |x_f|), open-loop simulation (solve_ivp, "
                                   "DOP853, rtol 1e-11) of the model's equations under the planned input; angles "
                                   "(states the equations and the flat output see modulo 2 pi) compared modulo 2 pi",
        "samples": {"t": [_r(v) for v in plan.t],
                    "x": {s: [_r(v) for v in plan.x[i]] for i, s in enumerate(mod.STATES)},
                    "u": {s: [_r(v) for v in plan.u[i]] for i, s in enumerate(mod.INPUTS)}},
    }
    if plan.path is not None:
        d0, d1 = plan.path["inputs_at_path_ends"]
        L = mod.FLAG_LENGTH
        out["path"] = {
            "inputs_at_path_ends": {"from": dict(zip(mod.INPUTS, map(_r, d0))), "to": dict(zip(mod.INPUTS, map(_r, d1)))},
            "path": "gamma(s), s in [0, 1]: per flat output the polynomial of degree "
                    f"{2 * L - 1} matching the flags (forward) of the end states under these unit inputs",
            "time_law": f"s = sigma(t): degree {plan.path['time_law_degree']}, sigma(0) = 0, sigma(T) = 1, "
                        f"sigma^(k) = 0 at both ends for 1 <= k <= {L - 1}",
            "trajectory": "x(t) = x_path(sigma(t)), u(t) = sigma'(t) u_path(sigma(t)) (a driftless system is "
                          "invariant under time reparameterization)"}
    return out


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
    fig.suptitle(f"{mod.MODEL}: flat output {', '.join(mod.FLAT_OUTPUT)}\n{plan.method}; "
                 f"simulated end error {plan.end_error:.2g}", fontsize="medium")
    fig.tight_layout()
    fig.savefig(path, dpi=80, metadata={"Software": None})
    pyplot.close(fig)
