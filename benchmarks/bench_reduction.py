"""Seconds of the reduction test (Rathinam-Sluis 1995 §3) on the worked examples.

usage: PYTHONPATH=. python benchmarks/bench_reduction.py [--repeat N] [--seed S] [--skip-slow] [MODEL.yaml ...]

Runs ``flatcli.checks.reduction.check`` (in process, after one warm-up import
of sympy) on example (4) of the paper (both forms), the pendulum of Lévine
§5.3, the coupled rigid bodies of §4.1, and the models/reduction_*.yaml files
(PVTOL, car with two trailers, crane, 3D rigid body of §4.2), and prints one
JSON object: per model the best wall-clock and CPU times over the repeats, the verdict,
the number of cases of the tree, and the target where the issue sets one
(targets apply to the default model list only; the 1-minute load average is
printed because the machine is shared and wall-clock times scale with it)
(example (4) under 0.5 s, coupled rigid bodies under 60 s; for reference, a
plain sympy derived-flag script with ``simplify`` took 11 s on example (4),
and one on the pendulum family did not finish in 10 minutes).  Exit 1 if a
target is missed.

Measured 2026-12-13, session 3 (seed 0, shared 2-core machine, 1-minute load 1-2;
``benchmarks/results/reduction.json``): example (4) implicit 0.03 s, explicit 0.04-0.05 s
(the plain-sympy script of :func:`plain_example4` 3.2-3.6 s in the same run: ratio 66x);
pendulum family 0.06 s; coupled rigid bodies 1.3 s; PVTOL 0.13 s; crane 0.20 s; car with
two trailers 1.7 s; 3D rigid body 111 s (every case with generic inertia
decided, Prop. 16 for generic k1, k2, k3; `--skip-slow` leaves it out).

Issue 15 item 1, 2026-12-17 (seed 0, same machine, other sessions running): 3D rigid body
before (c18501f) 108.0 s at 1-minute load 3.2 and 96.9 s at load 1.3, after 82.1 s at load 3.0
and 82.0 s at load 2.1 (``benchmarks/results/reduction.json``), the same 46 cases; the JSON of
``flatcli check MODEL --test reduction --format json --jobs 1`` is identical apart from
``seconds`` on the four models/reduction_*.yaml and the three rs95_*.yaml of the acceptance
suite.  What changed (the case tree, the DAGs and every value are the same): λ batches invert
by Montgomery's trick (a Fermat power per entry cost 19 µs), GF(p) sums/products/powers of the
DAGs read the id memo directly, DAG sums and products are built without sympy's constructor
cache, Differ.free is keyed by identity, Q(λ) points compute coordinate-only subtrees as plain
rationals and lift a sum's terms by one cached product of atoms.  cProfile of the check (under
load): 341 s before, 179 s after; what is left is the Q(λ) evaluation of the non-integrable
brackets at the case's points (46 %, the polynomial arithmetic of
:class:`~flatcli.checks.reduction.points.LazyFrac`), the GF(p) λ samples (16 %) and the DAGs of
the brackets (16 %): the issue's 20 s target is not reached.

Issue 15 item 1 / issue 12 item 6, 2026-12-17 later (seed 0, same machine, 1-minute load 5-10
from four other sessions: wall-clock times are 2-5x the CPU times).  3D rigid body before
(22e4c88) 248.0 s wall at load 6-8 (CLI ``--jobs 1``: 252.4 s wall, 79.7 CPU s, 3.2 GB), after
192.0 s wall at load 5-8 (CLI: 78.7 CPU s at load 10, 3.2 GB): the same 46 cases and the same
report; the CPU time is unchanged within the noise, the issue's 20 s target is still not
reached.  What changed for it: λ batches memoize every node (λ-free scalars too) and read the
memo before the free symbols; Q(λ) products start from their first factor; the symbolic and
GF(p) sample points are kept per family (:class:`~flatcli.checks.reduction.lam.PointStore`).
cProfile of the rigid body at load 6: :meth:`SymbolicPoint._ev_assoc` 47 % (the Q(λ) values of
the non-integrable brackets, mostly the pre-checks at fixed parameter values with 2-3 unknowns:
77 of 176 s in five spans of 5-18 polynomials at 7-16 points), Differ's brackets 17 %, λ batches
16 %, GF(p) DAG evaluation 8 %.  Small models unchanged (example (4) 0.13-0.16 s, coupled rigid
bodies 3.5 s, car with two trailers 4.2 s at load 5-8).  Rewritten models (issue 12 item 6): the
car with two trailers after flatcli.rewrite seed 0 went past a 90 s deadline in all three variants
(the last output's kernel in 60-digit floats over 10^4-node DAGs, and its symbolic integration);
now 1.4 CPU s (rw0), 4.2 CPU s (rw0-feedback), 1.6 CPU s (rw0-state), each ``inconclusive`` with
the named bound ``MAX_INTEGRATION_NODES`` (the kernel in GF(p), the pivot minors of one unknown
from GF(p) λ samples).

Issue 15 item 1, 2026-12-17, third session (seed 0; 1-minute load 7-10 from five other sessions, so
wall-clock times are about 3x the CPU times; CPU seconds are compared).  3D rigid body, CLI
``--jobs 1``: before (c19b0a1) 78.5 CPU s, 3.2 GB peak (load 2-5); after (bfd665c) 55.4 CPU s at
load 7 (53.7 with PYTHONHASHSEED=1), 3.2 GB; the JSON of the seven reduction models is the same
bytes (both hash seeds).  What the time went to: the cyclic garbage collector.  The case tree
keeps 16 M container objects alive (per symbolic point the LazyFrac value of every node: 1.5 M
values at 119 points, the bulk of the 3.2 GB; 2.9 M GF(p) node values of the oracle; Differ's
2.4 M cache entries), and every full collection re-traversed them: 21 of 81 CPU s in 24 full
collections, which freed 190 000 objects in all.  Now the collector is paused while a family's
tree is explored (:mod:`flatcli.checks.reduction.collector`; reference counting frees
everything acyclic), the recursive closures of ``Differ.xreplace`` / ``evaluated`` no longer
leave reference cycles that held their memo and the Differ, and the family's caches are
released before the collector resumes.  ``cpu_seconds`` is now recorded next to ``seconds``.
Then (d), the memory: a case's symbolic points are dropped once the case is decided
(:meth:`~flatcli.checks.reduction.lam.PointStore.forget`; its sub-cases have fewer unknowns, so
other points): peak 3.2 -> 2.1 GB (CLI ``--jobs 1``: 56.5 CPU s, 2.15 GB at load 6-7; in process
54.7 CPU s, 2.1 GB: no time lost), the same report bytes.
The 20 s target is not reached: cProfile after (148 CPU s profiled, load 7) still has the Q(λ)
values of the non-integrable brackets at 42 % (the pre-checks at fixed parameter values: the
three largest, 18, 18 and 9 polynomials at 10-11 points of a 41 139-node DAG, 0.45 s per point,
23 s in all, each pruned by the solver), Differ's brackets 16 %, λ batches 15 %, the restriction
13 %.  Measured against idea (a): the largest pre-check's residual numerators have bidegree (6, 6)
over denominators of bidegree (6, 2), and its echelon basis has coefficients up to 101/57 bits
(numerator/denominator), so dense GF(p) interpolation needs about 190 λ pairs per coordinate
point and, for Wang's reconstruction (|n|, d < sqrt(M/2)), four primes of 61 bits: with
:class:`~flatcli.checks.reduction.points.LambdaBatch` at about 0.1 µs per node and value that is
more than the exact Q(λ) point costs.

Issue 15 item 1, 2026-12-18, fourth session (seed 0; 1-minute load 4-9 from other sessions; CPU
seconds are user + sys).  The collector's pause is back (:mod:`flatcli.checks.reduction.collector`),
safe at the soft deadline.  Why 695f14c had removed it, measured on the rigid body at ``--timeout 5``
forked from a process holding 3 M objects (as in a larger pytest process): the soft deadline fired,
but unwinding took 0.4-0.9 s of the 1 s margin -- the collector re-enabled over the million objects
allocated during the pause, then the exception's frames freeing the caches one by one (1.3 s wall
at a 40 s deadline) -- and the Q(λ) and λ-batch evaluations had no safe point (a 40 s deadline was
met at 52 s).  Now on an exception the family's caches are parked until the next block and the
block's objects frozen (``gc.freeze``) before the collector resumes (deadline -> result sent: 1 ms);
a decided case also drops its frame's references to its points (they outlived
``PointStore.forget``); ``SymbolicPoint._ev``, ``LambdaBatch.vec`` and :func:`sample_span` are safe
points; the restriction's "cannot solve" messages (up to 150 000 characters in the report) print
their DAG node by node (``restrict.dag_sstr``, sympy's text); a Q(λ) point shares one zero value
(a fresh ``ring.zero`` per sum was 9 % of the pre-checks) and computes its coordinate-only subtrees
in QQ's rationals, not ``fractions.Fraction`` (no conversion per product's ground factor; the spans
20.4 -> 17.2 CPU s at load 2).  3D rigid body, CLI ``--jobs 1`` (``/usr/bin/time -v``), both at
load 1.0-1.2: before (e280c66) 68.2 user + 7.8 sys = 76.0 CPU s, 76.0 s wall, peak 2.14 GB; after
(c62b624) 46.0 + 6.7 = 52.8 CPU s, 52.8 s wall, 1.81 GB (PYTHONHASHSEED=1: 45.2 + 6.9 at load 1.4;
at load 3.8 before: 84.5 CPU s, 131 s wall).  In process (this benchmark,
``benchmarks/results/reduction.json``): before 74.7 CPU s, 97.1 s wall at load 3.3-4.2; after
48.5 CPU s, 48.5 s wall at load 1.0 (51.7 CPU s at load 3.4-3.7 at fc1f0e0).  The JSON of the seven
reduction models is identical (``benchmarks/compare_reports.py``, both hash seeds).
Small models unchanged (car with two trailers 4.1 CPU s in the CLI; its rewrites,
``bench_invariance.py --only reduction_car_2_trailers --tests reduction --seeds 0,1``: at most 4.0 s,
none over 10 s).  ``tests/test_batch.py`` passes whole, and inside one process with
tests/test_reduction*.py, test_unipoly, test_bounds, test_deadline (load 9-10).  The CLI at
``--timeout 20`` and ``--timeout 35``: before, the rigid body ended ``timeout`` (killed: the soft
deadline fell inside a Q(λ) span); now ``inconclusive`` at its safe point, the phase named (load
3.4-4.4; at ``--timeout 12`` both).  The 20 s target is
not reached.  What is left (probe of :func:`sample_span`, load 5.5): 20.5 CPU s in the spans, 17.1 of
them in the pre-checks at fixed parameter values (the five largest: 5-18 polynomials in 2-3 unknowns
at 7-11 points, 2.8-5.1 s each; in their profile Fraction arithmetic of the coordinate-only subtrees
14 %, PolyElement sums 12 %); then Differ's brackets, the λ batches and the restriction.  A GF(p)
decision of the pre-checks was not landed: the solver is not monotone in its input span (it factors
the lowest polynomial first, so a partial span can end "unsolved" where the full one is
inconsistent), and ``LazyFrac.numer`` strips the denominator atoms met on the evaluation path, so
neither an early stop nor an interpolated span is guaranteed to give the same pruning decisions; the
one safe early stop (a nonzero constant in the span) occurs in none of the rigid body's pre-check spans.

Issue 15 item 1 / issue 20, 2026-12-18, fifth session (seed 0; 1-minute load 3.4-4.1 from other
sessions; CPU seconds are user + sys of ``flatcli check MODEL --test reduction --jobs 1``,
``/usr/bin/time``, before and after run alternately, base/new/new/base).  3D rigid body: before
(fd2681d) 59.6 and 56.3 CPU s (97.7 and 104.8 s wall), 1.81 GB; after 56.2 and 54.4 CPU s (99.1 and
92.7 s wall), 1.81 GB: about 2 CPU s (4 %) less, within the noise of the shared machine; in process
(this benchmark, ``benchmarks/results/reduction.json``) 49.7 CPU s, 72.6 s wall at load 3.0-3.3 (the
fourth session: 48.5 CPU s at load 1.0, 51.7 at load 3.4-3.7), the same 46 cases; the 20 s target is
not reached.  The JSON of the seven reduction models is identical
(``benchmarks/compare_reports.py``, PYTHONHASHSEED 0 and 1; the same bytes across hash seeds).
What changed for it: a pre-check span (at random parameter values) stops as soon as the solver proves
the partial span inconsistent (:func:`~flatcli.checks.reduction.lam.sample_span`, ``inconsistent``):
exact, since more points only add polynomials, so the full span has no solution either; it is asked
only while the span's lowest polynomial has total degree <= 2 (at degree 3-4 the solver factored
partial spans for 2-20 s each: measured, every proof on the rigid body ends at degree 0 or 2).  Probe
of where the time goes now (load 4.5): the spans 20.6 CPU s (the five pre-checks of 2-3 unknowns:
1.2, 1.5, 3.1, 3.5, 3.8 s, against 1.3, 2.4, 3.7, 3.9, 4.1 before; 1.37 M of their 1.53 M node values
depend on λ, so the coordinate-only rationals are not the cost), Theorem 9's brackets and their GF(p)
ranks 15.5 s, the λ batches 12.0 s (46 calls, every one with 19 λ values: the 16-point reconstruction
always suffices, so a degree bound would not shorten them; four calls of 1.3-1.5 s are the first
GF(p) walk of the λ-free DAG at a new coordinate point), the restriction 5.5 s, and 7.5 s of system
time (2 M minor page faults: the memos' dict tables reallocated as they grow).  Not done: a canonical
numerator for ``LazyFrac.numer``: the residual spans go through ``SymbolicPoint.fe`` (sympy's
fraction field, reduced numerators), so only the restriction's pivot spans read the path-dependent
numerator; the GF(p)-first pre-check still needs the exact solver's decision on its span.
Bounds (issue 20, :mod:`flatcli.checks.reduction.points`): ``MAX_QLAMBDA_TERM_PAIRS`` = 100 000 pairs
of terms per Q(λ) product, lift, power or factorization and ``MAX_QLAMBDA_REDUCTION_PAIRS`` = 8 M per
reduction of a fraction (sympy's gcd), counted before the operation; the seven models reach at most
270 and 930 (3D rigid body), the acceptance models at most 70 and 288, the 2D crane's flat automatic
family 1 365 and 105 840.  The coupled rigid bodies without candidates (``--auto-candidates``) now end
their body-1 families ``inconclusive`` naming the first bound at a product of 136 896 pairs, about 11
CPU s each (was: both killed at the job's timeout, inside a product of 969 000 pairs of 100-bit
rational coefficients in eight unknowns); mech_crane_2d's automatic families give the verdicts of
``auto_outputs.json`` (its two families killed at 60 s remain: not looked at).

Issue 15 item 1, 2026-12-18, sixth session (seed 0; 1-minute load 5-10 from other sessions, so CPU
seconds are noisy by +-10 %).  Theorem 9's involutivity brackets [W_i, W_k] take W_i(W_k^c) by
forward mode (:meth:`~flatcli.kernel.restrict.Differ.lie`: one pass over the DAG per field instead of
one partial derivative per coordinate; W_k(W_i^c) stays coordinate-wise: with the large W_k injected
at the leaves of W_i's DAG, its Q(λ) values cost more), and the λ samples reconstruct from 8 values
first (``FIRST_LAMBDA_VALUES``; every reconstruction of the rigid body has deg N + deg D <= 9).  3D
rigid body in process (probe of the components, cumulative CPU s): brackets and GF(p) ranks
20.0 -> 12.3, λ samples 15.5 -> 10.7, Q(λ) spans 30 -> 31 (unchanged), total 75 -> 62 (before at load
3, after at load 5-8); CLI ``--jobs 1`` alternated at load 7-10: before 78.8, 93.1 CPU s, after 82.2,
84.0: the gain is within the noise there; the 20 s target is not reached.  The reports are identical
(compare_reports: rigid body, crane, PVTOL, car with two trailers, rs95_*, l11_pendulum).  Measured
against: both bracket terms by ``lie`` (spans 30 -> 46 s), W_k = [X, W_(k-1)] by ``lie`` (spans -> 49 s;
it also changes the fields' DAGs that the flat leaves integrate), building both forms (brackets
27.7 s).  A cost: where the flag goes on past level k, the coordinate-wise partials of W_k are
built anyway for W_(k+1) and shared by the brackets, so ``lie`` adds nodes: the car with two trailers
rewritten (seed 1, state map) 1.7 -> 2.4 s in its flag (same report).  What is left is the Q(λ)
evaluation of the spans (about half the time): each point adds about one dimension to the span
(the 3-unknown pre-check: 9 dimensions at 11 points, 0.5 s each), so fewer points cannot give the same
span, and the GF(p)-first decisions of the earlier sessions still need the exact solver's input.
This benchmark at 14fed56, load 10.7: every model 1.5-2x its CPU seconds in
``benchmarks/results/reduction.json`` (untouched ones too: l11_pendulum 0.081 -> 0.161), the rigid
body 71.99 (1.45x), the same cases and verdicts; the results file is not rewritten at that load.

Issue 15 item 1, 2026-12-18, session 14 (seed 0).  gmpy2 as sympy's ground types (C mpz/mpq under
every Q(λ) polynomial): 3D rigid body, CLI ``--jobs 1``, idle, 56.5 -> 45.1 user CPU s, the same
report.  The λ batches of one case are shared by its pivot minors and residuals
(``PointStore.lambda_batch``: 213 000 of 1.3 M λ-dependent node evaluations were repeats) and a Q(λ)
sum accumulates its numerator in place (``lazy_sum``): side by side with the commit before, both
processes at once, twice: 56.0 / 54.1 against 58.2 / 56.0 user s.  Reports identical.  The system
time (6-12 s of a 50-60 s run, 1.5 M minor page faults) is not the memos: it is CPython 3.11's frame
stack, which maps a new 16 KiB chunk whenever a recursion crosses a chunk boundary and unmaps it on
return (strace: 414 000 mmap + 414 000 munmap of 16 KiB from ``_PyThreadState_BumpFramePointerSlow``);
the recursive walks (SymbolicPoint._ev, LambdaBatch.vec, evaluate_dag_mod, Differ) cross them all
the time.  Iterative walks (explicit stacks, the same post-order) cut it to 126 000 and the system
time to 2.5-4.8 s, but cost 7-11 s more user time (measured side by side) and were not kept.  Tried
and not kept either: the pre-checks' unit-ideal test in GF(p) with λ symbolic (values as fractions
with unfactored denominators, residuals as bordered minors by Bareiss): the multiples of the
numerators come out of degree 22 with 530 terms where the reduced ones have degree 3-4 and 2-4
terms, and a Gröbner basis of those in sympy does not end; a canonical multiple needs a GF(p)
multivariate gcd.  The 20 s target is not reached (45-51 s).

Session 15 (2026-12-18, seed 0; the machine ~20 % slower than the day before: the same commit's rigid
body 57 CPU s where it had been 45-51).  The frame-stack chunks again: a recursion that passes through
a comprehension or a generator pushes two frames per level of the DAG, so it crosses chunk
boundaries twice as often; the walks now recurse through one frame per level (loops in
Differ.free/xreplace/_diff/_lie_go, ore_diff, dag_xreplace; SymbolicPoint._ev combines a sum or
product apart from its recursion): strace on the rigid body 414 000 -> 145 000 mmap (and as many
munmap).  The oracle's three points in one walk (``evaluate_dag_mod3``), λ-dependence in
``LambdaBatch.vec`` read off the arguments' values instead of a free-symbol set per node, memo
first in ``_lie_go``.  Side by side with 7767b60, both processes at once (load 2-3 from a helper):
the rigid body 59.1 user + 6.9 sys -> 48.9 + 3.8 CPU s; the reduction test over models/ (``--jobs
1``) 72.3 + 13.9 -> 57.3 + 6.1.  Reports identical (models/, and the invariance bench's reduction
rewrites of the car with two trailers, the crane and PVTOL: 7/18 kept as in session 13, none over
10 s).  Tried and not kept: a GF(p) Gröbner test of the pre-check spans for the unit ideal (the
rigid body's spans are never the unit ideal: the pre-check's "no solution" comes from the real and
admissibility conditions of the solver); a cheaper CPU-time clock in the Smith test's WorkBudget
(py-spy put 12 % there; side by side it saved nothing: the samples were the profiler's artefact).

Session 16 (2026-12-18, seed 0).  The unit-ideal idea of session 15 again, with the excluded factors:
the pre-check's "no solution" holds off the pivots' zero sets, and {f = 0, g != 0} is empty iff
1 in <f, 1 - t*g> (Rabinowitsch); where it is not, the solver reads the saturation's basis (the
elimination ideal of that system, block order t first), far smaller than the raw span
(``checks/reduction/saturation.py``; a basis over Q, tried only where the same computation in GF(p),
with counted pairs and terms, predicts a proof: the span's coefficients have 100-550 digits and an
unpredicted basis over Q cost up to 18 s).  The rigid body's '{I^(3), dt} integrable' pre-checks end
after 4 points instead of 11 (k1 = 0, k2 = k3: the saturation is <lam2^2 + lam3^2>, no real zero
with lam2 != 0) and after 1 instead of 8 (the unit ideal); the pivot minors' pre-checks are
consistent and unchanged.  Side by side with faed445 (both at once, loaded by two helpers): 36.9 ->
32.4 CPU s; in the idle first command (--jobs 2, two runs each, alternated) the rigid body's job
36.6 / 35.7 -> 31.4 / 31.0 s.  Reports identical (models/ --test reduction; the invariance bench's
reduction rewrites 7/18 -> 9/18 kept, the gain from the last output's ansatz, checks/reduction/output.py).
What is left of the rigid body (py-spy): the λ batches in GF(p) 25 %, the Q(λ) values 16 %, the
involutivity brackets' DAGs 15 %, the restriction 13 %, the oracle's ranks 10 %, the saturation 5 %.

Session 17 (2026-12-18, seed 0; 1-minute load 1.3-3 from other helpers).  Rigid body, alternated with
the session's start daf3570 (a worktree, run from its own directory): in process 39.7 / 35.8 / 39.0
-> 34.9 / 30.3 / 30.8 CPU s; CLI ``--jobs 1`` (user + sys) 40.5 / 39.8 / 37.8 -> 33.8 / 35.5 / 33.5.
The JSON of the seven reduction models (models/reduction_*.yaml, the acceptance's rs95_*) is the
same bytes.  What changed: Theorem 9's involutivity check builds [W_(k-1), W_k] only (Jacobi: every
other [W_i, W_k] is in V^(k) once V^(k-1) is involutive; 75 -> 38 brackets); substitutions into
DAGs that are only evaluated keep integer powers unevaluated (sympy's Pow of a sum asked its
assumptions); a λ reconstruction starts with the number of values its kind of condition needed last
(the residuals need 16: one GF(p) walk instead of two); the roots of a one-unknown condition are read
at one random value of the parameters (the check at random values of everything rejects a moving
root); a pivot minor's pre-check at random parameter values reads the fully symbolic points with the
parameters substituted, so the exact span after it reuses them.  Not reached: the issue's 20 s.
Left (py-spy): λ batches 20 %, Q(λ) values of the residuals and minors 28 %, the brackets' DAGs 13 %,
the oracle's ranks 8 %, the restriction 14 %, the saturation 5 %.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.join(HERE, "..")
ACCEPTANCE = os.path.join(ROOT, "..", "shared", "acceptance")

MODELS = [
    (os.path.join(ACCEPTANCE, "rs95_example4_implicit.yaml"), 0.5),
    (os.path.join(ACCEPTANCE, "rs95_example4_explicit.yaml"), 0.5),
    (os.path.join(ACCEPTANCE, "l11_pendulum.yaml"), None),
    (os.path.join(ACCEPTANCE, "rs95_coupled_rigid_bodies.yaml"), 60.0),
    (os.path.join(ROOT, "models", "reduction_pvtol.yaml"), None),
    (os.path.join(ROOT, "models", "reduction_crane.yaml"), None),
    (os.path.join(ROOT, "models", "reduction_car_2_trailers.yaml"), None),
    (os.path.join(ROOT, "models", "reduction_rigid_body_3d.yaml"), None),
]
SLOW = {"reduction_rigid_body_3d"}


def plain_example4(jets: int = 6) -> float:
    """Seconds of a plain-sympy script for example (4) (what the issue's 11 s refers to): the
    restriction x1 = Y + lam*x4 written by hand, the drift X = d/dt + f + sum Y_{k+1} d/dY_k
    over (t, x, jets of Y), W = d/du-direction, lam symbolic; V^(k) = span{W, ad_X W, ...}
    with symbolic brackets and ``simplify``, ranks and involutivity over the states with
    ``rank(simplify=True)`` (Theorem 9, the same question the reduction test answers)."""
    import sympy as sp

    x2, x3, x4, u2, lam, t = sp.symbols("x2 x3 x4 u2 lam t")
    Y = sp.symbols(f"Y0:{jets + 1}")
    x1, u1 = Y[0] + lam * x4, Y[1] + lam * u2
    xs = (x2, x3, x4)
    coords = sp.Matrix((t,) + xs + (u2,) + Y[:-1])
    X = sp.Matrix([1, (x2 * u1 - x3) / x1, x4 / x1, u2, 0] + list(Y[1:]))     # u2 a state, u2' = v
    W = sp.Matrix([0, 0, 0, 0, 1] + [0] * jets)

    def bracket(A, B):
        return sp.simplify(B.jacobian(coords) * A - A.jacobian(coords) * B)

    def rank(vs):
        return sp.Matrix.hstack(*vs)[1:5, :].rank(simplify=True)
    t0 = time.perf_counter()
    V = [W]
    while len(V) < 4:
        V.append(bracket(X, V[-1]))
        if rank(V) < len(V):
            break
        for i in range(len(V)):
            for j in range(i + 1, len(V)):
                rank(V + [bracket(V[i], V[j])])
    return time.perf_counter() - t0


def _cases(node) -> int:
    return 1 + sum(_cases(c) for c in node.get("cases", []))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=1)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--skip-slow", action="store_true", help="leave out the 3D rigid body (minutes)")
    ap.add_argument("models", nargs="*")
    a = ap.parse_args(argv)
    sys.path.insert(0, ROOT)
    from flatcli.checks.options import CheckOptions
    from flatcli.checks.reduction import check
    from flatcli.loader import load_model

    todo = [(p, None) for p in a.models] if a.models else MODELS
    options = CheckOptions(seed=a.seed)
    out = {}
    ok = True
    for path, target in todo:
        if not os.path.exists(path):
            continue
        model = load_model(path)
        if a.skip_slow and model.name in SLOW:
            continue
        model = model.substitute(model.default_point())
        best = cpu = None
        result = None
        for _ in range(max(1, a.repeat)):
            t0, c0 = time.perf_counter(), time.process_time()
            result = check(model, options)
            dt, dc = time.perf_counter() - t0, time.process_time() - c0
            best = dt if best is None else min(best, dt)
            cpu = dc if cpu is None else min(cpu, dc)
        fams = result.evidence.get("families", {})
        entry = {"seconds": round(best, 3), "cpu_seconds": round(cpu, 3), "verdict": result.verdict,
                 "families": {k: v["verdict"] for k, v in sorted(fams.items())},
                 "cases": sum(_cases(f["cases"][0]) for f in fams.values())}
        if target is not None:
            entry["target_seconds"] = target
            entry["within_target"] = best < target
            ok = ok and best < target
        out[model.name] = entry
    if not a.models and "rs95_example4_explicit" in out:
        sys.path.insert(0, HERE)
        base = plain_example4()
        out["rs95_example4_explicit"]["plain_sympy_seconds"] = round(base, 3)
        out["rs95_example4_explicit"]["ratio_to_plain"] = round(base / out["rs95_example4_explicit"]["seconds"], 1)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else None
    print(json.dumps({"models": out, "seed": a.seed, "load_average_1min": load}, indent=2, sort_keys=True))
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
