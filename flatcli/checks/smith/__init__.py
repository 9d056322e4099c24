"""The Smith / moving-frame test (Lévine 2011 §4; Antritter–Lévine 2008).

Pipeline (DESIGN §2.4):

1. the variational matrix P(F) over K[d/dt]: explicit models
   (d/dt·I − ∂f/∂x, −∂f/∂u) acting on (dx, du); implicit models
   Σ_k ∂F/∂x^(k) (d/dt)^k acting on dx, its coefficients written on the jet
   space of the explicit form of the model;
2. its Smith decomposition V·P·U = (Δ, 0) (:mod:`flatcli.kernel.ore`); not
   hyper-regular ⇒ ``not_flat`` (Lévine 2011, Prop. 3: the tangent system is
   not controllable, its module has torsion);
3. Û = U (0; I_m), Q₀ = ((0, I_m); (I, 0)) U⁻¹ (eq. 22) and the variational flat
   output ω = Q̃₀ dx (eq. 25);
4. a bounded search for a unimodular M of degree ≤ k with d(Mω) = 0, for
   k = 0, 1, …, ``options.smith_max_order``: the exact forms of
   W_k = span_K{ω, ω̇, …, ω^(k)} span the last term of its derived flag (the
   largest integrable sub-codistribution); first integrals y of it are found by
   integration, M is read off dy = Mω and kept when the Smith form of M is the
   identity (Lévine 2011, Remark 8);
5. when found: μ = −M⁻¹𝔡(M) and a check of dω = μω and 𝔡(μ) = μ² (Theorem 4),
   then the independent certificate :func:`certify_flat_output`;  a claimed
   output that fails it is a bug (verdict ``error``), never ``flat``;
6. nothing found ⇒ ``inconclusive`` with the order searched;
7. an ``inconclusive`` (a size or work bound of the symbolic steps, or no M found) is then decided on
   values where it can be (:mod:`.values`): the Smith decomposition of P(F) on truncated series of dual
   numbers in GF(p) along generic trajectories (:mod:`flatcli.kernel.ore_values`, no symbolic
   derivative): ``flat`` when W_0 = span ω is integrable at every seeded point (Frobenius: M of degree
   0, no output shown), ``not_flat`` when its Smith form is not (I, 0) and no tangent ranks decided it.

All zero / rank / pivot decisions are taken by the generic oracle.  Decided on values
before any symbolic work: hyper-regularity of an explicit model (the tangent ranks,
:mod:`flatcli.checks.tangent`) and, with one input, Corollary 5 (ω ∧ dω = 0 for ω = λ·dx,
:mod:`.single`, exact GF(p) values and gradients); the symbolic steps then only serve to show
the flat output.  The symbolic work is bounded by operations (``WORK_LIMIT``) and by a clock of
processor time (``BUDGET_SECONDS``, CPU seconds: the load of other processes does not move it); a
bound reached is named in an ``inconclusive`` reason.

Package layout: :mod:`.forms` (exterior algebra on the jet space), :mod:`.span` (1-forms
over K, derived flag), :mod:`.integrals` (first integrals), :mod:`.operators` (operators
with form coefficients), :mod:`.variational` (P(F)), :mod:`.display`, :mod:`.search`
(unimodular M, moving frame), :mod:`.single` (one input, on values), :mod:`.values` (P(F) on values),
:mod:`.verdict` (the
verdict; ``check`` is the entry point the runner calls through :func:`flatcli.checks.get_check`).
"""
from __future__ import annotations

from ..certificate import certify_flat_output
from .verdict import TEST, analyse, check, plain_model
from .forms import Form, JetForms
from .integrals import first_integrals, integrate_closed
from .operators import FormOps
from .search import moving_frame_check, search_unimodular
from .span import derived_flag_limit, echelon, left_kernel, point_gradients, solve_in_span, span_rank
from .variational import Variational, variational_system

__all__ = ["TEST", "Form", "FormOps", "JetForms", "Variational", "analyse", "certify_flat_output", "check",
           "derived_flag_limit", "echelon", "first_integrals", "integrate_closed", "left_kernel",
           "moving_frame_check", "plain_model", "point_gradients", "search_unimodular", "solve_in_span",
           "span_rank", "variational_system"]
