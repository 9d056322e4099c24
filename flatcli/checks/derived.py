"""Derived-system test (Rathinam-Sluis 1995 §2, Theorem 9).

Single input (codimension 2): flat iff dim I^(i) = n - i down to 0 and every
{I^(i), dt} is integrable; then the flat output z is the first integral (with
t) of ann{I^(n-1), dt}.  Decides both ways.  Computed in the dual (vector
field) form, see :mod:`flatcli.kernel.distributions`.
"""
from __future__ import annotations

from typing import Optional, Sequence

import sympy

from ..kernel.distributions import (annihilated_by, annihilator_at_points, derived_flag, system_distribution,
                                    system_manifold)
from ..kernel.generic import GenericOracle
from ..kernel.jets import TIME, ConversionError, ExplicitSystem, SolvedFormBound, model_to_explicit
from ..model import Model
from ..result import CheckResult, canonical, singular_set
from ..kernel.integrals import ansatz_bases, ansatz_first_integrals, simplify_integral
from .certificate import certify_flat_output
from .common import genericity, system_parameters
from ..kernel.deadline import phase
from .derived_multi import multi_input_check, shown_explicit_form
from .options import CheckOptions

THEOREM_9 = ("Rathinam-Sluis 1995, Theorem 9: a codimension-2 system is flat iff dim I^(i) = dim I^(i-1) - 1 "
             "down to I^(n) = 0 and every {I^(i), dt} is integrable")


def check(model: Model, options: CheckOptions) -> CheckResult:
    """The derived-system test of a model: Rathinam–Sluis 1995, Theorem 9 for one input, the
    decisions of :func:`multi_input_check` for several (inconclusive if no explicit form).
    """
    oracle = options.oracle()
    try:
        system = model_to_explicit(model, oracle)
    except ConversionError as exc:
        return CheckResult("derived", "inconclusive", reason=f"cannot bring the model to explicit form: {exc}")
    try:
        if system.m == 1:
            return single_input_check(system, oracle, options)
        return multi_input_check(system, oracle, options)
    except SolvedFormBound as exc:
        evidence = {"states": system.n, "inputs": system.m, "explicit_form": shown_explicit_form(system)}
        return CheckResult("derived", "inconclusive", "", f"stopped: {exc}", None, evidence,
                           {"singular_set": singular_set(system.singular), "genericity": genericity(oracle, options)})


def single_input_check(system: ExplicitSystem, oracle: GenericOracle, options: CheckOptions,
                       time_functions: Sequence[str] = ()) -> CheckResult:
    """Theorem 9 on x' = f(t, x, u) with one input."""
    n = system.n
    M = system_manifold(system, time_functions)
    X0, V = system_distribution(system, M)
    with phase("the derived flag (Theorem 9)"):
        flag = derived_flag(M, X0, V, oracle)
    dims = flag.dims()
    evidence = {"derived_flag_dims": dims, "integrable": flag.involutive, "states": n,
                "explicit_form": shown_explicit_form(system)}
    assumptions = {"singular_set": singular_set(system.singular), "genericity": genericity(oracle, options)}
    expected = list(range(n, -1, -1))
    for i, d in enumerate(dims):
        if d != expected[i]:
            if i > 0 and d == dims[i - 1]:
                why = (f"the derived flag stops at dim I^({i - 1}) = {d} > 0 (I^({i}) = I^({i - 1})): "
                       f"the system is not controllable")
            else:
                why = f"dim I^({i}) = {d}, but Theorem 9 needs {expected[i]} (the derived flag must drop by exactly one)"
            return CheckResult("derived", "not_flat", THEOREM_9, why, None, evidence, assumptions)
    if dims[-1] != 0:
        why = (f"the derived flag stops at dim I^({len(dims) - 1}) = {dims[-1]} > 0: "
               f"the system is not controllable")
        return CheckResult("derived", "not_flat", THEOREM_9, why, None, evidence, assumptions)
    for i, ok in enumerate(flag.involutive):
        if not ok:
            why = f"{{I^({i}), dt}} is not integrable (condition 2 of Theorem 9 fails at i = {i})"
            return CheckResult("derived", "not_flat", THEOREM_9, why, None, evidence, assumptions)
    # flat: z is a first integral of V^(n-1) = D^(n-1) ∩ ker dt, besides t
    bottom = flag.levels[n - 1]
    with phase("the first integral z of I^(n-1)"):
        try:
            z = find_first_integral(M, bottom, system, oracle)
        except SolvedFormBound:
            z = None        # Theorem 9's conditions hold: flat all the same, no output shown
    if z is None:
        # Theorem 9 is a complete criterion: its conditions are a proof of flatness (DESIGN §2.5)
        evidence["flat_output_form"] = "not integrated in closed form; z exists by Frobenius (Theorem 9)"
        evidence["theorem_9_conditions"] = "hold"
        return CheckResult("derived", "flat", THEOREM_9,
                           "the conditions of Theorem 9 hold (the derived flag drops by one to 0 and every "
                           "{I^(i), dt} is integrable), so the system is flat: a flat output z(t, x) exists "
                           "(a first integral of ann{I^(n-1), dt}, by Frobenius), but it was not integrated in "
                           "closed form, so none is shown",
                           None, evidence, assumptions)
    cert = certify_flat_output(system, [z], oracle, max(options.certificate_max_order, n))
    evidence["certificate"] = cert.to_dict()
    evidence["alpha"] = _alpha_string(z, system)
    if not cert.ok and cert.bound:
        # Theorem 9 already proves flatness; only the shown output is undecided (issue 18: a bound is no verdict)
        evidence["flat_output_form"] = f"candidate {canonical(z)} not certified: {cert.bound} reached"
        return CheckResult("derived", "flat", THEOREM_9,
                           "the conditions of Theorem 9 hold, so the system is flat; the candidate flat output "
                           f"{canonical(z)} was not certified within the bound ({cert.reason}), so none is shown",
                           None, evidence, assumptions)
    if not cert.ok:
        return CheckResult("derived", "error", THEOREM_9,
                           f"BUG: the flat output {canonical(z)} built from the derived flag fails its certificate: "
                           f"{cert.reason}", None, evidence, assumptions)
    return CheckResult.certified_flat("derived", THEOREM_9,
                                      "the derived flag drops by one to 0 and every {I^(i), dt} is integrable",
                                      [z], system, evidence, assumptions)


def _alpha_string(z: sympy.Expr, system: ExplicitSystem) -> str:
    """α = dz - ż dt spans I^(n-1) (it annihilates X0 and V^(n-1))."""
    terms = []
    for s in system.states:
        c = sympy.diff(z, s)
        if c != 0:
            terms.append(f"({canonical(c)})*d{s}")
    zdot = sympy.diff(z, TIME) + sum(sympy.diff(z, s) * f for s, f in zip(system.states, system.f))
    zdot = sympy.cancel(zdot)
    if zdot != 0:
        terms.append(f"-({canonical(zdot)})*dt")
    return " + ".join(terms) if terms else "0"


# ----------------------------------------------------------------------------
# integrating {α, dt}


def _annihilates(M, fields, z, oracle) -> bool:
    return annihilated_by(M, fields, z, oracle) and not oracle.all_zero(
        [sympy.diff(z, s) for s in M.coords[1:]])


def find_first_integral(M, fields, system: ExplicitSystem, oracle: GenericOracle) -> Optional[sympy.Expr]:
    """A function z(t, x) with Y(z) = 0 for every Y in ``fields`` (dz ∈ {α, dt}).

    Tries, cheapest first: a single state; a constant linear combination of
    states (read off the kernel at the generic points); the potential of the
    normalized symbolic kernel β/β_p when it is closed (sympy integration).
    Every candidate is verified by the oracle before it is returned.
    """
    kernels = annihilator_at_points(fields, oracle)
    n = system.n
    # each kernel is 1-dimensional over (x, u); its support tells which x_i z depends on
    support = set()
    vectors = []
    for exact, basis in kernels:
        if len(basis) != 1:
            return None
        vec = basis[0]
        vectors.append((exact, vec))
        for i, v in enumerate(vec):
            if (v != 0) if exact else abs(v) > 1e-30:
                support.add(i)
    support = sorted(support)
    if any(i >= n for i in support):
        return None         # depends on u: cannot be a first integral of a field containing ∂u
    states = system.states
    if len(support) == 1:
        z = states[support[0]]
        if _annihilates(M, fields, z, oracle):
            return z
    # constant combination?
    p = support[0]
    normalized = []
    for exact, vec in vectors:
        if not exact:
            break
        normalized.append(tuple(vec[i] / vec[p] for i in support))
    if len(normalized) == len(vectors) and len(set(normalized)) == 1:
        z = sum(sympy.Rational(c.numerator, c.denominator) * states[i] for c, i in zip(normalized[0], support))
        if _annihilates(M, fields, z, oracle):
            return z
    z = _integrate_symbolic_kernel(M, fields, system, support, oracle)
    return z if z is not None else _dictionary_first_integral(M, fields, system, support, oracle)


def _dictionary_first_integral(M, fields, system: ExplicitSystem, support, oracle: GenericOracle):
    """A first integral among the combinations of monomials (degree ≤ 2, times parameters) of
    the states in the kernel's support, found by the linear ansatz in GF(p) (kernel/integrals.py);
    e.g. th·x2² + c·x3² for the field-controlled DC motor."""
    states = [system.states[i] for i in support]
    for basis in ansatz_bases(states, list(system.f), system_parameters(system)):
        for z in ansatz_first_integrals(M.apply, fields, basis, oracle):
            if z.free_symbols & set(states) and _annihilates(M, fields, z, oracle):
                return simplify_integral(z)
    return None


def _integrate_symbolic_kernel(M, fields, system, support, oracle):
    states = system.states
    cols = [1 + i for i in support]           # manifold coordinate indices
    rows = [[Y[c] for c in cols] for Y in fields]
    sel = oracle.independent_rows(rows)
    A = sympy.Matrix([rows[i] for i in sel])
    if A.rows != len(cols) - 1:
        return None
    for pivot in range(len(cols)):
        others = [j for j in range(len(cols)) if j != pivot]
        B = A[:, others]
        rhs = -A[:, pivot]
        if oracle.rank(B.tolist()) < len(others):
            continue
        try:
            sol = B.LUsolve(rhs)
        except (ValueError, ZeroDivisionError):
            continue
        beta = [None] * len(cols)
        beta[pivot] = sympy.Integer(1)
        for k, j in enumerate(others):
            beta[j] = sympy.cancel(sympy.together(sol[k]))
        xs = [states[i] for i in support]
        if any(TIME in b.free_symbols for b in beta):
            continue
        closed = all(oracle.is_zero(sympy.diff(beta[i], xs[j]) - sympy.diff(beta[j], xs[i]))
                     for i in range(len(xs)) for j in range(i + 1, len(xs)))
        if not closed:
            continue
        z = _potential(beta, xs, oracle)
        if z is not None and _annihilates(M, fields, z, oracle):
            return z
    return None


def _potential(beta, xs, oracle):
    """z with ∂z/∂x_i = β_i for a closed β (successive integration), or None."""
    z = sympy.Integer(0)
    for i, x in enumerate(xs):
        rest = sympy.cancel(beta[i] - sympy.diff(z, x))
        try:
            part = sympy.integrate(rest, x)
        except Exception:  # sympy's integrator may fail in many ways: then no closed form
            return None
        if part.has(sympy.Integral):
            return None
        z = z + part
    ok = all(oracle.is_zero(sympy.diff(z, x) - b) for x, b in zip(xs, beta))
    return sympy.simplify(z) if ok else None
