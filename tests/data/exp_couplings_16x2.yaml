flatcli: 1
name: exp_couplings_16x2
description: >-
  Two coupled 8-state chains with exp couplings (exp of products: outside the exact evaluator, so
  ranks are numeric). Regression: numeric ranks once made the derived flag grow
  ([16, 14, 12, 11, 9, 13]) and the test said not_flat; ranks are now taken on equilibrated
  matrices and only when stable under doubled precision. The flag must decrease.
source: batch helper, found while building the exploding test fixture
states: [x1, x2, x3, x4, x5, x6, x7, x8, x9, x10, x11, x12, x13, x14, x15, x16]
inputs: [u1, u2]
equations:
  x1: x2 + (x1*x3)
  x2: x3 + (x2*x4)
  x3: x4 + (x3*x5)
  x4: x5 + (x4*x6)
  x5: x6 + (x5*x7)
  x6: x7 + (x6*x8)
  x7: x8 + (x7*x9)
  x8: u1*exp(x1*x2)
  x9: x10 + (x9*x11)
  x10: x11 + (x10*x12)
  x11: x12 + (x11*x13)
  x12: x13 + (x12*x14)
  x13: x14 + (x13*x15)
  x14: x15 + (x14*x16)
  x15: x16 + (x15*x1)
  x16: u2*exp(x9*x2) + u1*x3
