"""Issue 18, item 1: a bound is never a verdict.

One test per bound of the audited files (checks/reduction/, certificate.py,
parameterization.py, kernel/restrict.py, eliminate.py): the bound is forced
(a constant monkeypatched small, or a small argument) and the result must be
undecided (``inconclusive``, a certificate that is not a rejection, or
``found: false`` for the evidence-only parameterization), never ``flat`` or
``not_flat``, with the bound named in the reason.
"""
from pathlib import Path

import pytest
import sympy

import flatcli.checks.combined as combined
import flatcli.checks.reduction as reduction
import flatcli.checks.reduction.cases as reduction_cases
import flatcli.checks.reduction.flag as reduction_flag
import flatcli.kernel.eliminate as eliminate
from flatcli.checks import certificate
from flatcli.checks.options import CheckOptions
from flatcli.checks.parameterization import parameterize
from flatcli.kernel.jets import model_to_explicit
from flatcli.kernel.restrict import restrict
from flatcli.loader import load_model

ROOT = Path(__file__).resolve().parents[1]
DATA = Path(__file__).parent / "data"
PVTOL = ROOT / "models" / "reduction_pvtol.yaml"
DECIDED = ("flat", "not_flat")


def _chain3():
    model = load_model(str(DATA / "chain3.yaml")).substitute({"k": sympy.Integer(2)})
    oracle = CheckOptions().oracle()
    return model, model_to_explicit(model, oracle), oracle


# ---------------------------------------------------------------- certificate.py

@pytest.mark.parametrize("method", ["series", "symbolic"])
def test_certificate_order_bound_is_named_and_is_not_a_rejection(method):
    """chain3 is flat with x1 at K = 3 (u needs x1'''); an order bound of 2 stops before."""
    _, system, oracle = _chain3()
    x1 = system.states[0]
    assert certificate.certify_flat_output(system, [x1], oracle, 3, method=method).order == 3
    cert = certificate.certify_flat_output(system, [x1], oracle, 2, method=method)
    assert not cert.ok and not cert.dependent and cert.bound == certificate.ORDER_BOUND
    assert "order bound reached" in cert.reason and "not excluded" in cert.reason
    assert cert.to_dict()["bound"] == "certificate_max_order"


@pytest.mark.parametrize("method", ["series", "symbolic"])
def test_certificate_regular_point_search_bound_is_named(method):
    _, system, oracle = _chain3()
    oracle.max_tries = 0
    if method == "symbolic":        # the symbolic path asks the oracle's rank: no point left to try
        oracle.points = 1
    cert = certificate.certify_flat_output(system, [system.states[0]], oracle, 4, method=method)
    assert not cert.ok and not cert.dependent and cert.bound == certificate.POINT_BOUND
    assert "search bound reached" in cert.reason


def test_an_expected_output_stopped_by_the_order_bound_is_a_mismatch_naming_the_bound(monkeypatch):
    # issue 13: an expected flat output that is not certified fails CI; the reason says that the
    # order bound stopped the certificate (a genuine output of higher order needs a larger bound)
    real = combined.certify_flat_output
    monkeypatch.setattr(combined, "certify_flat_output", lambda s, y, o, order: real(s, y, o, 2))
    model = load_model(str(DATA / "chain3.yaml"))
    result = combined.certify_expected(model.substitute({"k": sympy.Integer(2)}), CheckOptions())
    assert result.verdict == "inconclusive" and "order bound reached" in result.reason
    assert "limit" not in result.assumptions
    findings = combined.expectation_findings(model.expect, "flat", {}, {}, result.to_dict())
    (f,) = [f for f in findings if f.get("test") == "expect"]
    assert f["kind"] == "mismatch" and "certificate_max_order" in f["message"]
    assert combined.failing(findings)


# ---------------------------------------------------------------- reduction.py (and restrict.py)

def _reduction():
    return reduction.check(load_model(str(PVTOL)), CheckOptions())


def _leaf_reasons(result):
    out = []
    for fam in result.evidence["families"].values():
        stack = [fam.get("cases") or fam]
        while stack:
            node = stack.pop()
            if isinstance(node, list):
                stack += node
                continue
            if "verdict" in node:
                out.append((node["verdict"], node.get("reason", "")))
            stack += node.get("cases", [])
    return out


@pytest.mark.parametrize("name, value, words", [
    ("MAX_CASES", 0, "case budget of 0 cases exhausted"),
    ("MAX_RESTRICTION_NODES", 1, "size limit of the restriction"),
    ("MAX_BRACKET_NODES", 1, "size limit of the derived flag"),
])
def test_reduction_bounds_end_undecided_and_named(monkeypatch, name, value, words):
    """PVTOL (Rathinam-Sluis §3): flat with the thrust-axis family unbounded; every
    bound forced small leaves it undecided, and no leaf claims not_flat."""
    monkeypatch.setattr(reduction_flag if name == "MAX_BRACKET_NODES" else reduction_cases, name, value)
    result = _reduction()
    assert result.verdict not in DECIDED
    leaves = _leaf_reasons(result)
    assert leaves and all(v == "inconclusive" for v, _ in leaves)
    assert any(words in r for _, r in leaves), leaves
    assert not result.evidence.get("findings")       # no Prop. 16 finding from a cut search


def test_restriction_completion_bound_is_named():
    model = load_model(str(PVTOL))
    oracle = CheckOptions().oracle()
    system = model_to_explicit(model.substitute(dict(model.default_point())), oracle)
    x, theta = sympy.Symbol("x", real=True), sympy.Symbol("theta", real=True)
    outputs = [x + sympy.Rational(1, 3) * sympy.sin(theta)]
    names = ["Y1"]
    from flatcli.kernel.restrict import RestrictionError
    try:
        restrict(system, outputs, names, oracle, max_completions=-1)
    except RestrictionError as exc:
        assert "completion bound reached" in str(exc)
    else:
        pytest.skip("PVTOL's restriction needs no completion step")


def test_solver_depth_bound_reports_the_equations_unsolved():
    """Solver._components stops at max_depth: the equations left are unsolved (the
    case is then inconclusive), never silently without solutions."""
    a, b = sympy.symbols("a b")
    solver = reduction.Solver((a, b), frozenset(), frozenset(), frozenset({a, b}))
    comps, uns = solver.components([a * b - 1, a - b])
    assert comps or uns
    solver.max_depth = -1
    comps, uns = solver.components([a * b - 1, a - b])
    assert comps == [] and uns


# ---------------------------------------------------------------- eliminate.py

def test_eliminate_bounds_are_named(monkeypatch):
    _, system, oracle = _chain3()
    monkeypatch.setattr(eliminate, "MAX_SOLVE_ROW_SETS", 0)
    monkeypatch.setattr(eliminate, "MAX_GROEBNER_VARIABLES", 0)
    for method in ("solve", "groebner"):
        with pytest.raises(eliminate.EliminationError) as info:
            eliminate.eliminate_inputs(system, oracle, methods=(method,))
        assert "bound reached" in str(info.value) and "MAX_" in str(info.value)


# ---------------------------------------------------------------- parameterization.py (evidence only)

def test_parameterization_bounds_are_named_and_leave_the_verdict_alone(monkeypatch):
    import flatcli.checks.parameterization as par
    _, system, oracle = _chain3()
    x1 = system.states[0]
    assert parameterize(system, [x1], 3, oracle)["found"]
    cut = parameterize(system, [x1], 3, oracle, work_limit=0)
    assert cut == {"found": False, "reason": "not found within the search bound (0 oracle decisions)"}
    monkeypatch.setattr(par, "LINEAR_MAX_OPS", 1)
    cut = parameterize(system, [x1], 3, oracle)
    assert not cut["found"] and "size bound reached" in cut["reason"] and "LINEAR_MAX_OPS" in cut["reason"]


# ---------------------------------------------------------------- derived.py, derived_multi.py

def _checked(name):
    from flatcli.checks import derived
    model = load_model(str(ROOT / "models" / f"{name}.yaml"))
    return derived.check(model.substitute(model.default_point()), CheckOptions())


@pytest.mark.parametrize("name, module", [("si_flexible_joint", "derived"), ("mi_two_link_arm", "derived_multi")])
def test_derived_certificate_bound_proves_flat_without_showing_an_output(monkeypatch, name, module):
    """Theorem 9 / Gardner–Shadwick prove flatness; a candidate stopped by the certificate's
    order bound is not shown (and no "BUG" error): flat, flat_output null, the bound named."""
    import importlib
    mod = importlib.import_module(f"flatcli.checks.{module}")
    monkeypatch.setattr(mod, "certify_flat_output", lambda *a, **k: certificate.order_bound_reached(1))
    res = _checked(name)
    assert res.verdict == "flat" and res.flat_output is None
    assert "order bound reached" in res.reason and "none is shown" in res.reason


def test_derived_prolongation_search_bound_is_named(monkeypatch):
    import flatcli.checks.derived_multi as derived_multi
    monkeypatch.setattr(derived_multi, "_prolongation_bound", lambda system: 1)
    res = _checked("reduction_rigid_body_3d")   # 4 inputs: outside the x-flat search too
    assert res.verdict not in DECIDED and "search bound (total 1)" in res.reason


def test_derived_without_a_regular_point_is_not_decided(monkeypatch):
    """The regular-point search (GenericOracle.max_tries) exhausted: no verdict."""
    from flatcli.kernel.generic import GenericOracle
    # (a dataclass default is baked into __init__: patch the factory)
    monkeypatch.setattr(CheckOptions, "oracle", lambda self: GenericOracle(seed=self.seed, points=self.points,
                                                                           max_tries=0))
    from flatcli.checks import derived
    model = load_model(str(ROOT / "models" / "si_flexible_joint.yaml"))
    try:
        res = derived.check(model.substitute(model.default_point()), CheckOptions())
    except Exception as exc:            # the runner turns it into an error result naming the cause
        assert "regular point" in str(exc)
    else:
        assert res.verdict not in DECIDED


# ---------------------------------------------------------------- ruled/

def test_ruled_time_budget_is_named_and_not_a_verdict(monkeypatch):
    import flatcli.checks.ruled as ruled
    monkeypatch.setattr(ruled, "BUDGET_SECONDS", 0.0)
    res = ruled.check(load_model(str(DATA / "quadratic.yaml")), CheckOptions())
    assert res.verdict not in DECIDED and "budget" in res.reason
