"""The reduction test's caches are freed by reference counting (issue 15 item 1): no reference cycle
keeps a Differ alive; the cyclic collector is paused around a case tree and restored, and a case tree
stopped by the job's time budget ends without traversing or freeing its caches; the Q(λ) and λ-batch
evaluations are safe points of the time budget."""
import gc
import weakref

import pytest
import sympy

from flatcli.checks.reduction.collector import collector_paused
from flatcli.checks.reduction.points import LambdaBatch, SymbolicPoint
from flatcli.kernel import deadline
from flatcli.kernel.dag_oracle import FixedPoint, IdMemo
from flatcli.kernel.dag_walk import dag_sstr, evaluated
from flatcli.kernel.restrict import Differ


def test_xreplace_leaves_no_reference_cycle():
    x, y, lam = sympy.symbols("x y lam")
    gc.disable()
    try:
        D = Differ()
        e = D.add([D.mul([x, D.pow(y, 2)]), D.mul([lam, x])])
        out = D.xreplace(e, {lam: sympy.Integer(3)})
        assert evaluated(out) == x * y ** 2 + 3 * x
        ref = weakref.ref(D)
        del D
        assert ref() is None           # freed by reference counting alone
    finally:
        gc.enable()


class _Caches:
    pass


def test_collector_paused_restores_the_state_and_parks_the_caches_of_a_stopped_block():
    assert gc.isenabled()
    with collector_paused():
        assert not gc.isenabled()
    assert gc.isenabled()
    caches = _Caches()
    ref = weakref.ref(caches)
    try:
        with pytest.raises(deadline.TimeBudgetReached):
            with collector_paused(keep=(caches,)):
                raise deadline.TimeBudgetReached("a time limit")
        assert gc.isenabled()
        assert gc.get_freeze_count() > 0       # the block's objects: in the permanent generation
        del caches
        assert ref() is not None               # parked: not freed on the way out of the block
        with collector_paused():
            assert ref() is None               # released when the next block starts
        caches = _Caches()
        ref = weakref.ref(caches)
        with pytest.raises(MemoryError):
            with collector_paused(keep=(caches,)):
                raise MemoryError
        del caches
        assert ref() is None                   # another exception: freed at once (the result needs the memory)
    finally:
        gc.unfreeze()
    gc.disable()
    try:
        with collector_paused():
            pass
        assert not gc.isenabled()      # it stays off if it was off
    finally:
        gc.enable()


def test_symbolic_and_batch_evaluations_are_safe_points_of_the_time_budget():
    x, lam = sympy.symbols("x lam")
    e = x * lam + x ** 2
    deadline.arm(-1.0)                 # the soft deadline has passed
    try:
        with pytest.raises(deadline.TimeBudgetReached):
            SymbolicPoint((lam,), 0, 0).ev(e)
        point = FixedPoint(0, 0)
        with pytest.raises(deadline.TimeBudgetReached):
            LambdaBatch(point, lam, [1, 2, 3], IdMemo(), Differ()).vec(e)
    finally:
        deadline.disarm()
    assert SymbolicPoint((lam,), 0, 0).ev(e)       # not armed: evaluated


def test_dag_sstr_is_sympys_text_of_a_shared_dag():
    x, y, z = sympy.symbols("x y z")
    e = sympy.sin(x) / (1 + y)
    for _ in range(5):
        e = sympy.Mul(e, sympy.Add(e, x, evaluate=False), evaluate=False) - y / e + sympy.Float(1.5) * z
    assert dag_sstr(e) == sympy.sstr(e)
    assert dag_sstr(sympy.Float(0.25)) == sympy.sstr(sympy.Float(0.25))
