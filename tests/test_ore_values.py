"""The Smith decomposition of P(F) on values (flatcli.kernel.ore_values, flatcli.checks.smith.values)."""
import os
import random
import sys

import pytest
import sympy as sp

from flatcli.checks.options import CheckOptions
from flatcli.checks.smith import verdict as SV
from flatcli.checks.smith.values import THEOREM_FROBENIUS, decide_on_values
from flatcli.checks.smith.variational import variational_system
from flatcli.kernel.generic import PRIME
from flatcli.kernel.ore_smith import smith
from flatcli.kernel.ore_values import ValueRing, integrable_at, omega_at_point
from flatcli.loader import load_model
from flatcli.model import Model
from flatcli.rewrite import rewrite_model

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from invariance_cores import CORES  # noqa: E402

MODELS = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "models")
x, y, th, u, phi = sp.symbols("x y theta u phi")


def _random_ser(rng, R, T):
    return R.from_list([[rng.randrange(PRIME) for _ in range(R.N + 1)] for _ in range(T)])


def _apply(R, a, f):
    """(Σ a_k D^k) f for a series f: the operator acting on a function (values and gradients)."""
    out = None
    g = f
    for k, c in enumerate(a):
        t = R.mul(c, g)
        out = t if out is None else R.add(out, t)
        g = R.deriv(g)
    return out


def _entrywise_product(a, b, N):
    """The Cauchy product of two series of dual numbers entry by entry (the loop dual_pack replaces)."""
    out = []
    for k in range(min(len(a), len(b))):
        v, g = 0, [0] * N
        for i in range(k + 1):
            x0, y0 = a[i][0], b[k - i][0]
            v += x0 * y0
            g = [w + x0 * yg + y0 * xg for w, xg, yg in zip(g, a[i][1:], b[k - i][1:])]
        out.append([v % PRIME] + [w % PRIME for w in g])
    return out


def test_packed_cauchy_product_is_the_entrywise_one():
    """kernel/dual_pack.cauchy (Kronecker substitution, gradients packed in 192-bit slots, reduced mod
    2^61 - 1 on the packed integer) gives the numbers of the entry-by-entry loop, Python ints: zeros,
    p - 1 everywhere, lengths 1 to 16; reduced_slots on slot values up to 2^143."""
    from gmpy2 import pack
    from flatcli.kernel.dual_pack import SLOT_BITS, cauchy, reduced_slots
    rng = random.Random(5)
    for trial in range(300):
        N = rng.choice([1, 2, 5, 30])
        zp = rng.random()
        a, b = ([[0 if rng.random() < zp else rng.randrange(PRIME) for _ in range(N + 1)]
                 for _ in range(rng.randint(1, 16))] for _ in range(2))
        T = min(len(a), len(b))
        got = cauchy(a, b, T, N)
        assert got == _entrywise_product(a, b, N), trial
        assert all(type(v) is int for d in got for v in d)
    top = [[PRIME - 1] * 31 for _ in range(16)]
    assert cauchy(top, top, 16, 30) == _entrywise_product(top, top, 30)
    big = [0, 1, PRIME - 1, PRIME, PRIME + 1, 2 * PRIME, 2 ** 61, 2 ** 122, 2 ** 143 - 1] + \
        [rng.randrange(2 ** 143) for _ in range(200)]
    assert reduced_slots(pack(big, SLOT_BITS), len(big)) == [v % PRIME for v in big]
    R = ValueRing(4)
    a, b = _random_ser(rng, R, 9), _random_ser(rng, R, 7)
    assert R.to_list(R.mul(a, b)) == _entrywise_product(R.to_list(a), R.to_list(b), 4) and R.work == 28


def test_product_and_divisions_are_exact_on_values():
    rng = random.Random(3)
    R = ValueRing(3)
    T = 12
    a = [_random_ser(rng, R, T) for _ in range(3)]
    b = [_random_ser(rng, R, T) for _ in range(2)]
    f = _random_ser(rng, R, T)
    ab = R.pmul(a, b)
    lhs, rhs = R.to_list(_apply(R, ab, f)), R.to_list(_apply(R, a, _apply(R, b, f)))
    n = min(len(lhs), len(rhs))
    assert n > 0 and lhs[:n] == rhs[:n]                 # (ab) f = a (b f): eq. (21)
    for left in (True, False):
        q, r = R.divmod(a, b, left)
        assert len(r) < len(b)
        back = R.padd(R.pmul(b, q) if left else R.pmul(q, b), r)
        assert len(back) == len(a)
        for c1, c2 in zip(back, a):
            c1, c2 = R.to_list(c1), R.to_list(c2)
            n = min(len(c1), len(c2))
            assert n > 0 and c1[:n] == c2[:n]


def _variational(model):
    return variational_system(SV.plain_model(model), CheckOptions().oracle())


@pytest.mark.parametrize("name", ["mi_car_1_trailer", "mi_uncontrollable_3x2", "mi_pvtol", "mi_chained_4"])
def test_hyper_regularity_on_values_agrees_with_the_symbolic_smith_form(name):
    V = _variational(load_model(os.path.join(MODELS, name + ".yaml")))
    dec = decide_on_values(V)
    assert dec is not None and dec.points >= 2
    assert dec.hyper_regular == smith(V.P).hyper_regular


def test_w0_of_the_car_is_integrable_and_a_perturbed_form_is_not():
    car = Model(name="car", path="", sha256="", kind="explicit", states=(x, y, th), inputs=(u, phi),
                equations=(u * sp.cos(th), u * sp.sin(th), u * sp.tan(phi)))
    V = _variational(car)
    dec = decide_on_values(V)
    assert dec.hyper_regular and dec.integrable is True
    orc = CheckOptions().oracle()
    P = [[list(e.coeffs) for e in row] for row in V.P.rows]
    pw = omega_at_point(V.system, orc.point(0), V.variables, P, 6)
    assert integrable_at(pw) is True
    # add dθ ∧ du to dω_1 (jet coordinates: x, y, θ, u, φ, u', φ', ...): not ≡ 0 mod ω = span(dx, dy)
    N = len(pw.omega[0])
    unit = [[1 if i == k else 0 for i in range(N)] for k in range(N)]
    pw.domega[0].append((unit[2], unit[3]))
    assert integrable_at(pw) is False


def test_rewritten_chain_is_flat_by_frobenius_when_the_symbolic_decomposition_swells():
    model = rewrite_model(CORES["core_chained_6"](), 0, False, True)
    res = SV.check(model, CheckOptions())
    assert res.verdict == "flat" and res.theorem == THEOREM_FROBENIUS
    assert res.evidence["values"]["w0_integrable"] is True
    assert res.assumptions["genericity"]["points"] >= 2


def test_work_bound_reached_then_flat_on_values_names_the_bound(monkeypatch):
    monkeypatch.setattr(SV, "WORK_LIMIT", 10)
    res = SV.check(CORES["core_chained_4"](), CheckOptions())
    assert res.verdict == "flat" and res.theorem == THEOREM_FROBENIUS and res.flat_output is None
    assert "work bound of 10" in res.reason and "not integrated" in res.reason


def test_not_hyper_regular_on_values_without_tangent_ranks():
    model = Model(name="unc", path="", sha256="", kind="explicit", states=(x, y), inputs=(u,),
                  equations=(u, -y))
    V = _variational(model)
    dec = decide_on_values(V)
    assert dec.hyper_regular is False and dec.integrable is None
    res = SV._value_result(SV.CheckResult(SV.TEST, "inconclusive", "", "bound"), V, CheckOptions(), None)
    assert res.verdict == "not_flat" and "Prop. 3" in res.theorem


def test_implicit_models_on_values():
    from flatcli.model import jet_symbol
    z = sp.Symbol("z")

    def implicit(name, variables, eqs):
        return Model(name=name, path="", sha256="", kind="implicit", variables=tuple(variables), implicit=tuple(eqs))
    car = implicit("car_implicit", (x, y, th), (jet_symbol(x, 1) * sp.sin(th) - jet_symbol(y, 1) * sp.cos(th),))
    torsion = implicit("torsion", (x, y, z), (jet_symbol(x, 1) - y, jet_symbol(z, 1) + z))    # z' = -z
    dec = decide_on_values(_variational(car))
    assert dec.hyper_regular and dec.integrable is True
    dec = decide_on_values(_variational(torsion))
    assert dec.hyper_regular is False and dec.degrees[0] == [0, 1]


def test_another_decomposition_makes_w0_integrable_after_a_change_of_coordinates():
    # rewritten kinematic car: no pair of coordinates is a flat output; the default decomposition's W_0 is
    # not integrable, the one leaving two other columns free is (Frobenius: flat, M of degree 0)
    model = rewrite_model(load_model(os.path.join(MODELS, "mi_kinematic_car.yaml")), 0, True, True)
    V = _variational(model)
    dec = decide_on_values(V)
    assert dec.hyper_regular and dec.integrable is True and dec.preference is not None
    assert 1 <= dec.preferences_tried <= 8
    res = SV.check(model, CheckOptions())
    assert res.verdict == "flat" and res.theorem == THEOREM_FROBENIUS and "free" in res.reason


def test_trajectory_memo_returns_the_same_series_in_a_new_dict():
    """SeriesEval.trajectory remembers the series for the same system and point objects, truncation and
    options: equal to a fresh Picard iteration, a new dict each call, another point another series."""
    from flatcli.kernel import series as S
    from flatcli.kernel.generic import GenericOracle
    V = variational_system(SV.plain_model(load_model(os.path.join(MODELS, "mi_pvtol.yaml"))),
                           GenericOracle(seed=0))
    pt = V.F.oracle.point(0)
    ev = S.SeriesEval(V.system, pt, 6, 8)
    first = ev.trajectory()
    first["extra"] = None                       # a caller's addition stays its own
    again = S.SeriesEval(V.system, pt, 6, 8).trajectory()
    assert "extra" not in again and again == ev._trajectory()
    other = S.SeriesEval(V.system, V.F.oracle.point(1), 6, 8).trajectory()
    assert other != again and other == S.SeriesEval(V.system, V.F.oracle.point(1), 6, 8)._trajectory()
