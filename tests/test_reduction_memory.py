"""The reduction test's caches are freed by reference counting (issue 15 item 1): no reference cycle
keeps a Differ alive, and the cyclic collector is paused and restored around a case tree."""
import gc
import weakref

import pytest
import sympy

from flatcli.checks.reduction.collector import collector_paused
from flatcli.kernel.restrict import Differ, evaluated


def test_collector_paused_restores_the_state():
    assert gc.isenabled()
    with collector_paused():
        assert not gc.isenabled()
    assert gc.isenabled()
    with pytest.raises(RuntimeError):
        with collector_paused():
            raise RuntimeError("a time limit")
    assert gc.isenabled()
    gc.disable()
    try:
        with collector_paused():
            pass
        assert not gc.isenabled()      # it stays off if it was off
    finally:
        gc.enable()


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
