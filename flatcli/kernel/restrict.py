"""Restriction of an explicit system to {h = Y(t)} and completion (DESIGN §2.2).

The system x' = f(t, x, u) lives on M = (t, x, u) as the distribution
D = span{X0 = ∂t + f·∂x, ∂u_1..∂u_p}.  Its restriction to a submanifold
N = {g = 0} is D ∩ TN (Rathinam-Sluis 1995, Def. 10: the pull-back of the
Pfaffian system annihilates exactly D ∩ TN).  N is described by solving each
constraint for one coordinate (a state or an input), so that the coordinates
of N are the unsolved states x_R and inputs u_R, and every solved coordinate s
is a function φ_s(t, x_R, u_R, Y, Y', ...).

A vector w = ∂t + f_R·∂x_R + d·∂u_R on N is in D ∩ TN iff for every solved
state s its derivative along w equals f_s:

    T(φ_s) + Σ_j d_j ∂φ_s/∂u_j = f_s|_N,      T = ∂t + f_R·∂x_R

(∂t acting on the jets of Y as Σ Y^(k+1) ∂/∂Y^(k)).  This is the linear system
A d = r.  **Completion**: when it is not solvable, a combination of its rows
gives c(t, x_R, u_R, Y-jets) = 0 on every solution (the c·dt of DESIGN §2.2):
c is added as a constraint, solved for one more coordinate, and the test is
repeated.  Once it is solvable, D ∩ TN = span{X, W} with X = ∂t + f_R ∂x_R +
d_p ∂u_R (a particular solution) and W spanning ker A: codimension 2 iff
dim ker A = 1.  Inputs whose rate d_j is then fixed become states of the
restricted system (x4 in Rathinam-Sluis eq. (5)); when W is a coordinate field
∂v the restricted system is the explicit single-input system x_N' = f_N(t,
x_N, v; Y-jets) (``Restriction.explicit``).

All rank decisions go through the generic oracle; every coefficient divided by
is returned in ``pivots`` (the caller decides for which unknown constants it
may vanish and branches).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Dict, List, Optional, Sequence, Tuple

import sympy

from ..model import jet_symbol, split_jet
from . import deadline
from .dag_walk import dag_size, dag_sstr, evaluated
from .generic import GenericOracle, SingularPoint
from .jets import TIME, ExplicitSystem, input_jet


_ZERO, _ONE = sympy.S.Zero, sympy.S.One
_UNDEFINED = (sympy.zoo, sympy.nan, sympy.oo, -sympy.oo)


def _split_numbers(items) -> Tuple[list, list]:
    nums, rest = [], []
    for t in items:
        t = t if isinstance(t, sympy.Basic) else sympy.Integer(t)
        (nums if t.is_Number else rest).append(t)
    return nums, rest


class Differ:
    """Memoized differentiation of expression trees (no sympy ``Derivative`` machinery).

    ``sympy.diff`` on the large nested expressions of restricted systems spends
    most of its time in ``free_symbols`` scans; here free symbols and
    derivatives are cached per subexpression, and derivatives are built as
    unevaluated, hash-consed DAG nodes (:meth:`add`, :meth:`mul`).  Functions outside
    the table fall back to ``sympy.diff``.
    """

    def __init__(self):
        self._free: Dict[int, Tuple[sympy.Basic, frozenset]] = {}
        self._d: Dict[Tuple[sympy.Basic, sympy.Symbol], sympy.Expr] = {}
        self._nodes: Dict[tuple, sympy.Basic] = {}
        self._lie: Dict[tuple, tuple] = {}       # per field: (the field, id(node) -> (node, X(node)), jet images)

    # -- unevaluated, hash-consed construction ------------------------------------
    #
    # The brackets of the derived flag are large expression DAGs that are only
    # ever evaluated at points (DESIGN §1: the oracle decides every zero and
    # rank), so their nodes are built unevaluated: ``Add.flatten`` on them
    # compares and sorts deep subtrees and dominated the running time (3D rigid
    # body, Rathinam-Sluis §4.2).  Nodes are hash-consed (one object per
    # (head, argument objects)), so that memos keyed by identity see the sharing.

    def _intern(self, func, args):
        key = (func, tuple(map(id, args)))
        hit = self._nodes.get(key)
        if hit is None:
            # sums and products straight from their (sympified) arguments: the same node as
            # ``func(*args, evaluate=False)`` without sympy's constructor cache and argument checks
            hit = func._from_args(args) if func is sympy.Add or func is sympy.Mul else func(*args, evaluate=False)
            self._nodes[key] = hit
        return hit

    def _node(self, func, rest, empty):
        if not rest:
            return empty
        if len(rest) == 1:
            return rest[0]
        return self._intern(func, rest)

    def add(self, terms) -> sympy.Expr:
        """Sum without sympy's flattening and sorting (zero terms dropped, numbers folded)."""
        nums, rest = _split_numbers(terms)
        if nums:
            num = nums[0] if len(nums) == 1 else sympy.Add(*nums)
            if num is not _ZERO and num != 0:
                rest.append(num)
        return self._node(sympy.Add, rest, _ZERO)

    def mul(self, factors) -> sympy.Expr:
        """Product built unevaluated (see :meth:`add`): zero if a factor is zero, ones dropped."""
        nums, rest = _split_numbers(factors)
        if nums:
            num = nums[0] if len(nums) == 1 else sympy.Mul(*nums)
            if num is _ZERO or num == 0:
                return _ZERO
            if num is not _ONE and num != 1:
                rest.insert(0, num)
        return self._node(sympy.Mul, rest, _ONE)

    def pow(self, b, k) -> sympy.Expr:
        """b**k (k a number), unevaluated unless b is a number or k is 0 or 1."""
        b, k = sympy.sympify(b), sympy.sympify(k)
        if b.is_Number or k == 0 or k == 1:
            return b ** k
        return self._intern(sympy.Pow, [b, k])

    def inv(self, e) -> sympy.Expr:
        """1/e (see :meth:`pow`)."""
        return self.pow(e, -1)

    def free(self, e) -> frozenset:
        """The free symbols of ``e``, memoized by node identity."""
        hit = self._free.get(id(e))        # by identity (the node kept alive with its set): no deep hashing
        if hit is not None:
            return hit[1]
        if e.is_Symbol:
            out = frozenset((e,))
        elif not e.args:
            out = frozenset()
        else:
            # a loop, not a generator: one interpreter frame per level of the recursion (every
            # frame-stack chunk the recursion crosses is mapped and unmapped again, CPython 3.11)
            parts = []
            for a in e.args:
                parts.append(self.free(a))
            out = frozenset().union(*parts)
        self._free[id(e)] = (e, out)
        return out

    def has(self, e, s) -> bool:
        """Whether ``e`` depends on the symbol ``s`` (memoized free symbols)."""
        return s in self.free(sympy.sympify(e))

    def xreplace(self, e, rep: Dict[sympy.Basic, sympy.Basic], memo: Optional[dict] = None,
                 evaluate_powers: bool = True):
        """``e.xreplace(rep)`` for symbol keys, linear in the size of the expression DAG
        (``Basic.xreplace`` walks shared subexpressions again at every occurrence);
        sums and products are rebuilt unevaluated.  ``evaluate_powers=False``: powers with a
        numeric exponent too (:meth:`pow`), for DAGs that are only evaluated at points (the same
        values; sympy's ``Pow`` of a sum asks the sum's assumptions, 3D rigid body: 1.3 CPU s of
        the flag's rank checks after a substitution)."""
        if not rep:
            return e
        keys = frozenset(rep)
        memo = {} if memo is None else memo      # id(node) -> (node, image)

        def go(x):
            hit = memo.get(id(x))
            if hit is not None:
                return hit[1]
            if x in rep:
                out = rep[x]
            elif not x.args or not (self.free(x) & keys):
                out = x
            else:
                images = []
                for a in x.args:        # a loop: one frame per level (see :meth:`free`)
                    images.append(go(a))
                out = (self.add(images) if x.is_Add else self.mul(images) if x.is_Mul
                       else self.pow(*images) if x.is_Pow and not evaluate_powers and images[1].is_Integer
                       else x.func(*images))
            memo[id(x)] = (x, out)
            return out

        try:
            return go(sympy.sympify(e))
        finally:
            del go      # go refers to itself (a reference cycle that would keep memo and the Differ alive)

    def diff(self, e, s):
        """∂e/∂s as a memoized, hash-consed DAG."""
        e = sympy.sympify(e)
        return self._diff(e, s)

    def _diff(self, e, s):
        if s not in self.free(e):
            return sympy.Integer(0)
        key = (e, s)
        hit = self._d.get(key)
        if hit is not None:
            return hit
        deadline.check()            # a safe point of the job's time budget (every new derivative)
        if e.is_Symbol:
            out = sympy.Integer(1)
        elif e.is_Add:
            terms = []
            for a in e.args:            # a loop: one frame per level (see :meth:`free`)
                terms.append(self._diff(a, s))
            out = self.add(terms)
        elif e.is_Mul:
            args = e.args
            terms = []
            for i, a in enumerate(args):
                da = self._diff(a, s)
                if da is not _ZERO and (not da.is_Number or da != 0):
                    terms.append(self.mul(args[:i] + (da,) + args[i + 1:]))
            out = self.add(terms)
        elif e.is_Pow:
            b, x = e.args
            if s not in self.free(x):
                out = self.mul([x, self.pow(b, x - 1), self._diff(b, s)])
            else:
                out = self.mul([e, self.add([self.mul([self._diff(x, s), sympy.log(b)]),
                                           self.mul([x, self._diff(b, s), self.inv(b)])])])
        elif isinstance(e, sympy.sin):
            out = self.mul([sympy.cos(e.args[0]), self._diff(e.args[0], s)])
        elif isinstance(e, sympy.cos):
            out = self.mul([-1, sympy.sin(e.args[0]), self._diff(e.args[0], s)])
        elif isinstance(e, sympy.tan):
            out = self.mul([self.add([1, self.pow(e, 2)]), self._diff(e.args[0], s)])
        elif isinstance(e, sympy.exp):
            out = self.mul([e, self._diff(e.args[0], s)])
        elif isinstance(e, sympy.log) and len(e.args) == 1:
            out = self.mul([self._diff(e.args[0], s), self.inv(e.args[0])])
        else:
            out = sympy.diff(e, s)
        self._d[key] = out
        return out

    def lie(self, e, field: Sequence[sympy.Expr], coords: Sequence[sympy.Symbol], time_functions: Sequence[str]):
        """X(e) for the field X = ``field`` over (t, *coords), built in one pass over the DAG of e
        (forward mode: the derivation δ with δt = X^t, δY^(k) = X^t Y^(k+1) for the jets of the free
        functions of time, δc = X^c), memoized per field.  The same element of the field of
        expressions as ``X^t·time_derivative(e) + Σ_c X^c·diff(e, c)`` (Leibniz and chain rules on
        the same atoms), with one derivative node per node of e instead of one per node and
        coordinate."""
        key = (tuple(map(id, field)), tuple(coords), tuple(time_functions))
        hit = self._lie.get(key)
        if hit is None:
            hit = self._lie[key] = (tuple(field), {}, {})
        _field, memo, delta = hit
        x0 = field[0]
        syms = {c: xc for c, xc in zip(coords, field[1:]) if xc != 0}
        if x0 != 0:
            syms[TIME] = x0
            for s in self.free(sympy.sympify(e)):
                base, k = split_jet(s)
                if base in time_functions and s not in syms:
                    syms[s] = delta.get(s) or delta.setdefault(
                        s, self.mul([x0, jet_symbol(sympy.Symbol(base, **s.assumptions0), k + 1)]))
        keys = frozenset(syms)
        return self._lie_go(sympy.sympify(e), syms, keys, memo)

    def _lie_go(self, e, syms, keys, memo):
        hit = memo.get(id(e))           # only nodes that depend on the keys are remembered
        if hit is not None:
            return hit[1]
        if not (self.free(e) & keys):
            return sympy.Integer(0)
        deadline.check()            # a safe point of the job's time budget (every new derivative)
        go = self._lie_go
        if e.is_Symbol:
            out = syms[e]
        elif e.is_Add:
            terms = []
            for a in e.args:            # a loop: one frame per level (see :meth:`free`)
                terms.append(go(a, syms, keys, memo))
            out = self.add(terms)
        elif e.is_Mul:
            args = e.args
            terms = []
            for i, a in enumerate(args):
                da = go(a, syms, keys, memo)
                if da is not _ZERO and (not da.is_Number or da != 0):
                    terms.append(self.mul(args[:i] + (da,) + args[i + 1:]))
            out = self.add(terms)
        elif e.is_Pow:
            b, x = e.args
            if not (self.free(x) & keys):
                out = self.mul([x, self.pow(b, x - 1), go(b, syms, keys, memo)])
            else:
                out = self.mul([e, self.add([self.mul([go(x, syms, keys, memo), sympy.log(b)]),
                                           self.mul([x, go(b, syms, keys, memo), self.inv(b)])])])
        elif isinstance(e, sympy.sin):
            out = self.mul([sympy.cos(e.args[0]), go(e.args[0], syms, keys, memo)])
        elif isinstance(e, sympy.cos):
            out = self.mul([-1, sympy.sin(e.args[0]), go(e.args[0], syms, keys, memo)])
        elif isinstance(e, sympy.tan):
            out = self.mul([self.add([1, self.pow(e, 2)]), go(e.args[0], syms, keys, memo)])
        elif isinstance(e, sympy.exp):
            out = self.mul([e, go(e.args[0], syms, keys, memo)])
        elif isinstance(e, sympy.log) and len(e.args) == 1:
            out = self.mul([go(e.args[0], syms, keys, memo), self.inv(e.args[0])])
        else:
            out = self.add([self.mul([syms[s], self._diff(e, s)]) for s in sorted(self.free(e) & keys,
                                                                                 key=lambda q: q.name)])
        memo[id(e)] = (e, out)
        return out

    def time_derivative(self, e, time_functions: Sequence[str]):
        """∂/∂t with the chain rule through the jets of the free functions of time."""
        e = sympy.sympify(e)
        out = [self._diff(e, TIME)]
        for sym in sorted(self.free(e), key=lambda q: q.name):
            base, k = split_jet(sym)
            if base in time_functions:
                out.append(self.mul([self._diff(e, sym), jet_symbol(sympy.Symbol(base, **sym.assumptions0), k + 1)]))
        return self.add(out)


class RestrictionError(Exception):
    """The restricted system is degenerate (not codimension 2) or cannot be built."""


class RestrictionSizeLimit(RestrictionError):
    """The solved coordinates exceed the deterministic DAG size limit (``max_nodes``)."""


@dataclass
class Restriction:
    """D ∩ TN in the coordinates (t, *coords) of N (see the module docstring)."""
    coords: Tuple[sympy.Symbol, ...]          # vertical coordinates of N
    X: Tuple[sympy.Expr, ...]                 # drift over (t, *coords), t-component 1
    W: Tuple[sympy.Expr, ...]                 # the input direction over (t, *coords), t-component 0
    solved: Tuple[Tuple[sympy.Symbol, sympy.Expr], ...]
    constraints: Tuple[sympy.Expr, ...]       # every constraint (h - Y and completions), as solved
    pivots: Tuple[sympy.Expr, ...]            # expressions assumed nonzero
    time_functions: Tuple[str, ...]
    explicit: Optional[ExplicitSystem] = None # when W = ∂v
    completions: int = 0
    pivot_roles: Tuple[str, ...] = ()         # what each pivot is (same order)

    @property
    def n(self) -> int:
        """Number of states of the restricted single-input system (dim N - 2)."""
        return len(self.coords) - 1


def prolong(system: ExplicitSystem, times: int) -> ExplicitSystem:
    """The q-fold prolongation: inputs become states, their derivatives the new inputs."""
    for _ in range(times):
        new_inputs = tuple(input_jet(u, 1) for u in system.inputs)
        system = ExplicitSystem(system.states + system.inputs, new_inputs, system.f + new_inputs,
                                system.singular, system.origin)
    return system


def time_derivative(expr: sympy.Expr, time_functions: Sequence[str]) -> sympy.Expr:
    """∂/∂t with the chain rule through the jets of the free functions of time."""
    out = sympy.diff(expr, TIME) if expr.has(TIME) else sympy.Integer(0)
    for s in expr.free_symbols:
        base, k = split_jet(s)
        if base in time_functions:
            out += sympy.diff(expr, s) * jet_symbol(sympy.Symbol(base, **s.assumptions0), k + 1)
    return out


def _undefined(e: sympy.Expr) -> bool:
    """Whether zoo, nan or ±oo occurs in ``e`` (a DAG: shared nodes are visited once)."""
    seen = set()
    stack = [e]
    while stack:
        x = stack.pop()
        if id(x) in seen:
            continue
        seen.add(id(x))
        if x in _UNDEFINED:
            return True
        stack.extend(x.args)
    return False


def _angle_solution(e: sympy.Expr, c: sympy.Symbol):
    """(A, B) when the numerator of ``e``, reduced modulo sin²c + cos²c = 1, is A sin c +
    B cos c with A, B free of c and A ≠ 0 (structurally), else None."""
    S, C = sympy.Dummy("S"), sympy.Dummy("C")
    e = e.replace(sympy.tan, lambda a: sympy.sin(a) / sympy.cos(a)) if e.has(sympy.tan) else e
    try:
        num = sympy.fraction(sympy.cancel(sympy.together(e)))[0]
    except (sympy.PolynomialError, TypeError, ValueError):
        return None
    num = num.xreplace({sympy.sin(c): S, sympy.cos(c): C})
    if num.has(c):
        return None
    try:
        _, rem = sympy.reduced(sympy.expand(num), [S ** 2 + C ** 2 - 1], S, C)
        poly = sympy.Poly(rem, S, C)
    except (sympy.PolynomialError, sympy.polys.polyerrors.ComputationFailed):
        return None
    if poly.is_zero or any(sum(mon) != 1 for mon in poly.monoms()):
        return None
    A, B = poly.coeff_monomial(S), poly.coeff_monomial(C)
    if A == 0:
        return None
    return A, B


def _inside_compound_phase(e: sympy.Expr, c: sympy.Symbol) -> bool:
    """Whether ``c`` occurs in the argument of a sin/cos/tan that is not c alone (a rewritten model's
    sin(2·z3/3 − 3·z4 + 4·cos(z1/3))): such an equation is periodic in c, so it has no single
    solution for sympy's solver to return, and its search there does not end (measured: minutes in
    ``checksol``)."""
    return any(f.args[0] != c and f.args[0].has(c) for f in e.atoms(sympy.sin, sympy.cos, sympy.tan))


def _default_pivot_key(coeff: sympy.Expr, unknowns: Sequence[sympy.Symbol]) -> int:
    if coeff.is_number:
        return 0
    if not unknowns or not coeff.has(*unknowns):
        return 1
    return 2


@dataclass
class _State:
    system: ExplicitSystem
    time_functions: Tuple[str, ...]
    oracle: GenericOracle
    unknowns: Tuple[sympy.Symbol, ...]
    pivot_key: Callable[[sympy.Expr], int]
    differ: "Differ"
    max_nodes: Optional[int] = None
    solved: Dict[sympy.Symbol, sympy.Expr] = field(default_factory=dict)
    order: List[sympy.Symbol] = field(default_factory=list)
    constraints: List[sympy.Expr] = field(default_factory=list)
    pivots: List[sympy.Expr] = field(default_factory=list)
    roles: List[str] = field(default_factory=list)      # what each pivot is
    # sin, cos, tan of an angle solved as atan(r), written algebraically (exact in the tower)
    angle_rules: Dict[sympy.Expr, sympy.Expr] = field(default_factory=dict)

    def sub(self, e: sympy.Expr) -> sympy.Expr:
        """``e`` with the solved coordinates and the angle rules substituted (DAG-aware xreplace)."""
        if not self.solved:
            return sympy.sympify(e)
        return self.differ.xreplace(sympy.sympify(e), {**self.solved, **self.angle_rules})

    def remaining(self) -> List[sympy.Symbol]:
        """The states and inputs not yet solved for, in system order."""
        return [s for s in self.system.states + self.system.inputs if s not in self.solved]

    def _free_of(self, a: sympy.Expr, c: sympy.Symbol):
        """(c0, a at c = c0) for the first c0 of 0, 1, -1, 2, ... where a (which does not depend on c at
        generic points) is defined and nonzero at the oracle's points, or None."""
        for c0 in (0, 1, -1, 2, -2, 3):
            value = self.differ.xreplace(a, {c: sympy.Integer(c0)})
            if value == 0 or _undefined(value):     # c0 is a (removable) singularity of a
                continue
            try:
                if not self.oracle.is_zero(value):
                    return sympy.Integer(c0), value
            except SingularPoint:
                continue
        return None

    def _solve_nonlinear(self, g: sympy.Expr, cands: Sequence[sympy.Symbol], what: str):
        """(c, φ_c) for a constraint g = 0 that is linear in none of its coordinates: an angle c in
        A sin c + B cos c = 0 (A, B free of c) is c = atan(-B/A), the branch of the principal value
        (the other one is c + π; the test is local, at generic points of either branch), with
        sin c = -B/ρ, cos c = A/ρ, ρ = √(A² + B²) (algebraic, hence exact in the tower); else
        sympy's solver, where it gives one solution.  Only coordinates on which g depends at generic
        points are tried (a syntactic occurrence can cancel: sympy would then "solve" 0 = b)."""
        D = self.differ
        n = 0
        for _ in sympy.preorder_traversal(g):
            n += 1
            if n > 300:          # sympy.solve on a large nonlinear expression does not return
                raise RestrictionError(f"cannot solve {what} {dag_sstr(g)} = 0 for a coordinate")
        real = [c for c in cands if not self.oracle.is_zero(D.diff(g, c))]
        e = evaluated(g)
        for c in real:
            angle = _angle_solution(e, c)
            if angle is not None:
                A, B = angle
                rho = sympy.sqrt(A ** 2 + B ** 2)
                self.pivots.append(A)
                self.roles.append(f"coefficient of sin({c}) in {what} (solved as {c} = atan(...), principal branch)")
                return c, sympy.atan(-B / A), {sympy.sin(c): -B / rho, sympy.cos(c): A / rho, sympy.tan(c): -B / A}
        for c in real:
            if _inside_compound_phase(e, c):
                continue
            try:
                sols = sympy.solve(e, c, dict=False)
            except Exception:  # sympy's solver may fail in many ways: try the next coordinate
                continue
            if len(sols) == 1 and not _undefined(sympy.sympify(sols[0])):
                self.pivots.append(D.diff(g, c))
                self.roles.append(f"derivative by {c} of {what}")
                return c, sols[0], {}
        raise RestrictionError(f"cannot solve {what} {dag_sstr(g)} = 0 for a coordinate")

    def solve(self, g: sympy.Expr, what: str) -> None:
        """Solve the constraint g = 0 for one remaining coordinate and record it."""
        deadline.check()
        g = self.sub(g)
        D = self.differ
        if self.max_nodes is not None and dag_size([g], self.max_nodes) > self.max_nodes:
            raise RestrictionSizeLimit(f"{what} has more than {self.max_nodes} distinct expression nodes "
                                       f"(deterministic size limit)")
        cands = [c for c in self.remaining() if D.has(g, c)]
        if not cands:
            if self.oracle.is_zero(g):
                return
            raise RestrictionError(f"{what} {dag_sstr(g)} = 0 involves no coordinate: "
                                   "the candidate outputs are not differentially independent "
                                   "(the restricted system is empty for generic Y)")
        linear = self._linear_pivot(g, cands)
        rules: Dict[sympy.Expr, sympy.Expr] = {}
        if linear is not None:
            c, a, c0 = linear
            b = D.xreplace(g, {c: c0})                  # g = a·c + b with a, b free of c
            if c0 != 0:
                b = D.add([b, D.mul([-1, c0, a])])
            value = D.mul([-1, b, D.inv(a)])
            self.pivots.append(a)
            self.roles.append(f"coefficient of {c} in {what}")
        else:
            c, value, rules = self._solve_nonlinear(g, cands, what)
        self._record(g, c, value, rules, what)

    def _linear_pivot(self, g: sympy.Expr, cands: Sequence[sympy.Symbol]):
        """(c, a, c0): the coordinate g is solved for, linearly, g = a·c + b with a (read off at c = c0)
        and b free of c; or None when g is linear in none of its coordinates."""
        D = self.differ
        states = set(self.system.states)
        U = set(self.unknowns)
        coords = set(self.system.states) | set(self.system.inputs)
        # a constraint that involves the inputs is solved for an input when the pivots tie:
        # the states stay coordinates of N, so that a flat output of zero order is free of Y
        inputs_in_g = any(c not in states for c in cands)

        def option(idx, c, a):
            fa = D.free(a)
            cheap = 0 if not fa else (1 if not (fa & U) else (2 if not (fa & coords) else 3))
            prefer = (0 if c not in states else 1) if inputs_in_g else (0 if c in states else 1)
            # coefficients involving the unknowns: the caller's pivot_key ranks them (e.g. one
            # that cannot vanish identically for special unknowns first), after the preference
            # for inputs (a special pivot only costs a sub-case; a state solved for in terms
            # of the inputs makes the restricted system, and its brackets, much larger)
            return [cheap, prefer, None, len(fa), idx, c, a]

        options = []
        nonlinear = []
        for idx, c in enumerate(cands):
            a = D.diff(g, c)
            if D.has(a, c):
                nonlinear.append((idx, c, a))
            elif not self.oracle.is_zero(a):
                options.append(option(idx, c, a))
        at: Dict[sympy.Symbol, sympy.Integer] = {}     # where a coefficient free of c was read off
        if not options:
            # the DAGs are not simplified: g is linear in c iff da/dc vanishes at generic points; the
            # coefficient a is then read off at a value of c where it is defined (c = 0 can be a
            # removable singularity, e.g. R·(...)/R)
            for idx, c, a in nonlinear:
                if self.oracle.is_zero(D.diff(a, c)):
                    read = self._free_of(a, c)
                    if read is not None:
                        at[c], a = read
                        options.append(option(idx, c, a))
        if not options:
            return None
        # pivot_key (it may sample) only within the best (cheap, prefer) group
        top = min(tuple(o[:2]) for o in options)
        group = [o for o in options if tuple(o[:2]) == top]
        for o in group:
            o[2] = self.pivot_key(o[6]) if o[0] >= 2 else 0
        o = min(group, key=lambda o: tuple(o[:5]))
        return o[5], o[6], at.get(o[5], sympy.Integer(0))

    def _record(self, g: sympy.Expr, c: sympy.Symbol, value: sympy.Expr, rules: Dict, what: str) -> None:
        """Record c = value (and the angle rules of an angle solved as atan) in every solved coordinate."""
        self.constraints.append(g)
        rep = {c: value, **rules}
        self.angle_rules.update(rules)
        memo: dict = {}
        for s in list(self.solved):
            self.solved[s] = self.differ.xreplace(self.solved[s], rep, memo)
        self.solved[c] = value
        self.order.append(c)
        if self.max_nodes is not None:
            size = dag_size(self.solved.values(), self.max_nodes)
            if size > self.max_nodes:
                raise RestrictionSizeLimit(
                    f"after solving {what} for {c}, the solved coordinates have more than {self.max_nodes} "
                    f"distinct expression nodes (deterministic size limit)")


def _complete(st: "_State", rhs: Dict, limit: int):
    """Completion (DESIGN §2.2): while A d = r is not solvable, solve an obstruction c = 0 for one more
    coordinate; (A, r, rank A, number of completions) of the solvable system."""
    system, differ, oracle, tf = st.system, st.differ, st.oracle, st.time_functions
    completions = 0
    while True:
        xR = [s for s in system.states if s not in st.solved]
        uR = [u for u in system.inputs if u not in st.solved]
        SS = [s for s in system.states if s in st.solved]
        fR = {x: st.sub(rhs[x]) for x in xR}

        def T(e):
            out = differ.time_derivative(e, tf)
            for x in xR:
                if differ.has(e, x):
                    out += differ.diff(e, x) * fR[x]
            return out

        A = [[differ.diff(st.solved[s], u) for u in uR] for s in SS]
        r = [st.sub(rhs[s]) - T(st.solved[s]) for s in SS]
        rho = oracle.rank(A) if SS and uR else 0
        rho_aug = oracle.rank([A[i] + [r[i]] for i in range(len(SS))]) if SS else 0
        if rho_aug == rho:
            return A, r, rho, completions
        completions += 1
        if completions > limit:
            raise RestrictionError(f"completion bound reached: more than {limit} completion steps "
                                   f"(max_completions; the completion may not terminate)")
        c, piv = min(_obstructions(A, r, rho, oracle), key=lambda o: _completion_order(o[0], uR, st))
        if piv is not None:
            st.pivots.append(piv)
            st.roles.append("determinant of the minor that gave the completion constraint")
        st.solve(c, "the completion constraint")


def _input_direction(A, uR: Sequence[sympy.Symbol], rows: int, rho: int, oracle: GenericOracle) -> int:
    """The input v of the restricted system (its index in ``uR``): one whose column can be left out of
    A without losing rank, preferably a column that vanishes (then W = ∂v)."""
    colsets = []
    for j, u in enumerate(uR):
        others = [i for i in range(len(uR)) if i != j]
        if rho and oracle.rank([[A[i][c] for c in others] for i in range(rows)]) < rho:
            continue
        zero_col = (not rows) or oracle.all_zero([A[i][j] for i in range(rows)])
        colsets.append((0 if zero_col else 1, j))
    if not colsets:
        raise RestrictionError("no input direction of the restricted system found")
    return min(colsets)[1]


def restrict(system: ExplicitSystem, outputs: Sequence[sympy.Expr], time_functions: Sequence[str],
             oracle: GenericOracle, unknowns: Sequence[sympy.Symbol] = (),
             pivot_key: Optional[Callable[[sympy.Expr], int]] = None,
             max_completions: Optional[int] = None, differ: Optional[Differ] = None,
             max_nodes: Optional[int] = None) -> Restriction:
    """Restrict ``system`` to {outputs_k = Y_k(t)} (Y_k named ``time_functions[k]``) and complete it.

    ``max_nodes`` bounds the DAG size of the solved coordinates (:class:`RestrictionSizeLimit`)."""
    tf = tuple(time_functions)
    if pivot_key is None:
        pivot_key = lambda a: _default_pivot_key(a, tuple(unknowns))  # noqa: E731
    differ = differ or Differ()
    st = _State(system, tf, oracle, tuple(unknowns), pivot_key, differ, max_nodes)
    for h, name in zip(outputs, tf):
        st.solve(sympy.sympify(h) - sympy.Symbol(name), "the output constraint")
    rhs = dict(zip(system.states, system.f))
    limit = max_completions if max_completions is not None else system.n + system.m + 2
    A, r, rho, completions = _complete(st, rhs, limit)
    xR = [s for s in system.states if s not in st.solved]
    uR = [u for u in system.inputs if u not in st.solved]
    SS = [s for s in system.states if s in st.solved]
    fR = {x: st.sub(rhs[x]) for x in xR}
    if len(uR) - rho != 1:
        raise RestrictionError(
            f"the restricted system has codimension {1 + len(uR) - rho}, not 2 "
            + ("(the outputs determine every solution)" if len(uR) == rho else
               "(the candidate outputs do not reduce the number of inputs to one)"))
    jv = _input_direction(A, uR, len(SS), rho, oracle)
    v = uR[jv]
    Q = [i for i in range(len(uR)) if i != jv]
    d = {}
    k = {}
    if rho:
        AQ = [[A[i][c] for c in Q] for i in range(len(SS))]
        P = oracle.independent_rows(AQ)
        APQ = sympy.Matrix([AQ[i] for i in P])
        st.pivots.append(APQ.det(method="berkowitz"))
        st.roles.append("determinant of the system for the rates of the promoted inputs")
        sol_d = APQ.LUsolve(sympy.Matrix([r[i] for i in P]))
        sol_k = APQ.LUsolve(sympy.Matrix([-A[i][jv] for i in P]))
        for idx, c in enumerate(Q):
            d[uR[c]] = sol_d[idx]
            k[uR[c]] = sol_k[idx]
    promoted = [uR[c] for c in Q]
    coords = tuple(xR + promoted + [v])
    X = (sympy.Integer(1),) + tuple(fR[x] for x in xR) + tuple(d.get(u, sympy.Integer(0)) for u in promoted) \
        + (sympy.Integer(0),)
    W = (sympy.Integer(0),) * (1 + len(xR)) + tuple(k.get(u, sympy.Integer(0)) for u in promoted) \
        + (sympy.Integer(1),)
    explicit = None
    if oracle.all_zero(list(W[1:-1])):
        W = (sympy.Integer(0),) * (len(coords)) + (sympy.Integer(1),)
        explicit = ExplicitSystem(tuple(xR + promoted), (v,), tuple(X[1:-1]), system.singular, "restricted")
    solved = tuple((s, st.solved[s]) for s in st.order)
    return Restriction(coords, X, W, solved, tuple(st.constraints), tuple(st.pivots), tf, explicit, completions,
                       tuple(st.roles))


def _completion_order(c, inputs, st: "_State"):
    """Which of several completion constraints to solve first: one that can be solved for an
    input (its coefficient nonzero), then the smallest.  The order matters for the size of the
    solved coordinates, not for N: solving a purely algebraic constraint for a state before
    a dynamic one for an input substitutes the state's value into the input's (3D rigid body
    with lam1 = -k3, lam3 = 0: 21000 DAG nodes, against 4600 for its mirror lam1 = -k2, lam2 = 0)."""
    D = st.differ
    solvable_for_input = any(D.has(c, u) and not st.oracle.is_zero(D.diff(c, u)) for u in inputs)
    return (0 if solvable_for_input else 1, dag_size([c], 10 ** 6))


def _obstructions(A, r, rho, oracle):
    """The combinations of the rows of A d = r whose u-part vanishes and whose right side does
    not (one per dependent row), each with the minor it divided by (None when rho = 0)."""
    n = len(r)
    out = []
    if rho == 0:
        out = [(r[i], None) for i in range(n) if not oracle.is_zero(r[i])]
    else:
        P = oracle.independent_rows(A)
        AP = sympy.Matrix([A[i] for i in P])
        Qc = oracle.independent_rows(AP.T.tolist())
        APQ = AP[:, Qc]
        rP = sympy.Matrix([r[i] for i in P])
        det = None
        for s in range(n):
            if s in P:
                continue
            aQ = sympy.Matrix([[A[s][c] for c in Qc]])
            mu = APQ.T.LUsolve(aQ.T)          # aQ = mu^T APQ
            c = r[s] - (mu.T * rP)[0, 0]
            if not oracle.is_zero(c):
                det = det if det is not None else APQ.det(method="berkowitz")
                out.append((c, det))
    if not out:
        raise RestrictionError("internal: no obstruction found")
    return out
