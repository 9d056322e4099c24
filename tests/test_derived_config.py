"""Configuration flat outputs of mechanical systems underactuated by one control (checks/derived_config.py,
issue 20 lines 2-3): the planar coupled rigid bodies of Rathinam-Sluis 1995 §4.1 without the paper's
candidate family, and after random changes of configuration coordinates."""
from dataclasses import replace
from pathlib import Path

import pytest
import sympy

from flatcli.checks.derived import check
from flatcli.checks.derived_config import fibre_rows, mechanical_equation
from flatcli.checks.options import CheckOptions
from flatcli.kernel.generic import GenericOracle
from flatcli.kernel.jets import model_to_explicit
from flatcli.loader import load_model
from flatcli.rewrite import rewrite_model

ROOT = Path(__file__).resolve().parents[1]
OPT = CheckOptions()

#: the paper's output (eq. (12)-(13), as the reduction test certifies it), scaled to polynomial coefficients
PAPER_OUTPUT = ["th1*(mu*r1**2 - mu*r1 + mu*s1**2 - r1**3 + 2*r1**2 - r1*s1**2 - r1 + s1**2) + "
                "th2*(mu*s2**2 - r1*r2**2 - r1*s2**2 + r2**2 + s2**2)",
                "-mu*r2*sin(th2) + x*(mu - r1 + 1)", "mu*r2*cos(th2) + y*(mu - r1 + 1)"]


@pytest.fixture
def bodies(acceptance_model):
    """rs95_coupled_rigid_bodies without its candidate family (and without its expectations)."""
    from flatcli.model import Expect
    return replace(acceptance_model("rs95_coupled_rigid_bodies"), candidates=(), expect=Expect())


def test_the_papers_output_is_found_without_a_family(bodies):
    r = check(bodies, OPT)
    assert r.verdict == "flat"
    assert sorted(str(y) for y in r.flat_output_exprs) == sorted(PAPER_OUTPUT)
    assert "configuration flat output" in r.reason
    record = r.evidence["configuration_search"]
    assert record["fibre_direction"] == "unique (rank n - 1)" and record["certified"]


def test_the_papers_fibre_satisfies_the_fibre_conditions(bodies):
    """The level curves of the paper's output y(q): their direction v (the cofactors of dy) satisfies
    a·v = 0 and vᵀ(Γ − ∂a/∂q) = 0 identically; and the conditions have rank n − 1 = 3."""
    oracle = GenericOracle()
    system = model_to_explicit(bodies, oracle)
    (q, _w, a, b, gamma), why = mechanical_equation(system, oracle)
    assert why == "" and [s.name for s in q] == ["x", "y", "th1", "th2"]
    names = {s.name: s for e in system.f for s in sympy.sympify(e).free_symbols} | {s.name: s for s in q}
    ys = [sympy.sympify(y, locals=names) for y in PAPER_OUTPUT]
    J = sympy.Matrix([[sympy.diff(y, x) for x in q] for y in ys])
    v = [(-1) ** i * J[:, [j for j in range(4) if j != i]].det() for i in range(4)]
    rows = fibre_rows(q, a, b, gamma)
    assert oracle.all_zero([sum(r * c for r, c in zip(row, v)) for row in rows])
    assert oracle.rank(rows) == 3


@pytest.mark.parametrize("seed", [0, 1])
def test_rewritten_bodies_keep_the_verdict(bodies, seed):
    """After a random change of configuration coordinates (seed 0 puts θ2 inside a compound angle
    2 z3/3 − 3 z4 + 4 cos(z1/3) − cos(2 z2)) the derived test finds the same output, in the new
    coordinates, and certifies it: the fibre conditions do not depend on the coordinates."""
    model = rewrite_model(bodies, seed, True, False)
    r = check(model, OPT)
    assert r.verdict == "flat" and "configuration flat output" in r.reason
    assert all({s.name for s in y.free_symbols} & {"z1", "z2", "z3", "z4"} for y in r.flat_output_exprs)


def test_a_multiplier_of_the_equation_changes_nothing(bodies):
    """E and (2 + cos θ1) E define the same system: the same output."""
    from flatcli.model import jet_symbol
    th1 = next(v for v in bodies.variables if v.name == "th1")
    model = replace(bodies, implicit=tuple(sympy.expand((2 + sympy.cos(th1)) * e) for e in bodies.implicit))
    r = check(model, OPT)
    assert r.verdict == "flat" and sorted(str(y) for y in r.flat_output_exprs) == sorted(PAPER_OUTPUT)
    assert jet_symbol(th1, 2) in model.implicit[0].free_symbols


def test_outside_the_hypotheses_the_search_is_silent():
    """A kinematic model (no configuration/velocity pairs) and two forces on two masses (two inputs for
    two configurations): not applicable, with the reason."""
    oracle = GenericOracle()
    unicycle = model_to_explicit(load_model(str(ROOT / "models" / "mi_unicycle.yaml")), oracle)
    mech, why = mechanical_equation(unicycle, oracle)
    assert mech is None and "velocities" in why
    masses = model_to_explicit(load_model(str(ROOT / "models" / "mi_two_mass_two_forces.yaml")), oracle)
    mech, why = mechanical_equation(masses, oracle)
    assert mech is None and "n - 1" in why


def test_the_crane_load_is_a_configuration_flat_output():
    """mi_crane_2d (trolley x, rope length R, angle th; two accelerations as inputs) is underactuated by
    one control too: the search finds the load (x + R sin th, R cos th) on its own (the derived test
    finds it first by the x-flat search of derived_xflat)."""
    from flatcli.checks.derived_config import configuration_flat_outputs
    from flatcli.checks.derived_multi import _certify
    oracle = GenericOracle()
    system = model_to_explicit(load_model(str(ROOT / "models" / "mi_crane_2d.yaml")), oracle)
    evidence = {}
    ys = configuration_flat_outputs(system, oracle, evidence, lambda y: _certify(system, y, oracle, OPT, {}, system.n))
    assert ys is not None and evidence["configuration_search"]["certified"]
    R, th, x = sympy.symbols("R th x", real=True)
    load = [x + R * sympy.sin(th), R * sympy.cos(th)]
    J = sympy.Matrix([[sympy.diff(f, v) for v in system.states] for f in list(ys) + load])
    assert oracle.rank(J.tolist()) == 2          # the same functions up to a change of output coordinates
