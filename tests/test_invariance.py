"""Invariance under changes of coordinates and static feedback (DESIGN §2.6).

(a) Properties of the generator :mod:`flatcli.rewrite` (hypothesis): ψ^{-1}∘ψ and ψ∘ψ^{-1}
    are the identity exactly, ψ' has a nonzero constant determinant, the feedback is
    invertible, the rewritten vector field is the pushed-forward one at random rational
    points, and a rewritten model survives its model file.
(b) A metamorphic sample: models (bundled and ``tests/invariance_cores.py``) that the checks
    decide quickly today, rewritten with several seeds; the combined verdict must not
    change.  A contradiction (flat vs not_flat between original and rewrite, or a verdict
    against the known one) always fails; a verdict lost after rewriting (undecided where the
    original is decided) is listed in ``LOST`` and marked xfail (strict=False), so that the
    work on invariance shows up as XPASS.  The full run is ``benchmarks/bench_invariance.py``.
"""
from __future__ import annotations

import os
import random
import tempfile
import sys
from dataclasses import replace
from fractions import Fraction
from functools import lru_cache
from pathlib import Path

import pytest
import sympy
from hypothesis import HealthCheck, assume, example, given, settings
from hypothesis import strategies as st

from flatcli.checks.combined import combine
from flatcli.checks.options import CheckOptions
from flatcli.loader import load_model
from flatcli.model import Parameter, jet_symbol
from flatcli.rewrite import explicit_model, make_transformation, rewrite_model, write_model
from flatcli.merge import collect
from flatcli.runner import Limits, build_jobs, run_job

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from invariance_cores import CORES  # noqa: E402  (tests/ is not a package)

ROOT = Path(__file__).resolve().parents[1]
MODELS = ROOT / "models"
KINDS = {"both": (True, True), "state": (True, False), "feedback": (False, True)}

#: models of the property tests: every explicit bundled model and every core
PROPERTY_MODELS = sorted(p.stem for p in MODELS.glob("*.yaml") if load_model(str(p)).is_explicit) + sorted(CORES)


@lru_cache(maxsize=None)
def model(name: str):
    if name in CORES:
        return CORES[name]()
    return load_model(str(MODELS / f"{name}.yaml"))


@lru_cache(maxsize=None)
def transformation(name: str, seed: int, kind: str):
    return make_transformation(model(name), seed, *KINDS[kind])


@lru_cache(maxsize=None)
def rewritten(name: str, seed: int, kind: str):
    return rewrite_model(model(name), seed, *KINDS[kind])


PROPS = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
names = st.sampled_from(PROPERTY_MODELS)
seeds = st.integers(min_value=0, max_value=10 ** 6)
kinds = st.sampled_from(sorted(KINDS))
rationals = st.fractions(min_value=-2, max_value=2, max_denominator=7)


# -- (a) the generator -----------------------------------------------------------------

@PROPS
@given(names, seeds)
def test_inverse_of_the_state_map_is_exact(name, seed):
    t = transformation(name, seed, "both")
    assert set(t.new_states).isdisjoint(t.states)
    for x, back in zip(t.states, t.psi_inverse):
        assert back.xreplace(t.z_of_x) == x           # ψ^{-1}(ψ(x)) = x, no simplification
    for z, forward in zip(t.new_states, t.psi):
        assert sympy.sympify(forward).xreplace(t.to_old) == z   # ψ(ψ^{-1}(z)) = z


@settings(max_examples=25, deadline=None)
@given(names, seeds)
def test_jacobian_of_the_state_map_has_constant_nonzero_determinant(name, seed):
    t = transformation(name, seed, "both")
    jac = sympy.Matrix(t.psi).jacobian(sympy.Matrix(t.states))
    det = sympy.expand(jac.det(method="berkowitz"))
    assert det.is_number and det != 0


@PROPS
@given(names, seeds)
def test_feedback_is_invertible(name, seed):
    t = transformation(name, seed, "both")
    beta = sympy.Matrix(t.beta)
    m = beta.rows
    assert beta.is_upper or beta.is_lower
    assert all(beta[i, i].is_Rational and beta[i, i] != 0 for i in range(m))
    assert sympy.expand(beta.det()) != 0 and sympy.expand(beta.det()).is_number
    back = [sympy.expand(e.xreplace(t.input_map())) for e in t.inverse_feedback()]
    assert back == list(t.new_inputs)               # v = β^{-1}(u - α) undoes u = α + β v


def _parameter_values(m, rng):
    """Values for every parameter: the file's, else a random positive rational."""
    values = {p.symbol: p.value for p in m.parameters if p.value is not None}
    for p in m.parameters:
        values.setdefault(p.symbol, sympy.Rational(rng.randint(1, 9), rng.randint(1, 4)))
    return values


def _close(a, b) -> bool:
    d = sympy.sympify(a - b)
    if d == 0:
        return True
    value = sympy.N(d, 60)
    return value.is_number and abs(value) < sympy.Float("1e-40", 60)


def _finite(values) -> bool:
    return all(sympy.N(v, 30).is_finite for v in values)


@PROPS
@given(names, seeds, kinds, st.data())
def test_rewritten_vector_field_is_the_pushed_forward_one(name, seed, kind, data):
    m, t, r = model(name), transformation(name, seed, kind), rewritten(name, seed, kind)
    params = _parameter_values(m, random.Random(seed))
    xs = {x: sympy.Rational(data.draw(rationals)) for x in t.states}
    vs = {v: sympy.Rational(data.draw(rationals)) for v in t.new_inputs}
    us = {u: e.xreplace(xs).xreplace(vs) for u, e in t.input_map().items()}       # u = α + β v at x*
    jac = sympy.Matrix(t.psi).jacobian(sympy.Matrix(t.states)).xreplace(xs)
    f = sympy.Matrix([e.xreplace(params).xreplace(xs).xreplace(us) for e in m.equations])
    pushed = list(jac * f)
    assume(_finite(pushed))
    zs = {z: sympy.sympify(e).xreplace(xs) for z, e in zip(t.new_states, t.psi)}   # z* = ψ(x*)
    here = [e.xreplace(params).xreplace(zs).xreplace(vs) for e in r.equations]
    assert all(_close(a, b) for a, b in zip(here, pushed)), (name, seed, kind)


@PROPS
@given(names, seeds, st.data())
def test_flat_outputs_and_candidates_are_the_same_functions(name, seed, data):
    m, t, r = model(name), transformation(name, seed, "both"), rewritten(name, seed, "both")
    params = _parameter_values(m, random.Random(seed))
    xs = {x: sympy.Rational(data.draw(rationals)) for x in t.states}
    vs = {v: sympy.Rational(data.draw(rationals)) for v in t.new_inputs}
    us = {u: e.xreplace(xs).xreplace(vs) for u, e in t.input_map().items()}
    zs = {z: sympy.sympify(e).xreplace(xs) for z, e in zip(t.new_states, t.psi)}
    pairs = list(zip(m.expect.flat_output or (), r.expect.flat_output or ()))
    pairs += [pair for c, d in zip(m.candidates, r.candidates) for pair in zip(c.outputs, d.outputs)]
    unknowns = {u: sympy.Rational(7, 3) for c in m.candidates for u in c.unknowns}
    for old, new in pairs:
        a = old.xreplace(params).xreplace(unknowns).xreplace(xs).xreplace(us)
        assume(_finite([a]))
        b = new.xreplace(params).xreplace(unknowns).xreplace(zs).xreplace(vs)
        assert _close(a, b), (name, seed, old, new)


@settings(max_examples=30, deadline=None)
@given(names, seeds, kinds)
@example("mi_two_link_arm", 374276, "both")     # printing regrouped a product's sign (once)
def test_model_file_reads_back_as_the_same_model(name, seed, kind):
    r = rewritten(name, seed, kind)
    with tempfile.TemporaryDirectory() as folder:
        back = load_model(write_model(r, os.path.join(folder, "m.yaml")))
    assert back.sha256 == r.sha256
    assert replace(back, path=r.path) == r


@settings(max_examples=20, deadline=None)
@given(names, seeds, kinds)
def test_deterministic_and_leaves_the_global_random_state_alone(name, seed, kind):
    state = random.getstate()
    a = rewrite_model(model(name), seed, *KINDS[kind])
    assert random.getstate() == state
    assert a == rewrite_model(model(name), seed, *KINDS[kind])


def test_kinds_names_and_carried_fields():
    m = model("si_flexible_joint")
    both, state, feedback = (rewritten(m.name, 3, k) for k in ("both", "state", "feedback"))
    assert (both.name, state.name, feedback.name) == (
        "si_flexible_joint.rw3", "si_flexible_joint.rw3-state", "si_flexible_joint.rw3-feedback")
    assert both.path.endswith("si_flexible_joint.rw3.yaml")
    assert [s.name for s in both.states] == ["z1", "z2", "z3", "z4"] and [s.name for s in both.inputs] == ["v1"]
    assert state.inputs == m.inputs and feedback.states == m.states
    for r in (both, state, feedback):
        assert r.parameters == m.parameters and r.sweep == m.sweep
        assert r.expect.flat == m.expect.flat and r.expect.tests == m.expect.tests
        assert r.expect.when == m.expect.when
    assert len({both.sha256, state.sha256, feedback.sha256, m.sha256}) == 4
    assert rewritten(m.name, 4, "both").equations != both.equations


def test_symbols_match_the_loader():
    """New symbols carry exactly the assumptions of the loader's (real=True)."""
    r = rewritten("mi_unicycle", 0, "both")
    loaded = load_model(str(MODELS / "mi_unicycle.yaml"))
    assert all(s.assumptions0 == loaded.states[0].assumptions0 for s in r.states + r.inputs)


def test_new_names_avoid_parameters_and_unknowns():
    x1, x2, u = sympy.symbols("x1 x2 u", real=True)
    z1 = sympy.Symbol("z1", real=True)
    m = explicit_model("clash", (x1, x2), (u,), (x2 + z1, u), flat=True, flat_output=(x1,),
                       parameters=(Parameter("z1", z1, sympy.Integer(2)),))
    r = rewrite_model(m, 0)
    assert [s.name for s in r.states] == ["zz1", "zz2"]
    assert [s.name for s in r.inputs] == ["v1"]
    assert z1 in set().union(*(e.free_symbols for e in r.equations))     # still the parameter


def test_an_implicit_model_gets_the_state_map_only_and_feedback_alone_is_refused():
    m = load_model(str(MODELS / "si_second_order_example.yaml"))
    r = rewrite_model(m, 0)
    assert r.name == "si_second_order_example.rw0-state" and not r.is_explicit
    assert [q.name for q in r.variables] == ["z1", "z2"] and not r.inputs
    with pytest.raises(ValueError):
        rewrite_model(m, 0, state_map=False)
    with pytest.raises(ValueError):
        rewrite_model(model("mi_unicycle"), 0, state_map=False, feedback=False)


def _total_derivative(expr, variables, order):
    return sum((sympy.diff(expr, jet_symbol(q, k)) * jet_symbol(q, k + 1)
                for q in variables for k in range(order + 1)), sympy.Integer(0))


@settings(max_examples=3, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10 ** 6))
def test_implicit_jets_pulled_back_and_pushed_forward_are_the_identity(seed):
    # q^(k) = D^k ψ^{-1}(z) composed with z^(k) = D^k ψ(q) is q^(k), at random rational jets
    m = load_model(str(MODELS / "r92_double_inverted_pendulum_sweep.yaml"))
    t = make_transformation(m, seed)
    back = t.jet_pull_back(2)
    forward, order = {}, 2
    for z, psi in zip(t.new_states, t.psi):
        for k in range(order + 1):
            forward[jet_symbol(z, k)] = psi
            psi = _total_derivative(psi, t.states, k)
    rng = random.Random(seed)
    jets = {jet_symbol(q, k): sympy.Rational(rng.randint(-9, 9), rng.randint(1, 5))
            for q in t.states for k in range(order + 2)}
    z_jets = {z: sympy.N(e.xreplace(jets), 40) for z, e in forward.items()}
    for q in t.states:
        for k in range(order + 1):
            composed = back[jet_symbol(q, k)].xreplace(z_jets)
            assert abs(sympy.N(composed - jets[jet_symbol(q, k)], 30)) < 1e-20


def test_a_rewritten_implicit_model_survives_its_model_file(tmp_path):
    m = load_model(str(MODELS / "r92_double_inverted_pendulum_sweep.yaml"))
    r = rewrite_model(m, 1)
    back = load_model(write_model(r, str(tmp_path / "m.yaml")))
    assert back.variables == r.variables and back.implicit == r.implicit and back.sha256 == r.sha256
    assert len(back.implicit) == len(m.implicit)


# -- (b) metamorphic sample ------------------------------------------------------------------

TIMEOUT = 8.0      # seconds per job; the sample below takes well under 1 s per job today
OPTIONS = CheckOptions()

#: (model, tests run, seeds, grid points[, kinds]): decided quickly today.  The first seed
#: is run with each kind (state map and feedback, state map only, feedback only) or the
#: kinds given, the others with both; the tests are those that decide the model today (the others cost
#: time and cannot change the combined verdict without a contradiction).
SAMPLE = [
    ("core_autonomous_part", ("derived",), (0, 1), {}),
    ("core_brunovsky_3_1", ("derived",), (0, 1), {}),
    ("core_brunovsky_2_2_1", ("derived",), (0, 1), {}),
    ("core_extended_unicycle", ("derived",), (0, 1), {}),
    ("core_involutive_inputs", ("derived",), (0, 1), {}),
    ("core_no_real_line_2_drift", ("derived", "ruled"), (0, 1), {}),
    ("core_exp_surface", ("derived", "ruled"), (0,), {}),
    ("si_flexible_joint", ("derived",), (0, 1), {"k": (1,)}),
    ("si_quadratic_nonflat", ("derived", "ruled"), (0, 1), {}),
    ("mi_uncontrollable_3x2", ("derived",), (0, 1), {}),
    ("mi_driftless_holonomic", ("derived",), (0,), {}),
    ("reduction_pvtol", ("reduction",), (0,), {}),
    ("reduction_crane", ("reduction",), (0,), {}, ("feedback",)),   # both, state: timeout today
    ("si_second_order_example", ("derived", "ruled"), (0, 1), {}, ("state",)),   # implicit: state map only
]

_UNDECIDED = ("reduction: inconclusive after the state map of seed 0 (flat on the original, family member "
              "lam = eps / l1 = 0, l2 = eps): 'some cases are undecided'; the rewritten expect.flat_output passes "
              "the certificate (K = 4).  Until 7295002 the rewrite was reported 'no member is part of a flat "
              "output' (Prop. 16), a contradiction test_rewriting_never_contradicts catches")

#: (model, seed, kind) whose combined verdict is lost after rewriting today, and why
LOST = {
    ("reduction_pvtol", 0, "both"): _UNDECIDED,
    ("reduction_pvtol", 0, "state"): _UNDECIDED,
}
# ("reduction_crane", 0, "feedback") was lost until session 16 (the last output's ansatz kernel read
# at too few points: one field without components along the support), kept since

CASES = [(name, tests, seed, kind) for name, tests, seed_list, _, *first in SAMPLE for seed in seed_list
         for kind in ((first[0] if first else ("both", "state", "feedback")) if seed == seed_list[0]
                      else first[0][:1] if first else ("both",))]
POINTS = {name: tuple(sorted(points.items())) for name, _, _, points, *_ in SAMPLE}


@lru_cache(maxsize=None)
def verdicts(name: str, tests: tuple, seed=None, kind=None):
    """{point: (combined verdict, {test: verdict})} of a model or of its rewrite."""
    m = model(name) if seed is None else rewritten(name, seed, kind)
    overrides = {k: [sympy.Rational(v) for v in values] for k, values in POINTS.get(name, ())}
    jobs = [j for j in build_jobs([m], tests, overrides) if j.test in tests]
    jobs = [replace(j, index=i) for i, j in enumerate(jobs)]
    results = [run_job(j, OPTIONS, Limits(timeout=TIMEOUT)) for j in jobs]
    per_point = {}
    for unit in collect(jobs, results):
        per_point.setdefault(unit.point, {})[unit.test] = unit.result.to_dict()
    return {p: (combine(r)[0], {t: v["verdict"] for t, v in sorted(r.items())},
                {t: v["reason"][:300] for t, v in sorted(r.items())}, _family_verdicts(r))
            for p, r in per_point.items()}


def _family_verdicts(results):
    """{family: verdict} of the reduction test's candidate families (Rathinam-Sluis §3:
    ``flat``: a member completes to a flat output, ``not_flat``: Prop. 16, no member does)."""
    families = ((results.get("reduction") or {}).get("evidence") or {}).get("families") or {}
    return {name: f.get("verdict") for name, f in sorted(families.items())}


def _known(m, point):
    if m.expect.flat is None:
        return None
    values = dict(point)
    if any(k not in values or Fraction(values[k]) != Fraction(str(v)) for k, v in m.expect.when.items()):
        return None
    return "flat" if m.expect.flat else "not_flat"


def _opposite(a, b):
    return {a, b} == {"flat", "not_flat"} or "inconsistent" in (a, b)


def _case_id(case):
    name, tests, seed, kind = case
    return f"{name}-rw{seed}-{kind}"


@pytest.mark.parametrize("case", CASES, ids=[_case_id(c) for c in CASES])
def test_rewriting_never_contradicts(case):
    """Never flat vs not_flat between original and rewrite, nor against the known verdict."""
    name, tests, seed, kind = case
    original, new = verdicts(name, tests), verdicts(name, tests, seed, kind)
    assert set(new) == set(original)
    for point, (verdict, per_test, _, families) in original.items():
        known = _known(model(name), point)
        got, got_tests, reasons, got_families = new[point]
        assert not _opposite(verdict, got), (point, per_test, got_tests)
        for t in tests:
            assert not _opposite(per_test[t], got_tests[t]), (t, point, per_test, got_tests)
        for family, v in families.items():   # a family with a flat member never becomes "no member is"
            assert not _opposite(v, got_families.get(family, "")), (family, point, families, got_families, reasons)
        if known is not None:
            assert not _opposite(verdict, known), ("original", point, per_test)
            assert not _opposite(got, known), ("rewritten", point, got_tests)


def _same_verdict_cases():
    out = []
    for case in CASES:
        name, _, seed, kind = case
        reason = LOST.get((name, seed, kind))
        marks = [pytest.mark.xfail(strict=False, reason=reason)] if reason else []
        out.append(pytest.param(case, marks=marks, id=_case_id(case)))
    return out


@pytest.mark.parametrize("case", _same_verdict_cases())
def test_rewriting_keeps_the_combined_verdict(case):
    name, tests, seed, kind = case
    original, new = verdicts(name, tests), verdicts(name, tests, seed, kind)
    for point, (verdict, per_test, _, _) in original.items():
        assert verdict in ("flat", "not_flat"), f"the sample should hold decided models ({name}: {verdict})"
        assert new[point][0] == verdict, (point, per_test, new[point][1], new[point][2])


def test_same_rewrite_under_every_hash_seed():
    """The rewrite (hence its sha256) does not depend on PYTHONHASHSEED (no set or dict order leaks)."""
    import subprocess
    code = ("from flatcli.loader import load_model; from flatcli.rewrite import rewrite_model; "
            "m = load_model('models/mi_car_1_trailer.yaml'); "
            "print(rewrite_model(m, 5).sha256, rewrite_model(m, 6, feedback=False).sha256)")
    outs = {subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True,
                           env=dict(os.environ, PYTHONHASHSEED=h, PYTHONPATH=str(ROOT))).stdout
            for h in ("1", "2")}
    assert len(outs) == 1
    assert outs == {" ".join((rewritten("mi_car_1_trailer", 5, "both").sha256,
                              rewritten("mi_car_1_trailer", 6, "state").sha256)) + "\n"}
