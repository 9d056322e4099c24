"""Reduction test (Rathinam-Sluis 1995 §3; DESIGN §2.2).

For each candidate family h(t, x; λ) of p-1 outputs of a p-input system:

1. restrict the system to {h = Y(t)} (Y free functions of time whose jets are
   not coordinates) and complete it (:mod:`flatcli.kernel.restrict`): a
   codimension-2 system D_N = span{X, W} on the submanifold N;
2. run Theorem 9 on it in dual form, V^(0) = {W}, V^(k) = V^(k-1) + [X, V^(k-1)]:
   flat iff no level stalls before the full dimension and every V^(k) is
   involutive ({I^(k), dt} integrable);
3. keep the unknown constants λ and the model's symbolic parameters symbolic:
   every zero / rank decision is taken by the generic oracle (random values
   for everything), and where an obstruction does not vanish generically, its
   conditions are computed at random points of the coordinates and of the
   jets of Y with λ and the parameters kept as symbols (the obstruction must
   vanish identically in the coordinates and in the jets).  The polynomial
   conditions are solved (factorization and rational elimination), and every
   solution, and every pivot (a coefficient divided by, a minor assumed
   nonzero) that vanishes identically for special λ or parameter values, is a
   new case: it is substituted and the whole test is re-run on it.  Below the
   root, when a single unknown λ is left, its special values come from GF(p)
   samples instead (:func:`lambda_components`: rational reconstruction in λ,
   the gcd over coordinate points, its roots, the same at two random parameter
   values); the symbolic λ arithmetic of deep brackets is what made the 3D
   rigid body's cases take minutes.

Everything that is only evaluated at points (the restricted system, the brackets
of the flag) is built as an unevaluated, hash-consed expression DAG
(:class:`~flatcli.kernel.restrict.Differ`) and evaluated in GF(p) with one
persistent memo per point (:class:`DagOracle`); sympy's canonical form is
rebuilt only for what the report shows.  Deterministic bounds, each reported
where it stops a case: ``MAX_CASES`` nodes per family, the DAG size limits
``MAX_RESTRICTION_NODES`` / ``MAX_BRACKET_NODES``, ``MAX_QLAMBDA_TERM_PAIRS`` and
``MAX_QLAMBDA_REDUCTION_PAIRS`` on one operation on values with the unknowns symbolic (the
pairs of terms it multiplies, counted before it runs: :mod:`.points`), and relations among the
model's parameters are split on at the root only (the paper's cases, e.g.
k1 = 0 for the 3D rigid body of §4.2); below the root, once every λ is fixed,
the remaining conditions would only be parameter relations and are not searched.

Where a model's sin/cos have arguments that are not integer combinations of coordinates (a
rewritten model's sin(3·z4/2 − 1)), the family's symbolic points read them by their phase terms,
each exp(i·t/6) an independent rational point of the unit circle, as the GF(p) evaluator does
(:class:`~flatcli.checks.reduction.points.SymbolicPoint`).

The symbolic points and the GF(p) λ-sample points are kept per family
(:class:`~flatcli.checks.reduction.lam.PointStore`): a node's value depends on the node and the
point only, and the cases' DAGs share every node free of the unknowns a case substitutes.  The
last output's kernel is read in GF(p) where the fields have no exact value at rational points
(sin of a nonlinear argument, as in rewritten models), and its symbolic integration stops at the
named bound ``MAX_INTEGRATION_NODES`` (:mod:`.output`).

The result is a case tree per family.  A leaf whose restricted system is flat
gives the last output z (the first integral of {I^(n-1), dt}); it must not
depend on Y, and the full output set (h, z) is certified on the original
system.  A leaf whose restricted system is not flat is a real negative:
Rathinam-Sluis Prop. 16, those outputs are part of no flat output of any
order.

The package, one concept per module: :mod:`.verdict` (the entry and the family summary),
:mod:`.cases` (the case tree), :mod:`.conditions` (the solver of obstruction conditions),
:mod:`.flag` (Theorem 9's flag on the restricted system), :mod:`.output` (the last output and its
1-form), :mod:`.points` and :mod:`.lam` (values with λ symbolic, λ samples), :mod:`.show`
(display helpers); the evaluation memo per point is :mod:`flatcli.kernel.dag_oracle`.
"""
from .conditions import Solver
from .flag import theorem9_flag
from .lam import PointPool, RowSpace, sample_span
from .verdict import PROP16, THEOREM, check

__all__ = ["PROP16", "THEOREM", "PointPool", "RowSpace", "Solver", "check", "sample_span", "theorem9_flag"]
