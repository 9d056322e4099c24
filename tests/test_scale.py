"""Scale (issue 18 item 2): the coordinate levels of the derived flag, the sparse Jacobian of a
ring field, the sparse exact kernel and the demand-driven sparse Taylor mode give the answers of
the general code paths, and the strict-feedback system that once exploded is decided quickly."""
import random
import time
from fractions import Fraction

import pytest
import sympy as sp

from flatcli.checks.derived import single_input_check
from flatcli.checks.derived_multi import multi_input_check
from flatcli.checks.options import CheckOptions
from flatcli.kernel.distributions import (derived_flag, fields_rank_generic, system_distribution,
                                          system_manifold)
from flatcli.kernel.generic import GenericPoint, PointMatrix, nullspace_at
from flatcli.kernel.jets import ExplicitSystem
from flatcli.kernel.ring import try_ring
from flatcli.kernel.ring_fields import RingField, lazy_bracket
from flatcli.kernel.series import SeriesEval
from flatcli.kernel.sparse_series import SparseTaylor, sparse_nullspace_q, sparse_row

OPT = CheckOptions()
u, v = sp.symbols("u v", real=True)


def _sympy_flag(system: ExplicitSystem):
    """The flag computed on sympy tuples (the general path, no ring fields)."""
    M = system_manifold(system)
    X0, V = system_distribution(system, M)
    return derived_flag(M, tuple(X0), [tuple(f) for f in V], OPT.oracle())


def _systems():
    x = sp.symbols("x1:7", real=True)
    yield ExplicitSystem(x, (u,), x[1:] + (u,))                                      # chain
    yield ExplicitSystem(x, (u,), tuple(x[i + 1] + (x[i - 1] * x[i] / 2 if i else 0)  # strict feedback
                                        for i in range(5)) + (u,))
    yield ExplicitSystem(x[:4], (u, v), (x[1], u, x[3] + x[0] ** 2, v))               # two chains, coupled
    # leaves the coordinate levels: [X0, ∂x3] = −(∂x2 + 2 x3 ∂x1) has two new coordinates
    yield ExplicitSystem(x[:3], (u,), (x[1] + x[2] ** 2, x[2], u))
    yield ExplicitSystem(x[:3], (u,), (x[1] * u, x[2], u))                          # not involutive
    yield ExplicitSystem(x[:3], (u,), (x[0], x[2], u))                              # not controllable


def test_coordinate_levels_agree_with_the_general_flag():
    for system in _systems():
        M = system_manifold(system)
        X0, V = system_distribution(system, M)
        assert isinstance(X0, RingField)
        fast = derived_flag(M, X0, V, OPT.oracle())
        slow = _sympy_flag(system)
        assert fast.dims() == slow.dims(), system.f
        assert fast.involutive == slow.involutive, system.f
        o = OPT.oracle()
        for a, b in zip(fast.levels, slow.levels):   # the same distributions, level by level
            both = [tuple(f) for f in a] + list(b)
            assert fields_rank_generic(o, both, 1) == len(a) == len(b)


def test_the_strict_feedback_flag_is_read_from_coordinate_fields():
    # x_i' = x_(i+1) + x_(i-1) x_i / 2: every level is span{∂u, ∂x_n, ..., ∂x_(n-k+1)}, so its
    # generators are coordinate fields (no bracket of earlier brackets is multiplied out)
    n = 12
    x = sp.symbols(f"x1:{n + 1}", real=True)
    system = ExplicitSystem(x, (u,), tuple(x[i + 1] + (x[i - 1] * x[i] / 2 if i else 0)
                                           for i in range(n - 1)) + (u,))
    M = system_manifold(system)
    X0, V = system_distribution(system, M)
    flag = derived_flag(M, X0, V, OPT.oracle())
    assert flag.dims() == list(range(n, -1, -1)) and all(flag.involutive)
    for k, level in enumerate(flag.levels):
        supports = sorted(tuple(f.support()) for f in level)
        assert supports == [(c,) for c in range(1 + n - k, 2 + n)]


def test_sparse_jacobian_and_structural_columns_equal_the_dense_ones():
    a, b, c = sp.symbols("a b c", real=True)
    exprs = [a * sp.cos(b), b ** 2 + sp.exp(c), sp.sin(a - c) * b / (1 + a ** 2), sp.Integer(3)]
    R = try_ring((a, b, c, u), exprs)
    X = RingField(R, [R.convert(e) for e in exprs])
    pt = GenericPoint(0, 2)
    J = X.jacobian_mod(pt)
    structure = X.structural_columns()
    for j in range(4):
        for i in range(4):
            d = R.partial(X.elems[i], j)
            assert J.get(j, {}).get(i, 0) == (R.value_mod(d, pt) if d else 0)
            assert not d or i in structure.get(j, [])
        E = RingField(R, [R.one if i == j else R.zero for i in range(4)])
        assert E.jacobian_mod(pt) == {}
        lazy = lazy_bracket(X, E)
        assert lazy.values_mod(pt) == tuple(R.value_mod(-R.partial(e, j), pt) for e in X.elems)
        assert set(lazy.support()) <= set(structure.get(j, []))


def test_sparse_exact_kernel_equals_the_dense_one():
    rng = random.Random(18)
    for _ in range(200):
        nr, nc = rng.randint(1, 7), rng.randint(1, 8)
        rows = [[Fraction(rng.randint(-3, 3), rng.randint(1, 4)) if rng.random() < 0.4 else Fraction(0)
                 for _ in range(nc)] for _ in range(nr)]
        if rng.random() < 0.3:
            rows.append([p + q for p, q in zip(rows[0], rows[-1])])      # a dependent row
        sparse = [{j: x for j, x in enumerate(r) if x} for r in rows]
        assert sparse_nullspace_q(sparse, nc) == nullspace_at(PointMatrix(rows, True))


def test_demand_driven_taylor_rows_equal_the_full_series():
    # each node's series is computed only as far as y, ..., y^(T-1) need it: the rows are those of
    # the full computation (which is what a node needed by nothing would have given before)
    x = sp.symbols("x1:6", real=True)
    f = (x[1] + x[0] * x[2], x[2] / (1 + x[0] ** 2), x[3] + x[1] ** 2, x[4], u)
    system = ExplicitSystem(x, (u,), f)
    pt = GenericPoint(0, 3)
    rows = SparseTaylor(system, pt, 7, 9).jet_rows([x[0], x[1] * x[3]])
    dense = SeriesEval(system, pt, 7, 9, unknown_constants=True).jet_rows([x[0], x[1] * x[3]])
    assert [[sparse_row(r) for r in level] for level in dense] == rows


def _strict_feedback(n: int) -> ExplicitSystem:
    """x_i' = x_(i+1) + x_(i-1) x_i / 2, x_n' = u (benchmarks/bench_scale.py, flat output x1)."""
    x = sp.symbols(f"x1:{n + 1}", real=True)
    return ExplicitSystem(x, (u,), tuple(x[i + 1] + (x[i - 1] * x[i] / 2 if i else 0)
                                         for i in range(n - 1)) + (u,))


def test_a_40_state_strict_feedback_system_is_flat_in_seconds():
    # before the coordinate levels and the demand-driven series: 15 s at 15 states, > 120 s at 20
    t = time.perf_counter()
    res = single_input_check(_strict_feedback(40), OPT.oracle(), OPT)
    assert res.verdict == "flat" and res.flat_output == ["x1"]
    assert res.evidence["certificate"]["ok"]
    assert time.perf_counter() - t < 60


def test_a_150_state_strict_feedback_chain_and_four_such_blocks_of_200_states_are_flat():
    # issue 18 item 2: 41 s and 4.3 s before the reduced cotangent recursion of the certificate
    # (kernel/reduced_jets.py), the chain's certificate then O(n^4); under a second each now
    t = time.perf_counter()
    res = single_input_check(_strict_feedback(150), OPT.oracle(), OPT)
    assert res.verdict == "flat" and res.flat_output == ["x1"]
    assert res.evidence["certificate"]["ok"] and res.evidence["certificate"]["order"] == 150
    res = multi_input_check(_brunovsky(200, prefix="b", coupling=sp.Rational(1, 2)), OPT.oracle(), OPT)
    assert res.verdict == "flat" and res.flat_output == ["b1_1", "b2_1", "b3_1", "b4_1"]
    assert res.evidence["certificate"]["ok"] and res.evidence["certificate"]["order"] == 50
    assert time.perf_counter() - t < 60


def _brunovsky(n: int, m: int = 4, prefix: str = "c", coupling=0) -> ExplicitSystem:
    """m chains of n/m integrators, or (coupling a ≠ 0) of strict-feedback blocks
    c_i' = c_(i+1) + a c_(i-1) c_i (benchmarks/bench_scale.py); flat outputs the heads."""
    us = sp.symbols(f"u1:{m + 1}", real=True)
    states, eqs = [], []
    for j in range(m):
        c = sp.symbols(f"{prefix}{j + 1}_1:{n // m + 1}", real=True)
        states += c
        eqs += [c[i + 1] + (coupling * c[i - 1] * c[i] if i else 0) for i in range(n // m - 1)] + [us[j]]
    return ExplicitSystem(tuple(states), us, tuple(eqs))


def test_four_brunovsky_chains_of_300_states_are_flat_with_their_heads():
    # 56.5 s before the coordinate levels and the sparse ansatz rows; about 1 s now
    res = multi_input_check(_brunovsky(300), OPT.oracle(), OPT)
    assert res.verdict == "flat" and res.flat_output == ["c1_1", "c2_1", "c3_1", "c4_1"]
    assert res.evidence["brunovsky_indices"] == [75, 75, 75, 75] and res.evidence["certificate"]["ok"]


@pytest.mark.slow
def test_a_1000_state_chain_is_flat_within_the_issue_bound():
    n = 1000
    xs = sp.symbols(f"c0:{n}", real=True)
    t = time.perf_counter()
    res = single_input_check(ExplicitSystem(tuple(xs), (u,), tuple(xs[1:]) + (u,)), OPT.oracle(), OPT)
    assert res.verdict == "flat" and res.flat_output == ["c0"] and res.evidence["certificate"]["ok"]
    assert time.perf_counter() - t < 60


def _car_with_trailers(n: int) -> ExplicitSystem:
    """The kinematic car pulling n trailers (benchmarks/systems.py), unit hitch lengths."""
    th = sp.symbols(f"th0:{n + 1}", real=True)
    px, py, w = sp.symbols("px py w", real=True)
    f, vel = [u * sp.cos(th[0]), u * sp.sin(th[0]), w], u
    for i in range(1, n + 1):
        f.append(vel * sp.sin(th[i - 1] - th[i]))
        vel = vel * sp.cos(th[i - 1] - th[i])
    return ExplicitSystem((px, py) + th, (u, w), tuple(f))


def test_the_flag_of_the_car_with_trailers_never_multiplies_out_its_deep_brackets():
    # issue 15 item 2: ad_A^k B of the car with n trailers swells about 4.5 times per bracket when
    # multiplied out; the flag reads their values and Jacobians from series along the flow of A
    # (kernel/ring_flows.py), so the deep levels stay lazy and the flag is the one of the sympy path
    s = _car_with_trailers(6)
    M = system_manifold(s)
    X0, V = system_distribution(s, M)
    t = time.perf_counter()
    flag = derived_flag(M, X0, V, OPT.oracle())
    took = time.perf_counter() - t
    assert flag.dims() == [9, 7, 6, 5, 4, 3, 2, 1, 0] and flag.involutive[:2] == [True, False]
    deep = flag.levels[-1][-3:]
    assert all(isinstance(f, RingField) and not f.has_elems() for f in deep)
    small = _car_with_trailers(2)
    assert derived_flag(system_manifold(small), *system_distribution(small, system_manifold(small)),
                        OPT.oracle()).dims() == _sympy_flag(small).dims()
    assert took < 20
