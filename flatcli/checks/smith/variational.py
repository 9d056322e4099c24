"""The variational matrix P(F) over K[d/dt] (Lévine 2011 §3, eq. (13); DESIGN §2.4 step 1)."""
from __future__ import annotations
from dataclasses import dataclass
from typing import Callable, Dict, List, Optional, Tuple

import sympy

from ...kernel.generic import GenericOracle
from ...kernel.jets import ExplicitSystem, implicit_to_explicit
from ...kernel.ore import OreAlgebra, OreMatrix, WorkBudget, normalize
from ...model import Model, jet_symbol, split_jet
from .forms import Form, JetForms, ONE


@dataclass
class Variational:
    """P(F) and everything needed to read forms on the jet space of the model."""
    model_kind: str
    system: ExplicitSystem
    variables: Tuple[sympy.Symbol, ...]          # z: (x, u) explicit, x implicit
    R: OreAlgebra
    F: JetForms
    P: OreMatrix
    m: int
    budget: Optional[WorkBudget] = None     # the bound on the test's symbolic work (set by :func:`check`)

    def jet(self, j: int, k: int) -> sympy.Expr:
        """z_j^(k) as a function on the jet space."""
        return self.F.dt_k(self.variables[j], k)

    def dz(self, j: int, k: int) -> Form:
        """d z_j^(k): the differential of the k-th derivative of the variable z_j."""
        return self.F.d(self.jet(j, k))

    def forms_of(self, Q: OreMatrix) -> List[Form]:
        """The vector 1-form Q·dz (Σ_j Σ_α Q_ij,α d(z_j^(α)))."""
        out = []
        for row in Q.rows:
            terms, coeffs = [], []
            for j, p in enumerate(row):
                for k, c in enumerate(p.coeffs):
                    if c != 0:
                        terms.append(self.dz(j, k))
                        coeffs.append(c)
            out.append(self.F.add(*terms, coeffs=coeffs) if terms else {})
        return out


def variational_system(model: Model, oracle: GenericOracle,
                       simplify: Callable[[sympy.Expr], sympy.Expr] = normalize) -> Variational:
    """P(F) of the model (DESIGN §2.4), on the jet space of its explicit form.

    ``simplify``: the coefficient simplifier of the forms and of the Ore algebra (a
    :meth:`WorkBudget.simplifier` bounds the test's total symbolic work)."""
    if model.is_explicit:
        system = ExplicitSystem(tuple(model.states), tuple(model.inputs), tuple(sympy.sympify(e) for e in model.equations))
        F = JetForms(system, oracle, simplify)
        R = OreAlgebra(F.dt, oracle, simplify)
        z = tuple(system.states) + tuple(system.inputs)
        rows = []
        for i, fi in enumerate(system.f):
            row = []
            for j, v in enumerate(z):
                a = -sympy.diff(fi, v)
                row.append(R.poly([a, ONE]) if j == i else R.poly([a]))
            rows.append(row)
        return Variational("explicit", system, z, R, F, R.matrix(rows), len(system.inputs))
    system = implicit_to_explicit(model.variables, model.implicit, oracle)
    F = JetForms(system, oracle, simplify)
    R = OreAlgebra(F.dt, oracle, simplify)
    variables = tuple(model.variables)
    names = {v.name: v for v in variables}
    subs = {}
    top: Dict[sympy.Symbol, int] = {v: 0 for v in variables}
    for eq in model.implicit:
        for s in eq.free_symbols:
            base, k = split_jet(s)
            if base in names:
                top[names[base]] = max(top[names[base]], k)
                if not F.is_coord(s):
                    subs[s] = F.dt_k(names[base], k)
    rows = []
    for eq in model.implicit:
        row = []
        for v in variables:
            cs = [sympy.diff(eq, jet_symbol(v, k)).xreplace(subs) for k in range(top[v] + 1)]
            row.append(R.poly(cs))
        rows.append(row)
    m = len(variables) - len(model.implicit)
    return Variational("implicit", system, variables, R, F, R.matrix(rows), m)
