"""Display helpers of the reduction test: expressions too large for the report are summarized.
"""
from __future__ import annotations

from typing import Dict, List

import sympy

from ...kernel.dag_walk import evaluated
from ...kernel.restrict import Restriction
from ...result import canonical


# ----------------------------------------------------------------------------
# cases


def eq_string(sub: Dict[sympy.Symbol, sympy.Expr]) -> List[str]:
    """The substitution as sorted report strings "k = v"."""
    return sorted(f"{k} = {canonical(v)}" for k, v in sub.items())


def component_string(sub) -> str:
    """The substitution as one condition "a = b and ..." ("true" when empty)."""
    eqs = eq_string(sub)
    return " and ".join(eqs) if eqs else "true"


PRINT_LIMIT = 600     # expressions with more tree nodes are summarized in the report


def size_at_most(e, limit: int) -> bool:
    """Whether ``e`` has at most ``limit`` nodes (stops counting past the limit)."""
    n = 0
    for _ in sympy.preorder_traversal(e):
        n += 1
        if n > limit:
            return False
    return True


def pivot_string(p) -> str:
    """A pivot for the report: factored if it is small, else summarized."""
    return canonical(sympy.factor(p)) if size_at_most(p, 80) else short(p)


def short(e) -> str:
    """canonical(e), or a summary for an expression too large to be read."""
    e = sympy.sympify(e)
    if size_at_most(e, PRINT_LIMIT):
        return canonical(evaluated(e))
    return f"<expression of more than {PRINT_LIMIT} nodes>"


def restricted_dict(R: Restriction) -> dict:
    """The restricted system for the report: coordinates, solved coordinates, completions, time
    functions, and its explicit form or its fields (large expressions summarized).
    """
    out = {
        "coordinates": [str(c) for c in R.coords],
        "solved": [f"{s} = {short(e)}" for s, e in R.solved],
        "completions": R.completions,
        "time_functions": list(R.time_functions),
    }
    if R.explicit is not None:
        out["explicit_form"] = [f"{s}' = {short(e)}" for s, e in zip(R.explicit.states, R.explicit.f)]
        out["input"] = str(R.explicit.inputs[0])
    else:
        out["drift"] = [short(x) for x in R.X[1:]]
        out["input_direction"] = [short(x) for x in R.W[1:]]
    return out
