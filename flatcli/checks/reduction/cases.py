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
from ...kernel.restrict import Differ, RestrictionError, RestrictionSizeLimit, dag_size, restrict
from ...model import Candidate, Model, jet_symbol, split_jet
from ...result import canonical
from ..certificate import DerivativeSource, certify_flat_output
from ..options import CheckOptions
from .conditions import Solver, negative_lead, nice
from .flag import BracketSizeLimit, FlagCache, flag_rows, minor_at, theorem9_flag
from .lam import PointPool, lambda_components, sample_span
from .output import alpha_from_flag, alpha_string, last_output
from .show import PRINT_LIMIT, component_string, eq_string, pivot_string, restricted_dict, size_at_most

log = logging.getLogger(__name__)

MAX_CASES = 80            # bound on the number of case nodes per family
MAX_RESTRICTION_NODES = 8000   # deterministic size limits (distinct DAG nodes) of the solved coordinates


@dataclass
class Family:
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
    differ: Differ = field(default_factory=Differ)

    def key(self, sub):
        return tuple(sorted((str(k), canonical(v)) for k, v in sub.items()))

    # -- one case ---------------------------------------------------------
    def explore(self, sub: Dict[sympy.Symbol, sympy.Expr], depth: int = 0,
                cache: Optional[FlagCache] = None) -> dict:
        self.nodes += 1
        node: dict = {"conditions": eq_string(sub)}
        fixed = sorted(str(k) for k in sub if k not in self.candidate.unknowns)
        if fixed:
            node["fixes_parameters"] = fixed
        key = self.key(sub)
        self.seen[key] = node["conditions"] and " and ".join(node["conditions"]) or "generic"
        if self.nodes > MAX_CASES:
            node.update(verdict="inconclusive", reason=f"case budget of {MAX_CASES} cases exhausted: not explored")
            return node
        log.debug("case %s: start (depth %d)", node["conditions"], depth)
        rep = dict(sub)
        system = substitute_system(self.base, rep)
        outputs = [sympy.sympify(h).xreplace(rep) for h in self.candidate.outputs]
        unknowns = tuple(u for u in self.unknowns if u not in rep and (
            any(o.has(u) for o in outputs) or any(f.has(u) for f in system.f)))
        if outputs:
            node["outputs"] = [canonical(o) for o in outputs]
        pool = PointPool(unknowns, self.options.seed)
        lam = tuple(u for u in unknowns if u in self.candidate.unknowns)
        params_here = tuple(u for u in unknowns if u not in lam)
        fixed = {u.name: GenericPoint(self.options.seed + 43, 0).value(u) for u in params_here}
        fixed2 = {u.name: GenericPoint(self.options.seed + 47, 0).value(u) for u in params_here}
        # below the root, the large obstructions are first solved at random parameter values
        pool_lam = PointPool(lam, self.options.seed, fixed) if lam and params_here and depth else None
        solver_lam = Solver(lam, self.solver.positive, self.solver.nonzero, self.solver.primary)
        pruned = []
        unevaluated: List[str] = []     # conditions with no exactly evaluable point: never "no solution"

        def solve_sampled(fn, nonzero=(), what="", full=False):
            """Components of {fn(point) = 0 at every point}; first at random parameter values
            (λ symbolic only, cheap): no solution there means none for generic parameters.
            Below the root, once every unknown of the family is fixed, the only solutions left
            are relations among the model's parameters: they are not searched (the oracle has
            decided the generic case; the paper's cases are conditions on λ)."""
            if depth and not lam:
                if what:
                    pruned.append(what)
                return [], []
            if pool_lam is not None and not full and len(lam) == 1:
                # one unknown left: its values from GF(p) samples, without symbolic λ arithmetic
                cs = lambda_components(fn, lam[0], fixed, fixed2, self.options.seed, self.differ)
                if cs is not None:
                    if what:
                        pruned.append(what)
                    comps = [{lam[0]: c} for c in cs
                             if not any(self.oracle.is_zero(sympy.sympify(e).xreplace({lam[0]: c})) for e in nonzero)]
                    return comps, []
            if pool_lam is not None and not full:
                polys1 = sample_span(pool_lam, fn)
                if polys1 is not None:
                    rep = {u: sympy.Rational(v.numerator, v.denominator)
                           for u, v in ((u, fixed[u.name]) for u in params_here)}
                    nz1 = [sympy.sympify(e).xreplace(rep) for e in nonzero]
                    nz1 = [e for e in nz1 if e.has(*lam)]
                    c1, u1 = solver_lam.components(polys1, nz1)
                    if not [c for c in c1 if c] and not u1:
                        if what:
                            pruned.append(what)
                        return [], []
            polys = sample_span(pool, fn)
            if polys is None:
                # no point could be evaluated exactly (e.g. sin of a non-integer multiple of a
                # coordinate with the unknowns symbolic): the conditions are unknown, not unsolvable
                unevaluated.append(what or "conditions")
                return [], []
            if not polys:
                return [], []
            return self.solver.components(polys, nonzero)

        pivot_cache: Dict[sympy.Expr, list] = {}

        def special(expr):
            """Components of the unknowns for which expr vanishes identically in the coordinates."""
            if not unknowns or not (self.differ.free(expr) & set(unknowns)):
                return []
            s = expr
            if s in pivot_cache:
                return pivot_cache[s]
            comps, _uns = solve_sampled(lambda sp: [sp.ev(expr).numer], what="pivots of the restriction", full=True)
            comps = [c for c in comps if c]
            pivot_cache[s] = comps
            return comps

        coordinates = set(system.states) | set(system.inputs)

        origin = {u: sympy.Integer(0) for u in lam}

        def vanishes_at_origin(a) -> bool:
            try:
                return self.oracle.is_zero(self.differ.xreplace(a, origin))
            except (SingularPoint, ZeroDivisionError):
                return True

        def pivot_key(a):
            fa = self.differ.free(a)
            if not fa:
                return 0
            if not (fa & set(unknowns)):
                return 1
            # a pivot that vanishes for special unknowns makes those a separate case.  Among
            # such pivots prefer one that does not vanish where the family's unknowns are 0, so
            # that this natural member stays in the generic chart (3D rigid body: solve for
            # w2', w3' with pivots lam1 + k2, lam1 + k3 as the paper does, not for w1' with
            # pivot lam2 or lam3)
            at_origin = 1 if lam and vanishes_at_origin(a) else 0
            if not (fa & coordinates):
                return 2 + at_origin
            return 4 if not special(a) else 5 + at_origin

        try:
            R = restrict(system, outputs, self.names, self.oracle, unknowns, pivot_key, differ=self.differ,
                         max_nodes=MAX_RESTRICTION_NODES)
        except RestrictionSizeLimit as exc:
            node.update(verdict="inconclusive", size_limit=True, reason=f"size limit of the restriction: {exc}")
            return node
        except RestrictionError as exc:
            node.update(verdict="inconclusive", reason=f"degenerate restriction: {exc}")
            return node
        except (SingularPoint, ZeroDivisionError) as exc:
            node.update(verdict="inconclusive", reason=f"the restriction is singular at every sampled point: {exc}")
            return node
        log.debug("case %s: restricted to %s (%d completions, %d nodes)", node["conditions"], R.coords,
                  R.completions, dag_size(R.X + R.W))
        node["restricted_system"] = restricted_dict(R)
        branches: List[Tuple[Dict, str]] = []
        for p, role in itertools.zip_longest(R.pivots, R.pivot_roles, fillvalue="pivot"):
            for comp in special(p):
                branches.append((comp, f"pivot {pivot_string(p)} of the restriction vanishes"
                                 if size_at_most(p, PRINT_LIMIT) else f"the {role} (a pivot of the restriction) vanishes"))
        # where a denominator of this case's solution vanishes, the solution does not exist
        dens = {sympy.fraction(sympy.cancel(v))[1] for v in sub.values()}
        for den in sorted((d for d in dens if not d.is_number), key=canonical):
            comps, _u = self.solver.components([den])
            for comp in comps:
                if comp:
                    branches.append((comp, f"denominator {canonical(nice(-den) if negative_lead(den) else den)} of the solution vanishes"))

        try:
            flag, cache = theorem9_flag(R, self.oracle, unknowns, cache, self.differ)
        except BracketSizeLimit as exc:
            node.update(verdict="inconclusive", size_limit=True, reason=f"size limit of the derived flag: {exc}")
            return node
        except (SingularPoint, ZeroDivisionError):
            try:
                flag, cache = theorem9_flag(R, self.oracle, unknowns, None, self.differ)
            except BracketSizeLimit as exc:
                node.update(verdict="inconclusive", size_limit=True, reason=f"size limit of the derived flag: {exc}")
                return node
            except (SingularPoint, ZeroDivisionError) as exc:
                node.update(verdict="inconclusive", reason=f"the restricted system is singular at every sampled "
                                                           f"point: {exc}")
                return node
        node["derived_flag_dims"] = flag.dims
        node["integrable"] = flag.integrable
        log.debug("case %s: flag %s at level %d, dims %s", node["conditions"], flag.kind, flag.level, flag.dims)
        # pivots of the flag: keep a component where the rank really drops, or that
        # the condition computation divided by
        if unknowns:
            for level, rows, Q in flag.pivots:
                comps, _ = solve_sampled(minor_at(rows, Q), what=f"pivot minor of V^({level})")
                for comp in comps:
                    if not comp:
                        continue
                    if flag.kind == "noninvolutive" and level == flag.level:
                        branches.append((comp, f"pivot minor of V^({level}) vanishes"))
                    elif self._rank_drops(flag.fields[:level + 1], comp):
                        branches.append((comp, f"V^({level}) loses rank"))

        if flag.kind == "stall":
            node.update(verdict="not_flat",
                        reason=f"the derived flag of the restricted system stops at dim I^({flag.level - 1}) = "
                               f"{flag.dims[-1]} > 0 (not controllable): Theorem 9 fails")
        elif flag.kind == "noninvolutive":
            excluded = [sympy.fraction(sympy.together(next(iter(c)) - next(iter(c.values()))))[0]
                        for c, _w in branches if len(c) == 1]
            comps, uns = (solve_sampled(flag.residuals, excluded, what=f"{{I^({flag.level}), dt}} integrable")
                          if (unknowns and flag.residuals) else ([], []))
            comps = [c for c in comps if c]
            node.update(verdict="not_flat",
                        reason=f"{{I^({flag.level}), dt}} is not integrable (condition 2 of Theorem 9 fails at "
                               f"i = {flag.level})" + (" unless the conditions of a sub-case hold" if comps or uns else ""))
            for comp in comps:
                branches.append((comp, f"{{I^({flag.level}), dt}} integrable"))
            if uns:
                node["unsolved_conditions"] = sorted(
                    (component_string(s) + " and " if s else "") + f"{canonical(e)} = 0" for s, e in uns)
                node["verdict"] = "inconclusive"
                node["reason"] += "; some conditions have no rational solution and were not explored"
        else:
            self._flat_leaf(node, R, flag, sub, unknowns)
        if unevaluated and node.get("verdict") == "not_flat":
            # a negative needs every obstruction's solutions; some could not be computed
            node["verdict"] = "inconclusive"
            node["reason"] += ("; but the conditions (" + ", ".join(sorted(set(unevaluated))) + ") could not be "
                               "evaluated exactly at any sampled point, so sub-cases where they hold may be missing")

        if pruned:
            node["not_explored"] = sorted(set(
                f"{w}: no solution at random values of the parameters; special parameter values "
                f"were not searched" for w in pruned))
        # sub-cases (a case contained in a larger one is explored within it)
        kept = Solver._drop_contained([c for c, _w in branches])
        branches = [(c, w) for c, w in branches if any(c is k for k in kept)]
        # one sub-case per component; the reasons of a component found several times are merged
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
        children = []
        for k2, (comp, full, whys) in merged.items():
            why = "; ".join(sorted(whys))
            if k2 in self.seen:
                children.append({"conditions": eq_string(full), "why": why, "same_as": self.seen[k2]})
                continue
            if depth >= len(self.unknowns) + 2:
                children.append({"conditions": eq_string(full), "why": why, "verdict": "inconclusive",
                                 "reason": "case depth bound reached"})
                continue
            new_params = sorted(str(k0) for k0 in full if k0 not in self.candidate.unknowns and k0 not in sub)
            if depth >= 1 and new_params:
                # search bound: relations among the model's parameters are split on at the root
                # only (the paper's cases); below it they are listed, not explored
                children.append({"conditions": eq_string(full), "why": why, "verdict": "inconclusive",
                                 "fixes_parameters": sorted(str(k0) for k0 in full
                                                            if k0 not in self.candidate.unknowns),
                                 "reason": "a further relation among the parameters below the root cases "
                                           "(search bound: not explored)"})
                continue
            reuse = cache.substituted(comp, self.differ) if all(k0 in full for k0 in sub) else None
            child = self.explore(full, depth + 1, reuse)
            child["why"] = why
            children.append(child)
        if children:
            children.sort(key=lambda c: (c["conditions"], c.get("why", "")))
            node["cases"] = children
            node["excluding"] = sorted({component_string(c) for c, _ in branches})
        return node

    def _rank_drops(self, fields, comp) -> bool:
        memo: dict = {}
        rows = [[self.differ.xreplace(sympy.sympify(x), comp, memo) for x in r] for r in flag_rows(fields)]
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
        z = last_output(R, flag.fields[:n], self.oracle, unknowns, self.options.seed) if n > 0 else None
        if n == 0:
            node.update(verdict="inconclusive", reason="the restricted system has no state: nothing to find")
            return
        if z is None:
            alpha = alpha_from_flag(R, flag.fields[:n])
            if alpha is not None:
                node["alpha"] = alpha
            node.update(verdict="inconclusive",
                        reason="the restricted system is flat (Theorem 9) but its flat output z could not be "
                               "integrated in closed form, so independence of Y cannot be checked"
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
        self.flat_leaves.append({"family": self.candidate.name, "conditions": node["conditions"],
                                 "flat_output": flat_output, "generic": "fixes_parameters" not in node})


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
    if not rep:
        return system
    return ExplicitSystem(system.states, system.inputs, tuple(sympy.sympify(e).xreplace(rep) for e in system.f),
                          system.singular, system.origin)
