"""Display of operators, matrices and forms for the report (symbolic simplification for what is shown only)."""
from __future__ import annotations
from typing import Dict, List, Tuple

import sympy

from ...kernel.ore import OreMatrix, OrePoly, normalize
from ...kernel.ore import ops as expr_ops
from ...result import canonical
from .forms import Form, JetForms, ZERO
from .operators import FormOp


DISPLAY_D = sympy.Symbol("D", commutative=False)   # d/dt in displayed operators (kept on the right)


def _display_expr(e, nice: bool = False, max_ops: int = 40) -> sympy.Expr:
    """Expression for display only.  ``nice``: small expressions also get ``trigsimp``."""
    e = normalize(e)
    if nice and expr_ops(e) <= max_ops and e.has(sympy.sin, sympy.cos, sympy.tan):
        try:
            e2 = sympy.trigsimp(e)
            if expr_ops(e2) <= expr_ops(e):
                e = e2
        except Exception:  # display only: keep the normalised expression
            pass
    return e


def _show(e, nice: bool = False) -> str:
    return canonical(_display_expr(e, nice))


MAX_SHOWN = 1500


def cap(text: str) -> str:
    """Long strings are replaced by a deterministic summary (evidence stays readable)."""
    if len(text) <= MAX_SHOWN:
        return text
    return f"<expression of {len(text)} characters>"


SHOW_OPS_LIMIT = 800     # an operator whose coefficients are larger is summarised without printing it


_SHOWN: Dict[Tuple, str] = {}      # (coefficients, nice) -> the text: a pure function of both (printing P
#                                     twice, in the evidence and then in a bound's result, costs once)


def _show_poly(p: OrePoly, nice: bool = False) -> str:
    key = (tuple(p.coeffs), nice)
    hit = _SHOWN.get(key)
    if hit is None:
        if len(_SHOWN) > 10000:
            _SHOWN.clear()
        hit = _SHOWN[key] = _show_poly_text(p, nice)
    return hit


def _show_poly_text(p: OrePoly, nice: bool) -> str:
    size = sum(expr_ops(c) for c in p.coeffs)
    if size > SHOW_OPS_LIMIT:           # printing alone would take seconds (and be capped anyway)
        return f"<operator of degree {p.degree()} with coefficients of {size} operations>"
    if nice:
        return cap(canonical(sum((_display_expr(c, True) * DISPLAY_D ** k
                                   for k, c in enumerate(p.coeffs)), ZERO)))
    return cap(canonical(p.as_expr(DISPLAY_D)))


def brief_matrix(M: OreMatrix, why: str) -> str:
    """An Ore matrix described by its shape, degree and size, without printing it (``why``: the reason)."""
    p, q = M.shape
    size = sum(expr_ops(c) for r in M.rows for x in r for c in x.coeffs)
    return f"<{p}×{q} matrix over K[D] of degree {M.degree()}, coefficients of {size} operations (not printed: {why})>"


def show_matrix(M: OreMatrix, nice: bool = False) -> List[List[str]]:
    """An Ore matrix for the report, entry by entry (simplified when ``nice``)."""
    return [[_show_poly(x, nice) for x in row] for row in M.rows]


def show_form(F: JetForms, a: Form, nice: bool = False) -> str:
    """A form for the report as Σ (coefficient)*dc1^dc2..., terms sorted by their coordinates."""
    items = sorted(a.items(), key=lambda kv: [c.name for c in kv[0]])
    if not items:
        return "0"
    return cap(" + ".join(f"({_show(v, nice)})*" + "^".join("d" + c.name for c in I) for I, v in items))


def show_formop(F: JetForms, op: FormOp) -> str:
    """An operator Σ μ_k ∧ D^k with form coefficients for the report ("0" when empty)."""
    parts = []
    for k, c in enumerate(op):
        if c:
            parts.append(f"[{show_form(F, c, True)}]" + ("" if k == 0 else f"∧D^{k}" if k > 1 else "∧D"))
    return cap(" + ".join(parts)) if parts else "0"
