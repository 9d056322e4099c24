"""The bounded search of a unimodular M with d(Mω) = 0 and the moving-frame check
(Lévine 2011, Theorems 3-4 and Remark 8; Antritter–Lévine 2008, Thm 3)."""
from __future__ import annotations
from dataclasses import dataclass
from typing import Dict, List, Optional
import itertools

import sympy

from ...kernel.ore import OreMatrix, TooLarge
from ...kernel.ore import ops as expr_ops
from ...kernel.ore_smith import SmithDecomposition, inverse, is_unimodular
from ...kernel.series import NoSeries
from ..certificate import Certificate, certify_flat_output
from .display import show_formop, show_matrix
from .forms import Form
from .integrals import first_integrals
from .operators import FormOps
from .span import derived_flag_limit, solve_in_span
from .variational import Variational


@dataclass
class Found:
    """A flat output found by the search: y, the unimodular M with d(Mω) = 0, the order k of W_k and M's
    Smith decomposition (Lévine 2011, Theorems 3-4 and Remark 8).
    """
    y: List[sympy.Expr]
    M: OreMatrix
    order: int                    # the k of W_k
    Mdec: Optional[SmithDecomposition]      # None: the Smith test of M hit its size bound (y certified)
    certificate: Optional[Certificate] = None   # the series certificate of y (None: outside the evaluator);
    #                                             ranks do not depend on the order of the outputs


def _m_of(V: Variational, dy: Form, Wbasis: List[Form], k: int) -> Optional[OreMatrix]:
    """Row of M with dy = M ω, from the coordinates of dy in the basis ω^(j), j ≤ k."""
    c = solve_in_span(V.F, Wbasis, dy)
    if c is None:
        return None
    m = V.m
    row = []
    for l in range(m):
        row.append(V.R.poly([c[j * m + l] for j in range(k + 1)]))
    return V.R.matrix([row])


def _diagonal_order(V: Variational, M: OreMatrix) -> List[int]:
    """Row order of (y, M) that puts simple nonzero entries on the diagonal of M (display)."""
    m = M.shape[0]
    best = None
    for perm in itertools.permutations(range(m)):
        key = []
        for i, r in enumerate(perm):
            x = M.rows[r][i]
            if x.is_zero():
                key.append((2, 0))
            else:
                c = x.coeff(0) if x.degree() == 0 else x.lc()
                key.append((0 if (x.degree() == 0 and c.is_number) else 1, expr_ops(c)))
        key = (sum(k[0] for k in key), sum(k[1] for k in key), perm)
        if best is None or key < best:
            best = key
        if m > 4:            # m! permutations: keep it bounded
            break
    return list(best[2])


def definitely_not_flat(cert: Certificate) -> bool:
    """The certificate found a rank deficiency of (y, ẏ, ...): y is differentially dependent, so
    no unimodular M has dy = Mω (a unimodular M maps the free basis ω to a free basis)."""
    return not cert.ok and cert.dependent


def search_unimodular(V: Variational, omega: List[Form], max_order: int,
                      log: Optional[List[dict]] = None, certificate_order: int = 6) -> Optional[Found]:
    """Bounded search of y with dy = Mω, M unimodular of degree ≤ k ≤ max_order.

    Each candidate y (m first integrals of the integrable part of W_k) is first
    passed through the GF(p) certificate: a rank deficiency of its derivatives
    rejects it at once (differentially dependent y: M cannot be unimodular).
    The others get the Smith test of M (Lévine 2011, Remark 8), bounded by
    ``UNIMODULAR_SIZE_LIMIT``; a certified y whose Smith test hits that bound is
    kept (the certificate shows y is flat, hence M unimodular) with ``Mdec`` None.
    """
    F, m = V.F, V.m
    derivs = [omega]
    for k in range(max_order + 1):
        size = sum(expr_ops(c) for lev in derivs for w in lev for c in w.values())
        if k > 0:           # the next derivatives, one at a time: stop as soon as the bound is passed
            nxt = []
            for w in derivs[-1]:
                if size > SEARCH_SIZE_LIMIT:
                    break
                nxt.append(F.lie(w))
                size += sum(expr_ops(c) for c in nxt[-1].values())
            derivs.append(nxt)
        Wbasis = [w for lev in derivs for w in lev]
        if size > SEARCH_SIZE_LIMIT:
            if log is not None:
                log.append({"k": k, "dim_W": len(Wbasis), "stopped": f"W_{k} has {size} > {SEARCH_SIZE_LIMIT} "
                                                                     f"operations: not searched"})
            break
        limit, dims = derived_flag_limit(F, Wbasis, min_dim=m)
        entry = {"k": k, "dim_W": len(Wbasis), "derived_flag_dims": dims, "integrable_dim": len(limit)}
        if log is not None:
            log.append(entry)
        if len(limit) < m:
            continue
        stats: Dict[str, int] = {}
        fis = first_integrals(F, limit, stats=stats)
        entry["first_integrals"] = len(fis)
        entry.update(stats)
        if len(fis) < m:
            continue
        found = _try_candidates(V, fis, Wbasis, k, entry, certificate_order)
        if found is not None:
            return found
    return None


def _try_candidates(V: Variational, fis: List[sympy.Expr], Wbasis: List[Form], k: int, entry: dict,
                    certificate_order: int) -> Optional[Found]:
    """The m-subsets of the first integrals ``fis`` of W_k (lower jet order and simpler first, at most 64):
    the GF(p) certificate filter, then M from dy = Mω and its Smith test (Lévine 2011, Remark 8)."""
    F, m = V.F, V.m

    def cost(f):
        lv = max((F.level(c) for c in F.coords(f)), default=0)
        return (lv, expr_ops(f))
    order = sorted(range(len(fis)), key=lambda i: cost(fis[i]) + (i,))
    tried = rejected = 0
    found = None
    for combo in itertools.combinations(order, m):
        tried += 1
        if tried > 64:
            break
        if V.budget is not None:        # a safe point of the test's clock (a candidate costs a certificate)
            V.budget.check_clock()
        ys = [fis[i] for i in sorted(combo)]
        series = True
        try:                        # the fast GF(p) series only: a filter, not the final certificate
            cert = certify_flat_output(V.system, ys, F.oracle, certificate_order, method="series")
        except NoSeries:
            cert, series = Certificate(False, None, "outside the series evaluator"), False
        if definitely_not_flat(cert):
            rejected += 1
            continue
        rows = []
        for yv in ys:
            row = _m_of(V, F.d(yv), Wbasis, k)
            if row is None:
                break
            rows.append(row.rows[0])
        if len(rows) < m:
            continue
        perm = _diagonal_order(V, V.R.matrix(rows))
        ys = [ys[i] for i in perm]
        M = V.R.matrix([rows[i] for i in perm])
        try:
            ok, dec = is_unimodular(M, max_ops=UNIMODULAR_SIZE_LIMIT)
        except TooLarge:
            ok, dec = (True if cert.ok else False), None
        if ok:
            found = Found(ys, M, k, dec, cert if series else None)
            break
    entry["candidates_tried"] = tried
    entry["rejected_by_certificate"] = rejected
    return found


def moving_frame_check(V: Variational, omega: List[Form], M: OreMatrix,
                       dec: Optional[SmithDecomposition] = None) -> dict:
    """μ = −M⁻¹𝔡(M); verify dω = μω and 𝔡(μ) = μ² (Lévine 2011, Theorem 4).

    ``dec``: the Smith decomposition of M from the search (reused for M⁻¹).  When M⁻¹
    exceeds ``UNIMODULAR_SIZE_LIMIT`` the check is not made (``ok`` is None, the reason says so).
    """
    ops = FormOps(V.F, V.R)
    try:
        Minv = inverse(M, dec, max_ops=UNIMODULAR_SIZE_LIMIT)
    except TooLarge:
        return {"ok": None, "reason": f"not checked: M⁻¹ exceeds {UNIMODULAR_SIZE_LIMIT} operations "
                                      f"(size limit); the flat output rests on the certificate"}
    if Minv is None:
        return {"ok": False, "reason": "M is not unimodular"}
    dM = [[ops.frak_d_poly(x) for x in row] for row in M.rows]
    Mi = [[ops.lift_poly(x) for x in row] for row in Minv.rows]
    mu = ops.matmul(Mi, dM)
    mu = [[[V.F.scale(-1, c) for c in op] for op in row] for row in mu]
    domega = [V.F.dform(w, simplify=False) for w in omega]     # only compared (the oracle): not normalised
    muomega = ops.apply(mu, omega)
    eq1 = all(V.F.is_zero(V.F.add(a, b, coeffs=[1, -1])) for a, b in zip(domega, muomega))
    mu2 = ops.matmul(mu, mu)
    dmu = [[ops.frak_d(op) for op in row] for row in mu]
    diff = [[ops.add(a, b, -1) for a, b in zip(r1, r2)] for r1, r2 in zip(dmu, mu2)]
    eq2 = ops.is_zero(diff)
    return {"ok": bool(eq1 and eq2), "d_omega_eq_mu_omega": bool(eq1), "frak_d_mu_eq_mu_squared": bool(eq2),
            "mu": [[show_formop(V.F, op) for op in row] for row in mu],
            "M_inverse": show_matrix(Minv, True)}


#                                  completed decomposition of models/ and the acceptance suite is 1672, the crane)
SEARCH_SIZE_LIMIT = 6000    # W_k whose forms are larger than this in total is not searched


UNIMODULAR_SIZE_LIMIT = 2000     # Smith test of a candidate M / its inverse: pivot and derivative bound
