"""Mechanical models from their Lagrangian: the ``mechanics:`` block of a model file.

The user states the coordinates q, the kinetic energy T(q, q'), the potential
V(q), an optional Rayleigh dissipation function D(q, q') and the generalized
forces Q(q, q', u); flatcli forms the Euler--Lagrange equations

    d/dt dL/dq' - dL/dq + dD/dq' = Q,      L = T - V,

(Goldstein, *Classical Mechanics*, §1.4-1.5, eqs. (1.57) and (1.70)) which read
M(q, q') q'' + b(q, q', u) = 0 with the mass matrix M = d^2 L / dq' dq'.  The
first-order system analysed by the checks has the states (q, q_dot):

* explicit (q_dot' = -M^-1 b, solved symbolically) when the system is small
  (at most :data:`MAX_EXPLICIT_COORDINATES` coordinates and a solution of at
  most :data:`MAX_SOLVED_OPS` operations);
* implicit otherwise: the variables are (q, u) and the equations
  M(q, q') q'' + b = 0, with jet symbols ``q'``, ``q''`` (``flatcli.model``).

A mass matrix whose determinant vanishes identically (decided at seeded random
points by :class:`flatcli.kernel.generic.GenericOracle`) is a located error.

With ``constraints`` (holonomic phi(q) = 0, Pfaffian a(q) q' = 0) the equations are
the Lagrange--d'Alembert equations with multipliers (Bloch 2003, §1.3 and §5.2;
Murray, Li, Sastry 1994, §6.3), the multipliers eliminated exactly
(:mod:`flatcli.constraints`, :func:`_constrained`): holonomic constraints are solved
for dependent coordinates and the Lagrangian restricted to them; Pfaffian ones give
q' = S(q) eta on a kernel basis S of the constraints and the reduced equations
(S^T M S) eta' + S^T (M S' eta + b) = 0 (:func:`reduced_dynamics`), states (q, eta).
The located YAML values are read through the methods of the loader's reader
object (``expect_map``, ``expression``, ...), so every problem is a
:class:`~flatcli.model.ModelError` with a ``path:line:col`` location.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Dict, List, Sequence, Tuple

import sympy

from flatcli.constraints import CONSTRAINT_KEYS, Constraint, classify, kernel_basis, restrict
from flatcli.kernel.generic import GenericOracle
from flatcli.model import ModelError, jet_symbol, split_jet
from flatcli.yaml_source import Map

__all__ = ["MECHANICS_KEYS", "MAX_EXPLICIT_COORDINATES", "MAX_SOLVED_OPS", "VELOCITY_SUFFIX",
           "velocity_name", "Derivation", "euler_lagrange", "explicit_equations",
           "implicit_equations", "momenta_equations", "read_mechanics", "REDUCTIONS",
           "MOMENTUM_PREFIX", "EULER_LAGRANGE_FORM", "MOMENTA_FORM", "CONSTRAINED_FORM", "ETA_PREFIX",
           "solved_accelerations", "reduced_dynamics"]

MECHANICS_KEYS = ("coordinates", "kinetic", "potential", "dissipation", "forces", "constraints",
                  "reduce")
REDUCTIONS = ("none", "momenta")
EULER_LAGRANGE_FORM = "Euler-Lagrange equations in (q, q') (flatcli.mechanics)"
MOMENTA_FORM = ("momenta reduction: all coordinates q and the momenta p_q of the unactuated ones, "
                "p - dL/dq' = 0, p' - dL/dq = 0 (Rouchon 1992 §3.3)")
CONSTRAINED_FORM = ("Lagrange-d'Alembert equations in (q, eta) with the constraints eliminated "
                    "(flatcli.mechanics, flatcli.constraints)")
ETA_PREFIX = "eta"
MAX_EXPLICIT_COORDINATES = 3      # symbolic solve of the mass matrix up to 3 x 3
MAX_SOLVED_OPS = 4000             # larger solutions are kept implicit
VELOCITY_SUFFIX = "_dot"
MOMENTUM_PREFIX = "p_"


def velocity_name(coordinate: str) -> str:
    """Name of the velocity state of ``coordinate`` in the first-order system (``x`` -> ``x_dot``)."""
    return coordinate + VELOCITY_SUFFIX


@dataclass(frozen=True)
class Derivation:
    """Euler--Lagrange equations M(q, v) v' + b(q, v, u) = 0 of a mechanical system.

    ``velocities`` are the symbols v = q_dot; ``mass`` is the n x n mass matrix
    d^2 L / dv dv and ``remainder`` the vector b, both in (q, v, u).
    """
    coordinates: Tuple[sympy.Symbol, ...]
    velocities: Tuple[sympy.Symbol, ...]
    mass: sympy.Matrix
    remainder: Tuple[sympy.Expr, ...]

    @property
    def mass_determinant(self) -> sympy.Expr:
        """det M(q) of the mass matrix (Berkowitz: no division)."""
        return self.mass.det(method="berkowitz")


def euler_lagrange(coordinates: Sequence[sympy.Symbol], velocities: Sequence[sympy.Symbol],
                   kinetic: sympy.Expr, potential: sympy.Expr, dissipation: sympy.Expr,
                   forces: Sequence[sympy.Expr]) -> Derivation:
    """The Euler--Lagrange equations with Rayleigh dissipation (Goldstein §1.4-1.5, (1.57), (1.70)).

    With L = T - V and p = dL/dv, d/dt p = (dp/dv) v' + (dp/dq) v, so the
    equations d/dt p - dL/dq + dD/dv - Q = 0 are M v' + b = 0 with
    M = dp/dv and b = (dp/dq) v - dL/dq + dD/dv - Q.
    """
    q, v = list(coordinates), list(velocities)
    lagrangian = kinetic - potential
    momenta = [sympy.diff(lagrangian, vi) for vi in v]
    mass = sympy.Matrix([[_tidy(sympy.diff(p, vj)) for vj in v] for p in momenta])
    remainder = []
    for i, p in enumerate(momenta):
        convective = sum((sympy.diff(p, qj) * vj for qj, vj in zip(q, v)), sympy.Integer(0))
        remainder.append(_tidy(convective - sympy.diff(lagrangian, q[i])
                               + sympy.diff(dissipation, v[i]) - forces[i]))
    return Derivation(tuple(q), tuple(v), mass, tuple(remainder))


def _tidy(expr: sympy.Expr) -> sympy.Expr:
    """Expanded, with sin^2 + cos^2 = 1 applied: every cos(a)^k, k >= 2, is written
    cos(a)^(k mod 2) (1 - sin(a)^2)^(k div 2) and the result expanded again -- the normal form modulo
    sin(a)^2 + cos(a)^2 - 1 with cos(a)^2 as its leading term, so equal expressions of the models'
    sin/cos polynomials come out identical (cosmetic: the equations are shown in reports; sympy's
    trigsimp gave the same form on 117 of the bundled models' 121 expressions, sin(2a)/2 for
    sin(a) cos(a) on the others, at 50 times the cost)."""
    out = sympy.expand(expr)
    for a in sorted({t.args[0] for t in out.atoms(sympy.cos)}, key=sympy.default_sort_key):
        c, s = sympy.cos(a), sympy.sin(a)
        high = lambda t: t.is_Pow and t.base == c and t.exp.is_Integer and t.exp >= 2     # noqa: E731
        if any(high(t) for t in out.atoms(sympy.Pow)):
            out = sympy.expand(out.replace(high, lambda t: c ** (t.exp % 2) * (1 - s ** 2) ** (t.exp // 2)))
    return out


def solved_accelerations(mass: sympy.Matrix, remainder: Sequence[sympy.Expr]) -> Tuple[sympy.Expr, ...]:
    """v' = -M^-1 b of M v' + b = 0, by the adjugate, -adj(M) b / det M (Cramer's rule), with
    the determinant computed division-free (Berkowitz) and each component cancelled."""
    det = sympy.factor(_tidy(mass.det(method="berkowitz")))
    numerators = -(mass.adjugate(method="berkowitz") * sympy.Matrix(remainder))
    return tuple(sympy.cancel(_tidy(numerators[i]) / det) for i in range(mass.shape[0]))


def explicit_equations(derivation: Derivation) -> Tuple[sympy.Expr, ...]:
    """Right-hand sides of q' = v, v' = -M^-1 b (:func:`solved_accelerations`), interleaved
    (q1, v1, q2, v2, ...)."""
    accelerations = solved_accelerations(derivation.mass, derivation.remainder)
    return tuple(e for pair in zip(derivation.velocities, accelerations) for e in pair)


def implicit_equations(derivation: Derivation) -> Tuple[sympy.Expr, ...]:
    """The residuals M(q, q') q'' + b(q, q', u) in jet symbols (``q'``, ``q''``)."""
    subs = {v: jet_symbol(q, 1) for q, v in zip(derivation.coordinates, derivation.velocities)}
    out = []
    for i in range(len(derivation.coordinates)):
        row = sum((derivation.mass[i, j] * jet_symbol(q, 2)
                   for j, q in enumerate(derivation.coordinates)), sympy.Integer(0))
        out.append(sympy.expand((row + derivation.remainder[i]).xreplace(subs)))
    return tuple(out)


def momenta_equations(coordinates: Sequence[sympy.Symbol], kinetic: sympy.Expr,
                      potential: sympy.Expr, dissipation: sympy.Expr,
                      forces: Sequence[sympy.Expr], unactuated: Sequence[int],
                      momenta: Sequence[sympy.Symbol]) -> Tuple[sympy.Expr, ...]:
    """Rouchon 1992 §3.3, from (21) to (22): the reduced first-order implicit system.

    When each input is the generalized force of one coordinate, the
    Euler--Lagrange equations of those coordinates only define the inputs
    (p_j' = u_j + ...); what remains, in all coordinates q and the momenta
    p_i = dL/dq_i' of the unactuated coordinates i, is

        p_i - dL/dq_i' = 0,      p_i' - dL/dq_i + dD/dq_i' - Q_i = 0,

    with velocities written as jet symbols ``q'`` (``kinetic``, ``dissipation``
    and ``forces`` are given in them).  The reduced system is flat iff the
    full one is (the eliminated inputs are functions of q and its derivatives).
    """
    lagrangian = kinetic - potential
    out: List[sympy.Expr] = []
    for i, p in zip(unactuated, momenta):
        out.append(_tidy(p - sympy.diff(lagrangian, jet_symbol(coordinates[i], 1))))
    for i, p in zip(unactuated, momenta):
        out.append(_tidy(jet_symbol(p, 1) - sympy.diff(lagrangian, coordinates[i])
                         + sympy.diff(dissipation, jet_symbol(coordinates[i], 1)) - forces[i]))
    return tuple(out)


# -- reading the block (through the loader's reader object) ----------------------------

class _Block:
    """Reads one ``mechanics:`` block with the loader's reader ``r`` (its public methods)."""

    def __init__(self, reader, root, node):
        self.r = reader
        self.root = root
        self.node = reader.expect_map(node, "mechanics")
        reader.check_keys(self.node, MECHANICS_KEYS, required=("coordinates", "kinetic"),
                          what="mechanics")

    def coordinates(self) -> Tuple[List[str], Tuple[sympy.Symbol, ...], Dict[str, sympy.Symbol]]:
        """The coordinates' names and symbols, and their velocity states q' (declared here)."""
        node = self.r.get(self.node, "coordinates")
        names = self.r.name_list(node, "a coordinate", "mechanics.coordinates", minimum=1)
        symbols = self.r.real_symbols(names)
        velocities: Dict[str, sympy.Symbol] = {}
        for name, item in zip(names, node.items):
            vname = velocity_name(name)
            if vname in self.r.declared:
                kind, where = self.r.declared[vname]
                raise ModelError(f"the velocity of coordinate '{name}' is the state '{vname}', "
                                 f"but '{vname}' is already declared as {kind} at {where}",
                                 item.loc)
            self.r.declared[vname] = ("a velocity", item.loc)
            velocities[name] = sympy.Symbol(vname, real=True)
        return names, symbols, velocities

    def expression(self, key: str, names: Sequence[str], allowed: Sequence[sympy.Symbol],
                   derivatives: bool) -> sympy.Expr:
        """The expression under ``key`` (0 when absent), using only ``allowed`` variables."""
        node = self.r.get(self.node, key)
        if node is None:
            return sympy.Integer(0)
        return self.parsed(node, f"mechanics.{key}", names, allowed, derivatives)

    def parsed(self, node, what: str, names: Sequence[str], allowed: Sequence[sympy.Symbol],
               derivatives: bool) -> sympy.Expr:
        """A parsed expression of the block, allowed only the given symbols, parameters and first derivatives."""
        expr = self.r.expression(node, what, self.r.table, derivatives, set(names))
        for sym in sorted(expr.free_symbols, key=lambda s: s.name):
            if sym not in allowed and split_jet(sym)[1] > 1 and split_jet(sym)[0] in names:
                raise ModelError(f"{what} may use at most first derivatives (velocities "
                                 f"q'), not '{sym.name}'", node.loc)
            if sym not in allowed and not self.is_parameter(sym):
                raise ModelError(f"{what} must not depend on {sym.name!r}", node.loc)
        return expr

    def is_parameter(self, sym: sympy.Symbol) -> bool:
        """Whether ``sym`` is a declared parameter."""
        kind = self.r.declared.get(sym.name, ("",))[0]
        return kind == "a parameter" and self.r.table.get(sym.name) == sym

    def forces(self, names: Sequence[str], allowed: Sequence[sympy.Symbol]) -> List[sympy.Expr]:
        """The generalized force on each coordinate (0 where none is given), in coordinate order."""
        node = self.r.get(self.node, "forces")
        result = {name: sympy.Integer(0) for name in names}
        if node is None:
            return [result[n] for n in names]
        for key, (key_node, value_node) in self.r.expect_map(node, "mechanics.forces").entries.items():
            if key not in names:
                raise ModelError(f"force on unknown coordinate '{key}' (coordinates: "
                                 f"{', '.join(names)})", key_node.loc)
            result[key] = self.parsed(value_node, f"force on '{key}'", names, allowed, True)
        return [result[n] for n in names]

    def reduction(self, names: Sequence[str], forces: Sequence[sympy.Expr],
                  inputs: Sequence[sympy.Symbol]) -> Tuple[Tuple[int, ...], Tuple[sympy.Symbol, ...], str]:
        """The unactuated coordinates, their momentum variables, and the mode: ``"momenta"``
        (``reduce: momenta``: the reduced form is the model), ``"auto"`` (no ``reduce`` key and
        the forces allow it: the reduced form is offered beside the Euler-Lagrange one) or
        ``"none"``.

        The reduction needs each input to be exactly the generalized force of one coordinate
        (and to appear in no other force), as x and y in Rouchon 1992 §3.3, and an unactuated
        coordinate; ``reduce: momenta`` on other forces is a located error.
        """
        node = self.r.get(self.node, "reduce")
        if node is not None and self.r.expect_string(node, "mechanics.reduce") == "none":
            return (), (), "none"
        if node is not None and node.value not in REDUCTIONS:
            raise ModelError(f"unknown reduction {node.value!r} (reductions: "
                             f"{', '.join(REDUCTIONS)})", node.loc)
        actuated, why = _actuated_coordinates(forces, inputs)
        unactuated = tuple(i for i in range(len(names)) if i not in actuated)
        if why is None and not unactuated:
            why = "reduce: momenta needs an unactuated coordinate (all are driven by an input)"
        pnames = [MOMENTUM_PREFIX + names[i] for i in unactuated]
        taken = [p for p in pnames if p in self.r.declared]
        if node is None:
            if why is not None or taken:
                return (), (), "none"
            return unactuated, tuple(sympy.Symbol(p, real=True) for p in pnames), "auto"
        if why is not None:
            raise ModelError(why, node.loc)
        if taken:
            kind, where = self.r.declared[taken[0]]
            raise ModelError(f"the momentum variable is '{taken[0]}', but '{taken[0]}' is already declared "
                             f"as {kind} at {where}", node.loc)
        for p in pnames:
            self.r.declared[p] = ("a momentum", node.loc)
        return unactuated, tuple(sympy.Symbol(p, real=True) for p in pnames), "momenta"

    def constraints(self, names: Sequence[str], coords: Sequence[sympy.Symbol]) -> List[Constraint]:
        """The ``constraints:`` list (flatcli.constraints): each item an expression phi(q) or
        a(q).q', or the mapping {constraint: phi, solve: {q: h}} naming the branch q = h."""
        node = self.r.get(self.node, "constraints")
        if node is None:
            return []
        allowed = list(coords) + [jet_symbol(q, 1) for q in coords]
        out = []
        for i, item in enumerate(self.r.expect_list(node, "mechanics.constraints").items):
            what = f"mechanics.constraints[{i}]"
            branch = None
            if isinstance(item, Map):
                self.r.check_keys(item, CONSTRAINT_KEYS, required=("constraint",), what=what)
                branch = self.branch(self.r.get(item, "solve"), names, coords, what)
                item = self.r.get(item, "constraint")
            out.append(classify(self.parsed(item, what, names, allowed, True), coords, item.loc, branch))
        return out

    def branch(self, node, names: Sequence[str], coords: Sequence[sympy.Symbol], what: str):
        """The (coordinate, solution) of a ``solve: {q: h}`` mapping, h in the coordinates."""
        if node is None:
            return None
        entries = self.r.expect_map(node, f"{what}.solve").entries
        if len(entries) != 1:
            raise ModelError(f"{what}.solve names one coordinate and its solution, got "
                             f"{len(entries)} entries", node.loc)
        ((key, (key_node, value_node)),) = entries.items()
        if key not in names:
            raise ModelError(f"solve: unknown coordinate '{key}' (coordinates: {', '.join(names)})",
                             key_node.loc)
        return self.r.table[key], self.parsed(value_node, f"solution for '{key}'", names, list(coords), True)

    def reduced_velocities(self, count: int, where) -> Tuple[sympy.Symbol, ...]:
        """The new velocity states eta1..eta<count> of q' = S(q) eta, declared here."""
        names = [f"{ETA_PREFIX}{i + 1}" for i in range(count)]
        for name in names:
            if name in self.r.declared:
                kind, at = self.r.declared[name]
                raise ModelError(f"the reduced velocity state is '{name}', but '{name}' is already "
                                 f"declared as {kind} at {at}", where.loc)
            self.r.declared[name] = ("a reduced velocity", where.loc)
        return tuple(sympy.Symbol(name, real=True) for name in names)

    def no_momenta(self) -> None:
        """``reduce: momenta`` needs independent velocities: refused with Pfaffian constraints."""
        node = self.r.get(self.node, "reduce")
        if node is None:
            return
        value = self.r.expect_string(node, "mechanics.reduce")
        if value not in REDUCTIONS:
            raise ModelError(f"unknown reduction {value!r} (reductions: {', '.join(REDUCTIONS)})",
                             node.loc)
        if value == "momenta":
            raise ModelError("reduce: momenta is not available with Pfaffian constraints (the "
                             "velocities are not independent)", node.loc)


def _actuated_coordinates(forces: Sequence[sympy.Expr], inputs: Sequence[sympy.Symbol]):
    """(indices of the coordinates whose whole generalized force is one input, None) when every
    input is such a force and appears in no other, else ((), the reason)."""
    actuated = []
    for u in inputs:
        owners = [i for i, f in enumerate(forces) if u in f.free_symbols]
        if len(owners) != 1 or forces[owners[0]] != u:
            return (), (f"reduce: momenta needs each input to be the whole generalized force of one "
                        f"coordinate; input '{u.name}' is not")
        actuated.append(owners[0])
    return tuple(actuated), None


def _check_velocities(block: _Block, kinetic: sympy.Expr, names: Sequence[str]) -> None:
    node = block.r.get(block.node, "kinetic")
    for name in names:
        if jet_symbol(block.r.table[name], 1) not in kinetic.free_symbols:
            raise ModelError(f"coordinate '{name}' is missing from the kinetic energy (no "
                             f"{name}' in it): its mass matrix row would be zero", node.loc)


def _check_inputs(block: _Block, forces: Sequence[sympy.Expr], inputs: Sequence[sympy.Symbol],
                  where: str = "mechanics.forces") -> None:
    used = set().union(*(f.free_symbols for f in forces)) if forces else set()
    for u in inputs:
        if u not in used:
            raise ModelError(f"input '{u.name}' appears in no generalized force ({where})",
                             block.r.get(block.root, "inputs").loc)


def _check_regular(det: sympy.Expr, node, message: str) -> None:
    """A located error with ``message`` when ``det`` vanishes at the seeded random points."""
    oracle = GenericOracle(seed=0)
    try:
        singular = oracle.is_zero(det)
    except ArithmeticError:          # SingularPoint: no regular point at all
        singular = True
    if singular:
        raise ModelError(message, node.loc)


SINGULAR_MASS = ("singular mass matrix: det(d^2 T / dq' dq') vanishes identically (the coordinates "
                 "are not independent, or a kinetic term is missing)")
SINGULAR_REDUCED_MASS = ("singular reduced mass matrix: det(S^T M S) vanishes identically on the "
                         "constraints (a kinetic term is missing)")


@dataclass(frozen=True)
class _System:
    """A mechanics block as parsed: velocities as jet symbols ``q'`` in the energies and forces,
    ``velocities`` the state symbols ``q_dot``."""
    names: Tuple[str, ...]
    coordinates: Tuple[sympy.Symbol, ...]
    velocities: Tuple[sympy.Symbol, ...]
    kinetic: sympy.Expr
    potential: sympy.Expr
    dissipation: sympy.Expr
    forces: Tuple[sympy.Expr, ...]
    inputs: Tuple[sympy.Symbol, ...]

    def derivation(self) -> Derivation:
        """The Euler–Lagrange equations of the system with the velocities as states."""
        to_state = {jet_symbol(q, 1): v for q, v in zip(self.coordinates, self.velocities)}
        return euler_lagrange(self.coordinates, self.velocities, self.kinetic.xreplace(to_state),
                              self.potential.xreplace(to_state), self.dissipation.xreplace(to_state),
                              [f.xreplace(to_state) for f in self.forces])


def read_mechanics(reader, root) -> Dict[str, object]:
    """Fields of the :class:`~flatcli.model.Model` described by the ``mechanics:`` block.

    ``reader`` is the loader's model reader, ``root`` the located top mapping.
    Returns the keyword arguments of ``Model`` (``kind`` included): explicit in
    (q, q_dot) when small, implicit in (q, u) otherwise (see the module doc), or
    with ``reduce: momenta`` the reduced implicit system of :func:`momenta_equations`;
    with ``constraints`` the Lagrange--d'Alembert system of :func:`_constrained`.
    """
    node = reader.get(root, "mechanics")
    block = _Block(reader, root, node)
    names, coords, velocities = block.coordinates()
    inputs = reader.real_symbols(reader.name_list(reader.get(root, "inputs"), "an input",
                                                  "inputs", minimum=1))
    parameters = reader.parameters(root)
    reader.definitions_section(root, True, set(names))
    jets = [jet_symbol(q, 1) for q in coords]
    kinetic = block.expression("kinetic", names, list(coords) + jets, True)
    potential = block.expression("potential", names, list(coords), True)
    dissipation = block.expression("dissipation", names, list(coords) + jets, True)
    forces = block.forces(names, list(coords) + jets + list(inputs))
    constraints = block.constraints(names, coords)
    _check_inputs(block, forces, inputs)
    system = _System(tuple(names), coords, tuple(velocities[n] for n in names), kinetic, potential,
                     dissipation, tuple(forces), inputs)
    if constraints:
        fields = _constrained(block, system, constraints)
    else:
        _check_velocities(block, kinetic, names)
        fields = _lagrangian(block, system, "", SINGULAR_MASS)
    fields["parameters"] = parameters
    return fields


def _lagrangian(block: _Block, system: _System, note: str, singular: str) -> Dict[str, object]:
    """The Euler--Lagrange system of ``system`` (and its momenta reduction, module doc)."""
    unactuated, momenta, mode = block.reduction(list(system.names), system.forces, system.inputs)
    where = block.r.get(block.node, "kinetic")
    try:
        derivation = system.derivation()
        _check_regular(derivation.mass_determinant, where, singular)
        reduced = dict(kind="implicit", variables=system.coordinates + momenta, form=MOMENTA_FORM + note,
                       implicit=momenta_equations(system.coordinates, system.kinetic, system.potential,
                                                  system.dissipation, system.forces, unactuated,
                                                  momenta)) if unactuated else None
        if mode == "momenta":
            fields = reduced
        else:
            fields = dict(_first_order(derivation, system.inputs), form=EULER_LAGRANGE_FORM + note)
            if mode == "auto":
                fields["reduced"] = reduced
    except (ArithmeticError, ValueError, TypeError, NotImplementedError) as exc:
        raise ModelError(f"cannot form the Euler-Lagrange equations: {exc}", where.loc) from None
    for sym in momenta if mode == "momenta" else system.velocities:
        block.r.table[sym.name] = sym
    return fields


def _first_order(derivation: Derivation, inputs: Sequence[sympy.Symbol]) -> Dict[str, object]:
    """Model fields of the first-order system: explicit when small, else implicit (module doc)."""
    coords, vel = derivation.coordinates, derivation.velocities
    fields: Dict[str, object] = {}
    if len(coords) <= MAX_EXPLICIT_COORDINATES:
        rhs = explicit_equations(derivation)
        if sum(sympy.count_ops(e) for e in rhs) <= MAX_SOLVED_OPS:
            states = tuple(s for pair in zip(coords, vel) for s in pair)
            fields.update(kind="explicit", states=states, inputs=inputs, equations=rhs)
            return fields
    fields.update(kind="implicit", variables=tuple(coords) + tuple(inputs),
                  implicit=implicit_equations(derivation))
    return fields


# -- constraints (flatcli.constraints) ---------------------------------------------------

def _constrained(block: _Block, system: _System, constraints: Sequence[Constraint]) -> Dict[str, object]:
    """Model fields of a block with constraints: the Lagrange--d'Alembert equations with the
    multipliers eliminated (Bloch 2003 §1.3, §5.2; Murray, Li, Sastry 1994 §6.3).

    Holonomic constraints are solved and the mechanics restricted to them
    (:func:`flatcli.constraints.restrict`: dependent coordinates q_d = h(q_ind), forces J^T Q);
    without Pfaffian constraints the result is the Euler--Lagrange system of the restricted
    Lagrangian (with its momenta reduction, as for any block), else :func:`_nonholonomic`.
    The dependent coordinates and velocities become definitions of the model file, so
    ``expect`` and ``candidates`` may use them.
    """
    where = block.r.get(block.node, "constraints")
    try:
        r = restrict(constraints, system.coordinates, system.kinetic, system.potential,
                     system.dissipation, system.forces)
    except (ArithmeticError, ValueError, TypeError, NotImplementedError) as exc:
        raise ModelError(f"cannot restrict the mechanics to the holonomic constraints: {exc}",
                         where.loc) from None
    index = {q: i for i, q in enumerate(system.coordinates)}
    kept = [index[q] for q in r.coordinates]
    reduced = _System(tuple(system.names[i] for i in kept), r.coordinates,
                      tuple(system.velocities[i] for i in kept), r.kinetic, r.potential,
                      r.dissipation, r.forces, system.inputs)
    _check_inputs(block, reduced.forces, system.inputs, "its virtual work J^T Q on the holonomic "
                  "constraints vanishes")
    note = ""
    if r.solution:
        note = "; holonomic constraints solved: " + ", ".join(
            f"{q.name} = {sympy.sstr(h)}" for q, h in r.solution.items())
    if r.rows:
        fields, speeds = _nonholonomic(block, reduced, r.rows, note, where)
    else:
        fields = _lagrangian(block, reduced, note, SINGULAR_MASS.replace("mass matrix", "mass matrix on "
                                                                        "the holonomic constraints", 1))
        speeds = {v: v for v in reduced.velocities}
    _define_dependent(block.r, system, r.solution, speeds)
    return fields


def _define_dependent(reader, system: _System, solution: Dict[sympy.Symbol, sympy.Expr],
                      speeds: Dict[sympy.Symbol, sympy.Expr]) -> None:
    """Definitions q_d = h(q_ind), q_d_dot = (dh/dq_ind) q_ind_dot, and q_dot = S eta (``speeds``,
    independent velocity -> its expression in the states) for the later sections."""
    vel = dict(zip(system.coordinates, system.velocities))
    for q, h in solution.items():
        reader.definitions[q] = h
        reader.definitions[vel[q]] = sympy.expand(sum(
            (sympy.diff(h, p) * speeds[vel[p]] for p in h.free_symbols if p in vel), sympy.Integer(0)))
        reader.table[vel[q].name] = vel[q]
    for v, e in speeds.items():
        if e != v:
            reader.definitions[v] = e
            reader.table[v.name] = v


def reduced_dynamics(derivation: Derivation, basis: sympy.Matrix, etas: Sequence[sympy.Symbol]
                     ) -> Tuple[sympy.Matrix, Tuple[sympy.Expr, ...]]:
    """The Lagrange--d'Alembert equations on q' = S(q) eta (Bloch 2003 §5.2; Murray, Li, Sastry
    1994 §6.3): S^T (M (S eta)' + b) = 0, i.e. (S^T M S) eta' + S^T (M S' eta + b) = 0 with
    S' = sum_j dS/dq_j (S eta)_j.  Returns (S^T M S, S^T (M S' eta + b)), in (q, eta, u)."""
    eta = sympy.Matrix(etas)
    speeds = basis * eta
    to = {v: speeds[i] for i, v in enumerate(derivation.velocities)}
    mass = derivation.mass.xreplace(to)
    b = sympy.Matrix(derivation.remainder).xreplace(to)
    rate = sympy.zeros(*basis.shape)
    for j, q in enumerate(derivation.coordinates):
        rate += basis.diff(q) * speeds[j]
    reduced_mass = (basis.T * mass * basis).applyfunc(_tidy)
    rest = (basis.T * (mass * rate * eta + b)).applyfunc(_tidy)
    return reduced_mass, tuple(rest)


def _nonholonomic(block: _Block, system: _System, rows, note: str, where):
    """Model fields of the Pfaffian case, states (q, eta): q' = S(q) eta and eta' solved from
    :func:`reduced_dynamics` when small (as :func:`_first_order`), else implicit in (q, eta, u);
    and the map q_dot -> (S eta) of the velocities."""
    block.no_momenta()
    try:
        basis = kernel_basis(rows, system.coordinates, where.loc)
    except (ArithmeticError, ValueError, TypeError, NotImplementedError) as exc:
        raise ModelError(f"cannot eliminate the Pfaffian constraints: {exc}", where.loc) from None
    etas = block.reduced_velocities(basis.shape[1], where)
    speeds = basis * sympy.Matrix(etas)
    try:
        mass, rest = reduced_dynamics(system.derivation(), basis, etas)
        _check_regular(mass.det(method="berkowitz"), where, SINGULAR_REDUCED_MASS)
        fields = _reduced_first_order(system, etas, speeds, mass, rest)
    except (ArithmeticError, ValueError, TypeError, NotImplementedError) as exc:
        raise ModelError(f"cannot form the Lagrange-d'Alembert equations: {exc}", where.loc) from None
    fields["form"] = CONSTRAINED_FORM + note + "; q' = S(q) eta: " + ", ".join(
        f"{q.name}' = {sympy.sstr(e)}" for q, e in zip(system.coordinates, speeds))
    for eta in etas:
        block.r.table[eta.name] = eta
    return fields, {v: speeds[i] for i, v in enumerate(system.velocities)}


def _reduced_first_order(system: _System, etas, speeds, mass, rest) -> Dict[str, object]:
    coords, inputs = system.coordinates, system.inputs
    if len(etas) <= MAX_EXPLICIT_COORDINATES:
        rhs = tuple(sympy.expand(e) for e in speeds) + solved_accelerations(mass, rest)
        if sum(sympy.count_ops(e) for e in rhs) <= MAX_SOLVED_OPS:
            return dict(kind="explicit", states=tuple(coords) + tuple(etas), inputs=inputs, equations=rhs)
    implicit = [jet_symbol(q, 1) - e for q, e in zip(coords, speeds)]
    implicit += [sympy.expand(sum((mass[i, j] * jet_symbol(eta, 1) for j, eta in enumerate(etas)),
                                  sympy.Integer(0)) + rest[i]) for i in range(len(etas))]
    return dict(kind="implicit", variables=tuple(coords) + tuple(etas) + tuple(inputs),
                implicit=tuple(implicit))
