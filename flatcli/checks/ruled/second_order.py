"""Second-order test: no real ruling direction where a quadratic form is definite.

A real line through p0 = f(x, u0) in the velocity surface S_x = {f(x, u)} of a flat system
is traced by a curve of inputs u(λ) = u0 + λw + λ²c + … (Rouchon 1992, proof of Thm 5: the
line is f(x, ψ(y, …, y^(α+1) + λv)) for the flat parametrization u = ψ): differentiating
f(x, u(λ)) = p0 + λa twice at λ = 0 gives a = f_u w and f_u·2c + f_uu(x, u0)[w, w] = 0,
i.e. ν·f_uu(x, u0)[w, w] = 0 for every normal ν of the surface (ν ⊥ im f_u), with w ≠ 0
real (a ≠ 0).  If a real combination Σ c_k ν_k·f_uu is definite at a regular real point,
no such w exists; definiteness is an open condition, so on an open set no real line lies
in S_x and the system is **not flat** (Thm 5).  The same holds for an implicit F(x, p) = 0:
a line p0 + λa in {F = 0} needs F_p a = 0 and F_pp[a, a] = 0, so the forms are Kᵀ F_pp K
with K a basis of ker F_p (for Theorem 6 on the top derivatives: set λ_1..λ_{r-1} = 0).

Parametric route (:func:`parametric_second_order`, explicit models, no elimination of the
inputs): at seeded random *real* points (:class:`flatcli.kernel.quadratic.RealPoint`: exact
rationals and rational points of the unit circle where that is a real point; otherwise
``mpmath.iv`` intervals at the rational coordinates, e.g. for exp(u1) or sin(z/3)), f_u must
have certified rank m (else the point is skipped and counted), the normals are built from
m certified-independent rows of f_u, and a definite combination is searched
(:func:`flatcli.kernel.quadratic.definite_combination`: each normal, seeded random rational
combinations, a floating-point proposal; always verified exactly or with certified
intervals).  A point where none is found is *undecided* — not a proof of anything.

Not used with symbolic parameters and m > 1: definiteness at the sampled parameter values
holds on an open set of parameter values only, not generically.  With one input the form is
1×1 and "definite" means "nonzero", which at a random point holds generically.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Dict, List, Optional, Sequence

import sympy

from ...kernel.generic import GenericPoint, NotExact, SingularPoint
from ...kernel.jets import ExplicitSystem
from ...kernel.quadratic import (PRECISION, RankDeficient, RealPoint, Uncertain, definite_combination,
                                 format_value, kernel_forms, normal_forms, precision)
from ...kernel.seeds import purpose_seed
from .common import MAX_TRIES, Skip
from .manifold import PointConditions

METHOD = "second-order test: a definite combination of the quadratic forms ν·f_uu(x, u0) (parametric, no elimination)"


@dataclass
class SecondOrderOutcome:
    """The points of the second-order test: certified (a definite form), undecided, skipped, and why it stopped."""
    certified: List[dict] = field(default_factory=list)
    undecided: List[dict] = field(default_factory=list)
    skipped: List[str] = field(default_factory=list)
    stopped: Optional[str] = None        # why the method did not run to its end (None: it did)

    def summary(self) -> Dict[str, object]:
        """The summary for the report: method, certified and undecided point indices, skipped count."""
        return {"method": METHOD, "certified_points": sorted(p["index"] for p in self.certified),
                "undecided_points": sorted(p["index"] for p in self.undecided),
                "skipped_points": len(self.skipped), **({"stopped": self.stopped} if self.stopped else {})}


@dataclass(frozen=True)
class InputDerivatives:
    """∂f/∂u (n×m) and ∂²f/∂u² (n matrices m×m, symmetric) of an explicit system, built once."""
    fu: List[List[sympy.Expr]]
    fuu: List[List[List[sympy.Expr]]]

    @staticmethod
    def of(system: ExplicitSystem) -> "InputDerivatives":
        """f_u and the symmetric f_uu of ``system`` (zero entries without differentiating)."""
        ins = list(system.inputs)
        m = len(ins)
        fu, fuu = [], []
        for e in system.f:
            row = [sympy.diff(e, u) if u in e.free_symbols else sympy.Integer(0) for u in ins]
            H = [[sympy.Integer(0)] * m for _ in range(m)]
            for a in range(m):
                for b in range(a, m):
                    H[a][b] = H[b][a] = (sympy.diff(row[a], ins[b]) if ins[b] in row[a].free_symbols
                                         else sympy.Integer(0))
            fu.append(row)
            fuu.append(H)
        return InputDerivatives(fu, fuu)

    def flat(self) -> List[sympy.Expr]:
        """Every entry of f_u and f_uu in one list (for the oracle's evaluation)."""
        return [x for row in self.fu for x in row] + [x for H in self.fuu for row in H for x in row]


def parametric_second_order(system: ExplicitSystem, der: InputDerivatives, seed: int, need: int,
                            deadline: float) -> SecondOrderOutcome:
    """Run the parametric second-order test until ``need`` points are certified (a definite
    form) or ``need`` are undecided, at most MAX_TRIES indices, or the deadline."""
    ins = list(system.inputs)
    n, m = system.n, system.m
    exprs = list(system.f) + der.flat()
    out = SecondOrderOutcome()
    for idx in range(MAX_TRIES):
        if len(out.certified) >= need or len(out.undecided) >= need:
            break
        if time.monotonic() > deadline:
            out.stopped = "time budget used up"
            break
        try:
            rec = _at_point(GenericPoint(seed, idx), exprs, n, m, seed, list(system.states) + ins)
        except NotExact as exc:
            out.stopped = f"a function has no exact value or interval enclosure ({exc})"
            break
        except (SingularPoint, ZeroDivisionError, RankDeficient, Uncertain) as exc:
            out.skipped.append(f"point {idx}: {_why(exc)}")
            continue
        rec["index"] = idx
        (out.certified if "combination" in rec else out.undecided).append(rec)
    return out


def _why(exc: Exception) -> str:
    if isinstance(exc, RankDeficient):
        return "∂f/∂u drops rank here"
    if isinstance(exc, Uncertain):
        return f"a sign is not certified by the interval evaluation ({exc})"
    return f"singular ({exc})"


def _at_point(gp: GenericPoint, exprs, n: int, m: int, seed: int, coordinates: Sequence[sympy.Symbol]) -> dict:
    """The second-order test at one point (raises on singular / uncertain points).  An
    interval point where a sign was uncertain, or where no definite combination was found,
    is evaluated once more at 4x the precision."""
    last: Optional[Exception] = None
    done = None                                    # (real point, rows, forms, combination) of the last pass
    for bits in (PRECISION, 4 * PRECISION):
        with precision(bits):
            try:
                rp = RealPoint(gp, exprs, bits)
                rows, forms = normal_forms(*_split(rp.values, n, m))
            except Uncertain as exc:
                last = exc
                continue
            combo = definite_combination(forms, seed=purpose_seed(seed, "ruled.definite_combination", gp.index))
            done = (rp, rows, forms, combo)
        if done[3] is not None or rp.exact:
            break
    if done is None:
        raise last
    rp, rows, forms, comb = done
    rec = rp.record(coordinates)
    if rp.exact:
        rec["velocity"] = [format_value(v) for v in rp.values[:n]]
    rec["rows_of_f_u"] = rows
    if comb is not None:
        rec["combination"] = comb.to_dict()
    else:
        rec["forms"] = len(forms)
    return rec


def _split(vals, n: int, m: int):
    """(f_u, [f_uu of each row]) from the flat list of values f, f_u, f_uu."""
    fu = [vals[n + i * m: n + (i + 1) * m] for i in range(n)]
    base = n + n * m
    fuu = [[vals[base + i * m * m + a * m: base + i * m * m + (a + 1) * m] for a in range(m)] for i in range(n)]
    return fu, fuu


def definite_at_point(pc: PointConditions) -> Optional[dict]:
    """The forms Kᵀ F_pp K of an implicit F at a point of its λ-conditions (exact values):
    a definite combination (as a dict), or None.  The caller makes sure the point is real."""
    try:
        cols, forms = kernel_forms(pc.jacobian, pc.top_hessians())
    except (RankDeficient, Uncertain, ZeroDivisionError, SingularPoint, NotExact, Skip):
        return None
    comb = definite_combination(forms, seed=pc.point.index)
    if comb is None:
        return None
    out = comb.to_dict()
    out["kernel_basis_free_components"] = [pc.top[j].name for j in cols]
    out["meaning"] = ("Kᵀ·(Σ c_i ∂²F_i/∂x^(r)²)·K with K the basis of ker ∂F/∂x^(r) that is 1 at one free "
                      "component and 0 at the others: definite, so no real a ≠ 0 has ∂F/∂x^(r)·a = 0 and "
                      "∂²F/∂x^(r)²[a, a] = 0 (the λ- and λ²-coefficients of F along the line)")
    return out


def state_names(system: ExplicitSystem, rows: Sequence[int]) -> List[str]:
    """The names of the states of the given rows."""
    return [system.states[i].name for i in rows]
