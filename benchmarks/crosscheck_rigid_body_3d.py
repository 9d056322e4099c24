"""Independent cross-check of Rathinam-Sluis 1995 §4.2 (3D rigid body, body-fixed point), plain sympy.

Not part of flatcli and shares no code with it: the paper's restricted system written by
hand, unprolonged (a body rate is the input), in ZYX Euler angles, with x = Y + R lam (the
worksheet's sign, y = x - R lam), R^T x'' = R^T Y'' + w' x lam + w x (w x lam) and eq. (14).
An equation without w' (cases 1, 2 with lam2 = 0 resp. lam3 = 0) is an algebraic constraint:
it is solved for the body rate it contains linearly and differentiated once.  The flag
V^(0) = {W}, V^(k) = V^(k-1) + [X, V^(k-1)] (the dual of {I^(k), dt}) is computed with symbolic
brackets; ranks and involutivity at 3 random exact points (rational sin/cos).

usage: python benchmarks/crosscheck_rigid_body_3d.py "" "lam1=-k2" "lam2=0,lam3=0" ...

Measured 2026-12-13 (V^(k) involutive means the paper's {I^(k), dt} is integrable):
  generic                     V^(1) not involutive
  lam1 = -k2                  V^(1) not involutive   (the text says integrable in case 1)
  lam1 = -k2, lam2 = 0        V^(1) not involutive
  lam1 = -k2, lam3 = 0        V^(1) involutive, V^(2) not
  lam1 = -k3, lam2 = 0        V^(1) involutive, V^(2) not
  lam2 = lam3 = 0, and the three cases with k1 = 0 (4-6):  V^(1) involutive, V^(2) not
  lam1 = -k3, lam3 = 0        not finished in 15 minutes (the mirror of lam1 = -k2, lam2 = 0 in
                              this chart is much larger); flatcli decides it: V^(1) not involutive
flatcli's reduction test agrees in every case it shares with this script (shifted by one
level: its restricted system keeps w1' as the input).
"""
import random
import sys
from fractions import Fraction

import sympy as sp

t = sp.Symbol("t")
ps, th, ph, w1, w2, w3 = sp.symbols("ps th ph w1 w2 w3")
k1, k2, k3, l1, l2, l3 = sp.symbols("k1 k2 k3 lam1 lam2 lam3")
JET = 10
Y = [[sp.Symbol(f"Y{i}_{j}") for j in range(JET + 1)] for i in range(3)]


def Rz(a):
    return sp.Matrix([[sp.cos(a), -sp.sin(a), 0], [sp.sin(a), sp.cos(a), 0], [0, 0, 1]])


def Ry(a):
    return sp.Matrix([[sp.cos(a), 0, sp.sin(a)], [0, 1, 0], [-sp.sin(a), 0, sp.cos(a)]])


def Rx(a):
    return sp.Matrix([[1, 0, 0], [0, sp.cos(a), -sp.sin(a)], [0, sp.sin(a), sp.cos(a)]])


def build(sub):
    lam = sp.Matrix([l1, l2, l3]).subs(sub)
    kk = [k.subs(sub) for k in (k1, k2, k3)]
    R = Rz(ps) * Ry(th) * Rx(ph)
    w = sp.Matrix([w1, w2, w3])
    dw = sp.Matrix(sp.symbols("dw1 dw2 dw3"))
    Ydd = sp.Matrix([Y[i][2] for i in range(3)])
    # body acceleration of the centre of mass: R^T x'' with x = Y + R lam
    acc = R.T * Ydd + dw.cross(lam) + w.cross(w.cross(lam))
    e1 = sp.expand(-acc[1] - (kk[2] * dw[2] + (kk[1] - kk[0]) * w1 * w2))
    e2 = sp.expand(acc[2] - (kk[1] * dw[1] + (kk[0] - kk[2]) * w3 * w1))
    kinem = [(w2 * sp.sin(ph) + w3 * sp.cos(ph)) / sp.cos(th), w2 * sp.cos(ph) - w3 * sp.sin(ph),
             w1 + (w2 * sp.sin(ph) + w3 * sp.cos(ph)) * sp.tan(th)]
    eqs = [e1, e2]
    solved = {}
    for i, e in enumerate(eqs):
        if all(e.coeff(d) == 0 for d in dw):
            # algebraic constraint: solve for an omega it contains linearly, differentiate
            for wj in (w3, w2, w1):
                p = sp.Poly(e, wj)
                if p.degree() == 1:
                    val = sp.cancel(-p.coeff_monomial(1) / p.coeff_monomial(wj))
                    break
            solved[wj] = val
            print("  algebraic constraint solved:", wj, "=", val)
            # time derivative of w_j - val = 0, with w' = dw
            dval = sum(sp.diff(val, a) * k for a, k in zip((ps, th, ph), kinem))
            dval += sum(sp.diff(val, wk) * dk for wk, dk in zip((w1, w2, w3), dw))
            dval += sum(sp.diff(val, Y[a][j]) * Y[a][j + 1] for a in range(3) for j in range(JET))
            eqs[i] = dw[[w1, w2, w3].index(wj)] - dval
    eqs = [sp.expand(sp.sympify(e).subs(solved)) for e in eqs]
    kinem = [sp.sympify(k).subs(solved) for k in kinem]
    A = sp.Matrix([[e.coeff(d) for d in dw] for e in eqs])
    b = -sp.Matrix([e.subs({d: 0 for d in dw}) for e in eqs])
    return A, b, kinem, solved


coords = [t, ps, th, ph, w1, w2, w3] + [Y[i][j] for i in range(3) for j in range(JET + 1)]


def vf(comp):
    return [sp.sympify(comp.get(c, 0)) for c in coords]


def bracket(X, V):
    out = []
    for i in range(len(coords)):
        s = 0
        for j, c in enumerate(coords):
            if X[j] != 0 and V[i] != 0:
                s += X[j] * sp.diff(V[i], c)
            if V[j] != 0 and X[i] != 0:
                s -= V[j] * sp.diff(X[i], c)
        out.append(s)
    return out


def rand_point(rng, params):
    pt = {}
    for a in (ps, th, ph):
        q = Fraction(rng.randint(-50, 50), rng.randint(51, 97))
        # exact rational sin/cos from the tangent half angle
        pt[sp.cos(a)] = sp.Rational((1 - q * q) / (1 + q * q))
        pt[sp.sin(a)] = sp.Rational(2 * q / (1 + q * q))
        pt[sp.tan(a)] = pt[sp.sin(a)] / pt[sp.cos(a)]
    num = {}
    for c in coords[4:] + list(params):
        num[c] = sp.Rational(rng.randint(-97, 97), rng.randint(1, 31))
    return pt, num


def at(e, pt, num):
    e = sp.sympify(e).subs(pt)
    return e.subs(num)


def run(sub, depth=5, points=3):
    A, b, kinem, solved = build(sub)
    global coords
    coords = [c for c in coords if c not in solved]
    params = sorted((A.free_symbols | b.free_symbols) & {k1, k2, k3, l1, l2, l3}, key=str)
    ker = A.nullspace()
    assert len(ker) == 1, ker
    kv = ker[0]
    # a particular solution of A dw = b
    sol, = sp.linsolve((A, b), sp.symbols("p1 p2 p3"))
    part = [s.subs({s2: 0 for s2 in sp.symbols("p1 p2 p3")}) for s in sol]
    Xc = {t: 1, ps: kinem[0], th: kinem[1], ph: kinem[2], w1: part[0], w2: part[1], w3: part[2]}
    for s_ in solved: Xc.pop(s_)
    for i in range(3):
        for j in range(JET):
            Xc[Y[i][j]] = Y[i][j + 1]
    X = vf(Xc)
    W = vf({c: v for c, v in zip((w1, w2, w3), kv) if c not in solved})
    V = [W]
    rng = random.Random(5)
    pts = [rand_point(rng, params) for _ in range(points)]
    print("case", sub, "ker", list(kv))
    for k in range(1, depth + 1):
        V.append(bracket(X, V[-1]))
        rk = max(sp.Matrix([[at(c, *p) for c in v] for v in V]).rank() for p in pts)
        invol = True
        for i in range(len(V)):
            for j in range(i + 1, len(V)):
                B = bracket(V[i], V[j])
                for p in pts:
                    M = sp.Matrix([[at(c, *p) for c in v] for v in V])
                    if sp.Matrix.vstack(M, sp.Matrix([[at(c, *p) for c in B]])).rank() > M.rank():
                        invol = False
        print(f"  V^({k}): rank {rk} of {len(V)} vectors, involutive {invol}", flush=True)
        if rk < len(V) or not invol:
            break


if __name__ == "__main__":
    for arg in sys.argv[1:] or [""]:
        sub = {}
        for eq in filter(None, arg.split(",")):
            lhs, rhs = eq.split("=")
            sub[sp.Symbol(lhs.strip())] = sp.sympify(rhs)
        run(sub)
