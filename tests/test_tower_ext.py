"""atan and log of arguments over radical constants (atan(√3·x), log(x + √3)): primitives over E
(kernel/tower_ext.py), issue 19 item 2."""
import pytest
import sympy as sp
from hypothesis import given, settings, strategies as st

from flatcli.checks.derived import check
from flatcli.checks.options import CheckOptions
from flatcli.kernel.generic import GenericOracle
from flatcli.kernel.tower_ext import ext_atan_normal, ext_items, gradients_independent, over_radicals
from flatcli.loader import load_model
from test_tower import exact_zero          # the oracle's zero test, asserting no numeric fallback
from test_tower_extension import write_model

x, y = sp.symbols("x y")
w = sp.Symbol("w", positive=True)
R3, R7, C5, Q4 = sp.sqrt(3), sp.sqrt(7), sp.Integer(5) ** sp.Rational(1, 3), 3 ** sp.Rational(1, 4)
CONSTANTS = st.sampled_from([R3, R7, C5, Q4, sp.sqrt(2) * C5])
SMALL = st.integers(min_value=1, max_value=5)


def test_arguments_over_radical_constants():
    assert over_radicals(R3 * x) and over_radicals((x + C5) / (1 - x * R3)) and over_radicals(Q4 * x ** 2 + 1)
    assert not over_radicals(x + 1) and not over_radicals(sp.sin(x) * R3) and not over_radicals(sp.pi * R3 * x)
    assert ext_atan_normal(-R3 * x) == (-1, R3 * x)


@settings(max_examples=15, deadline=None)
@given(CONSTANTS, SMALL, SMALL)
def test_derivation_rules_over_radical_constants_are_exact(c, a, b):
    """∂ atan(c·x + a) = c/(1 + (c·x + a)²), ∂ log|x² + c| = 2x/(x² + c), products and chain rules:
    0 exactly (no numeric fallback); atan(c·x) is neither atan(x) nor a multiple of it."""
    assert exact_zero(sp.diff(sp.atan(c * x + a), x) - c / (1 + (c * x + a) ** 2))
    assert exact_zero(sp.diff(y * sp.log(x ** 2 + c * b), x) - 2 * x * y / (x ** 2 + c * b))
    assert exact_zero(sp.diff(sp.exp(b * sp.atan(c * x)) * sp.log(1 + c * y ** 2), y)
                      - sp.exp(b * sp.atan(c * x)) * 2 * c * y / (1 + c * y ** 2))
    assert not exact_zero(sp.atan(c * x) - sp.atan(x)) and not exact_zero(sp.atan(c * x) - b * sp.atan(x))
    assert not exact_zero(sp.log(x + c) - sp.log(x) - b)


@settings(max_examples=15, deadline=None)
@given(CONSTANTS, SMALL)
def test_identities_among_atoms_over_radical_constants_are_never_independent(c, a):
    """atan(c·w) + atan(1/(c·w)) = π/2 (w > 0), log|w² − c²| = log|w − c| + log|w + c|,
    log(a·(w + c)) = log a + log(w + c): dependent primitives are never given independent values
    (the gradients' rank finds the dependency, the zero test falls back to numbers: True), and the
    perturbed identities are not zero."""
    o = GenericOracle(seed=0)
    assert o.is_zero(sp.atan(c * w) + sp.atan(1 / (c * w)) - sp.pi / 2)
    assert o.is_zero(sp.log(w ** 2 - c ** 2) - sp.log(w - c) - sp.log(w + c))
    assert o.is_zero(sp.log(a * w + a * c) - sp.log(a) - sp.log(w + c))
    assert not o.is_zero(sp.atan(c * w) + sp.atan(1 / (c * w)) - sp.pi / 4)
    assert not o.is_zero(sp.log(w ** 2 - c ** 2) - sp.log(w - c) - 2 * sp.log(w + c))


def test_gradient_rank_decides_the_dependencies():
    atan_r3 = ("atanx", R3 * x)
    assert gradients_independent((atan_r3, ("atanx", R3 * x + 1), ("log", x)))
    assert not gradients_independent((atan_r3, ("atanx", ext_atan_normal(1 / (R3 * x))[1])))
    assert not gradients_independent((("logx", x - R3), ("logx", x + R3), ("log", x ** 2 - 3)))
    assert gradients_independent((("logx", x - R3), ("log", x ** 2 - 3)))
    assert ext_items([sp.atan(R3 * x) + sp.log(1 + C5 * x ** 2) * sp.log(x)]) == [
        ("atanx", R3 * x), ("logx", C5 * x ** 2 + 1)]


def _model(tmp_path, coupled: bool) -> str:
    eqs = {"x1": "x2 + atan(sqrt(3)*x1)", "x2": "x3 + x1*log(1 + sqrt(3)*x2**2)" + (" + x4**2" if coupled else ""),
           "x3": "x4 + 2*atan(x2 + 5**(1/3))", "x4": "x5 - x3*atan(sqrt(7)*x1*x2)", "x5": "x6 + exp(x1)",
           "x6": "u + 3**(1/4)*log(x1**2 + sqrt(3))"}
    return write_model(tmp_path, "ext_atan", eqs)


@pytest.mark.parametrize("coupled", [False, True])
def test_strict_feedback_with_atan_and_log_over_radicals_is_decided_exactly(tmp_path, coupled):
    """Issue 19's acceptance line 2 with atan(√3·x1), log(1 + √3·x2²), atan(x2 + 5^(1/3)): flat with
    the certified output x1, the coupled twin not flat; no numeric fallback; the report lists the atoms."""
    result = check(load_model(_model(tmp_path, coupled)), CheckOptions()).to_dict()
    gen = result["assumptions"]["genericity"]
    assert gen["numeric_fallbacks"] == 0
    assert {"atom": "atan(sqrt(7)*x1*x2)", "rule": "d atan(a) = da / (1 + a^2)"} in gen["tower"]
    if coupled:
        assert result["verdict"] == "not_flat"
    else:
        assert result["verdict"] == "flat" and result["flat_output"] == ["x1"]
        assert {"atom": "atan(sqrt(3)*x1)", "rule": "d atan(a) = da / (1 + a^2)"} in gen["tower"]


def test_the_ring_reads_primitives_over_radicals_and_refuses_dependent_ones():
    """kernel/ring.py: atan(√3·x) and log(x + √3) are ring generators with the oracle's values and
    their derivation rules (∂ atan(√3x) = √3/(1 + 3x²) exactly); a model whose primitives over E are
    dependent (atan(√3x), atan(1/(√3x))) is refused (the oracle decides it, by numbers)."""
    from flatcli.kernel.generic import GenericPoint
    from flatcli.kernel.modular import evaluate_ext
    from flatcli.kernel.ring import try_ring
    exprs = [sp.atan(R3 * x) * y, sp.log(x + R3)]
    R = try_ring((x, y), exprs)
    assert R is not None
    pt = GenericPoint(0, 1)
    for e in exprs:
        assert R.value_mod(R.convert(e), pt) == evaluate_ext(e, pt)
        assert R.value_mod(R.partial(R.convert(e), 0), pt) == evaluate_ext(sp.diff(e, x), pt)
    assert try_ring((x,), [sp.atan(R3 * x) + sp.atan(1 / (R3 * x))]) is None
    assert try_ring((x,), [sp.log(x ** 2 - 3) * sp.log(x - R3) * sp.log(x + R3)]) is None


def test_ring_values_never_raise_and_unchecked_primitives_are_checked_at_the_next_use():
    """At a point where the oracle met atan(1/(√3x)), the ring of atan(√3x) reads its generator
    without the per-point check (its own primitives are independent: no NotExact out of the ring);
    the next checked use of atan(√3x) there finds the dependency and falls back (NotExact)."""
    from flatcli.kernel.generic import PRIME, GenericPoint, NotExact
    from flatcli.kernel.modular import evaluate_mod
    from flatcli.kernel.ring import try_ring
    pt = GenericPoint(0, 3)
    evaluate_mod(sp.atan(1 / (R3 * x)), pt)
    R = try_ring((x,), [sp.atan(R3 * x)])
    assert R.value_mod(R.convert(sp.atan(R3 * x)), pt) == -evaluate_mod(sp.atan(-R3 * x), GenericPoint(0, 3)) % PRIME
    with pytest.raises(NotExact):
        evaluate_mod(sp.atan(R3 * x) * x, pt)
