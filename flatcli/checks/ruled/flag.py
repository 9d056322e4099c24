"""Theorem 5 on the reduced systems of an affine system x' ∈ f0(x) + D0(x) (coordinate-free).

A control-affine x' = f0(x) + G(x) u is trivially ruled (Rouchon 1992 §3.2): every line
f0 + G(u0 + λv) lies in its velocity set.  The ruled-manifold criterion becomes a real test on
a *reduced* system, as in Rouchon's momenta reduction of a mechanical system (§3.3: the double
inverted pendulum): if D = D0 = span G is involutive of constant rank d, its n - d first
integrals y = π(x) satisfy y' = dπ·f0(x) (dπ·G = 0), a function of y and of the point of the
D-leaf π⁻¹(y): the reduced system y' = Y(y, w), w coordinates on the leaf.  The original system
is its prolongation (w' is free: it is set by u), a Lie-Bäcklund isomorphism, so it is flat iff
the reduced one is (Fliess, Lévine, Martin, Rouchon 1995), and Theorem 5 applies to the reduced
system.  Nothing needs integrating: along a field d of D, L_d L_f0 y = dπ·[d, f0] (L_d y = 0),
and once more L_d' L_d L_f0 y = dπ·[d', [d, f0]].  So at a point x, with

* E = D + [D, f0] (the velocity directions of the reduced system are dπ·[D, f0] ≅ E/D),
* J a set of fields d_j of D with [d_j, f0] independent modulo D (|J| = m', the reduced inputs;
  the others are constant along the fibres of w ↦ Y and drop out of every form),
* ω ranging over the covectors that annihilate E (= ν·dπ, ν a normal of the reduced velocity
  surface {Y(y, w)}),

the second fundamental forms of the reduced surface are Q_ω[a, b] = ω·[d_a, [d_b, f0]] (a, b ∈ J;
tensorial and symmetric modulo E, because D is involutive).  A line in {Y(y, w)} needs a real
c ≠ 0 with Q_ω[c, c] = 0 for every ω (the λ²-coefficient, :mod:`.second_order`); a definite real
combination of the Q_ω at a regular real point excludes it on an open set, and the system is not
flat.  Invariant by construction: D, [D, f0] modulo D and the forms (up to a nonzero factor) do
not change under a change of state coordinates or a static feedback u = α + βv (f0 ↦ f0 + Gα).

If every form vanishes identically (the reduced system is affine in its inputs: [d_a, [d_b, f0]]
∈ E generically), the reduced system is again of the form y' ∈ Y0(y) + span(Y_w) and the step
repeats with D ← E (its first integrals are those of the reduced system's input distribution):
the derived flag D0 ⊂ D1 ⊂ … of the system, each member required involutive (generic ranks by
the oracle at exact points mod p).  For one input the form is 1×1: definite means
[g, [g, f0]] ∉ span{g, [g, f0]}, i.e. span{g, ad_f0 g} not involutive.

The fields are computed in a chart of :func:`flatcli.kernel.angle_charts.search_coordinates`
when the trigonometric arguments are not integer-linear (a rewritten model's sin(z1/3)): the
forms are coordinate-free, and in the chart the real points are exact.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence

import sympy

from ...kernel.angle_charts import search_coordinates
from ...kernel.distributions import component_bracket
from ...kernel.generic import GenericOracle, GenericPoint, NotExact, SingularPoint
from ...kernel.jets import ExplicitSystem
from ...kernel.quadratic import (PRECISION, RankDeficient, RealPoint, Uncertain, definite_combination,
                                 normal_forms, precision)
from ...kernel.seeds import purpose_seed
from ...model import Model
from ...result import CheckResult, canonical
from ..options import CheckOptions
from .budget import OutOfTime, run_before
from .common import MAX_TRIES, TEST, THEOREM_5, assumptions, evaluations, needed_points

METHOD = ("reduced system (first integrals of the involutive input distribution, Rouchon 1992 §3.3): "
          "a definite combination of its second fundamental forms ω·[d_a, [d_b, f0]]")
MAX_OPS = 4000        # count_ops of the fields beyond which the brackets are not attempted


class NotReducible(Exception):
    """The reduction does not apply (the message says why)."""


@dataclass
class FlagOutcome:
    """What the reduction found: the level and dimensions, the certified / undecided / skipped points."""
    levels: List[Dict[str, int]] = field(default_factory=list)
    certified: List[dict] = field(default_factory=list)
    undecided: List[int] = field(default_factory=list)
    skipped: List[str] = field(default_factory=list)
    stopped: Optional[str] = None


#: [X, Y] of fields by their components (the kernel's; the name the tests use)
bracket = component_bracket


def _size(fields: Sequence[Sequence[sympy.Expr]]) -> int:
    return sum(sympy.count_ops(e) for f in fields for e in f)


def reduced_forms(states: Sequence[sympy.Symbol], f0: Sequence[sympy.Expr], d0: Sequence[Sequence[sympy.Expr]],
                  oracle: GenericOracle, seed: int, need: int, deadline: float, one_input_only: bool = False
                  ) -> FlagOutcome:
    """The derived-flag reduction of x' ∈ f0 + span(d0) (module docstring): at the first level whose
    forms do not vanish identically, the forms at seeded real points until ``need`` are certified
    definite or ``need`` undecided.  ``one_input_only``: claim nothing when the level has more than
    one reduced input (symbolic parameters: a definite m'×m' form at sampled values is not generic).
    Raises NotReducible when a member of the flag is not involutive, the reduced system has no
    equation or no input, or the expressions are too large."""
    n = len(states)
    D = [[sympy.sympify(e) for e in d] for d in d0]
    f0 = [sympy.sympify(e) for e in f0]
    out = FlagOutcome()
    for _ in range(n):
        if time.monotonic() > deadline:
            raise NotReducible("time budget used up")
        if _size(D) + _size([f0]) > MAX_OPS:
            raise NotReducible("the vector fields are too large to bracket")
        d = len(D)
        if oracle.rank(D) < d:
            raise NotReducible(f"the distribution of level {len(out.levels)} has generic rank < {d}")
        pairs = [bracket(D[i], D[j], states) for i in range(d) for j in range(i + 1, d)]
        if pairs and oracle.rank(D + pairs) > d:
            raise NotReducible(f"the distribution of level {len(out.levels)} (rank {d}) is not involutive")
        C = [bracket(x, f0, states) for x in D]
        rows = oracle.independent_rows(D + C, keep=range(d))
        J = [i - d for i in rows if i >= d]
        level = {"distribution_rank": d, "reduced_inputs": len(J), "reduced_states": n - d}
        out.levels.append(level)
        if not J:
            raise NotReducible("the reduced system has no input (f0 keeps the distribution invariant)")
        E = D + [C[j] for j in J]
        if len(E) >= n:
            raise NotReducible(f"the reduced system at level {len(out.levels)} has no equation "
                               f"({n - d} states, {len(J)} inputs)")
        B = {(a, b): bracket(D[a], C[b], states) for ia, a in enumerate(J) for b in J[ia:]}
        if oracle.rank(E + list(B.values())) == len(E):
            D = E                       # the reduced system is affine in its inputs: next level
            continue
        if one_input_only and len(J) > 1:
            raise NotReducible(f"{len(J)} reduced inputs and symbolic parameters: a definite form at sampled "
                               "parameter values is not a generic statement")
        _forms_at_points(out, states, E, J, B, seed, need, deadline)
        return out
    raise NotReducible("no level of the flag has non-vanishing forms")


def _forms_at_points(out: FlagOutcome, states, E, J, B, seed: int, need: int, deadline: float) -> None:
    n, M, k = len(states), len(E), len(J)
    exprs = [E[c][i] for i in range(n) for c in range(M)]
    exprs += [B[(min(J[a], J[b]), max(J[a], J[b]))][i] for i in range(n) for a in range(k) for b in range(k)]
    for idx in range(MAX_TRIES):
        if len(out.certified) >= need or len(out.undecided) >= need:
            return
        if time.monotonic() > deadline:
            out.stopped = "time budget used up"
            return
        try:
            rec = _at_point(GenericPoint(seed, idx), exprs, n, M, k, seed, states)
        except NotExact as exc:
            out.stopped = f"a function has no exact value or interval enclosure ({exc})"
            return
        except (SingularPoint, ZeroDivisionError, RankDeficient, Uncertain) as exc:
            out.skipped.append(f"point {idx}: " + ("the reduced system's ranks drop here"
                                                   if isinstance(exc, RankDeficient) else f"singular ({exc})"))
            continue
        if rec is None:
            out.undecided.append(idx)
        else:
            out.certified.append({"index": idx, **rec})


def _at_point(gp: GenericPoint, exprs, n: int, M: int, k: int, seed: int, states) -> Optional[dict]:
    """The forms at one real point: a record with the definite combination, or None (undecided).
    An interval point where a sign was uncertain or nothing was found is evaluated once more at 4x
    the precision."""
    last: Optional[Exception] = None
    done = None
    for bits in (PRECISION, 4 * PRECISION):
        with precision(bits):
            try:
                rp = RealPoint(gp, exprs, bits)
                vals = rp.values
                fu = [vals[i * M:(i + 1) * M] for i in range(n)]
                base = n * M
                hess = [[vals[base + i * k * k + a * k: base + i * k * k + (a + 1) * k] for a in range(k)]
                        for i in range(n)]
                _, forms = normal_forms(fu, hess)
            except Uncertain as exc:
                last = exc
                continue
            comb = definite_combination(forms, seed=purpose_seed(seed, "ruled.definite_combination", gp.index))
            done = (rp, comb, len(forms))
        if comb is not None or rp.exact:
            break
    if done is None:
        raise last
    rp, comb, count = done
    if comb is None:
        return None
    return {**rp.record(states), "combination": comb.to_dict(), "normals": count}


# ----------------------------------------------------------------------------
# the route of an explicit control-affine model


def reduced_route(model: Model, options: CheckOptions, oracle: GenericOracle, system: ExplicitSystem,
                  deadline: float) -> Optional[CheckResult]:
    """``not_flat`` when the reduced system of the control-affine x' = f(x, u) has a definite form at
    the required regular real points (module docstring); None when the route does not decide (the
    caller keeps its "ruled" answer: this model's own velocity sets are affine)."""
    chart, back = search_coordinates(system)
    zero = {u: 0 for u in chart.inputs}
    f0 = [sympy.sympify(e).xreplace(zero) for e in chart.f]
    cols = [[sympy.diff(e, u) for e in chart.f] for u in chart.inputs]
    params = {p.name for p in model.symbolic_parameters()}
    used = any(s.name in params for e in chart.f for s in sympy.sympify(e).free_symbols)
    need = needed_points(options)
    try:
        out = run_before(deadline, "reduced-system route", reduced_forms, list(chart.states), f0, cols, oracle,
                         options.seed, need, deadline, used)
    except (OutOfTime, NotReducible):
        return None
    if len(out.certified) < need:
        return None
    return _result(model, options, chart, back, out)


def _result(model: Model, options: CheckOptions, chart: ExplicitSystem, back: Dict, out: FlagOutcome) -> CheckResult:
    points = sorted(out.certified, key=lambda p: p["index"])
    indices = ", ".join(str(p["index"]) for p in points)
    level = len(out.levels)
    dims = out.levels[-1]
    flag = ("the input distribution D = span ∂f/∂u is involutive" if level == 1 else
            f"the derived flag D0 = span ∂f/∂u ⊂ … ⊂ D{level - 1} (D_(i+1) = D_i + [D_i, f0]) is involutive and "
            f"the reduced systems of the first {level - 1} level(s) are affine in their inputs")
    reason = (f"Rouchon 1992 Thm 5 on the reduced system: {flag}; its {dims['reduced_states']} first integrals "
              f"y satisfy y' = Y(y, w) with {dims['reduced_inputs']} input(s) w (the model is its prolongation, "
              "a Lie-Bäcklund isomorphism), and a combination of the second fundamental forms "
              "ω·[d_a, [d_b, f0]] (ω ⊥ D + [D, f0]) of its velocity surface is definite at the regular real "
              f"points {indices} ({evaluations(points)}): no real line lies in it, so the reduced system and the "
              "model are not flat")
    evidence = {
        "form": "explicit, control-affine: reduced system (first integrals of the input distribution)",
        "order": 1,
        "decided_by": "Theorem 5 (order 1) on the reduced system: a definite second fundamental form",
        "method": METHOD,
        "states": [s.name for s in chart.states],
        "inputs": [u.name for u in chart.inputs],
        "levels": out.levels,
        "points": points,
        "forms_meaning": ("Q_ω[a, b] = ω·[d_a, [d_b, f0]] for the fields d_a of D whose brackets with f0 span "
                          "the reduced velocity directions, ω over a basis of the covectors annihilating "
                          "D + [D, f0]; f0 = f(x, 0)"),
        "regular_points": len(points),
        "undecided_points": out.undecided,
        "skipped_points": len(out.skipped),
        "skipped": out.skipped,
    }
    if back:
        evidence["chart"] = {q.name: canonical(e) for q, e in sorted(back.items(), key=lambda t: t[0].name)}
        evidence["chart_meaning"] = ("the fields and points are in coordinates where every trigonometric "
                                     "argument is integer-linear (each listed coordinate as a function of the "
                                     "model's states; kernel.angle_charts): a change of state coordinates "
                                     "keeps the reduced system and its forms")
    assume = assumptions(options, model)
    assume["genericity"]["skipped_points"] = len(out.skipped)
    return CheckResult(TEST, "not_flat", THEOREM_5, reason=reason, evidence=evidence, assumptions=assume)
