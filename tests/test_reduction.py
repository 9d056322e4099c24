"""Reduction test (Rathinam-Sluis 1995 §3, DESIGN §2.2): restriction, completion, conditions, case tree."""
from dataclasses import replace
from pathlib import Path

import pytest
import sympy as sp

from flatcli.checks import reduction
from flatcli.checks.reduction import cases as reduction_cases, verdict as reduction_verdict
from flatcli.checks.options import CheckOptions
from flatcli.checks.reduction import PROP16, RowSpace, Solver, check, theorem9_flag
from flatcli.kernel.jets import TIME, model_to_explicit
from flatcli.kernel.seeds import seed_sympy
from flatcli.kernel.restrict import Differ, RestrictionError, prolong, restrict
from flatcli.model import Candidate

ROOT = Path(__file__).resolve().parents[1]
OPT = CheckOptions()


def load(name):
    from flatcli.loader import load_model
    m = load_model(str(ROOT / "models" / f"{name}.yaml"))
    return m.substitute(m.default_point())


def leaves(node):
    out = [node] if "verdict" in node else []
    for c in node.get("cases", []):
        out += leaves(c)
    return out


def family(result, name):
    return result.evidence["families"][name]


def flat_leaves(fam):
    return [lf for lf in leaves(fam["cases"][0]) if lf.get("verdict") == "flat"]


# ---------------------------------------------------------------------------
# the worked example of §3, eq. (4)-(7)

def _example4(acceptance_model):
    m = acceptance_model("rs95_example4_implicit")
    oracle = OPT.oracle()
    system = model_to_explicit(m, oracle)
    lam = m.candidates[0].unknowns[0]
    R = restrict(system, m.candidates[0].outputs, ("Y",), oracle, (lam,))
    return m, oracle, system, lam, R


def test_restriction_of_example4_is_eq5(acceptance_model):
    m, oracle, system, lam, R = _example4(acceptance_model)
    x1, x2, x3, x4 = sp.symbols("x1 x2 x3 x4", real=True)
    Y, Yd = sp.Symbol("Y"), sp.Symbol("Y'")
    x2d = sp.Symbol("x2'", real=True)
    ((s1, v1),) = R.solved
    assert s1 == x1 and sp.expand(v1 - (Y + lam * x4)) == 0
    assert R.explicit is not None and R.explicit.inputs == (x2d,)
    f = dict(zip(R.explicit.states, R.explicit.f))
    # eq. (5): lam x2 x4' + x2 Y' - (Y + lam x4) x2' = x3 and (lam x4 + Y) x3' = x4
    assert oracle.is_zero(lam * x2 * f[x4] + x2 * Yd - (Y + lam * x4) * x2d - x3)
    assert oracle.is_zero((lam * x4 + Y) * f[x3] - x4)
    assert R.n == 3 and len(R.coords) == 4


def test_alpha_of_eq7_spans_the_second_derived_system(acceptance_model):
    # our restricted system has x2' as a coordinate (a prolongation of the paper's (6)),
    # so the paper's I^(1) = {alpha} is our I^(2): alpha annihilates X and V^(2)
    m, oracle, system, lam, R = _example4(acceptance_model)
    flag, _ = theorem9_flag(R, oracle, (lam,))
    assert flag.kind == "noninvolutive" and flag.level == 2
    assert flag.dims == [3, 2, 1] and flag.integrable == [True, True, False]
    x2, x3, x4 = sp.symbols("x2 x3 x4", real=True)
    Y, Yd = sp.Symbol("Y"), sp.Symbol("Y'")
    alpha = {TIME: -(2 * lam * x3 * x4 + Y * x3 - Y * Yd * x2),
             x2: -Y ** 2 - lam * Y * x4, x3: 2 * lam * x3 * Y + 2 * lam ** 2 * x3 * x4, x4: lam * x2 * Y}
    coords = (TIME,) + tuple(R.coords)

    def pair(V):
        return sum(alpha.get(c, 0) * v for c, v in zip(coords, V))

    for V in [R.X] + flag.fields[:3]:
        assert oracle.is_zero(pair(V))
    # and alpha is not identically zero on the fourth field (it spans I^(2), not I^(3))
    assert len(flag.fields) == 3


def test_without_a_closed_form_z_the_leaf_reports_its_one_form(acceptance_model, monkeypatch):
    # issue 4 item 2: "the 1-form otherwise" -- pretend no first integral can be integrated
    monkeypatch.setattr(reduction_cases, "last_output", lambda *a, **k: None)
    r = check(acceptance_model("rs95_example4_implicit"), OPT)
    fam = family(r, "x1_minus_lam_x4")
    leaf = [lf for lf in reduction_verdict.case_leaves(fam["cases"][0]) if lf["conditions"] == ["lam = 0"]][0]
    assert leaf["verdict"] == "inconclusive" and "could not be integrated" in leaf["reason"]
    # the generator of I^(n-1) mod dt is dz for z = x2 (up to a factor): only dx2 and dt appear
    assert leaf["alpha"] == "(1)*dx2 + ((-Y1'*x2 + x3)/Y1)*dt"     # dx2 - x2' dt on N
    assert r.verdict == "inconclusive"


def test_example4_only_lambda_zero_and_z_is_x2(acceptance_model):
    r = check(acceptance_model("rs95_example4_implicit"), OPT)
    assert r.verdict == "flat" and r.flat_output == ["x1", "x2"]
    fam = family(r, "x1_minus_lam_x4")
    assert fam["verdict"] == "flat" and fam["conditions"] == [["lam = 0"]]
    root = fam["cases"][0]
    assert root["verdict"] == "not_flat" and root["excluding"] == ["lam = 0"]
    (leaf,) = flat_leaves(fam)
    assert leaf["z"] == "x2" and leaf["z_depends_on_Y"] is False
    assert leaf["certificate"]["ok"]


def test_obstruction_of_eq7_vanishes_only_for_lambda_zero(acceptance_model):
    # d alpha = 2 lam^2 x3 dx3 ^ dx4 mod (alpha, dt): in our coordinates (x4' = .../lam) the
    # obstruction has no zero with lam != 0, and lam = 0 is the pivot of the restriction
    m, oracle, system, lam, R = _example4(acceptance_model)
    flag, _ = theorem9_flag(R, oracle, (lam,))
    pool = reduction.PointPool((lam,), OPT.seed)
    polys = reduction.sample_span(pool, flag.residuals)
    solver = Solver((lam,), frozenset(), frozenset(), frozenset({lam}))
    comps, unsolved = solver.components(polys, [lam])
    assert comps == [] and not unsolved
    specials = []
    for p in R.pivots:
        if p.has(lam):
            specials += solver.components(reduction.sample_span(pool, lambda sp_: [sp_.ev(p).numer]))[0]
    assert specials == [{lam: 0}]


def test_example4_explicit_fixed_family_is_part_of_no_flat_output(acceptance_model):
    r = check(acceptance_model("rs95_example4_explicit"), OPT)
    assert r.verdict == "flat" and r.flat_output == ["x1", "x2"]
    assert family(r, "x1_minus_lam_x4")["conditions"] == [["lam = 0"]]
    fixed = family(r, "x1_minus_x4")
    assert fixed["verdict"] == "not_flat" and fixed["finding"] == PROP16
    (root,) = fixed["cases"]
    assert root["verdict"] == "not_flat" and "cases" not in root
    assert "{I^(2), dt} is not integrable" in root["reason"]


def test_without_candidates_not_applicable(acceptance_model):
    r = check(acceptance_model("al08_car"), OPT)
    assert r.verdict == "not_applicable"


def test_only_the_fixed_failing_family_is_inconclusive_with_prop16(acceptance_model):
    m = acceptance_model("rs95_example4_explicit")
    m = replace(m, candidates=(m.candidates[1],))
    r = check(m, OPT)
    assert r.verdict == "inconclusive" and r.flat_output is None
    assert PROP16 in r.reason


def test_prolonged_family(acceptance_model):
    m = acceptance_model("rs95_example4_explicit")
    c = m.candidates[0]
    m = replace(m, candidates=(Candidate(c.name, c.outputs, c.unknowns, prolong=1),))
    r = check(m, OPT)
    fam = family(r, c.name)
    assert fam["prolong"] == 1 and r.verdict == "flat"
    assert fam["conditions"] == [["lam = 0"]]


# ---------------------------------------------------------------------------
# Lévine §5.3: the pendulum, completion step

def test_pendulum_completion_and_huygens_centre(acceptance_model):
    r = check(acceptance_model("l11_pendulum"), OPT)
    assert r.verdict == "flat"
    assert r.flat_output == ["a*sin(theta) + x", "a*cos(theta) + z"]
    fam = family(r, "point_on_the_pendulum_axis")
    assert fam["conditions"] == [["lam = a"]]
    root = fam["cases"][0]
    # x = Y - lam sin(theta) forces x' = Y' - lam cos(theta) theta' (DESIGN §2.2), then x''
    solved = root["restricted_system"]["solved"]
    assert solved[0] == "x = Y1 - lam*sin(theta)" and solved[1].startswith("x' = ")
    assert root["restricted_system"]["completions"] == 2


def test_completion_detects_dependent_outputs():
    x1, x2, u1, u2, u3 = sp.symbols("x1 x2 u1 u2 u3", real=True)
    from flatcli.kernel.jets import ExplicitSystem
    s = ExplicitSystem((x1, x2), (u1, u2, u3), (u1, u1))
    with pytest.raises(RestrictionError, match="not differentially independent"):
        restrict(s, (x1, x2), ("Y1", "Y2"), OPT.oracle())


def test_3d_crane_load_restriction_solves_the_rope_azimuth_and_reads_off_removable_singularities():
    """The 3D crane with the horizontal load position as h (issue 20): the completion gives
    Y1'' tan(ph) = Y2'' (the rope points along the load's horizontal acceleration), solved as
    ph = atan(Y2''/Y1'') with sin/cos written algebraically; a coefficient with R·(...)/R is
    read off where it is defined (R = 0 is a removable singularity)."""
    model = load("mi_crane_3d")
    x, y, R, th, ph = (next(s for s in model.states if s.name == n) for n in ("x", "y", "R", "th", "ph"))
    system = model_to_explicit(model, OPT.oracle())
    h = (x + R * sp.sin(th) * sp.cos(ph), y + R * sp.sin(th) * sp.sin(ph))
    r = restrict(system, h, ("Y1", "Y2"), OPT.oracle(), differ=Differ())
    assert sorted(str(c) for c in r.coords) == ["R", "Rd", "th", "thd", "u2"]
    assert str(dict(r.solved)[ph]) == "atan(Y2''/Y1'')"
    fixed = replace(model, candidates=(Candidate("load", h),))
    # as every pipeline does (flatcli.checks.run_check): this case's restricted system depends on sympy's
    # own random state (its gcds' evaluation points), unseeded 2 of 12 states give "{I^(3), dt} not
    # integrable" and the case undecided (session 17 closing note: a branch choice to make canonical)
    seed_sympy(OPT.seed)
    res = check(fixed, OPT)
    assert res.verdict == "flat"
    assert res.flat_output[:2] == ["R*sin(th)*cos(ph) + x", "R*sin(ph)*sin(th) + y"]


# ---------------------------------------------------------------------------
# models of issue 4

def test_pvtol_body_point():
    r = check(load("reduction_pvtol"), OPT)
    assert r.verdict == "flat"
    assert family(r, "point_on_the_thrust_axis")["conditions"] == [["lam = eps"]]
    assert family(r, "body_fixed_point")["conditions"] == [["l1 = 0", "l2 = eps"]]
    (leaf,) = flat_leaves(family(r, "body_fixed_point"))
    assert leaf["flat_output"] == ["-eps*sin(th) + x", "eps*cos(th) + z"]


def test_coupled_rigid_bodies_eq12_eq13(acceptance_model):
    # the acceptance line: the leaf of eq. (12) with a z proportional to eq. (13); 1.4 s
    r = check(acceptance_model("rs95_coupled_rigid_bodies"), OPT)
    assert r.verdict == "flat"
    fam = family(r, "body_fixed_point_of_body_2")
    assert ["l1 = mu*r2/(mu - r1 + 1)", "l2 = 0"] in fam["conditions"]
    leaf = [lf for lf in flat_leaves(fam) if lf["conditions"] == ["l1 = mu*r2/(mu - r1 + 1)", "l2 = 0"]][0]
    # the special cases it split on: where the solution's denominator vanishes, and the
    # parameter relation where a pivot minor of V^(2) vanishes (a leaf flat only there)
    root = fam["cases"][0]
    sub = {" and ".join(c["conditions"]): c for c in root["cases"]}
    eq12 = sub["l1 = mu*r2/(mu - r1 + 1) and l2 = 0"]
    assert [" and ".join(c["conditions"]) for c in eq12["cases"]] == ["l2 = 0 and mu = r1 - 1"]
    assert "denominator mu - r1 + 1" in eq12["cases"][0]["why"]
    assert "pivot minor of V^(2) vanishes" in sub["l2 = 0 and mu = (r2**2 + s2**2)/r2 and r1 = (r2 + s2**2)/r2"]["why"]
    assert fam["special_parameter_cases"]
    mu, r1, r2, s1, s2 = sp.symbols("mu r1 r2 s1 s2", positive=True)
    th1, th2 = sp.symbols("th1 th2", real=True)
    eq13 = ((-r1 ** 3 + 2 * r1 ** 2 - r1 + s1 ** 2 * mu + r1 ** 2 * mu - s1 ** 2 * r1 - r1 * mu + s1 ** 2) * th1
            + (-s2 ** 2 * r1 + s2 ** 2 * mu - r2 ** 2 * r1 + s2 ** 2 + r2 ** 2) * th2)
    from flatcli.parser import parse_expression  # noqa: F401  (names as in the report)
    z = sp.sympify(leaf["z"], locals={"mu": mu, "r1": r1, "r2": r2, "s1": s1, "s2": s2, "th1": th1, "th2": th2})
    assert sp.simplify(z / eq13).is_number
    assert leaf["certificate"]["ok"]


# ---------------------------------------------------------------------------
# the polynomial machinery

def test_solver_reproduces_the_worksheet_cases():
    # cond_1, cond_2 of the Maple worksheet (§4.2); lam1 = -k2, lam1 = -k3 are the pivots
    l1, l2, l3 = sp.symbols("lam1 lam2 lam3", real=True)
    k1 = sp.Symbol("k1", real=True)
    k2, k3 = sp.symbols("k2 k3", positive=True)
    c1 = l3 * (k1 * (l1 + k2) ** 2 - (k2 - k3) * l2 ** 2)
    c2 = l2 * (k1 * (l1 + k3) ** 2 + (k2 - k3) * l3 ** 2)
    S = Solver((l1, l2, l3, k1, k2, k3), frozenset({k2, k3}), frozenset({k2, k3}), frozenset({l1, l2, l3}))
    comps, unsolved = S.components([c1, c2], [l1 + k2, l1 + k3])
    assert not unsolved
    def as_set(cs):
        return {frozenset(c.items()) for c in cs}
    # cases 3-6 of the paper (cases 1, 2 are the excluded pivots)
    assert as_set(comps) == as_set([{l2: 0, l3: 0}, {l3: 0, k1: 0}, {l2: 0, k1: 0}, {k1: 0, k2: k3}])


def test_sum_of_squares_has_only_the_common_real_zeros():
    l1, l2, l3 = sp.symbols("lam1 lam2 lam3", real=True)
    k2, k3 = sp.symbols("k2 k3", positive=True)
    S = Solver((l1, l2, l3, k2, k3), frozenset({k2, k3}), frozenset({k2, k3}), frozenset({l1, l2, l3}))
    q = sp.Poly(l2 ** 2 * (l1 + k3) ** 2 + l3 ** 2 * (l1 + k2) ** 2, l1, l2, l3, k2, k3)
    zs = S.real_zero_polys(q)
    assert sorted(str(z.as_expr()) for z in zs) == ["k2*lam3 + lam1*lam3", "k3*lam2 + lam1*lam2"]
    assert S.known_nonzero(sp.Poly(l1 ** 2 + k2, l1, k2))
    assert not S.known_nonzero(sp.Poly(l1 ** 2 - k2, l1, k2))


def test_positive_parameters_exclude_solutions():
    lam = sp.Symbol("lam", real=True)
    a = sp.Symbol("a", positive=True)
    S = Solver((lam, a), frozenset({a}), frozenset({a}), frozenset({lam}))
    comps, _ = S.components([lam * (lam + a), a * lam + a ** 2])
    assert comps == [{lam: -a}]
    comps, _ = S.components([a + 1])
    assert comps == []


def test_rowspace_is_canonical():
    x, y = sp.symbols("x y")
    from sympy.polys.rings import ring
    R, X, Y_ = ring("x,y", sp.QQ)
    A = RowSpace((x, y))
    for p in (X ** 2 + Y_, 3 * X ** 2 - 2 * Y_ + 1):
        A.add(p)
    B = RowSpace((x, y))
    for p in (5 * Y_ - 1, 2 * X ** 2 + 7 * Y_ + 12 * X ** 2 * 0 - 1):
        B.add(p)
    assert [q.as_expr() for q in A.polys()] == [q.as_expr() for q in B.polys()]


def test_differ_agrees_with_sympy():
    x, y, t = sp.symbols("x y t")
    e = sp.sin(x * y) ** 2 / (1 + sp.cos(x - y)) + sp.exp(x) * sp.tan(y) * x ** 3 + sp.log(1 + x ** 2)
    D = Differ()
    for v in (x, y):
        assert sp.simplify(D.diff(e, v) - sp.diff(e, v)) == 0
    Y = sp.Symbol("Y")
    assert sp.expand(D.time_derivative(Y ** 2 * x, ("Y",)) - 2 * Y * sp.Symbol("Y'") * x) == 0


def test_prolong_makes_inputs_states():
    from flatcli.kernel.jets import ExplicitSystem
    x, u = sp.symbols("x u")
    s = prolong(ExplicitSystem((x,), (u,), (u ** 2,)), 2)
    assert [str(v) for v in s.states] == ["x", "u", "u'"] and [str(v) for v in s.inputs] == ["u''"]


# ---------------------------------------------------------------------------
# §4.2: the 3D rigid body with 4 inputs (cases 1-6 of the paper)

# the paper's cases, in its numbering: 1. lam1 = -k2, 2. lam1 = -k3, 3. lam2 = lam3 = 0,
# 4. lam2 = k1 = 0, 5. lam3 = k1 = 0, 6. k2 - k3 = k1 = 0
RB3D_CASES = ["k1 = 0 and k2 = k3", "k1 = 0 and lam2 = 0", "k1 = 0 and lam3 = 0",
              "lam1 = -k2", "lam1 = -k3", "lam2 = 0 and lam3 = 0"]


def test_rigid_body_3d_root_splits_into_the_papers_cases_1_to_6(monkeypatch):
    # the root case alone (its sub-cases are left unexplored): {I^(1), dt} of the paper (our
    # {I^(2), dt}, the restricted system keeps w1' as its input) is integrable only in cases 1-6
    monkeypatch.setattr(reduction_cases, "MAX_CASES", 1)
    r = check(load("reduction_rigid_body_3d"), OPT)
    root = family(r, "body_fixed_point")["cases"][0]
    assert root["restricted_system"]["input"] == "a1"
    assert root["derived_flag_dims"] == [6, 5, 4] and root["integrable"] == [True, True, False]
    assert root["verdict"] == "not_flat" and root["excluding"] == RB3D_CASES
    whys = {" and ".join(c["conditions"]): c["why"] for c in root["cases"]}
    assert "pivot" in whys["lam1 = -k2"] and "pivot" in whys["lam1 = -k3"]
    for case in ("k1 = 0 and k2 = k3", "k1 = 0 and lam2 = 0", "k1 = 0 and lam3 = 0", "lam2 = 0 and lam3 = 0"):
        assert "{I^(2), dt} integrable" in whys[case]
    # unexplored cases keep the family undecided: no Prop. 16 finding
    assert r.verdict == "inconclusive" and family(r, "body_fixed_point")["verdict"] == "inconclusive"


@pytest.mark.slow
def test_rigid_body_3d_no_body_fixed_point_gives_three_flat_outputs():
    r = check(load("reduction_rigid_body_3d"), OPT)
    fam = family(r, "body_fixed_point")
    root = fam["cases"][0]
    assert root["excluding"] == RB3D_CASES
    by_case = {" and ".join(c["conditions"]): c for c in root["cases"]}
    for case in RB3D_CASES:
        assert by_case[case]["verdict"] == "not_flat", case
    # cases 3-6: {I^(1), dt} of the paper integrable, {I^(2), dt} not (our I^(2), I^(3))
    for case in ("k1 = 0 and k2 = k3", "k1 = 0 and lam2 = 0", "k1 = 0 and lam3 = 0", "lam2 = 0 and lam3 = 0"):
        assert by_case[case]["integrable"] == [True, True, True, False]
    # cases 1, 2 (the pivots lam1 + k2, lam1 + k3 of the worksheet): for generic lam2, lam3
    # already {I^(2), dt} fails; their own sub-cases are split again
    for case in ("lam1 = -k2", "lam1 = -k3"):
        assert by_case[case]["integrable"] == [True, True, False] and by_case[case]["cases"]
    assert not flat_leaves(fam) and "flat_leaves" not in r.evidence
    # the sub-cases of cases 1 and 2 mirror each other (rotation by 90 degrees about e1):
    # lam1 = -k3, lam3 = 0 is decided like lam1 = -k2, lam2 = 0 (an algebraic constraint in
    # the body rates, solved for w2 resp. w3); only relations among k1, k2, k3 stay undecided
    sub1 = {" and ".join(c["conditions"]): c for c in by_case["lam1 = -k2"]["cases"]}
    sub2 = {" and ".join(c["conditions"]): c for c in by_case["lam1 = -k3"]["cases"]}
    assert sub1["lam1 = -k2 and lam2 = 0"]["integrable"] == sub2["lam1 = -k3 and lam3 = 0"]["integrable"] \
        == [True, True, False]
    assert sub1["lam1 = -k2 and lam3 = 0"]["integrable"] == sub2["lam1 = -k3 and lam2 = 0"]["integrable"] \
        == [True, True, True, False]
    # every case with generic inertia fails: Prop. 16 for generic k1, k2, k3
    assert r.verdict == "inconclusive" and fam["verdict"] == "not_flat"
    assert fam["finding"].startswith(PROP16 + ", for generic values of k1, k2, k3")
    assert all(any(k in " ".join(c["conditions"]) for k in ("k1 =", "k2 =")) for c in fam["special_parameter_cases"])
    assert "undecided_cases" not in fam


def test_conditions_that_cannot_be_evaluated_are_never_read_as_no_solution():
    # the PVTOL family rewritten by a change of coordinates (sin(z5/2): no exact rational value
    # with the unknowns symbolic): the original's flat member (lam = eps) must not become a
    # Prop. 16 'no member' on the rewrite; the family is undecided there, with the reason
    from flatcli.rewrite import rewrite_model
    from flatcli.loader import load_model
    model = load_model(str(Path(__file__).parent.parent / "models" / "reduction_pvtol.yaml"))
    rewritten = rewrite_model(model, 0, state_map=True, feedback=False)
    res = check(rewritten.substitute(rewritten.default_point()), CheckOptions())
    assert res.verdict != "not_flat"
    assert "no member of this family" not in res.reason


def test_fast_evaluators_agree_with_the_generic_ones():
    """The DAG evaluators of the reduction (GF(p) on the id memo, λ batches with batch
    inversion, Q(λ) points with rational constants) give the values of the plain ones."""
    from fractions import Fraction

    from flatcli.checks.reduction.points import LambdaBatch, SymbolicPoint
    from flatcli.kernel.dag_oracle import FixedPoint, IdMemo, evaluate_dag_mod
    from flatcli.kernel.generic import PRIME, GenericPoint
    from flatcli.kernel.modular import evaluate_mod

    x, y, lam = sp.symbols("x y lam")
    D = Differ()
    e = D.add([D.mul([x, D.inv(D.add([lam, -2]))]), D.mul([3, D.pow(D.add([x, y, lam]), 2)]),
               D.inv(D.add([x, 1])), sp.Rational(1, 3)])
    pt = GenericPoint(0, 0)
    assert evaluate_dag_mod(e, pt, IdMemo()) == evaluate_mod(e, pt, {})
    base = FixedPoint(0, 1)
    batch = LambdaBatch(base, lam, range(0, 6), IdMemo(), D)
    vals = batch.vec(e)
    assert batch.bad == {2}                     # lam = 2: the pole
    for j, lv in enumerate(range(0, 6)):
        if j not in batch.bad:
            assert vals[j] == evaluate_mod(e.xreplace({lam: lv}), base, {})
    spt = SymbolicPoint((lam,), 0, 2)
    v = spt.fe(e)
    want = sp.together(e.xreplace({x: sp.Rational(*_frac(spt.point.value(x))),
                                   y: sp.Rational(*_frac(spt.point.value(y)))}))
    assert sp.simplify(v.as_expr() - want.subs(lam, spt.unknowns[0])) == 0
    assert isinstance(spt.point.value(x), Fraction) and PRIME > 2 ** 60


def _frac(v):
    return v.numerator, v.denominator


def test_rewritten_car_with_two_trailers_gives_up_by_name_on_the_integration():
    """Issue 12 item 6: the car with two trailers after the seed-0 state map and feedback
    (flatcli.rewrite): its restricted system is flat (Theorem 9) but the brackets swell (cos of
    nonlinear arguments, 10^4 DAG nodes); the kernel is read in GF(p), the symbolic integration
    of z is not tried past its size bound, and the case says so (before: past a 90 s deadline)."""
    from flatcli.rewrite import rewrite_model
    m = rewrite_model(load("reduction_car_2_trailers"), 0)
    r = check(m.substitute(m.default_point()), OPT)
    root = family(r, "point_on_the_last_trailer_axis")["cases"][0]
    assert root["verdict"] == "inconclusive"
    assert root["derived_flag_dims"] == [5, 4, 3, 2, 1, 0]
    assert "size limit of the symbolic integration" in root["reason"]


def test_one_unknown_pivot_minors_from_gf_p_samples_agree_with_the_exact_span():
    """The rational roots of a pivot minor with one unknown λ and no parameter, from GF(p) samples
    (lambda_components), are the components of the exact span's conditions (Solver)."""
    from flatcli.checks.reduction.flag import minor_at
    from flatcli.checks.reduction.lam import PointPool, lambda_components, sample_span
    x, lam = sp.symbols("x lam")
    D = Differ()
    e = D.mul([D.add([lam, -2]), D.add([lam, sp.Rational(1, 3)]), D.add([x, lam ** 2, 1])])
    fn = minor_at([[e]], [0])
    got = lambda_components(fn, lam, {}, None, 0, D)
    comps, _uns = Solver((lam,), frozenset(), frozenset(), frozenset({lam})).components(
        sample_span(PointPool((lam,), 0), fn))
    assert sorted(got) == sorted(c[lam] for c in comps) == [sp.Rational(-1, 3), 2]


def test_tree_size_counts_shared_nodes_at_every_occurrence():
    """The numeric evaluation walks the tree, not the DAG: (x + y)·(x + y) has 3 DAG nodes
    below its root and a tree of 7."""
    from flatcli.checks.reduction.output import tree_size
    x, y = sp.symbols("x y")
    a = sp.Add(x, y, evaluate=False)
    b = sp.Mul(a, a, evaluate=False)
    assert (tree_size([b]), tree_size([x]), tree_size([b, a])) == (7, 1, 10)
