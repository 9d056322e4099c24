"""The reduction test on rewritten models (issue 20 line 3): the coupled rigid bodies of Rathinam-Sluis
1995 §4.1 after a random state map (flatcli.rewrite), the family pulled back through it."""
import pytest

from flatcli.checks.options import CheckOptions
from flatcli.checks.reduction import check
from flatcli.checks.reduction.points import SymbolicPoint, needs_phases

from test_reduction import leaves          # the case tree's decided nodes

OPT = CheckOptions()


def _rewritten(acceptance_model, seed):
    from flatcli.rewrite import rewrite_model
    return rewrite_model(acceptance_model("rs95_coupled_rigid_bodies"), seed, True, False)


def test_phase_terms_give_exact_values_consistent_with_trigonometry():
    import sympy as sp
    z, w = sp.symbols("z w")
    assert needs_phases([sp.sin(3 * z / 2 - 1)]) and not needs_phases([sp.sin(2 * z) + sp.cos(z - w)])
    pt = SymbolicPoint((), 0, 3, phases=True)
    a, b = pt.ev(sp.sin(3 * z / 2 - 1)), pt.ev(sp.cos(3 * z / 2 - 1))
    assert (a * a + b * b).n == pt.ring.one            # a point of the unit circle
    s2, c3 = pt.ev(sp.sin(3 * z - 2)), pt.ev(sp.cos(3 * z / 2 - 1))
    assert (s2 - pt.const(2) * a * c3).n == pt.ring.zero       # sin 2x = 2 sin x cos x, exactly
    with pytest.raises(Exception, match="phase coefficient"):
        pt.ev(sp.sin(z / 4))                           # 6·(1/4) is not an integer


def test_rewritten_coupled_rigid_bodies_keep_the_papers_flat_output(acceptance_model):
    """seed 1: sin(3·z4/2 − 1) in the model; the conditions at symbolic points by phase terms, the
    paper's case l1 = mu·r2/(1 + mu − r1), l2 = 0 (eq. 12), z linear in the angles, certified."""
    r = check(_rewritten(acceptance_model, 1), OPT)
    assert r.verdict == "flat"
    leaf = next(lf for f in r.evidence["families"].values() for lf in leaves(f["cases"][0])
                if lf.get("verdict") == "flat")
    assert leaf["conditions"] == ["l1 = mu*r2/(mu - r1 + 1)", "l2 = 0"] and leaf["certificate"]["ok"]


def test_rewritten_outputs_inside_a_compound_angle_are_read_in_its_chart(acceptance_model):
    """seed 0: every coordinate of the outputs is inside the compound angle th2 = 2 z3/3 - 3 z4 + 4 cos(z1/3)
    - cos(2 z2); in the chart (th2, y) of checks/reduction/angles.py the paper's case (eq. 12) is found and
    the flat output, mapped back to the model's coordinates, is certified there."""
    from flatcli.checks.certificate import certify_flat_output
    from flatcli.kernel.generic import GenericOracle
    from flatcli.kernel.jets import model_to_explicit
    import sympy as sp
    model = _rewritten(acceptance_model, 0)
    r = check(model, OPT)
    assert r.verdict == "flat"
    fam = next(iter(r.evidence["families"].values()))
    assert sorted(fam["chart"]) == ["a1", "b2"]
    leaf = next(lf for lf in leaves(fam["cases"][0]) if lf.get("verdict") == "flat")
    assert leaf["conditions"] == ["l1 = mu*r2/(mu - r1 + 1)", "l2 = 0"] and leaf["certificate"]["ok"]
    # the report's output is in the model's own variables z1..z4 and certified on the model's system
    assert all(not ({str(s) for s in sp.sympify(y).free_symbols} & {"a1", "b2"}) for y in r.flat_output_exprs)
    oracle = GenericOracle()
    assert certify_flat_output(model_to_explicit(model, oracle), r.flat_output_exprs, oracle, 8).ok


def test_feedback_rewritten_crane_finds_the_load_height():
    """models/reduction_crane.yaml after the static feedback of seed 0: one of the restricted system's
    three fields has no component along the support (R, th) of the last output, so each point gives two
    rows of the ansatz, not three; the kernel is read until the points stop shrinking it (12 points, not
    the 6 that a count of width + 3 rows took) and z = R cos(th) is found, as in the original."""
    from flatcli.loader import load_model
    from flatcli.rewrite import rewrite_model
    import pathlib
    model = load_model(str(pathlib.Path(__file__).resolve().parents[1] / "models" / "reduction_crane.yaml"))
    r = check(rewrite_model(model, 0, state_map=False, feedback=True), OPT)
    assert r.verdict == "flat"
    assert [str(y) for y in r.flat_output_exprs] == ["R*sin(th) + x", "R*cos(th)"]
