"""Input elimination x' = f(x, u) -> F(x, x') = 0 (flatcli.kernel.eliminate)."""
import glob
import os

import pytest
import sympy

from flatcli.kernel.eliminate import (EliminationError, eliminate_inputs, is_control_affine, polynomialize,
                                      velocity)
from flatcli.kernel.generic import GenericOracle
from flatcli.kernel.jets import ExplicitSystem, implicit_to_explicit
from flatcli.model import Model

ACCEPTANCE = os.path.join(os.path.dirname(__file__), "..", "..", "shared", "acceptance")

x1, x2, x3, x4, u, u1, u2, v1, v2 = sympy.symbols("x1 x2 x3 x4 u u1 u2 v1 v2")
th, phi = sympy.symbols("theta phi")


def oracle():
    return GenericOracle(seed=0, points=3)


def vanishes_on_image(system: ExplicitSystem, F) -> bool:
    """F(x, f(x, u)) is generically zero."""
    subs = {velocity(x): e for x, e in zip(system.states, system.f)}
    return oracle().all_zero([sympy.sympify(e).xreplace(subs) for e in F])


def velocity_rank(system, F) -> int:
    vel = [velocity(x) for x in system.states]
    return oracle().rank([[sympy.diff(e, p) for p in vel] for e in F])


def check_elimination(system, elim):
    assert len(elim.equations) == system.n - system.m
    assert vanishes_on_image(system, elim.equations)
    assert velocity_rank(system, elim.equations) == system.n - system.m


def test_affine_driftless():
    s = ExplicitSystem((x1, x2, x3), (u1, u2), (u1, u2, x2 * u1))
    e = eliminate_inputs(s, oracle())
    assert e.method == "affine"
    check_elimination(s, e)
    assert e.velocities == (sympy.Symbol("x1'"), sympy.Symbol("x2'"), sympy.Symbol("x3'"))


def test_affine_with_drift_and_nonconstant_gain():
    # x1' = x2 + x1*u, x2' = x1**2 + u*cos(x2)
    s = ExplicitSystem((x1, x2), (u,), (x2 + x1 * u, x1 ** 2 + u * sympy.cos(x2)))
    e = eliminate_inputs(s, oracle())
    assert e.method == "affine"
    check_elimination(s, e)
    # u is recovered from the chosen row
    sol = dict(e.inputs_solution)
    row = e.input_rows[0]
    back = sol[u].xreplace({velocity(x): f for x, f in zip(s.states, s.f)})
    assert oracle().is_zero(back - u), row


def test_solve_quadratic_levine():
    s = ExplicitSystem((x1, x2), (u,), (u, u ** 2 / 2))
    e = eliminate_inputs(s, oracle())
    assert e.method == "solve"
    check_elimination(s, e)
    F = e.equations[0]
    p1, p2 = velocity(x1), velocity(x2)
    assert oracle().is_zero(F - (p2 - p1 ** 2 / 2)) or oracle().is_zero(F + (p2 - p1 ** 2 / 2))


def test_solve_with_trig_input_car():
    s = ExplicitSystem((x1, x2, th), (u, phi), (u * sympy.cos(th), u * sympy.sin(th), u * sympy.tan(phi)))
    e = eliminate_inputs(s, oracle())
    assert e.method == "solve"
    check_elimination(s, e)


def test_solve_accepts_branches_with_equal_equations():
    # u2 enters squared only: two branches of u2, one equation independent of the branch
    s = ExplicitSystem((x1, x2, x3), (u1, u2), (x2 + u1 * sympy.sin(x1), u1 ** 2 + u2 ** 2 * x3, u1))
    e = eliminate_inputs(s, oracle())
    assert e.method == "solve"
    check_elimination(s, e)


def test_groebner_cusp():
    s = ExplicitSystem((x1, x2), (u,), (u ** 2, u ** 3))
    e = eliminate_inputs(s, oracle())
    assert e.method == "groebner"
    check_elimination(s, e)
    p1, p2 = velocity(x1), velocity(x2)
    F = e.equations[0]
    assert oracle().is_zero(F - (p1 ** 3 - p2 ** 2)) or oracle().is_zero(F + (p1 ** 3 - p2 ** 2))


def test_groebner_circle_polynomialises_trig():
    s = ExplicitSystem((x1, x2), (u,), (sympy.cos(u), sympy.sin(u)))
    e = eliminate_inputs(s, oracle(), methods=("groebner",))
    check_elimination(s, e)
    p1, p2 = velocity(x1), velocity(x2)
    assert oracle().is_zero(e.equations[0] - (p1 ** 2 + p2 ** 2 - 1)) or \
        oracle().is_zero(e.equations[0] + (p1 ** 2 + p2 ** 2 - 1))


def test_groebner_with_state_trig_and_denominator():
    s = ExplicitSystem((x1, x2, x3), (u,), (u, u ** 2 / x1, sympy.sin(x2) * u))
    e = eliminate_inputs(s, oracle(), methods=("groebner",))
    check_elimination(s, e)


def test_polynomialize_rejects_exp():
    with pytest.raises(EliminationError):
        polynomialize([sympy.exp(u)])
    out, trig = polynomialize([sympy.cos(x1 - x2)])
    assert set(trig) == {x1, x2}


def test_redundant_inputs_rejected():
    s = ExplicitSystem((x1, x2), (u1, u2), (u1 + u2, x1))
    with pytest.raises(EliminationError, match="rank"):
        eliminate_inputs(s, oracle())


def test_no_input_rejected():
    s = ExplicitSystem((x1,), (), (x1,))
    with pytest.raises(EliminationError):
        eliminate_inputs(s, oracle())


def test_fully_actuated_gives_no_equation():
    s = ExplicitSystem((x1, x2), (u1, u2), (u1, u2 ** 3 + u1))
    e = eliminate_inputs(s, oracle())
    assert e.equations == ()


def test_is_control_affine_generic_not_structural():
    # (u + x1)**2 - u**2 - 2*u*x1 is affine in u although not written so
    s = ExplicitSystem((x1,), (u,), ((u + x1) ** 2 - u ** 2 - 2 * u * x1 + u,))
    assert is_control_affine(s, oracle())
    s2 = ExplicitSystem((x1,), (u,), (u ** 2,))
    assert not is_control_affine(s2, oracle())


def test_to_model_and_back_to_explicit():
    m = Model(name="kap", path="kap.yaml", sha256="", kind="explicit", states=(x1, x2, x3), inputs=(u,),
              equations=(x2 + u * sympy.sin(x1), (1 - u ** 2 * sympy.cos(x1)) * sympy.sin(x1) - u * x2 * sympy.cos(x1), u))
    e = eliminate_inputs(m, oracle())
    im = e.to_model(m)
    assert im.kind == "implicit" and im.variables == (x1, x2, x3) and len(im.implicit) == 2
    ex = implicit_to_explicit(im.variables, im.implicit, oracle())
    assert ex.m == 1 and ex.n == 3
    # every solution of the implicit form solves the original one for some u: the implicit
    # equations hold on the explicit form obtained from them
    subs = {velocity(x): f for x, f in zip(ex.states, ex.f)}
    assert oracle().all_zero([F.xreplace(subs) for F in im.implicit])


def test_implicit_model_rejected():
    m = Model(name="i", path="i", sha256="", kind="implicit", variables=(x1, x2),
              implicit=(sympy.Symbol("x1'") - x2,))
    with pytest.raises(EliminationError):
        eliminate_inputs(m, oracle())


def _acceptance_explicit():
    try:
        from flatcli.loader import load_model
    except ImportError:  # pragma: no cover
        return []
    out = []
    for path in sorted(glob.glob(os.path.join(ACCEPTANCE, "*.yaml"))):
        m = load_model(path)
        if m.is_explicit:
            out.append(m.substitute(m.default_point()))
    return out


@pytest.mark.parametrize("model", _acceptance_explicit(), ids=lambda m: m.name)
def test_acceptance_explicit_models_eliminate(model):
    s = ExplicitSystem(tuple(model.states), tuple(model.inputs), tuple(model.equations))
    e = eliminate_inputs(model, oracle())
    check_elimination(s, e)


def test_pivots_are_the_expressions_behind_the_singular_set():
    s = ExplicitSystem((x1, x2), (u,), (u * (x2 - 1), u ** 2))
    e = eliminate_inputs(s, oracle())
    assert e.method == "solve" and len(e.pivots) == len(e.singular) == 1
    assert oracle().is_zero(e.pivots[0] - (x2 - 1))
    g = eliminate_inputs(ExplicitSystem((x1, x2), (u,), (u ** 2 / x1, u ** 3)), oracle(), methods=("groebner",))
    assert g.pivots and oracle().is_zero(g.pivots[0] - x1)
