flatcli: 1
name: reduction_rigid_body_3d
description: >-
  Rigid body in R^3 without gravity, three forces through a body-fixed point P on the first
  principal axis and a torque about that axis (Rathinam-Sluis 1995 §4.2). After stripping the
  Cartan prolongation (F1, T eliminated), the state is the position x of the centre of mass,
  the attitude (ZYX Euler angles ps, th, ph: R = Rz(ps) Ry(th) Rx(ph)), the body angular
  velocity w and the body velocity v = R^T x'; the inputs are w1', v1', v2', v3' and eq. (14)
  gives w2', w3' (k_i = I_i / (M l)). Candidate: the three coordinates of an unknown body-fixed
  point. The sign of lam is the one of the paper's Maple worksheet, whose forms eta4, eta5
  contain -(lam1 + k2) dw2 + lam2 dw1 and (lam1 + k3) dw3 - lam3 dw1, i.e. y = x - R lam (the
  text writes x + R lam, which flips the sign of lam and turns cases 1, 2 into lam1 = k2, k3).
  The paper finds {I^(1), dt} integrable only in cases 1-6 (lam1 = -k2, lam1 = -k3,
  lam2 = lam3 = 0, lam2 = k1 = 0, lam3 = k1 = 0, k2 - k3 = k1 = 0) and {I^(2), dt} never
  integrable: no body-fixed point gives three flat outputs (Prop. 16). The paper's restricted
  system has w1 as its input; ours has w1' (a prolongation), so the paper's I^(1), I^(2) are
  our I^(2), I^(3). The text says {I^(1), dt} is integrable in all six cases; in cases 1, 2 it
  is so only in the sub-cases lam3 = 0 resp. lam2 = 0 (for generic lam2, lam3 it fails, as
  flatcli finds and benchmarks/crosscheck_rigid_body_3d.py confirms with plain sympy in the
  paper's own coordinates); the conclusion is the same.
source: rathinam-sluis-1995-reduction-test.md, section 4.2, eq. (14)-(15) and the Maple worksheet
states: [x1, x2, x3, ps, th, ph, w1, w2, w3, v1, v2, v3]
inputs: [a1, b1, b2, b3]
parameters:
  k1: {}                       # k1 = 0 is a degenerate case of the paper
  k2: {assume: [positive]}
  k3: {assume: [positive]}
definitions:
  R11: cos(ps)*cos(th)
  R12: cos(ps)*sin(th)*sin(ph) - sin(ps)*cos(ph)
  R13: cos(ps)*sin(th)*cos(ph) + sin(ps)*sin(ph)
  R21: sin(ps)*cos(th)
  R22: sin(ps)*sin(th)*sin(ph) + cos(ps)*cos(ph)
  R23: sin(ps)*sin(th)*cos(ph) - cos(ps)*sin(ph)
  R31: -sin(th)
  R32: cos(th)*sin(ph)
  R33: cos(th)*cos(ph)
  # R^T x'' = v' + w x v; eq. (14): -R_2^T x'' = k3 w3' + (k2 - k1) w1 w2, R_3^T x'' = k2 w2' + (k1 - k3) w3 w1
  acc2: b2 + w3*v1 - w1*v3
  acc3: b3 + w1*v2 - w2*v1
equations:
  x1: R11*v1 + R12*v2 + R13*v3
  x2: R21*v1 + R22*v2 + R23*v3
  x3: R31*v1 + R32*v2 + R33*v3
  ps: (w2*sin(ph) + w3*cos(ph))/cos(th)
  th: w2*cos(ph) - w3*sin(ph)
  ph: w1 + (w2*sin(ph) + w3*cos(ph))*tan(th)
  w1: a1
  w2: (acc3 - (k1 - k3)*w3*w1)/k2
  w3: (-acc2 - (k2 - k1)*w1*w2)/k3
  v1: b1
  v2: b2
  v3: b3
candidates:
  - name: body_fixed_point
    outputs: ["x1 - R11*lam1 - R12*lam2 - R13*lam3", "x2 - R21*lam1 - R22*lam2 - R23*lam3", "x3 - R31*lam1 - R32*lam2 - R33*lam3"]
    unknowns: [lam1, lam2, lam3]
expect:
  flat: unknown
  tests:
    reduction: inconclusive   # the family fails in every case (Prop. 16): other flat outputs may exist
