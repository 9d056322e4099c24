"""A chart of an implicit model in which every trigonometric argument is integer-linear.

A model rewritten by a random change of variables (flatcli.rewrite) carries sines of compound
arguments, sin(z2/2 + z5·(2 z1 + …)/4 - z5 + z6 - 3 sin(z5/2)), which have no exact value at the
random rational points of the ruled test.  The steps of :mod:`flatcli.kernel.angle_charts`
(q ↦ q̂ = a(q), a an argument linear in q with a rational coefficient; then q ↦ q/D) are changes
of the *variables* of F(q, q', …, q^(r)) = 0, applied here to the jets: q^(k) = D^k φ(q̂), D the
total derivative.  The chart system is Lie-Bäcklund isomorphic to the model (a static change of
variables prolonged to the jets), so a verdict of the ruled test on it (Rouchon 1992 Thm 5 / 6:
a necessary condition of flatness of an equivalent system) is the model's.  Pure sympy.
"""
from __future__ import annotations

from typing import Dict, Optional, Sequence, Tuple

import sympy

from ...kernel.angle_charts import angle_step, integer_angles, integer_linear
from ...kernel.jets import ExplicitSystem, jet_orders, total_derivative
from ...model import jet_symbol


def needs_chart(variables: Sequence[sympy.Symbol], eqs: Sequence[sympy.Expr]) -> bool:
    """Some sin/cos/tan argument is not an integer-linear combination of the variables."""
    atoms = set().union(*(sympy.sympify(e).atoms(sympy.sin, sympy.cos, sympy.tan) for e in eqs))
    return any(not integer_linear(t.args[0], list(variables)) for t in atoms)


def _on_jets(eqs, variables, q: sympy.Symbol, inverse: sympy.Expr):
    """The equations after q = inverse (an expression in the variables), on every jet of q."""
    order = jet_orders(variables, eqs)[q]
    top = max(jet_orders(variables, eqs).values())
    rep, expr = {}, inverse
    for k in range(order + 1):
        rep[jet_symbol(q, k)] = expr
        expr = total_derivative(expr, variables, top + k)
    return tuple(sympy.sympify(e).xreplace(rep) for e in eqs)


def implicit_chart(variables: Sequence[sympy.Symbol], eqs: Sequence[sympy.Expr]
                   ) -> Optional[Tuple[Tuple[sympy.Expr, ...], Dict[sympy.Symbol, sympy.Expr]]]:
    """(the equations in the chart, {chart coordinate: its expression in the model's variables}), or
    None when the steps leave an argument that is not integer-linear.  The chart's variables keep
    the model's names."""
    variables = list(variables)
    eqs = tuple(sympy.sympify(e) for e in eqs)
    back: Dict[sympy.Symbol, sympy.Expr] = {q: q for q in variables}
    used: set = set()
    for _ in range(len(variables)):
        step = angle_step(ExplicitSystem(tuple(variables), (), eqs), used)
        if step is None:
            break
        q, arg, c = step
        used.add(q)
        eqs = _on_jets(eqs, variables, q, (q - (arg - c * q)) / c)
        back[q] = arg.xreplace(back)
    _, scale = integer_angles(ExplicitSystem(tuple(variables), (), eqs))
    for q, e in scale.items():          # e = q / D_q: q = D_q q̂ on every jet
        eqs = _on_jets(eqs, variables, q, q * (q / e))
        back[q] = sympy.sympify(e).xreplace(back)
    if needs_chart(variables, eqs):
        return None
    return eqs, {q: e for q, e in back.items() if e != q}
