"""kernel/packed_series (series of dual numbers with packed gradients) gives the numbers of the
entry-by-entry loops it replaced in kernel/ore_values.ValueRing (sums, scalings, Cauchy products,
d/dt, inverses; polynomial products and divisions of Lévine 2011 eq. (21) on values)."""
import random

import pytest

from flatcli.kernel.generic import PRIME, SingularPoint
from flatcli.kernel.ore_values import Exhausted, ValueRing
from flatcli.kernel.packed_series import SLOT_BITS, masks, pack, reduce_full, unpack

p = PRIME


def _add(a, b, sign=1):
    return [[(x + sign * y) % p for x, y in zip(ca, cb)] for ca, cb in zip(a, b)]


def _scal(c, a):
    return [[c * x % p for x in d] for d in a]


def _mul(a, b, N):
    out = []
    for k in range(min(len(a), len(b))):
        v, g = 0, [0] * N
        for i in range(k + 1):
            x, y = a[i], b[k - i]
            v += x[0] * y[0]
            g = [u + x[0] * yg + y[0] * xg for u, xg, yg in zip(g, x[1:], y[1:])]
        out.append([v % p] + [u % p for u in g])
    return out


def _deriv(a):
    return [[k * x % p for x in a[k]] for k in range(1, len(a))]


def _dmul(x, y):
    return [x[0] * y[0] % p] + [(x[0] * b + y[0] * a) % p for a, b in zip(x[1:], y[1:])]


def _inv(a, N):
    iv = pow(a[0][0], p - 2, p)
    b0 = [iv] + [(-iv * iv * g) % p for g in a[0][1:]]
    b = [b0]
    for k in range(1, len(a)):
        acc = _mul([[0] * (N + 1)] + a[1:k + 1], b[:k] + [[0] * (N + 1)], N)[k]
        b.append([(-v) % p for v in _dmul(b0, acc)])
    return b


def _ser(rng, N, T, zp):
    return [[0 if rng.random() < zp else rng.randrange(p) for _ in range(N + 1)] for _ in range(T)]


def test_packed_operations_are_the_entrywise_ones():
    rng = random.Random(11)
    for trial in range(400):
        N = rng.choice([0, 1, 3, 30, 72])
        zp = rng.choice([0, 0.3, 0.9, 1.0])
        R = ValueRing(N)
        a, b = _ser(rng, N, rng.randint(1, 16), zp), _ser(rng, N, rng.randint(1, 16), zp)
        if rng.random() < 0.3:
            a[0][0] = rng.randrange(1, p)
        A, B = R.from_list(a), R.from_list(b)
        assert R.to_list(A) == a
        assert R.to_list(R.add(A, B)) == _add(a, b), trial
        assert R.to_list(R.add(A, B, -1)) == _add(a, b, -1), trial
        c = rng.choice([0, 1, -1, 2, p - 1, rng.randrange(p), -7])
        assert R.to_list(R.scal(c, A)) == _scal(c, a), trial
        assert R.to_list(R.mul(A, B)) == _mul(a, b, N), trial
        T = min(len(a), len(b))
        assert R.work == T * (T + 1) // 2
        assert R.to_list(R.deriv(A)) == _deriv(a), trial
        assert R.is_zero(A) == (a[0][0] == 0)
        assert R.is_const(A) == (not any(a[0][1:]) and not any(any(d) for d in a[1:]))
        if a[0][0]:
            assert R.to_list(R.inv(A)) == _inv(a, N), trial
        else:
            with pytest.raises(SingularPoint):
                R.inv(A)
    top = [[p - 1] * 31 for _ in range(16)]
    R = ValueRing(30)
    assert R.to_list(R.mul(R.from_list(top), R.from_list(top))) == _mul(top, top, 30)
    with pytest.raises(Exhausted):
        R.is_zero(R.deriv(R.from_list(top[:1])))


def test_slot_reduction_up_to_2_143():
    rng = random.Random(2)
    big = [0, 1, p - 1, p, p + 1, 2 * p, 2 ** 61, 2 ** 122, 2 ** 143 - 1] + [rng.randrange(2 ** 143) for _ in range(200)]
    g = 0
    for i, v in enumerate(big):
        g += v << (SLOT_BITS * i)
    assert unpack(reduce_full(g, len(big)), len(big)) == [v % p for v in big]
    assert unpack(pack([5, 0, p - 1]), 3) == [5, 0, p - 1] and masks(0)[5] == 0


def test_polynomial_products_and_divisions_agree_with_the_lists():
    """(a·b) f = a (b f) and a = b·q + r on packed coefficients, read back as lists."""
    rng = random.Random(4)
    R = ValueRing(5)
    for trial in range(30):
        a = [R.from_list(_ser(rng, 5, 10, 0.2)) for _ in range(rng.randint(1, 3))]
        b = [R.from_list(_ser(rng, 5, 10, 0.2)) for _ in range(rng.randint(1, 3))]
        for poly in (a, b):             # leading coefficients nonzero at the point
            poly[-1] = R.from_list([[rng.randrange(1, p)] + [0] * 5] + R.to_list(poly[-1])[1:])
        for left in (True, False):
            q, r = R.divmod(a, b, left)
            back = R.padd(R.pmul(b, q) if left else R.pmul(q, b), r)
            assert len(back) == len(a), trial
            for c1, c2 in zip(back, a):
                l1, l2 = R.to_list(c1), R.to_list(c2)
                n = min(len(l1), len(l2))
                assert n > 0 and l1[:n] == l2[:n], trial


def test_packed_sincos_is_the_series_one():
    """SeriesEval.sincos in GF(p) on packed gradients (PackedOps.sincos) gives the lists of its loop."""
    from flatcli.kernel.packed_series import PackedOps
    from flatcli.kernel.series import SeriesEval

    class ListPath(SeriesEval):         # a subclass keeps the entry-by-entry loop
        pass
    rng = random.Random(3)
    for trial in range(120):
        N, T, zp = rng.choice([1, 4, 30, 72]), rng.randint(3, 16), rng.choice([0, .5, .95])
        g = _ser(rng, N, T, zp)
        s0, c0 = rng.randrange(p), rng.randrange(p)
        ev = object.__new__(ListPath)
        ev.p, ev.N, ev.T = p, N, T
        ev._circle = lambda arg: (c0, s0)
        ops = PackedOps(N)
        S, C = ops.sincos(ops.from_list(g), s0, c0, [0] + [pow(k, p - 2, p) for k in range(1, T)])
        assert (ops.to_list(S), ops.to_list(C)) == SeriesEval.sincos(ev, g, None), trial


@pytest.mark.parametrize("name", ["mi_pvtol", "mech_crane_2d", "si_magnetic_levitation", "mi_car_2_trailers",
                                  "mi_kapitsa_averaged", "mech_double_inverted_pendulum"])
def test_packed_evaluation_is_the_list_one(name):
    """SeriesEval.evaluate in GF(p) on packed series (trajectory, jet rows of the right-hand sides and of
    expressions with powers, tan, exp, atan, radicals) gives the lists of the entry-by-entry path."""
    import os
    import sympy as sp
    from flatcli.checks.options import CheckOptions
    from flatcli.kernel.generic import NotExact
    from flatcli.kernel.jets import model_to_explicit
    from flatcli.kernel.series import NoSeries, SeriesEval
    from flatcli.loader import load_model

    class ListPath(SeriesEval):         # a subclass keeps the entry-by-entry path (and no trajectory memo)
        pass
    models = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "models")
    model = load_model(os.path.join(models, name + ".yaml"))
    oracle = CheckOptions().oracle()
    system = model_to_explicit(model, oracle)
    x0, u0 = system.states[0], system.inputs[0]
    exprs = list(system.f) + [sp.tan(x0) / (1 + u0 ** 2), sp.exp(x0) * u0 - x0 ** -3, sp.atan(u0 * x0),
                              sp.Rational(3, 7) * system.f[0] ** 2]
    for order, extra in ((2, []), (6, []), (11, []), (6, [sp.sqrt(2 + x0 ** 2)])):
        got = []
        for cls in (SeriesEval, ListPath):
            ev = cls(system, oracle.point(0), order, order + 2)
            try:
                got.append((ev.trajectory(), ev.jet_rows(exprs + extra)))
            except (NoSeries, NotExact, SingularPoint, ZeroDivisionError) as exc:
                got.append(type(exc))
        assert got[0] == got[1], order
        assert extra or not isinstance(got[0], type), got[0]      # evaluated, not only refused


def test_online_trajectory_is_picards():
    """kernel/online_series (each coefficient once, order after order) gives the trajectory of Picard's
    iteration on a system with sums, products, negative powers, tan, exp, a parameter and rationals; a
    node it does not handle (log) leaves the trajectory to Picard's iteration."""
    import sympy as sp
    from flatcli.checks.options import CheckOptions
    from flatcli.kernel.jets import ExplicitSystem
    from flatcli.kernel.online_series import online_trajectory
    from flatcli.kernel.series import SeriesEval

    class ListPath(SeriesEval):
        pass
    a, b, c, u, v, k = sp.symbols("a b c u v k")
    f = (b * sp.cos(a) + u / 3, sp.tan(c) - sp.exp(a * b) * v, k * a ** 2 / (1 + b ** 2) - sp.sin(u) ** 3 * c ** -2)
    system = ExplicitSystem((a, b, c), (u, v), f)
    oracle = CheckOptions().oracle()
    for order, options in ((2, {}), (5, {}), (9, {}), (6, {"gradients": False}), (6, {"unknown_constants": True})):
        got = online_trajectory(SeriesEval(system, oracle.point(1), order, order + 1, **options))
        ref = ListPath(system, oracle.point(1), order, order + 1, **options).trajectory()
        assert got is not None and got == ref and list(got) == list(ref), (order, options)
    logged = ExplicitSystem((a, b, c), (u, v), f[:2] + (sp.log(1 + a ** 2),))
    assert online_trajectory(SeriesEval(logged, oracle.point(1), 5, 6)) is None


def test_packing_without_gmpy2_is_the_same(monkeypatch):
    """flatcli runs without gmpy2 (a bare interpreter): the pure-Python packing gives the same integers,
    for slot values beyond 64 bits too (the masks' 70-bit slots), and the same masks."""
    import flatcli.kernel.packed_series as ps
    rng = random.Random(5)
    cases = [[rng.randrange(1 << bits) for _ in range(n)] for bits in (10, 61, 64, 70, 143) for n in (0, 1, 7)]
    with_gmpy = [int(pack(v)) for v in cases]
    gmpy_masks = [tuple(int(x) for x in masks(n)) for n in (1, 3, 9)]
    monkeypatch.setattr(ps, "_gmpy_pack", None)
    monkeypatch.setattr(ps, "mpz", int)
    monkeypatch.setattr(ps, "_MASKS", {})
    assert [ps.pack(v) for v in cases] == with_gmpy
    assert [tuple(ps.masks(n)) for n in (1, 3, 9)] == gmpy_masks
    assert ps.unpack(ps.pack([3, PRIME - 1, 0]), 3) == [3, PRIME - 1, 0]
