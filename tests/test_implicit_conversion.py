"""implicit_to_explicit's branch-free back-substitution (kernel/jets.py): triangular nonlinear
systems are solved exactly; a system nonlinear in every highest derivative is refused at once
(sympy.solve on such systems ran without bound on rewritten mechanical models)."""
import time

import pytest
import sympy

from flatcli.checks.options import CheckOptions
from flatcli.kernel.jets import ConversionError, implicit_to_explicit
from flatcli.model import jet_symbol

x, y, z = sympy.symbols("x y z", real=True)
dx, dy, dz = (jet_symbol(v, 1) for v in (x, y, z))


def test_a_triangular_nonlinear_system_is_solved_by_back_substitution():
    # no jointly linear choice of two highest derivatives (dy and dz enter squared), but dy - dz**2 = 0
    # is linear in dy, and then the first equation in dx
    eqs = [dx + dy ** 2 + sympy.sin(x) * dz ** 2, dy - dz ** 2]
    s = implicit_to_explicit([x, y, z], eqs, CheckOptions().oracle())
    assert s.inputs == (dz,)
    f = dict(zip(s.states, s.f))
    assert sympy.expand(f[y] - dz ** 2) == 0
    assert sympy.expand(f[x] + dz ** 4 + sympy.sin(x) * dz ** 2) == 0


def test_equations_nonlinear_in_every_highest_derivative_are_refused_quickly():
    eqs = [dx ** 2 + dy ** 2 - x - dz, dx * dy + dy ** 2 * dz - y]
    t = time.perf_counter()
    with pytest.raises(ConversionError, match="nonlinear in every remaining highest derivative"):
        implicit_to_explicit([x, y, z], eqs, CheckOptions().oracle())
    assert time.perf_counter() - t < 5
