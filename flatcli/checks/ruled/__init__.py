"""Ruled-manifold test: the necessary flatness condition of Rouchon (1992) §3.

**Theorem 5** (Rouchon 1992; Sluis 1993).  If the first-order system
F(x, x') = 0 (n variables, n - m equations, ∂F/∂x' of generic rank n - m) is
flat, then through a generic point (x, p) of {F = 0} passes a line
{(x, p + λa), λ ∈ R} with a ≠ 0 contained in {F = 0}.  Expanding
F(x, p + λa) in λ (Rouchon's eq. (20), Lévine 2011 eq. (57)) gives homogeneous
polynomial equations in a; if they have no common nonzero root at a generic
point, the system is **not flat**.

**Theorem 6** (order r > 1).  If F(x, x', ..., x^(r)) = 0 (∂F/∂x^(r) of
generic rank n - m) is flat, then at a generic point (x, p_1, ..., p_r) there
are a ≠ 0 and polynomial corrections with, for all λ_1..λ_r,

    F(x, p_1 + λ_1 a, p_2 + λ_2 a + Q_1(λ_1), ...,
      p_r + λ_r a + Q_{r-1}(λ_1, ..., λ_{r-1})) = 0,

where the correction of the i-th derivative, Q_{i-1}, has degree ≤ i + 1 - k in
λ_k (proof of Thm 6: x^(i) is linear in y^(α+i) with coefficient A_{y^(α)} and
polynomial of degree ≤ i + 1 - k in y^(α+k)).  The statement of Thm 6 indexes the
correction of p_{i+1} as Q_i with the bound i + 1 - k, one less than the proof gives; the
§3.4 example (λb + λ²c in x'', degree 2 in λ_1) needs the proof's bound, which is used here
(more unknowns: weaker, hence sound).  The coefficients of Q are
further unknowns; (a, Q) ↦ (ta, Q(t·)) keeps solutions, so a may be
normalised.

Decision procedure (DESIGN §2.3).  At seeded random exact points of the
manifold (explicit models: random (x, u), p = f(x, u); implicit models: random
values for all jets except n - m in which F is affine, those solved for
exactly; cos/sin of a coordinate at an independent rational point of the unit
circle, see :mod:`flatcli.kernel.generic`), the identity in λ becomes a
polynomial system over Q.  A nonzero a exists iff for some k the system with
a_1 = … = a_{k-1} = 0, a_k = 1 has a solution (:mod:`.directions`).  The lines
are **real**: a reduced Gröbner basis {1} means no complex (so no real)
solution; a finite solution set is also discarded when a univariate eliminant
has no real root, and any set when a real combination of the second-order
forms Kᵀ F_pp K is definite (:mod:`.second_order`) — these two only at real
points without symbolic parameters.  A direction counts as a ruling only when a
real solution is exhibited; directions that exist over C only as far as the
test can tell give ``inconclusive`` ("directions exist over C; no real direction
was found/proved"), never "ruled".  No direction ⇒ ``not_flat``; this is claimed
only when at least 3 independent regular points agree.  Otherwise the directions
are reported per point (Gröbner bases, real witnesses) and, where the
λ-conditions can be solved in closed form, as a(x, x') checked exactly at those
points (display only).  Points where a denominator vanishes or ∂F/∂x^(r) drops
rank are skipped and counted.

Explicit models (:mod:`.explicit`): control-affine f is trivially ruled
(x' ∈ f0(x) + im G(x), a = G v); the test then runs on the reduced system, the
first integrals of the involutive input distribution (and of the members of the
derived flag while the reduced systems stay affine, :mod:`.flag`; Rouchon's
momenta reduction §3.3 without coordinates, invariant under changes of state
coordinates and static feedback).  Otherwise, in this order, the first that
decides wins: the parametric second-order test (a definite quadratic form
ν·f_uu(x, u0) at regular real points, no elimination; exact rationals, or
certified intervals where exp, log, roots or trigonometric functions of
non-integer combinations enter); Theorem 5 on F(x, x') = 0 with the inputs
eliminated (:mod:`flatcli.kernel.eliminate`); the parametric Taylor conditions
up to order N (``CheckOptions.ruled_max_order``, necessary conditions: "no real
nonzero c" still proves ``not_flat``, a solution only means "ruled up to order
N", :mod:`.taylor`).

Budget: one ruled test takes at most about :data:`~.common.BUDGET_SECONDS`
seconds; the symbolic routes run in a child process killed at the deadline
(:mod:`.budget`) and a route that did not finish is named in the reason.

Modules: :mod:`.common` (names, report pieces), :mod:`.manifold` (points and the
line identity), :mod:`.directions` (real directions), :mod:`.second_order`,
:mod:`.taylor`, :mod:`.decide` (per-point loop, verdict), :mod:`.explicit`,
:mod:`.implicit`, :mod:`.flag`, :mod:`.chart` (implicit models whose trigonometric
arguments have no exact values run in a chart where they are integer-linear), :mod:`.budget`.
"""
from __future__ import annotations

import time

from ...kernel.generic import SingularPoint
from ...model import Model
from ...result import CheckResult
from ..options import CheckOptions
from .budget import OutOfTime, run_before
from .common import BUDGET_SECONDS, GRACE_SECONDS, MAX_TRIES, MIN_POINTS, TEST, THEOREM_5, THEOREM_6, assumptions
from .directions import nonzero_direction, real_solution
from .explicit import check_explicit
from .implicit import check_implicit
from .manifold import correction_monomials

__all__ = ["check", "check_explicit", "check_implicit", "nonzero_direction", "real_solution",
           "correction_monomials", "TEST", "THEOREM_5", "THEOREM_6", "MIN_POINTS", "MAX_TRIES", "BUDGET_SECONDS"]


def check(model: Model, options: CheckOptions) -> CheckResult:
    """Theorem 5 (first order) or Theorem 6 (order r > 1) of Rouchon (1992) on ``model``.

    ``not_flat`` only when no real ruling direction exists at every one of at
    least 3 regular random exact points (or a definite second-order form is certified
    at 3 regular real points); otherwise ``inconclusive`` (with the directions found, and
    whether they are real) or ``not_applicable`` (hypotheses of the theorems fail).
    """
    deadline = time.monotonic() + BUDGET_SECONDS
    try:
        return run_before(deadline + GRACE_SECONDS, "the ruled test", _check, model, options, deadline)
    except OutOfTime as exc:
        return CheckResult(TEST, "inconclusive", THEOREM_5,
                           reason=f"{exc} ({BUDGET_SECONDS:g} s): the symbolic preliminaries (derivatives, "
                                  "ranks, affinity) of this model are too large",
                           assumptions=assumptions(options, model))


def _check(model: Model, options: CheckOptions, deadline: float) -> CheckResult:
    oracle = options.oracle()
    try:
        if model.is_explicit:
            return check_explicit(model, options, oracle, deadline=deadline)
        return check_implicit(model, options, oracle, deadline)
    except SingularPoint as exc:
        return CheckResult(TEST, "inconclusive", THEOREM_5, reason=f"no regular point found: {exc}",
                           assumptions=assumptions(options, model))
