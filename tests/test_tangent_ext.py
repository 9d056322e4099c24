"""The tangent system's ranks and the Smith test's exact gradients in GF(p^L) for models with roots of
constants that are not residues mod p (√3, 3^(1/4), 5^(1/3)): issue 19 item 3."""
import pytest
import sympy as sp

from flatcli.checks.smith.verdict import check as smith_check
from flatcli.checks.options import CheckOptions
from flatcli.checks.tangent import tangent_ranks
from flatcli.kernel.generic import GenericOracle, GenericPoint
from flatcli.kernel.jets import ExplicitSystem, input_jet
from flatcli.kernel.modular import evaluate_ext
from flatcli.kernel.series_ext import oracle_point_duals
from flatcli.loader import load_model
from test_tower_extension import write_model

x1, x2, x3, x4, u = sp.symbols("x1 x2 x3 x4 u")
R3, Q4, C5 = sp.sqrt(3), 3 ** sp.Rational(1, 4), sp.Integer(5) ** sp.Rational(1, 3)


@pytest.mark.parametrize("f, ranks", [
    ((x2 + R3 * x1 * sp.exp(-x1), x3 + Q4 * sp.atan(x2), x4 + x1 * x3, u + x2 * x4), [1, 2, 3, 4]),
    ((x2 + R3 * x1, R3 * x2, x4 + Q4 * x3, u), [1, 2, 2, 2]),          # x2' = √3·x2: torsion
    ((x2 + C5 * x1 ** 2, x3 - Q4 * x2 * x1, u + R3 * sp.sin(x1), x4 ** 2), [1, 2, 3, 3]),   # x4 decoupled
    ((x2, x3 + Q4 * (Q4 * x4 + 1) - R3 * x4 - Q4, u, x4), [1, 2, 3, 3]),   # (3^(1/4))² = √3: x4 unreached
])
def test_tangent_ranks_with_radical_constants_are_exact(f, ranks):
    """rank (B_0, …, B_k) at the oracle's points in GF(p^L) (kernel/series_ext.py): the Kalman-type
    ranks of the tangent system over Q(√3, 3^(1/4), ...)(x), with the relations among the constants
    (the last row: x4 is not reached only because (3^(1/4))² = √3) and no numeric fallback."""
    system = ExplicitSystem((x1, x2, x3, x4), (u,), f)
    o = GenericOracle(seed=0)
    got = tangent_ranks(system, o)
    assert got is not None and got.ranks == ranks and o.numeric_fallbacks == 0


def test_smith_gradients_are_the_symbolic_ones_in_the_extension():
    """oracle_point_duals (the Smith test's exact gradients): [v, ∂v/∂z] at the oracle's points are
    the values in GF(p^L) of the expression and of its sympy derivatives."""
    system = ExplicitSystem((x1, x2), (u,), (x2 + Q4 * x1, u + C5 * sp.atan(x2)))
    exprs = [Q4 * x1 * sp.exp(R3 * x2), C5 * sp.atan(x1) + x2 ** 2, input_jet(u, 1) * R3]
    o = GenericOracle(seed=0)
    pts = oracle_point_duals(system, o, exprs, 1)
    assert len(pts) == o.points
    for idx, (index, vals) in enumerate(pts):
        pt = o.point(idx)
        for e, dual in zip(exprs, vals):
            assert dual[0] == evaluate_ext(e, pt)
            for c, i in index.items():
                assert dual[i] == evaluate_ext(sp.diff(e, c), pt), (e, c)
    assert any(not isinstance(d, int) for _, vals in pts for dual in vals for d in dual)


def _model(tmp_path, name: str, coupled: bool) -> str:
    eqs = {"x1": "x2 + 3**(1/4)*x1*exp(-x1)", "x2": "x3 + 5**(1/3)*atan(x2) + sqrt(3)*cos(x1)" + (" + x4**2" if coupled else ""),
           "x3": "x4 + sqrt(7)*x2*x3", "x4": "u + 7**(1/8)*x1*x4"}
    return write_model(tmp_path, name, eqs)


@pytest.mark.parametrize("coupled", [False, True])
def test_smith_test_decides_radical_constants_exactly(tmp_path, coupled):
    """The Smith test on a strict-feedback system with 3^(1/4), 7^(1/8), √3, √7, 5^(1/3): flat with a
    certified output, its coupled twin (x4² in x2') not flat; no numeric fallback."""
    r = smith_check(load_model(_model(tmp_path, "smith_ext", coupled)), CheckOptions()).to_dict()
    assert r["assumptions"]["genericity"]["numeric_fallbacks"] == 0
    assert r["verdict"] == ("not_flat" if coupled else "flat")
