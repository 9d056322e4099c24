"""The case tree of one candidate family (Rathinam-Sluis 1995 §3, Prop. 11 and 16): restrict, run
Theorem 9, split on the conditions of every obstruction, certify the flat leaves.
"""
from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Tuple

import sympy

from ...kernel.distributions import Manifold
from ...kernel.generic import GenericOracle, GenericPoint, SingularPoint
from ...kernel.integrals import real_log_form
from ...kernel.jets import TIME, ExplicitSystem
from ...kernel.dag_walk import dag_size
from ...kernel.restrict import Differ, RestrictionError, RestrictionSizeLimit, restrict
from ...model import Candidate, Model, jet_symbol, split_jet
from ...result import canonical
from ..certificate import DerivativeSource, certify_flat_output
from ...kernel.deadline import phase
from ...kernel.seeds import purpose_seed
from ..options import CheckOptions
from .conditions import Solver, negative_lead, nice
from .flag import BracketSizeLimit, FlagCache, flag_rows, minor_at, theorem9_flag
from .lam import INCONSISTENCY_DEGREE, PointPool, PointStore, SpecializedPool, lambda_components, sample_span
from .saturation import UNIT, saturation_basis
from .points import QLambdaSizeLimit
from .output import MAX_INTEGRATION_NODES, alpha_from_flag, alpha_string, integration_bound_reached, last_output
from .show import PRINT_LIMIT, component_string, eq_string, pivot_string, restricted_dict, size_at_most

log = logging.getLogger(__name__)

MAX_CASES = 80            # bound on the number of case nodes per family
MAX_RESTRICTION_NODES = 8000   # deterministic size limits (distinct DAG nodes) of the solved coordinates


class CaseConditions:
    """The unknowns of one case and how their conditions are solved (Rathinam-Sluis 1995 §3).

    An obstruction must vanish identically in the coordinates and the jets of Y: its conditions
    on the unknowns are read at random points (:func:`sample_span`) and solved
    (:class:`Solver`); below the root, first at random parameter values (λ symbolic only,
    cheap: no solution there means none for generic parameters), and with one unknown left from
    GF(p) samples (:func:`lambda_components`)."""

    def __init__(self, family: "Family", sub: Dict[sympy.Symbol, sympy.Expr], depth: int):
        self.family, self.depth = family, depth
        seed = family.options.seed
        rep = dict(sub)
        self.system = substitute_system(family.base, rep)
        self.outputs = [sympy.sympify(h).xreplace(rep) for h in family.candidate.outputs]
        self.unknowns = tuple(u for u in family.unknowns if u not in rep and (
            any(o.has(u) for o in self.outputs) or any(f.has(u) for f in self.system.f)))
        self.pool = PointPool(self.unknowns, seed, store=family.points)
        self.lam = tuple(u for u in self.unknowns if u in family.candidate.unknowns)
        self.params_here = tuple(u for u in self.unknowns if u not in self.lam)
        first = GenericPoint(purpose_seed(seed, "reduction.case.parameters"), 0)
        again = GenericPoint(purpose_seed(seed, "reduction.case.parameters_again"), 0)
        self.fixed = {u.name: first.value(u) for u in self.params_here}
        self.fixed2 = {u.name: again.value(u) for u in self.params_here}
        # below the root, the large obstructions are first solved at random parameter values
        self.pool_lam = (PointPool(self.lam, seed, self.fixed, family.points)
                         if self.lam and self.params_here and depth else None)
        s = family.solver
        self.solver_lam = Solver(self.lam, s.positive, s.nonzero, s.primary)
        self.pruned: List[str] = []
        self.unevaluated: List[str] = []     # conditions with no exactly evaluable point: never "no solution"
        self.pivot_cache: Dict[sympy.Expr, list] = {}
        self.coordinates = set(self.system.states) | set(self.system.inputs)
        self.origin = {u: sympy.Integer(0) for u in self.lam}

    def solve_sampled(self, fn, nonzero=(), what="", full=False, roots_only=False):
        """Components of {fn(point) = 0 at every point}.  Below the root, once every unknown of
        the family is fixed, the only solutions left are relations among the model's
        parameters: they are not searched (the oracle has decided the generic case; the paper's
        cases are conditions on λ).  ``roots_only``: the caller reads the components only (not
        the conditions left unsolved), so with one unknown and no parameter they are the rational
        roots common to fn's entries, found from GF(p) samples (:func:`lambda_components`, which
        leaves to the exact span whatever it cannot decide)."""
        fam, lam = self.family, self.lam
        if self.depth and not lam:
            if what:
                self.pruned.append(what)
            return [], []
        if roots_only and len(self.unknowns) == 1 and lam and not nonzero:
            cs = lambda_components(fn, lam[0], {}, None, fam.options.seed, fam.differ, fam.points, kind=what)
            if cs is not None:
                return [{lam[0]: c} for c in cs], []
        if self.pool_lam is not None and not full and len(lam) == 1:
            # one unknown left: its values from GF(p) samples, without symbolic λ arithmetic
            cs = lambda_components(fn, lam[0], self.fixed, self.fixed2, fam.options.seed, fam.differ, fam.points,
                                   kind=what)
            if cs is not None:
                if what:
                    self.pruned.append(what)
                comps = [{lam[0]: c} for c in cs
                         if not any(fam.oracle.is_zero(sympy.sympify(e).xreplace({lam[0]: c})) for e in nonzero)]
                return comps, []
        if self.pool_lam is not None and not full:
            rep = {u: sympy.Rational(v.numerator, v.denominator)
                   for u, v in ((u, self.fixed[u.name]) for u in self.params_here)}
            nz1 = [sympy.sympify(e).xreplace(rep) for e in nonzero]
            nz1 = [e for e in nz1 if e.has(*lam)]
            proved: List[bool] = []
            asked = [0]

            def no_solution(ps) -> bool:
                asked[0] += 1
                # the saturation's basis after the 1st, 2nd, 4th, 8th ... enlargement of the span
                if self.no_solution(ps, nz1, saturate=asked[0] & (asked[0] - 1) == 0):
                    proved.append(True)
                    return True
                return False
            polys1 = None
            if roots_only:
                # a pivot minor's components are read with every unknown symbolic unless the fixed
                # values decide: read those from the same points (SpecializedPool)
                try:
                    polys1 = sample_span(SpecializedPool(self.pool, lam, self.fixed), fn, inconsistent=no_solution)
                except QLambdaSizeLimit:        # a bound the fixed values may not reach: read them as before
                    proved.clear()
                    asked[0] = 0
            if polys1 is None and not proved:
                polys1 = sample_span(self.pool_lam, fn, inconsistent=no_solution)
            if proved:
                if what:
                    self.pruned.append(what)
                return [], []
            if polys1 is not None:
                c1, u1 = self.solver_lam.components(polys1, nz1)
                if not [c for c in c1 if c] and not u1:
                    if what:
                        self.pruned.append(what)
                    return [], []
        polys = sample_span(self.pool, fn)
        if polys is None:
            # no point could be evaluated exactly (e.g. sin of a non-integer multiple of a
            # coordinate with the unknowns symbolic): the conditions are unknown, not unsolvable
            self.unevaluated.append(what or "conditions")
            return [], []
        if not polys:
            return [], []
        return fam.solver.components(polys, nonzero)

    def no_solution(self, polys, nonzero, saturate: bool = True) -> bool:
        """Whether {polys = 0, nonzero ≠ 0} provably has no admissible solution in the unknowns λ (the
        parameters fixed): the saturation by the excluded factors is the unit ideal, or the solver finds
        no component of its basis (:mod:`.saturation`; exact, over Q, tried where GF(p) predicts a
        proof); else the solver reads the polynomials themselves, only when the lowest has total degree
        at most ``INCONSISTENCY_DEGREE`` (at degree 3-4 it factored partial spans for seconds each)."""
        def solver_proves(ps) -> bool:
            return bool(ps) and min(p.total_degree() for p in ps) <= INCONSISTENCY_DEGREE \
                and self.solver_lam.components(ps, nonzero) == ([], [])
        basis = saturation_basis(polys, nonzero, self.lam, solver_proves) if saturate else None
        if basis == UNIT or (basis is not None and solver_proves(basis)):
            return True
        return solver_proves(polys)

    def special(self, expr):
        """Components of the unknowns for which expr vanishes identically in the coordinates."""
        if not self.unknowns or not (self.family.differ.free(expr) & set(self.unknowns)):
            return []
        if expr in self.pivot_cache:
            return self.pivot_cache[expr]
        comps, _uns = self.solve_sampled(lambda sp: [sp.ev(expr).numer], what="pivots of the restriction",
                                         full=True)
        comps = [c for c in comps if c]
        self.pivot_cache[expr] = comps
        return comps

    def vanishes_at_origin(self, a) -> bool:
        """Whether ``a`` vanishes at the case's origin point (a singular evaluation counts as vanishing)."""
        try:
            return self.family.oracle.is_zero(self.family.differ.xreplace(a, self.origin, evaluate_powers=False))
        except (SingularPoint, ZeroDivisionError):
            return True

    def pivot_key(self, a):
        """The restriction's preference among pivots (smaller first)."""
        fa = self.family.differ.free(a)
        if not fa:
            return 0
        if not (fa & set(self.unknowns)):
            return 1
        # a pivot that vanishes for special unknowns makes those a separate case.  Among
        # such pivots prefer one that does not vanish where the family's unknowns are 0, so
        # that this natural member stays in the generic chart (3D rigid body: solve for
        # w2', w3' with pivots lam1 + k2, lam1 + k3 as the paper does, not for w1' with
        # pivot lam2 or lam3)
        at_origin = 1 if self.lam and self.vanishes_at_origin(a) else 0
        if not (fa & self.coordinates):
            return 2 + at_origin
        return 4 if not self.special(a) else 5 + at_origin


@dataclass
class Family:
    """One candidate family (h, unknowns λ) of the reduction test and its case tree: restrict to
    {h = Y(t)}, Theorem 9 on the restricted system, split on the obstructions' conditions
    (Rathinam–Sluis 1995 §3, Prop. 11 and 16).
    """
    model: Model
    candidate: Candidate
    base: ExplicitSystem          # explicit (prolonged) system, parameters symbolic
    original: ExplicitSystem      # explicit system of the model (for the certificate)
    names: Tuple[str, ...]        # Y_1 .. Y_{p-1}
    unknowns: Tuple[sympy.Symbol, ...]   # λ then symbolic parameters
    options: CheckOptions
    oracle: GenericOracle
    solver: Solver
    nodes: int = 0
    seen: Dict[tuple, str] = field(default_factory=dict)
    flat_leaves: List[dict] = field(default_factory=list)
    #: the sympy flat output of each flat leaf, by its canonical strings
    leaf_outputs: Dict[Tuple[str, ...], Tuple[sympy.Expr, ...]] = field(default_factory=dict)
    differ: Differ = field(default_factory=Differ)
    points: PointStore = field(default_factory=PointStore)

    def release(self) -> None:
        """Drop the family's caches (its DAG nodes, their derivatives and their values at every point,
        and the oracle's GF(p) values of them) once its case tree is explored: they are the bulk of
        the memory (3D rigid body: 16 million objects, 3.2 GB) and no later question reads them."""
        self.differ = Differ()
        self.points = PointStore()
        self.oracle.forget_values()

    def key(self, sub):
        """The canonical key of a substitution of the unknowns (sorted canonical strings), for the seen cases."""
        return tuple(sorted((str(k), canonical(v)) for k, v in sub.items()))

    # -- one case ---------------------------------------------------------
    def explore(self, sub: Dict[sympy.Symbol, sympy.Expr], depth: int = 0,
                cache: Optional[FlagCache] = None) -> dict:
        """:meth:`explore_case`, inside the phase that names the case (for the job's time budget)."""
        label = ", ".join(f"{k} = {v}" for k, v in self.key(sub)) or "generic"
        with phase(f"case {label}"):
            return self.explore_case(sub, depth, cache)

    def explore_case(self, sub: Dict[sympy.Symbol, sympy.Expr], depth: int = 0,
                     cache: Optional[FlagCache] = None) -> dict:
        """One case of the tree (Rathinam-Sluis 1995 §3): restrict to {h = Y(t)}, run Theorem 9
        on the restricted system, decide the case, and explore a sub-case for every special
        value of the unknowns where a pivot vanishes or an obstruction's conditions hold."""
        node, key = self._open(sub)
        if "verdict" in node:
            return node
        log.debug("case %s: start (depth %d)", node["conditions"], depth)
        try:
            branches, cache = self._decide_case(node, sub, depth, cache)
        except QLambdaSizeLimit as exc:
            # a deterministic bound, never a negative: the case's conditions are not computed
            self.points.forget_symbolic()
            self.points.forget_batches()
            node.update(verdict="inconclusive", size_limit=True, reason=f"size limit of the conditions: {exc}")
            return node
        if branches is not None:
            self._explore_children(node, sub, key, depth, branches, cache)
        return node

    def _decide_case(self, node: dict, sub, depth: int, cache):
        """The case's restriction, flag and verdict (:meth:`explore_case`): (its sub-cases' branches, the
        flag cache), or (None, None) when the node is decided without sub-cases."""
        case = CaseConditions(self, sub, depth)
        if case.outputs:
            node["outputs"] = [canonical(o) for o in case.outputs]
        R = self._restricted(case, node)
        if R is None:
            return None, None
        branches = self._restriction_branches(case, R, sub)
        flag, cache = self._flag(case, R, cache, node)
        if flag is None:
            return None, None
        node["derived_flag_dims"] = flag.dims
        node["integrable"] = flag.integrable
        log.debug("case %s: flag %s at level %d, dims %s", node["conditions"], flag.kind, flag.level, flag.dims)
        branches += self._flag_pivot_branches(case, flag)
        branches += self._decide(case, node, R, flag, sub, branches)
        if case.unevaluated and node.get("verdict") == "not_flat":
            # a negative needs every obstruction's solutions; some could not be computed
            node["verdict"] = "inconclusive"
            node["reason"] += ("; but the conditions (" + ", ".join(sorted(set(case.unevaluated))) + ") could "
                               "not be evaluated exactly at any sampled point, so sub-cases where they hold may "
                               "be missing")
        if case.pruned:
            node["not_explored"] = sorted(set(
                f"{w}: no solution at random values of the parameters; special parameter values "
                f"were not searched" for w in case.pruned))
        # a sub-case has fewer unknowns, so it never reads this case's symbolic points: drop them
        self.points.forget({case.unknowns, case.lam})
        self.points.forget_batches()
        return branches, cache

    def _open(self, sub) -> Tuple[dict, tuple]:
        """The node of a case, counted against ``MAX_CASES`` (its verdict set when over budget)."""
        self.nodes += 1
        node: dict = {"conditions": eq_string(sub)}
        fixed = sorted(str(k) for k in sub if k not in self.candidate.unknowns)
        if fixed:
            node["fixes_parameters"] = fixed
        key = self.key(sub)
        self.seen[key] = node["conditions"] and " and ".join(node["conditions"]) or "generic"
        if self.nodes > MAX_CASES:
            node.update(verdict="inconclusive", reason=f"case budget of {MAX_CASES} cases exhausted: not explored")
        return node, key

    def _restricted(self, case: "CaseConditions", node: dict):
        """The restriction of the case's system to {h = Y(t)} (Prop. 11), or None (node decided)."""
        try:
            R = restrict(case.system, case.outputs, self.names, self.oracle, case.unknowns, case.pivot_key,
                         differ=self.differ, max_nodes=MAX_RESTRICTION_NODES)
        except RestrictionSizeLimit as exc:
            node.update(verdict="inconclusive", size_limit=True, reason=f"size limit of the restriction: {exc}")
            return None
        except RestrictionError as exc:
            node.update(verdict="inconclusive", reason=f"degenerate restriction: {exc}")
            return None
        except (SingularPoint, ZeroDivisionError) as exc:
            node.update(verdict="inconclusive", reason=f"the restriction is singular at every sampled point: {exc}")
            return None
        log.debug("case %s: restricted to %s (%d completions, %d nodes)", node["conditions"], R.coords,
                  R.completions, dag_size(R.X + R.W))
        node["restricted_system"] = restricted_dict(R)
        return R

    def _restriction_branches(self, case: "CaseConditions", R, sub) -> List[Tuple[Dict, str]]:
        """Sub-cases where a pivot of the restriction, or a denominator of the case's solution, vanishes."""
        branches: List[Tuple[Dict, str]] = []
        for p, role in itertools.zip_longest(R.pivots, R.pivot_roles, fillvalue="pivot"):
            for comp in case.special(p):
                branches.append((comp, f"pivot {pivot_string(p)} of the restriction vanishes"
                                 if size_at_most(p, PRINT_LIMIT) else f"the {role} (a pivot of the restriction) vanishes"))
        # where a denominator of this case's solution vanishes, the solution does not exist
        dens = {sympy.fraction(sympy.cancel(v))[1] for v in sub.values()}
        for den in sorted((d for d in dens if not d.is_number), key=canonical):
            comps, _u = self.solver.components([den])
            for comp in comps:
                if comp:
                    branches.append((comp, f"denominator {canonical(nice(-den) if negative_lead(den) else den)} "
                                           f"of the solution vanishes"))
        return branches

    def _flag(self, case: "CaseConditions", R, cache, node: dict):
        """(Theorem 9's flag of the restricted system, its cache), or (None, None) (node decided)."""
        try:
            return theorem9_flag(R, self.oracle, case.unknowns, cache, self.differ)
        except BracketSizeLimit as exc:
            node.update(verdict="inconclusive", size_limit=True, reason=f"size limit of the derived flag: {exc}")
            return None, None
        except (SingularPoint, ZeroDivisionError):
            pass
        try:
            return theorem9_flag(R, self.oracle, case.unknowns, None, self.differ)
        except BracketSizeLimit as exc:
            node.update(verdict="inconclusive", size_limit=True, reason=f"size limit of the derived flag: {exc}")
        except (SingularPoint, ZeroDivisionError) as exc:
            node.update(verdict="inconclusive", reason=f"the restricted system is singular at every sampled "
                                                       f"point: {exc}")
        return None, None

    def _flag_pivot_branches(self, case: "CaseConditions", flag) -> List[Tuple[Dict, str]]:
        """Pivots of the flag: a component where the rank really drops, or that the condition
        computation divided by."""
        branches: List[Tuple[Dict, str]] = []
        if not case.unknowns:
            return branches
        for level, rows, Q in flag.pivots:
            comps, _ = case.solve_sampled(minor_at(rows, Q), what=f"pivot minor of V^({level})", roots_only=True)
            for comp in comps:
                if not comp:
                    continue
                if flag.kind == "noninvolutive" and level == flag.level:
                    branches.append((comp, f"pivot minor of V^({level}) vanishes"))
                elif self._rank_drops(flag.fields[:level + 1], comp):
                    branches.append((comp, f"V^({level}) loses rank"))
        return branches

    def _decide(self, case: "CaseConditions", node: dict, R, flag, sub, branches) -> List[Tuple[Dict, str]]:
        """The case's verdict from the flag (Theorem 9): stalled or not integrable is not flat
        (with sub-cases where the integrability conditions hold), else the flat leaf."""
        more: List[Tuple[Dict, str]] = []
        if flag.kind == "stall":
            node.update(verdict="not_flat",
                        reason=f"the derived flag of the restricted system stops at dim I^({flag.level - 1}) = "
                               f"{flag.dims[-1]} > 0 (not controllable): Theorem 9 fails")
        elif flag.kind == "noninvolutive":
            excluded = [sympy.fraction(sympy.together(next(iter(c)) - next(iter(c.values()))))[0]
                        for c, _w in branches if len(c) == 1]
            comps, uns = (case.solve_sampled(flag.residuals, excluded, what=f"{{I^({flag.level}), dt}} integrable")
                          if (case.unknowns and flag.residuals) else ([], []))
            comps = [c for c in comps if c]
            node.update(verdict="not_flat",
                        reason=f"{{I^({flag.level}), dt}} is not integrable (condition 2 of Theorem 9 fails at "
                               f"i = {flag.level})" + (" unless the conditions of a sub-case hold" if comps or uns else ""))
            for comp in comps:
                more.append((comp, f"{{I^({flag.level}), dt}} integrable"))
            if uns:
                node["unsolved_conditions"] = sorted(
                    (component_string(s) + " and " if s else "") + f"{canonical(e)} = 0" for s, e in uns)
                node["verdict"] = "inconclusive"
                node["reason"] += "; some conditions have no rational solution and were not explored"
        else:
            self._flat_leaf(node, R, flag, sub, case.unknowns)
        return more

    def _explore_children(self, node: dict, sub, key, depth: int, branches, cache) -> None:
        """One sub-case per component (a case contained in a larger one is explored within it;
        the reasons of a component found several times are merged)."""
        kept = Solver._drop_contained([c for c, _w in branches])
        branches = [(c, w) for c, w in branches if any(c is k for k in kept)]
        merged: Dict[tuple, Tuple[Dict, Dict, List[str]]] = {}
        for comp, why in branches:
            full = {}
            for k0, v0 in sub.items():
                v1 = nice(sympy.sympify(v0).xreplace(comp))
                if not v1.has(sympy.nan, sympy.zoo, sympy.oo, -sympy.oo):
                    full[k0] = v1      # else the earlier solution does not exist here: k0 is free again
            full.update(comp)
            if not self.solver.admissible(full):
                continue
            k2 = self.key(full)
            if k2 == key:
                continue
            if k2 not in merged:
                merged[k2] = (comp, full, [])
            if why not in merged[k2][2]:
                merged[k2][2].append(why)
        children = [self._child(sub, depth, comp, full, "; ".join(sorted(whys)), k2, cache)
                    for k2, (comp, full, whys) in merged.items()]
        if children:
            children.sort(key=lambda c: (c["conditions"], c.get("why", "")))
            node["cases"] = children
            node["excluding"] = sorted({component_string(c) for c, _ in branches})

    def _child(self, sub, depth: int, comp, full, why: str, k2, cache) -> dict:
        if k2 in self.seen:
            return {"conditions": eq_string(full), "why": why, "same_as": self.seen[k2]}
        if depth >= len(self.unknowns) + 2:
            return {"conditions": eq_string(full), "why": why, "verdict": "inconclusive",
                    "reason": "case depth bound reached"}
        new_params = sorted(str(k0) for k0 in full if k0 not in self.candidate.unknowns and k0 not in sub)
        if depth >= 1 and new_params:
            # search bound: relations among the model's parameters are split on at the root
            # only (the paper's cases); below it they are listed, not explored
            return {"conditions": eq_string(full), "why": why, "verdict": "inconclusive",
                    "fixes_parameters": sorted(str(k0) for k0 in full if k0 not in self.candidate.unknowns),
                    "reason": "a further relation among the parameters below the root cases "
                              "(search bound: not explored)"}
        reuse = cache.substituted(comp, self.differ) if all(k0 in full for k0 in sub) else None
        child = self.explore(full, depth + 1, reuse)
        child["why"] = why
        return child

    def _rank_drops(self, fields, comp) -> bool:
        memo: dict = {}
        rows = [[self.differ.xreplace(sympy.sympify(x), comp, memo, evaluate_powers=False) for x in r]
                for r in flag_rows(fields)]
        try:
            return self.oracle.rank(rows) < len(fields)
        except SingularPoint:
            return True

    def _prolong_hint(self) -> str:
        """Why (not) to prolong, for a z that depends on jets of Y.

        When the family's outputs h involve no input, the restriction to
        {h = Y(t)} of the q-fold prolonged system is the q-fold prolongation of
        the restricted system, whose Theorem 9 output z is the same (Rathinam-
        Sluis 1995 §3): a larger ``prolong`` cannot remove the dependence, and
        no hint is given.  Outputs that involve inputs change the manifold
        {h = Y(t)} when the inputs become states, so there it may help.
        """
        inputs = {split_jet(u)[0] for u in self.original.inputs}
        uses_inputs = any(split_jet(s)[0] in inputs for h in self.candidate.outputs
                          for s in sympy.sympify(h).free_symbols)
        if not uses_inputs:
            return "; a larger prolong gives the prolonged restricted system and the same z"
        return f" (the outputs involve inputs: try prolong: {self.candidate.prolong + 1})"

    def _flat_leaf(self, node, R, flag, sub, unknowns):
        n = R.n
        M = Manifold((TIME,) + tuple(R.coords), R.time_functions)
        z = (last_output(R, flag.fields[:n], self.oracle, unknowns, self.options.seed, self.points.phases)
             if n > 0 else None)
        if n == 0:
            node.update(verdict="inconclusive", reason="the restricted system has no state: nothing to find")
            return
        if z is None:
            alpha = alpha_from_flag(R, flag.fields[:n])
            if alpha is not None:
                node["alpha"] = alpha
            bound = (f" (its fields have more than {MAX_INTEGRATION_NODES} expression nodes: deterministic "
                     f"size limit of the symbolic integration)"
                     if integration_bound_reached(flag.fields[:n], self.oracle) else "")
            node.update(verdict="inconclusive",
                        reason="the restricted system is flat (Theorem 9) but its flat output z could not be "
                               "integrated in closed form" + bound + ", so independence of Y cannot be checked"
                               + ("; alpha is the 1-form with {alpha, dt} = {dz, dt}" if alpha is not None else
                                  "; its 1-form is too large to show"))
            return
        ynames = set(self.names)
        ydep = sorted({str(s) for s in z.free_symbols if split_jet(s)[0] in ynames})
        node["z_restricted"] = canonical(z)
        node["alpha"] = alpha_string(z, R, M)
        z_full = z
        if ydep:
            # on N, Y_k = h_k: a dependence on the 0-th jets only can be written on the original manifold
            if all(split_jet(sympy.Symbol(s))[1] == 0 for s in ydep):
                outs = [sympy.sympify(h).xreplace(sub) for h in self.candidate.outputs]
                z_full = z.xreplace({sympy.Symbol(nm): o for nm, o in zip(self.names, outs)})
            else:
                node.update(verdict="inconclusive", z_depends_on_Y=True,
                            reason=f"the restricted system is flat but its flat output {canonical(z)} depends on "
                                   f"{', '.join(ydep)}" + self._prolong_hint())
                return
        node["z_depends_on_Y"] = bool(ydep)
        z_full = real_log_form(z_full, self.oracle)        # same differential, real where shown
        outputs = [sympy.sympify(h).xreplace(sub) for h in self.candidate.outputs] + [z_full]
        original = substitute_system(self.original, sub)
        order = max(self.options.certificate_max_order, original.n)
        cert = certify_flat_output(original, outputs, self.oracle, order,
                                  derivatives=differ_derivatives(original, self.differ))
        node["certificate"] = cert.to_dict()
        flat_output = [canonical(o) for o in outputs]
        if not cert.ok:
            node.update(verdict="inconclusive", flat_output_candidate=flat_output,
                        reason=f"the restricted system is flat, but (h, z) fails the certificate: {cert.reason}")
            return
        node.update(verdict="flat", flat_output=flat_output, z=canonical(z_full),
                    reason="the restricted system is flat (Theorem 9) and z does not depend on Y; "
                           "(h, z) is a certified flat output")
        shown = self._member_shown(original, outputs, sub, order, node) or outputs
        shown_strings = [canonical(o) for o in shown]
        self.leaf_outputs[tuple(shown_strings)] = tuple(shown)     # for the parameterization step
        self.flat_leaves.append({"family": self.candidate.name, "conditions": node["conditions"],
                                 "flat_output": shown_strings, "generic": "fixes_parameters" not in node})

    def _member_shown(self, original, outputs, sub, order, node) -> Optional[List[sympy.Expr]]:
        """The member with the unknowns this case leaves free set to 0, when it is certified too:
        every member of the case is flat (it holds for all their values), and the report's flat
        output should be one member, not the family (e.g. the crane's load point on its rope,
        found in an automatic family)."""
        free = [u for u in self.candidate.unknowns if u not in sub and any(o.has(u) for o in outputs)]
        if not free:
            return None
        zero = {u: sympy.Integer(0) for u in free}
        member = [nice(sympy.sympify(o).xreplace(zero)) for o in outputs]
        cert = certify_flat_output(original, member, self.oracle, order,
                                   derivatives=differ_derivatives(original, self.differ))
        if not cert.ok:
            return None
        node["member_shown"] = {"values": [f"{u} = 0" for u in free], "flat_output": [canonical(o) for o in member],
                                "certificate": cert.to_dict()}
        return member


def differ_derivatives(system: ExplicitSystem, D: Differ) -> DerivativeSource:
    """The certificate's derivatives through the memoized :class:`Differ` (the total derivatives
    of the outputs of a trailer system are large nested expressions)."""
    rhs = dict(zip(system.states, system.f))
    bases = {split_jet(u)[0]: split_jet(u)[1] for u in system.inputs}

    def rate(sym):
        if sym in rhs:
            return rhs[sym]
        b, k = split_jet(sym)
        if b in bases and k >= bases[b]:
            return jet_symbol(sympy.Symbol(b, **sym.assumptions0), k + 1)
        return None

    def total(y):
        out = [D.diff(y, TIME)]
        for sym in sorted(D.free(y), key=lambda q: q.name):
            r = rate(sym)
            if r is not None:
                out.append(D.diff(y, sym) * r)
        return sympy.Add(*out)

    return DerivativeSource(total, D.diff)


def substitute_system(system: ExplicitSystem, rep) -> ExplicitSystem:
    """``system`` with the substitution ``rep`` applied to its right-hand sides (itself when empty)."""
    if not rep:
        return system
    return ExplicitSystem(system.states, system.inputs, tuple(sympy.sympify(e).xreplace(rep) for e in system.f),
                          system.singular, system.origin)
