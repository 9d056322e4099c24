"""Held-out cores for the invariance benchmark (issue 12's acceptance: "a held-out set like
the one measured, other seeds, other cores, decided in full").

None of these is in ``tests/invariance_cores.py`` (the cores the work was tuned on); run them
with seeds the default suite does not use::

    PYTHONPATH=. python benchmarks/bench_invariance.py --cores benchmarks/heldout_cores.py \
        --no-models --seeds 7,8 --kinds both --timeout 60 --out benchmarks/results/invariance_heldout.json

Each builder returns an explicit model with ``expect.flat`` known from the literature cited.

Measured (``benchmarks/results/invariance_heldout.json``, commit 4b09dfc, seeds 7 and 8, kind
both, all four tests, ``--timeout 60 --jobs 1``, 2 cores shared with other work, 166 s): every
original decided (13/13: 7 flat, 6 not flat); combined verdict kept on 24 of 26 rewrites, no
contradiction, no wrong verdict, no timeout (slowest job 8.8 s, smith).  Every rewritten non-flat
system is ``not_flat``; the two lost are the rewrites of the PVTOL (eps = 1/3), where the Smith
test stops at its symbolic work bound and the derived test has no linearizing prolongation of
the given inputs.  Before the odd-denominator phases (4b09dfc) the rewritten kinematic car and
unicycle with height (a 4/27 inside a cosine) also timed out at 60 s in the derived test.

Measured again with other seeds (``benchmarks/results/invariance_heldout_seeds_11_12.json``, commit
0d9e9cf, ``--seeds 11,12 --kinds both,state --timeout 60 --jobs 1``, 290 s, load about 3): every
original decided (13/13); combined verdict kept on 48 of 52 rewrites (both 24/26, state map 24/26), no
contradiction, no wrong verdict, no timeout; the 4 lost are again the PVTOL's rewrites (smith: expression
swell in the Smith decomposition; derived: no linearizing prolongation of the given inputs).

Measured again in session 7 (``benchmarks/results/invariance_heldout_seeds_13_14.json``, seeds 13 and 14,
``--kinds both,state --timeout 60 --jobs 2``, 211 s), with the ducted fan added after the derived test's
x-flat output search was written: every original decided (14/14: 8 flat, 6 not flat) and the combined
verdict kept on all 56 rewrites, no contradiction, no wrong verdict, no timeout.  The PVTOL's and the
ducted fan's rewrites are decided by the derived test (``checks/derived_xflat.py``), including those
whose state map puts sin(z_5²/18 − z_6) inside another sine or an offset z_4 − 1 in an angle.

Measured again in session 10 (``benchmarks/results/invariance_heldout_seeds_21_22.json``, commit
81b8667, seeds 21 and 22, ``--kinds both,state --timeout 60 --jobs 1``, 488 s at load 6-7 from other
sessions): every original decided (14/14) and the combined verdict kept on all 56 rewrites, no
contradiction, no wrong verdict, no timeout; the derived test's flat results on the rewrites carry a
certified output for 8/8 static feedback linearizable and 20/24 other systems.  Five Smith jobs took
over 10 s of wall-clock time at that load (the longest 26 s).
"""
from __future__ import annotations

from typing import Callable, Dict, List

import sympy as sp

from flatcli.rewrite import explicit_model


def _syms(names: str):
    return sp.symbols(names, real=True)


def _model(name, states, inputs, equations, flat, output=None, source=""):
    return explicit_model(f"heldout_{name}", states, inputs, equations, flat=flat, flat_output=output,
                          source=source)


FLMR95 = "Fliess, Levine, Martin, Rouchon 1995, Int. J. Control 61(6)"
RULED = "Rouchon 1992, PR412, Thm 5; Sluis 1993, Systems & Control Letters 21"


# -- flat --------------------------------------------------------------------------------------

def brunovsky_3_2():
    """Linear controllable, indices (3, 2): flat with the chain heads (Brunovsky 1970)."""
    a1, a2, a3, b1, b2, u1, u2 = _syms("a1 a2 a3 b1 b2 u1 u2")
    return _model("brunovsky_3_2", (a1, a2, a3, b1, b2), (u1, u2), (a2, a3, u1, b2, u2), True, (a1, b1),
                  "Brunovsky 1970, Kybernetika 6(3)")


def triangular_fl():
    """x1' = x2 + x3^2, x2' = u1, x3' = x4, x4' = u2: static feedback linearizable (flat output
    (x1, x3): x1'' = u1 + 2 x3 x4), Gardner-Shadwick 1992 / Jakubczyk-Respondek 1980."""
    x1, x2, x3, x4, u1, u2 = _syms("x1 x2 x3 x4 u1 u2")
    return _model("triangular_fl", (x1, x2, x3, x4), (u1, u2), (x2 + x3 ** 2, u1, x4, u2), True, (x1, x3),
                  "Jakubczyk, Respondek 1980; Gardner, Shadwick 1992, IEEE TAC 37(2)")


def kinematic_car():
    """x' = v cos th, y' = v sin th, th' = v tan ph, ph' = w: flat output (x, y) (FLMR 1995 §3)."""
    x, y, th, ph, v, w = _syms("x y th ph v w")
    return _model("kinematic_car", (x, y, th, ph), (v, w), (v * sp.cos(th), v * sp.sin(th), v * sp.tan(ph), w),
                  True, (x, y), FLMR95)


def unicycle_with_height():
    """x' = v cos th, y' = v sin th, th' = w, h' = s (4 states, 3 inputs): flat output (x, y, h)."""
    x, y, th, h, v, w, s = _syms("x y th h v w s")
    return _model("unicycle_with_height", (x, y, th, h), (v, w, s), (v * sp.cos(th), v * sp.sin(th), w, s), True,
                  (x, y, h), FLMR95)


def pvtol_third():
    """PVTOL with eps = 1/3 and gravity 2: flat output (x - eps sin th, z + eps cos th)
    (Martin, Devasia, Paden 1996, Automatica 32(1))."""
    x, xd, z, zd, th, thd, u1, u2 = _syms("x xd z zd th thd u1 u2")
    eps = sp.Rational(1, 3)
    eqs = (xd, -u1 * sp.sin(th) + eps * u2 * sp.cos(th), zd, u1 * sp.cos(th) + eps * u2 * sp.sin(th) - 2,
           thd, u2)
    return _model("pvtol_third", (x, xd, z, zd, th, thd), (u1, u2), eqs, True,
                  (x - eps * sp.sin(th), z + eps * sp.cos(th)), "Martin, Devasia, Paden 1996, Automatica 32(1)")


def ducted_fan():
    """Planar ducted fan without aerodynamic damping, m = 2, J = 1/4, r = 1/4, g = 3:
    m x'' = u1 cos th - u2 sin th, m z'' = u1 sin th + u2 cos th - m g, J th'' = r u1; flat output
    (x - e sin th, z + e cos th), e = J / (m r) = 1/2 (Martin, Murray, Rouchon 2003, "Flat systems,
    equivalence and trajectory generation", CDS Tech. Report, §4.3).  Added in session 7, after the
    x-flat search of the derived test was written (it was not tuned on it)."""
    x, xd, z, zd, th, thd, u1, u2 = _syms("x xd z zd th thd u1 u2")
    m, J, r, g = 2, sp.Rational(1, 4), sp.Rational(1, 4), 3
    e = J / (m * r)
    eqs = (xd, (u1 * sp.cos(th) - u2 * sp.sin(th)) / m, zd, (u1 * sp.sin(th) + u2 * sp.cos(th)) / m - g,
           thd, r * u1 / J)
    return _model("ducted_fan", (x, xd, z, zd, th, thd), (u1, u2), eqs, True,
                  (x - e * sp.sin(th), z + e * sp.cos(th)), "Martin, Murray, Rouchon 2003, CDS Tech. Report")


def chained_plus_integrator():
    """Chained form (x1, x2, x4, x5) with a decoupled integrator x3' = u3: flat output
    (x1, x5, x3) (Murray, Sastry 1993, IEEE TAC 38(5))."""
    x1, x2, x3, x4, x5, u1, u2, u3 = _syms("x1 x2 x3 x4 x5 u1 u2 u3")
    return _model("chained_plus_integrator", (x1, x2, x3, x4, x5), (u1, u2, u3),
                  (u1, u2, u3, x2 * u1, x4 * u1), True, (x1, x5, x3), "Murray, Sastry 1993, IEEE TAC 38(5)")


def driftless_m_plus_2():
    """Driftless, 3 inputs, 5 = m + 2 states, controllable: flat (Martin, Rouchon 1995,
    Systems & Control Letters 25; the flat output of the chained form is (x1, x4, x5))."""
    x1, x2, x3, x4, x5, u1, u2, u3 = _syms("x1 x2 x3 x4 x5 u1 u2 u3")
    return _model("driftless_m_plus_2", (x1, x2, x3, x4, x5), (u1, u2, u3),
                  (u1, u2 + x3 * u1, u3, x2 * u1, x3 * u1), True, None, "Martin, Rouchon 1995, SCL 25")


# -- not flat ----------------------------------------------------------------------------------

def elliptic_paraboloid_drift():
    """x3' = u1^2 + 2 u2^2 + x2: no real line in the velocity surface ({RULED})."""
    x1, x2, x3, u1, u2 = _syms("x1 x2 x3 u1 u2")
    return _model("elliptic_paraboloid_drift", (x1, x2, x3), (u1, u2), (u1, u2, u1 ** 2 + 2 * u2 ** 2 + x2),
                  False, source=RULED)


def quartic_surface():
    """x3' = u1^4 + u2^2: a line needs b1 = 0 (quartic term) and then b2 = 0 ({RULED})."""
    x1, x2, x3, u1, u2 = _syms("x1 x2 x3 u1 u2")
    return _model("quartic_surface", (x1, x2, x3), (u1, u2), (u1, u2, u1 ** 4 + u2 ** 2), False, source=RULED)


def no_real_line_4():
    """x_i' = u_i (i = 1..3), x4' = u1^2 + 3 u2^2 + u3^2 - x4: no real line ({RULED})."""
    x = _syms("x1 x2 x3 x4")
    u = _syms("u1 u2 u3")
    return _model("no_real_line_4", x, u, (u[0], u[1], u[2], u[0] ** 2 + 3 * u[1] ** 2 + u[2] ** 2 - x[3]),
                  False, source=RULED)


def integrable_inputs():
    """x3' = x2 u1 + x1 u2: x3 - x1 x2 is a first integral (involutive inputs, Frobenius): not
    controllable, not flat ({FLMR95})."""
    x1, x2, x3, u1, u2 = _syms("x1 x2 x3 u1 u2")
    return _model("integrable_inputs", (x1, x2, x3), (u1, u2), (u1, u2, x2 * u1 + x1 * u2), False,
                  source=FLMR95)


def autonomous_cubic():
    """x1' = u1, x2' = x3, x3' = u2, x4' = x4^3 + 1: an autonomous element ({FLMR95})."""
    x = _syms("x1 x2 x3 x4")
    u1, u2 = _syms("u1 u2")
    return _model("autonomous_cubic", x, (u1, u2), (u1, x[2], u2, x[3] ** 3 + 1), False, source=FLMR95)


def engel_235():
    """Driftless, 2 inputs, 5 states with growth (2, 3, 5) (Hilbert-Cartan): not flat
    (Martin, Rouchon 1994, MCSS 7; Cartan 1914)."""
    x1, x2, x3, x4, x5, u1, u2 = _syms("x1 x2 x3 x4 x5 u1 u2")
    return _model("cartan_235", (x1, x2, x3, x4, x5), (u1, u2), (u1, u2, x2 * u1, x3 * u1, x2 ** 2 * u1), False,
                  source="Martin, Rouchon 1994, MCSS 7; Cartan 1914")


for _f in (elliptic_paraboloid_drift, quartic_surface, no_real_line_4, integrable_inputs, autonomous_cubic):
    _f.__doc__ = _f.__doc__.format(RULED=RULED, FLMR95=FLMR95)

CORES: Dict[str, Callable] = {f().name: f for f in (
    brunovsky_3_2, triangular_fl, kinematic_car, unicycle_with_height, pvtol_third, ducted_fan,
    chained_plus_integrator,
    driftless_m_plus_2, elliptic_paraboloid_drift, quartic_surface, no_real_line_4, integrable_inputs,
    autonomous_cubic, engel_235)}


def core_models() -> List:
    return [CORES[name]() for name in sorted(CORES)]
