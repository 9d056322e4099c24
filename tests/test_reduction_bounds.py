"""The deterministic size bound on Q(λ) work of the reduction test (issue 20: a case whose symbolic
conditions outgrow it ends ``inconclusive`` naming ``MAX_QLAMBDA_TERM_PAIRS``, never ``not_flat``)."""
import pytest
import sympy as sp

from flatcli.checks.options import CheckOptions
from flatcli.checks.reduction import check, points
from flatcli.checks.reduction.lam import field_solve_residual
from flatcli.checks.reduction.points import MAX_QLAMBDA_TERM_PAIRS, QLambdaSizeLimit, SymbolicPoint

from test_reduction import leaves          # the case tree's decided nodes

OPT = CheckOptions()


def _dense(gens, degree):
    """Σ of every monomial of total degree <= ``degree`` in ``gens`` (unevaluated-free sympy sum)."""
    return sp.Add(*[m for m in sp.itermonomials(gens, degree)])


def test_the_bound_fires_on_a_constructed_large_product_before_it_runs():
    gens = sp.symbols("a0:6")
    p = _dense(gens, 5)                         # 462 terms
    q = _dense(gens, 5) - 1                     # 461 terms
    assert len(sp.Poly(p, *gens).terms()) * len(sp.Poly(q, *gens).terms()) > MAX_QLAMBDA_TERM_PAIRS
    spt = SymbolicPoint(gens, 0, 0)
    spt.ev(p), spt.ev(q)                        # each operand alone is within the bound
    with pytest.raises(QLambdaSizeLimit, match="MAX_QLAMBDA_TERM_PAIRS"):
        spt.ev(sp.Mul(p, q, evaluate=False))
    with pytest.raises(QLambdaSizeLimit, match="a power"):
        spt.ev(sp.Pow(q, 2, evaluate=False))
    small = sp.Mul(_dense(gens[:2], 2), _dense(gens[:2], 3), evaluate=False)
    assert spt.ev(small).n == spt.ring(sp.expand(small))          # below the bound: the exact value


def test_the_bound_fires_in_the_field_elimination():
    gens = sp.symbols("b0:6")
    spt = SymbolicPoint(gens, 0, 1)
    big = spt.fe(_dense(gens, 5) + 2)            # 462 terms
    one = spt.F(1)
    with pytest.raises(QLambdaSizeLimit, match="elimination step|residual"):
        field_solve_residual([[one, big]], [big, big * 0 + spt.F(gens[0])], [0])
    res, det = field_solve_residual([[one, spt.F(gens[1])]], [spt.F(2), spt.F(gens[0])], [0])
    assert det == one and res == [spt.F(gens[0]) - 2 * spt.F(gens[1])]


def test_the_reduction_of_a_fraction_has_its_own_bound(monkeypatch):
    gens = sp.symbols("c0:3")
    spt = SymbolicPoint(gens, 0, 2)
    e = _dense(gens, 3) / (_dense(gens, 2) + 1)          # 20 / 10 terms
    assert spt.fe(e) == spt.F(_dense(gens, 3)) / spt.F(_dense(gens, 2) + 1)
    v = spt.ev(e)
    assert len(v.n) * len(v.den_poly()) == 200 < MAX_QLAMBDA_TERM_PAIRS
    monkeypatch.setattr(points, "MAX_QLAMBDA_REDUCTION_PAIRS", 199)
    with pytest.raises(QLambdaSizeLimit, match="MAX_QLAMBDA_REDUCTION_PAIRS"):
        SymbolicPoint(gens, 0, 2).fe(e)


def test_a_case_over_the_bound_is_inconclusive_naming_it(acceptance_model, monkeypatch):
    monkeypatch.setattr(points, "MAX_QLAMBDA_TERM_PAIRS", 0)
    r = check(acceptance_model("rs95_example4_implicit"), OPT)
    assert r.verdict == "inconclusive"
    nodes = [lf for f in r.evidence["families"].values() for lf in leaves(f["cases"][0])]
    stopped = [n for n in nodes if n.get("size_limit") and "MAX_QLAMBDA_TERM_PAIRS" in n["reason"]]
    assert stopped and all(n["verdict"] == "inconclusive" for n in stopped)
    assert not any(f["verdict"] == "not_flat" for f in r.evidence["families"].values())


@pytest.mark.parametrize("name", ["rs95_example4_implicit", "rs95_example4_explicit", "l11_pendulum",
                                  "rs95_coupled_rigid_bodies"])
def test_the_bundled_models_stay_ten_times_below_the_bound(acceptance_model, monkeypatch, name):
    """Measured maximum on the bundled models and the acceptance suite: 930 pairs (3D rigid body,
    50 s: not run here); with the bound lowered tenfold every fast one still decides alike."""
    monkeypatch.setattr(points, "MAX_QLAMBDA_TERM_PAIRS", MAX_QLAMBDA_TERM_PAIRS // 10)
    r = check(acceptance_model(name), OPT)
    assert r.verdict == "flat"
    nodes = [lf for f in r.evidence["families"].values() for lf in leaves(f["cases"][0])]
    assert not any("MAX_QLAMBDA_TERM_PAIRS" in n.get("reason", "") for n in nodes)
