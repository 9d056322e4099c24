"""The reduction test's caches are freed by reference counting (issue 15 item 1): no reference cycle
keeps a Differ alive."""
import gc
import weakref

import sympy

from flatcli.kernel.restrict import Differ, evaluated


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
