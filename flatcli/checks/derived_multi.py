"""Derived-system test for several inputs (DESIGN §2.1; issue 3).

Order of the decisions, each with its theorem:

1. the derived flag ends at I^(N) ≠ 0 ⇒ ``not_flat`` (the system has a first
   integral h(t, x) with ḣ = 0: an autonomous element; flat systems have none);
2. I^(N) = 0 and every {I^(k), dt} integrable ⇒ static feedback linearizable
   (Gardner-Shadwick 1992) ⇒ ``flat``; Brunovsky indices from the dimension
   drops, flat outputs = first integrals at the bottom of each block;
3. control-affine, n states, n-1 inputs: Rouchon 1992 Thm 2 (rank of f_i,
   [f_i, f_j], [f, f_i] equal to n ⇔ flat);
4. driftless with 2 inputs and a Goursat flag (ranks 2, 3, ..., n): flat
   (chained form, Murray 1994; n = 4 is Rouchon 1992 Thm 3 / Engel);
5. otherwise a bounded search: prolong inputs by pure integrators (a Cartan
   prolongation keeps flat outputs) and retest 2; ``flat`` if some prolongation
   is static feedback linearizable;
6. two or three inputs: x-flat outputs whose second derivative sees one input direction
   (:mod:`.derived_xflat`: the crane's load, PVTOL's Huygens point), certified;
   else ``inconclusive``.

An implicit model whose solved right-hand side is over :data:`~flatcli.kernel.jets.SOLVED_FORM_BOUND`
(a rewritten double pendulum's) runs 1, 2 and 5 only, on its drift read through the implicit
equations (:class:`~flatcli.kernel.ring_fields.ImplicitField`); the steps that need the right-hand
side as an expression (3, 4, 6 and the velocity forms) are named as not run, and when 1, 2 and 5 do
not decide, the verdict is ``inconclusive`` with the bound named (:func:`_implicit_only`); a flat
verdict of 2 or 5 stands without shown outputs when integrating them would need that expression.

Flat outputs always pass :func:`certify_flat_output` on the original system.
"""
from __future__ import annotations

import itertools
from typing import Dict, List, Optional, Sequence, Tuple

import sympy

from ..kernel.distributions import (Manifold, cauchy_characteristics, derived_flag, distribution_flag,
                                    fields_rank_generic, is_involutive, kernel_of_differential, system_distribution,
                                    system_manifold, vector_fields)
from ..kernel.characteristics import Characteristic
from ..kernel.generic import GenericOracle
from ..kernel.integrals import ansatz_bases, ansatz_first_integrals, independent_extension, simplify_integral
from ..kernel.jets import ExplicitSystem, SolvedFormBound, input_jet, solved_form_bound
from ..result import CheckResult, canonical, singular_set
from .certificate import certify_flat_output
from .common import explicit_form, genericity, system_parameters
from .derived_velocity import PROLONGATION_AFTER_FEEDBACK, velocity_input_systems
from .derived_config import CONFIG_SEARCH, configuration_flat_outputs
from .derived_xflat import XFLAT_SEARCH, rank_one_xflat_outputs
from ..kernel.deadline import phase
from .options import CheckOptions

GARDNER_SHADWICK = ("Gardner-Shadwick 1992: x' = f(x, u) is static feedback linearizable iff its derived flag "
                    "ends at I^(N) = 0 and every {I^(k), dt} is integrable")
ACCESSIBILITY = ("flat systems have no autonomous element: if the derived flag stops at I^(N) ≠ 0, the integrable "
                 "I^(N) gives a nonconstant h(t, x) with dh/dt = 0 along every trajectory, so the system is not flat "
                 "(strong accessibility fails)")
ROUCHON_THM2 = ("Rouchon 1992, Theorem 2: x' = f(x) + Σ f_i(x) u_i with n states and n-1 inputs is flat iff "
                "rank{f_i, [f_i, f_j], [f, f_i]} = n")
GOURSAT = ("driftless system with 2 inputs whose distribution has a Goursat flag (ranks 2, 3, ..., n) is "
           "equivalent to chained form, hence flat (Murray 1994)")
ENGEL = ("Rouchon 1992, Theorem 3: a controllable driftless system with 4 states and 2 inputs is flat "
         "(Engel normal form)")
MARTIN_ROUCHON_1994 = ("Martin-Rouchon 1994 (Math. Control Signals Systems 7, after Cartan 1914): a driftless "
                       "system with 2 inputs is flat iff, at generic points, the derived flag E_0 = span{g_1, g_2}, "
                       "E_(k+1) = E_k + [E_k, E_k] of its distribution has ranks 2, 3, ..., n (Goursat/chained form)")
MARTIN_ROUCHON_1995 = ("Martin-Rouchon 1995 (Proc. 34th IEEE CDC; 3 inputs and 5 states: Systems Control Lett. 1995): "
                       "a controllable driftless system with m inputs and m + 2 states is flat")
PROLONGATION = ("a Cartan prolongation (inputs through integrators) of the system is static feedback linearizable "
                "(Gardner-Shadwick 1992), hence the system is flat (Rathinam-Sluis 1995 §2, Def. 4 and 7)")
#: the reasons of the two output searches when they find a certified output
XFLAT_FOUND = ("x-flat output found as first integrals of G + ad_f K, K = ker l for a rational linear factor l "
               "of [g, ad_f g] mod G + ad_f G on G = span{g_i} (the input directions y'' does not see), and certified")
CONFIG_FOUND = ("configuration flat output found as first integrals of the one direction v with a·v = b·v = 0 and "
                "vᵀ(Γ − ∂a/∂q) = 0 of the equation a·q'' + q'ᵀΓq' + b·q' + V = 0 left by the inputs, and certified")


def multi_input_check(system: ExplicitSystem, oracle: GenericOracle, options: CheckOptions) -> CheckResult:
    """The derived-system test on x' = f(t, x, u) with several inputs: an autonomous element
    (not_flat), Gardner–Shadwick 1992 static feedback linearization, Rouchon 1992 Thm 2, the
    Goursat flag (Murray 1994; Rouchon 1992 Thm 3), then prolongations (module docstring).
    """
    M = system_manifold(system)
    X0, V = system_distribution(system, M)
    with phase("the derived flag"):
        flag = derived_flag(M, X0, V, oracle)
    dims = flag.dims()
    evidence: Dict = {"derived_flag_dims": dims, "integrable": flag.involutive, "states": system.n,
                      "inputs": system.m, "explicit_form": shown_explicit_form(system)}
    singular = list(system.singular)

    def result(verdict, theorem, reason, outputs=None, **more):
        evidence.update(more)
        assumptions = {"singular_set": singular_set(singular), "genericity": genericity(oracle, options)}
        if outputs is not None:
            return CheckResult.certified_flat("derived", theorem, reason, outputs, system, evidence, assumptions)
        return CheckResult("derived", verdict, theorem, reason, None, evidence, assumptions)

    if dims[-1] > 0:
        return result("not_flat", ACCESSIBILITY,
                      f"the derived flag stops at dim I^({len(dims) - 1}) = {dims[-1]} > 0: the system has "
                      f"{dims[-1]} autonomous element(s) (not accessible)")
    if all(flag.involutive):
        indices = brunovsky_indices(dims)
        evidence["brunovsky_indices"] = indices
        with phase("the first integrals of the flag (static linearizing outputs)"):
            outputs = linearizing_outputs_or_none(system, M, X0, flag, oracle)
        return _flat_or_error(result, system, outputs, oracle, options, GARDNER_SHADWICK,
                              f"static feedback linearizable with Brunovsky indices {indices}")
    first_bad = next(k for k, ok in enumerate(flag.involutive) if not ok)
    evidence["static_feedback_linearizable"] = (
        f"no: {{I^({first_bad}), dt}} is not integrable (this alone does not exclude dynamic feedback)")

    cache: Dict = {}
    if solved_form_bound(system) is not None:     # the classes, x-flat and velocity forms need expressions
        return _implicit_only(system, oracle, options, evidence, result)
    with phase("the feedback-invariant classes"):
        decided = decided_class(system, oracle, evidence, cache)
    if decided is not None and decided[1] in (GOURSAT, ENGEL):
        with phase("the Goursat flat outputs"):
            outputs = goursat_flat_outputs(system, oracle, options, evidence, cache)
        if outputs is not None:
            return _flat_or_error(result, system, outputs, oracle, options, decided[1], decided[2], cache)
    found = prolongation_search(system, oracle, options, evidence)    # also for the other decided classes
    if decided is not None and decided[0] == "not_flat":
        if found is not None:
            return result("error", decided[1], f"BUG: {decided[2]}, yet a prolongation is linearizable")
        return result("not_flat", decided[1], decided[2])
    if found is None or found[0] is None:          # (a decided not_flat has returned above)
        certify = lambda ys: _certify(system, ys, oracle, options, cache, system.n)  # noqa: E731 (bound: n)
        searches = (
            ("the x-flat output search (one input direction in y'')", XFLAT_SEARCH, XFLAT_FOUND,
             lambda: rank_one_xflat_outputs(system, oracle, lambda s: _affine_fields(
                 s, oracle, cache if s is system else None), evidence, certify)),
            ("the configuration flat output search (one fibre direction)", CONFIG_SEARCH, CONFIG_FOUND,
             lambda: configuration_flat_outputs(system, oracle, evidence, certify)))
        for title, search, found_how, run in searches:
            with phase(title):
                outputs = run()
            if outputs is not None:
                theorem = decided[1] if decided else search
                reason = (decided[2] + "; " if decided else "") + found_how
                return _flat_or_error(result, system, outputs, oracle, options, theorem, reason, cache)
    if found is not None:
        outputs, prolongation = found
        theorem = decided[1] if decided else PROLONGATION
        reason = (decided[2] + "; " if decided else "") + \
            f"static feedback linearizable after prolonging the inputs {prolongation}"
        return _flat_or_error(result, system, outputs, oracle, options, theorem, reason)
    if decided is not None:
        # a complete criterion proves flatness: a verdict without a shown output (DESIGN §2.5)
        return result("flat", decided[1], decided[2] + ": the theorem proves that the system is flat; a flat "
                      "output exists but none was found in closed form, so none is shown")
    with phase("prolongations after the feedback w = velocities of m states"):
        done = _velocity_prolongation(system, oracle, options, evidence, result)
    if done is not None:
        return done
    return result("inconclusive", "",
                  "not static feedback linearizable, in no decided class, and no prolongation within the "
                  f"search bound (total {_prolongation_bound(system)}) is linearizable")


def _implicit_only(system: ExplicitSystem, oracle: GenericOracle, options: CheckOptions, evidence: Dict,
                   result) -> CheckResult:
    """The steps of :func:`multi_input_check` after the static test that need no expression of the
    right-hand side (the prolongation search: flags of fields given by the implicit equations, see
    :class:`~flatcli.kernel.ring_fields.ImplicitField`), for a system whose solved right-hand side
    is over :data:`~flatcli.kernel.jets.SOLVED_FORM_BOUND`; the others are named as not run."""
    too_large = solved_form_bound(system)
    found = prolongation_search(system, oracle, options, evidence)
    if found is not None:
        outputs, prolongation = found
        return _flat_or_error(result, system, outputs, oracle, options, PROLONGATION,
                              f"static feedback linearizable after prolonging the inputs {prolongation}")
    evidence["not_run"] = ["the feedback-invariant classes", "the x-flat output search",
                           "the prolongations after the feedback w = velocities"]
    return result("inconclusive", "",
                  "not static feedback linearizable and no prolongation within the search bound "
                  f"(total {_prolongation_bound(system)}) is linearizable; the feedback-invariant classes, the "
                  f"x-flat search and the velocity-input prolongations were not run: {too_large}")


def shown_explicit_form(system: ExplicitSystem) -> List[str]:
    """:func:`~flatcli.checks.common.explicit_form`, except for a solved right-hand side over
    :data:`~flatcli.kernel.jets.SOLVED_FORM_BOUND`: its lines name the implicit equations instead."""
    too_large = solved_form_bound(system)
    if too_large is None:
        return explicit_form(system)
    slots = {s for s, _, _ in system.implicit.slots}
    return [f"{s}' = (solved from the implicit equations; not shown: {too_large})" if s in slots
            else f"{s}' = {canonical(e)}" for s, e in zip(system.states, system.f)]


def _velocity_prolongation(system: ExplicitSystem, oracle: GenericOracle, options: CheckOptions, evidence: Dict,
                           result):
    """The flat result of the first linearizable prolongation of a velocity-input form
    (:mod:`.derived_velocity`), or None.  Its outputs are shown only when they are functions of the
    states (then they are flat outputs of the system itself, certified on it); else the proof stands
    without them.  The evidence of the search is kept only when it succeeds."""
    for vsys, states, _ in velocity_input_systems(system, oracle):
        ev: Dict = {}
        found = prolongation_search(vsys, oracle, options, ev)
        if found is None:
            continue
        outputs, prolongation = found
        if outputs is not None and any(y.free_symbols - set(system.states) - set(system_parameters(system))
                                       for y in outputs):
            outputs = None
        evidence.update(ev)
        evidence["velocity_inputs"] = {str(w): f"{q}'" for w, q in zip(vsys.inputs, states)}
        reason = (f"static feedback linearizable after the feedback "
                  f"{', '.join(f'{w} = {q}' + chr(39) for w, q in zip(vsys.inputs, states))} "
                  f"and prolonging the inputs {prolongation}")
        return _flat_or_error(result, system, outputs, oracle, options, PROLONGATION_AFTER_FEEDBACK, reason)
    return None


def _certify(system, outputs, oracle, options, cache: Optional[Dict] = None, max_order: Optional[int] = None):
    """The certificate of the outputs (each distinct list certified once per check and order bound;
    ``max_order`` defaults to max(certificate_max_order, 2n))."""
    order = max(options.certificate_max_order, 2 * system.n) if max_order is None else max_order
    key = ("certificate", tuple(outputs), order)
    if cache is not None and key in cache:
        return cache[key]
    cert = certify_flat_output(system, outputs, oracle, order)
    if cache is not None:
        cache[key] = cert
    return cert


def _flat_or_error(result, system, outputs, oracle, options, theorem, reason, cache: Optional[Dict] = None):
    if outputs is None:
        return result("flat", theorem, reason + ", so the system is flat: flat outputs exist (first integrals "
                      "of the derived flag, by Frobenius), but they were not integrated in closed form, so none "
                      "is shown")
    cert = _certify(system, outputs, oracle, options, cache)
    if not cert.ok and cert.bound:
        # the theorem proves flatness; only the shown outputs are undecided (a bound is no verdict)
        return result("flat", theorem, f"{reason}, so the system is flat; the candidate flat outputs "
                      f"{[canonical(y) for y in outputs]} were not certified within the bound ({cert.reason}), "
                      "so none is shown", certificate=cert.to_dict())
    if not cert.ok:
        return result("error", theorem, f"BUG: flat outputs {[canonical(y) for y in outputs]} fail their "
                                        f"certificate: {cert.reason}", certificate=cert.to_dict())
    return result("flat", theorem, reason, outputs, certificate=cert.to_dict())


def brunovsky_indices(dims: Sequence[int]) -> List[int]:
    """Controllability (Brunovsky) indices from d_k = dim I^(k) = Σ_j max(κ_j - k, 0), descending."""
    d = list(dims) + [0]
    r = [d[k] - d[k + 1] for k in range(len(d) - 1)] + [0]   # r_k = #{j : κ_j ≥ k+1}
    indices: List[int] = []
    for k in range(len(r) - 1):
        indices += [k + 1] * (r[k] - r[k + 1])
    return sorted(indices, reverse=True)


def static_linearizing_outputs(system: ExplicitSystem, M: Manifold, X0, flag, oracle: GenericOracle
                               ) -> Optional[List[sympy.Expr]]:
    """Flat outputs of a static feedback linearizable system, block by block from the flag bottom.

    At level k the first integrals of V^(k) = D^(k) ∩ ker dt are spanned by the
    outputs z_j with κ_j > k and their derivatives of order < κ_j - k; the new
    outputs of level k (blocks of length k+1) extend those independently.
    """
    dims = flag.dims()
    d = dims + [0]
    r = [d[k] - d[k + 1] for k in range(len(d) - 1)] + [0]
    states = list(system.states)
    found: List[Tuple[sympy.Expr, int]] = []
    for k in range(len(dims) - 2, -1, -1):
        new = r[k] - r[k + 1]
        if new <= 0:
            continue
        known = []
        for z, kappa in found:
            g = z
            for _ in range(kappa - k):
                known.append(g)
                g = M.apply(X0, g)
        fields = flag.levels[k]
        chosen: List[sympy.Expr] = []
        for basis in ansatz_bases(states, list(system.f), system_parameters(system)):
            cands = ansatz_first_integrals(M.apply, fields, basis, oracle)
            chosen = independent_extension(known, cands, states, oracle, new)
            if len(chosen) == new:
                break
        if len(chosen) < new:
            return None
        found += [(simplify_integral(z), k + 1) for z in chosen]
    return [z for z, _ in found]


def linearizing_outputs_or_none(system: ExplicitSystem, M: Manifold, X0, flag, oracle: GenericOracle
                                ) -> Optional[List[sympy.Expr]]:
    """:func:`static_linearizing_outputs`, or None when finding them would need the solved right-hand
    side as an expression over SOLVED_FORM_BOUND (Gardner-Shadwick proves flatness without them)."""
    try:
        return static_linearizing_outputs(system, M, X0, flag, oracle)
    except SolvedFormBound:
        return None


def _affine_fields(system: ExplicitSystem, oracle: GenericOracle, cache: Optional[Dict] = None):
    """(state manifold, drift f0, input fields g_i, form) of an affine system x' = f0(x) + Σ g_i(x) v_i
    static feedback equivalent to ``system``, or None when there is none (built once per check).

    Control-affine f: f0 = f(x, 0), g_i = ∂f/∂u_i.  Otherwise f is affine after a feedback
    u = φ(x, v) iff every velocity set {f(x, u) : u} is (an open part of) an m-dimensional affine
    subspace, i.e. ∂f/∂u(x, ũ) and f(x, u) - f(x, ũ) lie in the span of ∂f/∂u(x, u) at generic
    (x, u, ũ); then f0 = f(x, u*), g_i = ∂f/∂u_i(x, u*) at a fixed regular u* (DESIGN §2.6).
    """
    if cache is not None and "fields" in cache:
        return cache["fields"]
    out = _affine_form(system, oracle)
    if out is not None:
        drift, comps, form = out
        X = Manifold(tuple(system.states))
        built = vector_fields(X, [drift] + comps)
        out = (X, built[0], built[1:], form)
    if cache is not None:
        cache["fields"] = out
    return out


def _affine_form(system: ExplicitSystem, oracle: GenericOracle):
    """(f0, [g_i], form) as in :func:`_affine_fields`, as plain expression tuples, or None."""
    inputs = list(system.inputs)
    jac = [[partial_of_terms(e, u) for e in system.f] for u in inputs]      # columns g_i = ∂f/∂u_i
    second = [partial_of_terms(c, u) for col in jac for c in col for u in inputs]
    if oracle.all_zero(second):
        zero = {u: 0 for u in inputs}
        return (tuple(e.xreplace(zero) for e in system.f), [tuple(c.xreplace(zero) for c in col) for col in jac],
                "control-affine")
    other = {u: sympy.Symbol(u.name + "~", real=True) for u in inputs}
    moved = [[c.xreplace(other) for c in col] for col in jac]
    chord = [(e - e.xreplace(other)) for e in system.f]
    if oracle.rank(jac + moved + [chord]) != len(inputs):
        return None
    for k in range(1, 6):                    # a fixed regular u* (∂f/∂u of full rank there)
        star = {u: sympy.Rational(k + j, k) for j, u in enumerate(inputs)}
        cols = [tuple(c.xreplace(star) for c in col) for col in jac]
        if oracle.rank([list(c) for c in cols]) == len(inputs):
            return (tuple(e.xreplace(star) for e in system.f), cols,
                    f"affine after the feedback v = f(x, u) (velocity sets are affine; u* = "
                    f"{', '.join(f'{u} = {v}' for u, v in star.items())})")
    return None


def partial_of_terms(e: sympy.Expr, u: sympy.Symbol) -> sympy.Expr:
    """∂e/∂u, the expression ``sympy.diff`` returns (a sum is differentiated term by term, the terms
    without u give 0), with only the terms holding u differentiated: sympy's Derivative costs an
    assumption query per term otherwise (a double pendulum's solved right-hand side has hundreds)."""
    return sympy.Add(*[sympy.diff(a, u) for a in sympy.Add.make_args(e) if a.has(u)])


def _input_distribution_flag(system: ExplicitSystem, oracle: GenericOracle, cache: Optional[Dict] = None):
    """The derived flag of span{g_1, ..., g_m} of the affine form (computed once per check)."""
    if cache is not None and "levels" in cache:
        return cache["levels"]
    X, _, fields, _ = _affine_fields(system, oracle, cache)
    levels = distribution_flag(X, fields, oracle)
    if cache is not None:
        cache["levels"] = levels
    return levels


def decided_class(system: ExplicitSystem, oracle: GenericOracle, evidence: Dict, cache: Optional[Dict] = None):
    """('flat'|'not_flat', theorem, reason) for a class decided by a complete criterion, or None.

    Classes are recognized after static feedback (DESIGN §2.6): the system is first brought
    to an affine form x' = f0 + Σ g_i v_i (:func:`_affine_fields`), and it counts as driftless
    when f0 lies in span{g_i} at generic points (the feedback v = w - a(x) removes it).
    Rouchon Thm 2 (n - 1 inputs), then for driftless systems Martin-Rouchon 1994 (2 inputs:
    flat iff Goursat flag; Engel for n = 4) and Martin-Rouchon 1995 (m inputs, m + 2 states).
    ``cache`` (a dict) shares the fields and their flag with :func:`goursat_flat_outputs`.
    """
    if not system.is_time_invariant():
        return None
    n, m = system.n, system.m
    form = _affine_fields(system, oracle, cache)
    if form is None:
        return None
    X, drift, fields, how = form
    if fields_rank_generic(oracle, fields) < m:
        return None
    if how != "control-affine":
        evidence["affine_form"] = how
    if m == n - 1:
        gens = list(fields) + [X.bracket(fields[i], fields[j]) for i in range(m) for j in range(i + 1, m)] + \
            [X.bracket(drift, fi) for fi in fields]
        rank = fields_rank_generic(oracle, gens)
        evidence["rouchon_thm2_rank"] = rank
        if rank == n:
            return ("flat", ROUCHON_THM2, f"rank{{f_i, [f_i, f_j], [f, f_i]}} = {n} = n")
        return ("not_flat", ROUCHON_THM2, f"rank{{f_i, [f_i, f_j], [f, f_i]}} = {rank} < n = {n}")
    if fields_rank_generic(oracle, list(fields) + [drift]) > m:
        return None                              # a genuine drift: no driftless class applies
    drifting = fields_rank_generic(oracle, [drift]) > 0
    which = "driftless after feedback (the drift lies in span{g_i})" if drifting else "driftless"
    if drifting:
        evidence["driftless_after_feedback"] = True
    levels = _input_distribution_flag(system, oracle, cache)
    ranks = [len(lv) for lv in levels]
    evidence["distribution_flag_ranks"] = ranks
    if ranks[-1] < n:
        return None          # not controllable: the derived flag's accessibility test decides that
    if m == 2:
        if ranks == list(range(2, n + 1)):
            if n == 4:
                return ("flat", ENGEL, f"controllable {which} system with 4 states and 2 inputs")
            return ("flat", GOURSAT, f"{which}, Goursat flag with ranks {ranks}")
        return ("not_flat", MARTIN_ROUCHON_1994,
                f"{which} with 2 inputs and controllable, but the derived flag of its distribution has ranks "
                f"{ranks}, not 2, 3, ..., {n}")
    if n == m + 2:
        return ("flat", MARTIN_ROUCHON_1995, f"controllable {which} system with {m} inputs and {n} = m + 2 states")
    return None


def _prolongation_bound(system: ExplicitSystem) -> int:
    """Total number of integrators tried: enough for the chained forms up to 5 states."""
    return min(3, max(1, system.n - 1))


def prolong(system: ExplicitSystem, counts: Sequence[int]) -> ExplicitSystem:
    """Put counts[j] integrators in front of input j (Cartan prolongation)."""
    states, f, inputs = list(system.states), list(system.f), []
    for u, a in zip(system.inputs, counts):
        for i in range(a):
            states.append(input_jet(u, i))
            f.append(input_jet(u, i + 1))
        inputs.append(input_jet(u, a))
    return ExplicitSystem(tuple(states), tuple(inputs), tuple(f), system.singular, system.origin, system.implicit)


def _counts_text(system: ExplicitSystem, counts: Sequence[int]) -> str:
    return ", ".join(f"{u} x{a}" for u, a in zip(system.inputs, counts))


def prolongation_search(system: ExplicitSystem, oracle: GenericOracle, options: CheckOptions, evidence: Dict,
                        max_trials: int = 12):
    """(outputs, prolongation) for the first prolongation (by total number of integrators, then
    lexicographic) that is linearizable with its linearizing outputs integrated; else (None,
    prolongation) for the first linearizable one whose outputs were not integrated (Gardner–Shadwick on
    the prolongation proves flatness all the same, DESIGN §2.5); else None."""
    bound = _prolongation_bound(system)
    trials = 0
    proven = None
    for total in range(1, bound + 1):
        for counts in sorted(c for c in itertools.product(range(total + 1), repeat=system.m) if sum(c) == total):
            if trials >= max_trials:
                break
            trials += 1
            ext = prolong(system, counts)
            M = system_manifold(ext)
            X0, V = system_distribution(ext, M)
            with phase(f"prolongation search, trial {trials} ({_counts_text(system, counts)})"):
                flag = derived_flag(M, X0, V, oracle, stop_at_non_involutive=True)
            if flag.complete and flag.dims()[-1] == 0 and all(flag.involutive):
                evidence["prolongations_tried"] = trials
                evidence["prolongation"] = {str(u): a for u, a in zip(system.inputs, counts)}
                evidence["prolonged_brunovsky_indices"] = brunovsky_indices(flag.dims())
                with phase(f"the linearizing outputs of prolongation {_counts_text(system, counts)}"):
                    outputs = linearizing_outputs_or_none(ext, M, X0, flag, oracle)
                if outputs is None:
                    if proven is None:
                        proven = (None, {str(u): a for u, a in zip(system.inputs, counts)},
                                  brunovsky_indices(flag.dims()))
                    continue
                return outputs, {str(u): a for u, a in zip(system.inputs, counts)}
    evidence["prolongations_tried"] = trials
    if proven is not None:
        evidence["prolongation"], evidence["prolonged_brunovsky_indices"] = proven[1], proven[2]
        return proven[:2]
    return None


def goursat_flat_outputs(system: ExplicitSystem, oracle: GenericOracle, options: CheckOptions,
                         evidence: Dict, cache: Optional[Dict] = None) -> Optional[List[sympy.Expr]]:
    """Flat outputs (h1, h2) of a driftless 2-input system with a Goursat flag.

    In chained form the flat outputs are first integrals of the Cauchy
    characteristic L of Δ^(n-3) (the corank-one member of the flag) whose
    differentials span a plane containing the form α that annihilates Δ^(n-3)
    (Murray 1994; for n = 4 the Engel normal form of Rouchon's Thm 3).
    Candidates come from the first-integral ansatz; each pair satisfying the
    α-condition is certified, simplest first.  L is the whole Cauchy characteristic
    C(Δ^(n-3)) = {X ∈ Δ^(n-3) : [X, Δ^(n-3)] ⊂ Δ^(n-3)}, read at points
    (:class:`~flatcli.kernel.characteristics.Characteristic`) when the generators that are
    characteristic by themselves span less of it (a rewritten model, DESIGN §2.6).
    """
    n = system.n
    X, _, _, _ = _affine_fields(system, oracle, cache)
    levels = _input_distribution_flag(system, oracle, cache)
    top = levels[n - 3] if n >= 3 else levels[0]
    char = cauchy_characteristics(X, top, top, oracle) if n >= 4 else []
    evidence["cauchy_characteristic_dim"] = len(char)
    # the generators that are characteristic by themselves span only part of C(Δ^(n-3)) after a change
    # of coordinates: then its first integrals come from the whole kernel at points (kernel/characteristics.py)
    whole = Characteristic(X, top)
    if n >= 4 and whole.dim(oracle) > len(char):
        outs = _goursat_pairs(system, X, top, lambda basis: whole.first_integrals(basis, oracle), oracle, options, cache)
    else:
        outs = _goursat_pairs(system, X, top, lambda basis: ansatz_first_integrals(X.apply, char, basis, oracle)
                              if char else basis, oracle, options, cache)
    return outs


def _goursat_pairs(system: ExplicitSystem, X, top, pool_of, oracle: GenericOracle, options: CheckOptions,
                   cache: Optional[Dict]) -> Optional[List[sympy.Expr]]:
    """The first certified pair (h1, h2) of :func:`goursat_flat_outputs`: h1 from ``pool_of(basis)`` (the first
    integrals of the characteristic in span(basis)), h2 a first integral of Δ^(n-3) ∩ ker dh1."""
    subs: Dict = {}
    for basis in ansatz_bases(list(system.states), list(system.f), system_parameters(system)):
        pool = pool_of(basis)
        for h1 in independent_first(pool, list(system.states), oracle, 12):
            # h2 is a first integral of Δ^(n-3) ∩ ker dh1 (then dh2 ∈ span{α, dh1})
            if h1 not in subs:      # the same h1 recurs at degree 2: its sub-distribution is kept
                sub = kernel_of_differential(X, top, h1, oracle)
                # Frobenius: an h2 independent of h1 exists only if Δ^(n-3) ∩ ker dh1 is involutive
                # (otherwise its first integrals are those of its involutive closure, functions of h1 alone)
                subs[h1] = sub if sub is not None and is_involutive(X, sub, oracle) else None
            sub = subs[h1]
            if sub is None:
                continue
            cands = ansatz_first_integrals(X.apply, sub, basis, oracle)
            for h2 in independent_extension([h1], cands, list(system.states), oracle, 3):
                outs = [simplify_integral(h1), simplify_integral(h2)]
                if _certify(system, outs, oracle, options, cache).ok:
                    return outs
    return None


def independent_first(pool: Sequence[sympy.Expr], variables: Sequence[sympy.Symbol], oracle: GenericOracle,
                      limit: int) -> List[sympy.Expr]:
    """The candidates h1 of :func:`goursat_flat_outputs`: a functionally independent subset of ``pool``
    (greedy in its order, simplest first), then the other members that are not a function of one
    candidate before them, at most ``limit`` in all.

    The ansatz returns a basis of a vector space of first integrals, and the functions of one
    integral (θ, θ², cos θ, d·θ, ...) crowd out an independent integral with more terms (the rewritten
    trailer position x(z), a quadric): the first integrals of the Cauchy characteristic form a ring
    generated by n - dim L independent ones (Frobenius), so those are tried first.  A function g(h) of
    an earlier candidate h is left out: dg ∥ dh gives the same Δ^(n-3) ∩ ker dh1, hence the same h2.
    """
    chosen = independent_extension([], pool, variables, oracle, len(variables))
    grads = {h: [sympy.diff(h, v) for v in variables] for h in chosen}
    out = list(chosen)
    for h in pool:
        if len(out) >= limit:
            break
        if h in grads:
            continue
        dh = [sympy.diff(h, v) for v in variables]
        if oracle.rank([dh]) == 0 or any(oracle.rank([grads[g], dh]) < 2 for g in out):
            continue
        grads[h] = dh
        out.append(h)
    return out[:limit]
