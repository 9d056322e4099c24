"""The Smith / moving-frame test (flatcli.checks.smith) and its flat-output certificate."""
import json
import os

import pytest
import sympy as sp

from flatcli.checks import smith as S
from flatcli.checks.smith import integrals as SI
from flatcli.checks.smith import search as SS
from flatcli.checks.smith import verdict as SV
from flatcli.checks.certificate import Certificate
from flatcli.checks.options import CheckOptions
from flatcli.kernel.generic import GenericOracle
from flatcli.kernel.jets import ExplicitSystem
from flatcli.kernel.ore import Action, TooLarge
from flatcli.kernel.ore_smith import smith
from flatcli.kernel.series import NoSeries
from flatcli.model import Model, Parameter, jet_symbol

ACCEPTANCE = "/work/shared/acceptance"
OPTS = CheckOptions()

x, y, th, u, phi = sp.symbols("x y theta u phi")
z, a = sp.symbols("z a")


def explicit(name, states, inputs, rhs, params=()):
    return Model(name=name, path="", sha256="", kind="explicit", states=tuple(states), inputs=tuple(inputs),
                 equations=tuple(rhs), parameters=tuple(params))


def implicit(name, variables, eqs, params=()):
    return Model(name=name, path="", sha256="", kind="implicit", variables=tuple(variables),
                 implicit=tuple(eqs), parameters=tuple(params))


CAR = explicit("car", (x, y, th), (u, phi), (u * sp.cos(th), u * sp.sin(th), u * sp.tan(phi)))
CAR_IMPLICIT = implicit("car_implicit", (x, y, th), (jet_symbol(x, 1) * sp.sin(th) - jet_symbol(y, 1) * sp.cos(th),))
APOS = sp.Symbol("a", positive=True)
PENDULUM = implicit("pendulum", (x, z, th),
                    (APOS * jet_symbol(th, 2) + jet_symbol(x, 2) * sp.cos(th) - (jet_symbol(z, 2) + 1) * sp.sin(th),),
                    (Parameter("a", APOS, None, ("positive",)),))
x1, x2, x3 = sp.symbols("x1 x2 x3")
u1, u2 = sp.symbols("u1 u2")
QUADRATIC = explicit("quadratic", (x1, x2), (u,), (u, u ** 2 / 2))
UNCONTROLLABLE = explicit("uncontrollable", (x1, x2, x3), (u1, u2), (u1, u2, x3))

CAR_SYSTEM = ExplicitSystem((x, y, th), (u, phi), (u * sp.cos(th), u * sp.sin(th), u * sp.tan(phi)))


def oracle():
    return GenericOracle(seed=0)


def same_functions(f, g):
    return oracle().is_zero(sp.sympify(f) - sp.sympify(g))


# ---------------------------------------------------------------------------
# the certificate


def test_certificate_accepts_car_position():
    cert = S.certify_flat_output(CAR_SYSTEM, [x, y], oracle(), 6)
    assert cert.ok and cert.order == 2 and cert["rank"] == 6


def test_certificate_rejects_x_theta_for_the_car():
    assert S.certify_flat_output(CAR_SYSTEM, [x, th], oracle(), 6).ok is False


def test_certificate_rejects_wrong_count_and_dependent_outputs():
    assert S.certify_flat_output(CAR_SYSTEM, [x], oracle(), 6).ok is False
    assert S.certify_flat_output(CAR_SYSTEM, [x, 2 * x + 1], oracle(), 6).ok is False
    assert S.certify_flat_output(CAR_SYSTEM, [th, sp.sin(th)], oracle(), 6).ok is False


def test_certificate_other_flat_output_of_the_car():
    cert = S.certify_flat_output(CAR_SYSTEM, [y - x * sp.tan(th), th], oracle(), 6)
    assert cert.ok and cert.order == 2


@pytest.mark.parametrize("outputs,order", [((x, y), 2),
                                           pytest.param((x, th), None, marks=pytest.mark.slow),
                                           ((y - x * sp.tan(th), th), 2)])
def test_certificate_series_and_symbolic_agree(outputs, order):
    for method in ("series", "symbolic"):
        cert = S.certify_flat_output(CAR_SYSTEM, list(outputs), oracle(), 6, method=method)
        assert (cert.order if cert.ok else None) == order


def test_certificate_falls_back_to_sympy_outside_the_series_evaluator():
    # erf is not handled by the series evaluator
    system = ExplicitSystem((x1, x2), (u1, u2), (u1, u2))
    with pytest.raises(NoSeries):
        S.certify_flat_output(system, [sp.erf(x1), x2], oracle(), 3, method="series")
    cert = S.certify_flat_output(system, [sp.erf(x1) + x1, x2], oracle(), 3)
    assert cert.ok and cert["method"] == "symbolic jacobian"


def test_certificate_pendulum_huygens_centre():
    V = S.variational_system(S.plain_model(PENDULUM), oracle())
    st = {s.name: s for s in V.system.states}
    ys = [st["x"] + APOS * sp.sin(st["theta"]), st["z"] + APOS * sp.cos(st["theta"])]
    cert = S.certify_flat_output(V.system, ys, oracle(), 6)
    assert cert.ok and cert.order == 4
    assert S.certify_flat_output(V.system, [st["x"], st["z"]], oracle(), 6).ok is False


# ---------------------------------------------------------------------------
# forms and the derived flag


def test_derived_flag_and_first_integrals_car_second_decomposition():
    V = S.variational_system(S.plain_model(CAR_IMPLICIT), oracle())
    F = V.F
    X, Y, TH = (sp.Symbol(n) for n in ("x", "y", "theta"))
    w1 = F.add(F.d(Y), F.d(X), coeffs=[1, -sp.tan(TH)])
    w2 = F.d(TH)
    limit, dims = S.derived_flag_limit(F, [w1, w2])
    assert dims == [2] and len(limit) == 2
    fis = S.first_integrals(F, limit)
    assert len(fis) == 2
    assert any(same_functions(f, TH) for f in fis)
    assert any(same_functions(f, Y - X * sp.tan(TH)) for f in fis)


def test_derived_flag_of_a_non_integrable_form():
    V = S.variational_system(S.plain_model(QUADRATIC), oracle())
    F = V.F
    X1, X2, U = (sp.Symbol(n) for n in ("x1", "x2", "u"))
    w = F.add(F.d(X2), F.d(X1), coeffs=[1, -U])
    limit, dims = S.derived_flag_limit(F, [w])
    assert limit == [] and dims == [1, 0]
    # W_1 = span{ω, ω̇} = span{dx1, dx2} is integrable
    limit, dims = S.derived_flag_limit(F, [w, F.lie(w)])
    assert len(limit) == 2


def test_lie_derivative_commutes_with_d():
    V = S.variational_system(S.plain_model(CAR), oracle())
    F = V.F
    f = sp.Symbol("x") * sp.cos(sp.Symbol("theta")) + sp.Symbol("u") ** 2
    assert F.is_zero(F.add(F.lie(F.d(f)), F.d(F.dt(f)), coeffs=[1, -1]))


def test_closedness_from_gf_p_gradients_matches_sympy(monkeypatch):
    V = S.variational_system(S.plain_model(CAR), oracle())
    F = V.F
    X, TH, U = (sp.Symbol(n) for n in ("x", "theta", "u"))
    f = X * sp.cos(TH) + U ** 2 * sp.sin(TH)
    closed = {c: F.d(f)[(c,)] for c in (X, TH, U)}
    open_ = {X: sp.cos(TH), TH: U}                      # d(cos θ dx + u dθ) = -sin θ dθ∧dx + du∧dθ ≠ 0
    fast = [SI.is_closed(F, a, []) for a in (closed, open_)]
    monkeypatch.setattr(SI, "point_gradients", lambda *a, **k: (_ for _ in ()).throw(NoSeries("forced")))
    slow = [SI.is_closed(F, a, []) for a in (closed, open_)]
    assert fast == slow == [True, False]
    assert SI.is_closed(F, {X: U}, [U])                    # u frozen: u dx is closed on u = const


def test_point_gradients_are_the_exact_partial_derivatives():
    from flatcli.kernel.generic import PRIME
    from flatcli.kernel.modular import evaluate_mod
    V = S.variational_system(S.plain_model(CAR), oracle())
    X, TH, U = (sp.Symbol(n) for n in ("x", "theta", "u"))
    e = X ** 2 * sp.sin(TH) / (1 + U ** 2)
    (gi, vals), = S.point_gradients(V.F, [e])[:1]
    pt = V.F.oracle.point(0)
    for c in (X, TH, U):
        assert vals[0][gi[c]] == evaluate_mod(sp.diff(e, c), pt) % PRIME


def test_quadrature_size_bound():
    TH = sp.Symbol("theta")
    big = sum(sp.sin(k * TH) ** 2 / (k + sp.cos(TH)) for k in range(1, 80))
    assert sp.count_ops(big) > SI.INTEGRAND_SIZE_LIMIT
    with pytest.raises(SI.IntegrandTooLarge):
        SI.integrate1(big, TH)
    assert SI.integrate1(sp.cos(TH), TH) == sp.sin(TH)


def test_certificate_filter_rejects_differentially_dependent_candidates():
    assert SS.definitely_not_flat(S.certify_flat_output(CAR_SYSTEM, [x, 2 * x + 1], oracle(), 6))
    assert not SS.definitely_not_flat(S.certify_flat_output(CAR_SYSTEM, [x, y], oracle(), 6))
    assert not SS.definitely_not_flat(Certificate(False, None, "outside the series evaluator"))


# ---------------------------------------------------------------------------
# the check


def test_car_explicit_flat_output_equivalent_to_position():
    res = S.check(CAR, OPTS)
    assert res.verdict == "flat", res.reason
    assert sorted(res.flat_output) == ["x", "y"]
    ev = res.evidence
    assert ev["certificate"]["order"] == 2
    assert ev["moving_frame"]["ok"]
    assert ev["ord_M"] == 0
    json.dumps(res.to_dict(), sort_keys=True)


def test_car_implicit_section_5_1():
    res = S.check(CAR_IMPLICIT, OPTS)
    assert res.verdict == "flat"
    assert sorted(res.flat_output) == ["x", "y"]
    assert res.evidence["Q0"] == [["0", "1", "0"], ["1", "0", "0"], ["sin(theta)*D", "-cos(theta)*D", "y'/sin(theta)"]]


def test_car_section_5_2_moving_frame():
    """From the second decomposition of §5.2: y = (y - x tanθ, θ), M = [[1, -x/cos²θ], [0, 1]]."""
    V = S.variational_system(S.plain_model(CAR_IMPLICIT), oracle())
    TH = sp.Symbol("theta")
    X, Y = sp.Symbol("x"), sp.Symbol("y")
    pre = [Action("scale", 0, -1, V.R.const(sp.cos(TH))), Action("add", 0, 1, V.R.const(sp.sin(TH)))]
    res = S.analyse(V, OPTS, right_prefix=pre)
    assert res.verdict == "flat"
    assert len(res.flat_output) == 2
    assert res.evidence["omega"] == ["(-sin(theta)/cos(theta))*dx + (1)*dy", "(1)*dtheta"]
    # re-run the search to inspect M and y symbolically
    dec = smith(V.P, right_prefix=pre)
    Qt, omega = SV.omega_from(V, dec)
    found = S.search_unimodular(V, omega, 0)
    assert found is not None and found.order == 0
    assert same_functions(found.y[0], Y - X * sp.tan(TH)) and same_functions(found.y[1], TH)
    M_paper = V.R.matrix([[1, -X / sp.cos(TH) ** 2], [0, 1]])
    assert found.M.equals(M_paper)
    # Theorem 4: μ = -M⁻¹𝔡(M) = [[0, d(x/cos²θ)], [0, 0]], dω = μω, 𝔡(μ) = μ²
    mf = S.moving_frame_check(V, omega, found.M)
    assert mf["ok"] and mf["d_omega_eq_mu_omega"] and mf["frak_d_mu_eq_mu_squared"]
    ops = S.FormOps(V.F, V.R)
    Minv = V.R.matrix([[1, X / sp.cos(TH) ** 2], [0, 1]])
    mu = ops.matmul([[ops.lift_poly(q) for q in r] for r in Minv.rows],
                    [[ops.frak_d_poly(q) for q in r] for r in found.M.rows])
    expected = V.F.d(X / sp.cos(TH) ** 2)
    assert V.F.is_zero(V.F.add(mu[0][1][0], expected, coeffs=[-1, -1]))   # μ12 = -(-d(x/cos²θ))
    assert all(not c for r in (mu[0][0], mu[1][0], mu[1][1]) for c in r)


def test_pendulum_section_5_3():
    res = S.check(PENDULUM, OPTS)
    assert res.verdict == "flat", res.reason
    assert sorted(res.flat_output) == ["a*cos(theta) + z", "a*sin(theta) + x"]      # the Huygens centre
    assert res.evidence["search"][0]["k"] == 0 and res.evidence["ord_M"] == 0


def test_quadratic_not_flat_by_corollary_5():
    res = S.check(QUADRATIC, OPTS)
    assert res.verdict == "not_flat"
    assert "Corollary 5" in res.theorem
    assert res.evidence["omega_wedge_d_omega_zero"] is False


def test_uncontrollable_not_hyper_regular():
    res = S.check(UNCONTROLLABLE, OPTS)
    assert res.verdict == "not_flat"
    assert "Prop. 3" in res.theorem
    assert max(res.evidence["torsion_degrees"]) == 1


def test_two_input_search_without_flat_output_is_inconclusive(monkeypatch):
    # no candidate is accepted: the test reports the order it searched, never flat
    monkeypatch.setattr(SS, "is_unimodular", lambda M, **k: (False, None))
    monkeypatch.setattr(SV, "decide_on_values", lambda V, budget=None: None)    # the search's own report
    res = S.check(CAR, CheckOptions(smith_max_order=1))
    assert res.verdict == "inconclusive"
    assert "degree ≤ 1" in res.reason
    assert [e["k"] for e in res.evidence["search"]] == [0, 1]


def _too_large(*a, **k):
    raise TooLarge("forced by the test")


def test_unimodularity_too_large_but_certified_is_flat_without_moving_frame(monkeypatch):
    # the certificate shows y flat, hence M unimodular; Theorem 4 is reported as not checked
    monkeypatch.setattr(SS, "is_unimodular", _too_large)
    monkeypatch.setattr(SS, "inverse", _too_large)
    res = S.check(CAR, OPTS)
    assert res.verdict == "flat" and sorted(res.flat_output) == ["x", "y"]
    assert res.evidence["moving_frame"]["ok"] is None
    assert "size limit" in res.evidence["moving_frame"]["reason"]
    assert res.evidence["certificate"]["ok"] is True


def test_unimodularity_too_large_and_uncertified_is_never_flat(monkeypatch):
    monkeypatch.setattr(SS, "is_unimodular", _too_large)
    monkeypatch.setattr(SV, "decide_on_values", lambda V, budget=None: None)    # the search's own report
    for mod in (SS, SV):
        monkeypatch.setattr(mod, "certify_flat_output", lambda *a, **k: Certificate(False, None, "rejected by the test"))
    res = S.check(CAR, CheckOptions(smith_max_order=0))
    assert res.verdict == "inconclusive" and res.flat_output is None
    assert "degree ≤ 0" in res.reason


def test_failed_certificate_is_an_error_never_flat(monkeypatch):
    for mod in (SS, SV):
        monkeypatch.setattr(mod, "certify_flat_output", lambda *a, **k: Certificate(False, None, "rejected by the test"))
    res = S.check(CAR, OPTS)
    assert res.verdict == "error"
    assert res.flat_output is None


def test_deterministic_json():
    r1 = json.dumps(S.check(CAR_IMPLICIT, OPTS).to_dict(), sort_keys=True, ensure_ascii=False)
    r2 = json.dumps(S.check(CAR_IMPLICIT, OPTS).to_dict(), sort_keys=True, ensure_ascii=False)
    assert r1 == r2


def test_time_varying_not_applicable():
    t = sp.Symbol("t", real=True)
    res = S.check(explicit("tv", (x1,), (u1,), (t * u1,)), OPTS)
    assert res.verdict == "not_applicable"


# ---------------------------------------------------------------------------
# the acceptance models (through the loader)

EXPECT = {
    "al08_car": {"flat"},
    "al08_car_implicit": {"flat"},
    "l11_pendulum": {"flat"},
    "l11_nonflat_quadratic": {"inconclusive", "not_flat"},
    "r92_uncontrollable_3x2": {"not_flat"},
    "r92_hilbert_monge": {"inconclusive"},
}


@pytest.mark.skipif(not os.path.isdir(ACCEPTANCE), reason="acceptance models not available")
@pytest.mark.parametrize("name", sorted(EXPECT))
def test_acceptance_models(name):
    from flatcli.loader import load_model
    model = load_model(os.path.join(ACCEPTANCE, name + ".yaml"))
    model = model.substitute(model.default_point())
    res = S.check(model, OPTS)
    assert res.verdict in EXPECT[name], (res.verdict, res.reason)
    if res.verdict == "flat":
        assert res.evidence["certificate"]["order"] >= 0
    json.dumps(res.to_dict(), sort_keys=True)


# ---------------------------------------------------------------------------
# invariance (issue 12, item 6): rewritten models, decided by values within a time budget

def _core(name):
    import importlib.util
    spec = importlib.util.spec_from_file_location("invariance_cores", os.path.join(os.path.dirname(__file__),
                                                                                     "invariance_cores.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.CORES[name]()


def _run_limited(model, seconds):
    """The test as one runner job killed after ``seconds`` (verdict ``timeout`` then)."""
    from flatcli.runner import Job, Limits, run_job
    out = run_job(Job(0, model, (), "smith"), OPTS, Limits(timeout=seconds))
    return out["result"]


@pytest.mark.parametrize("name", ["core_involutive_inputs", "core_autonomous_part"])
def test_rewritten_uncontrollable_stays_not_flat(name):
    from flatcli.rewrite import rewrite_model
    model = rewrite_model(_core(name), 0)
    res = _run_limited(model, 20)
    assert res["verdict"] == "not_flat", res["reason"]
    assert "Prop. 3" in res["theorem"]


def test_tangent_ranks_decide_controllability_by_values():
    from flatcli.checks.tangent import tangent_ranks
    from flatcli.rewrite import rewrite_model
    for name, ranks in (("core_chained_4", [2, 3, 4, 4]), ("core_involutive_inputs", [2, 2, 2]),
                        ("core_pvtol", [2, 4, 6, 6, 6, 6])):
        for model in (_core(name), rewrite_model(_core(name), 0)):
            V = S.variational_system(S.plain_model(model), oracle())
            assert tangent_ranks(V.system, oracle()).ranks == ranks, name


def test_uncontrollable_decided_by_values_when_the_smith_form_is_out_of_budget(monkeypatch):
    from flatcli.rewrite import rewrite_model
    monkeypatch.setattr(SV, "WORK_LIMIT_UNCONTROLLABLE", 0)
    res = S.check(rewrite_model(_core("core_involutive_inputs"), 0), OPTS)
    assert res.verdict == "not_flat" and "Prop. 3" in res.theorem
    assert res.evidence["tangent_controllability_ranks"] == [2, 2, 2]
    assert "torsion of dimension 1" in res.reason


def test_work_bound_reached_is_inconclusive_naming_it(monkeypatch):
    from flatcli.rewrite import rewrite_model
    monkeypatch.setattr(SV, "WORK_LIMIT", 2000)
    monkeypatch.setattr(SV, "decide_on_values", lambda V, budget=None: None)    # the bound's own report
    res = S.check(rewrite_model(_core("core_brunovsky_2_2"), 0), OPTS)
    assert res.verdict == "inconclusive" and res.flat_output is None
    assert "symbolic work bound of 2000 operations" in res.reason


def test_rewritten_brunovsky_is_flat_with_a_certified_output():
    from flatcli.rewrite import rewrite_model
    res = _run_limited(rewrite_model(_core("core_brunovsky_2_2"), 0), 20)
    assert res["verdict"] == "flat", res["reason"]
    assert res["evidence"]["certificate"]["ok"] is True


@pytest.mark.slow
@pytest.mark.parametrize("name", ["core_unicycle", "core_pvtol", "core_brunovsky_3_1", "core_extended_unicycle"])
def test_rewritten_flat_cores_keep_their_verdict(name):
    from flatcli.rewrite import rewrite_model
    original = _run_limited(_core(name), 30)
    rewritten = _run_limited(rewrite_model(_core(name), 0), 30)
    assert original["verdict"] == "flat"
    assert rewritten["verdict"] == "flat", rewritten["reason"]
    assert rewritten["evidence"]["certificate"]["ok"] is True


# ---------------------------------------------------------------------------
# decided on values: one input (Corollary 5) and rewritten models

def _model_file(name, seed=None):
    from flatcli.loader import load_model
    from flatcli.rewrite import rewrite_model
    model = load_model(os.path.join(os.path.dirname(__file__), "..", "models", f"{name}.yaml"))
    model = model.substitute(model.default_point())
    return model if seed is None else rewrite_model(model, seed)


def test_rewritten_pvtol_is_flat_with_a_certified_output(monkeypatch):
    """State map and feedback (seed 0): the Smith test still finds y (M of degree 0) and certifies it."""
    monkeypatch.setattr(SV, "BUDGET_SECONDS", 120.0)      # a loaded machine must not turn this into a bound
    res = S.check(_model_file("mi_pvtol", 0), OPTS)
    assert res.verdict == "flat", res.reason
    assert res.evidence["certificate"]["ok"] is True and len(res.flat_output) == 2
    assert all(str(s).startswith("z") for y in res.flat_output for s in sp.sympify(y).free_symbols
               if str(s) != "eps")


@pytest.mark.parametrize("name, closed", [("si_cart_pole", False), ("si_ball_and_beam", False),
                                          ("si_flexible_joint", True), ("si_isidori_exact_linearization", True)])
def test_single_input_closedness_by_values_is_invariant(name, closed):
    from flatcli.checks.smith.single import single_input_closedness
    for seed in (None, 1):
        V = S.variational_system(S.plain_model(_model_file(name, seed)), oracle())
        form = single_input_closedness(V.F)
        assert form is not None and form.closed is closed, (name, seed)


def test_rewritten_single_input_not_flat_by_values():
    res = S.check(_model_file("si_cart_pole", 0), OPTS)
    assert res.verdict == "not_flat" and "Corollary 5" in res.theorem and "GF(p)" in res.theorem
    assert res.evidence["omega_wedge_d_omega_zero"] is False and res.flat_output is None


def test_single_input_closed_but_not_integrated_is_flat_without_output(monkeypatch):
    monkeypatch.setattr(SV, "WORK_LIMIT", 10)
    res = S.check(_model_file("si_flexible_joint", 1), OPTS)
    assert res.verdict == "flat" and res.flat_output is None
    assert "Corollary 5" in res.theorem and "not integrated" in res.reason and "work bound of 10" in res.reason


def test_time_budget_reached_is_inconclusive_naming_it(monkeypatch):
    from flatcli.rewrite import rewrite_model
    monkeypatch.setattr(SV, "BUDGET_SECONDS", 0.0)
    res = S.check(rewrite_model(_core("core_brunovsky_2_2"), 0), OPTS)
    assert res.verdict == "inconclusive" and res.flat_output is None
    assert "time budget of 0 s" in res.reason and res.assumptions["limits"]["seconds"] == 0.0


def test_spent_clock_stops_by_name_and_describes_p(monkeypatch):
    """Past the test's clock no new derivative is started: an ``inconclusive`` naming the time
    budget, P(F) described instead of printed (printing a large P takes seconds)."""
    monkeypatch.setattr(SV, "BUDGET_SECONDS", 0.0)
    res = S.check(_core("core_chained_4"), OPTS)
    assert res.verdict == "inconclusive"
    assert "time budget" in res.reason and "processor time" in res.reason
    assert res.evidence["P"].startswith("<") and "not printed" in res.evidence["P"]


def test_work_bound_is_named_as_the_work_bound(monkeypatch):
    """The reason names the bound that fired (the work bound here), whatever the clock says."""
    monkeypatch.setattr(SV, "WORK_LIMIT", 10)
    monkeypatch.setattr(SV, "decide_on_values", lambda V, budget=None: None)    # the bound's own report
    res = S.check(_core("core_chained_4"), OPTS)
    assert res.verdict == "inconclusive"
    assert "symbolic work bound of 10 operations" in res.reason and "deterministic bound" in res.reason
    assert isinstance(res.evidence["P"], list)
