flatcli: 1
name: mech_double_inverted_pendulum
description: >-
  The inverse double pendulum of Rouchon 1992 §3.3 written from its Lagrangian: angles al1, al2
  of the two bars from the upright, suspension point (x, y) driven by the horizontal and
  vertical forces u and v; T = m (x'^2 + y'^2)/2 + I1 al1'^2/2 + I2 al2'^2/2
  + I al1' al2' cos(al1 - al2) + n1 al1' (x' cos(al1) - y' sin(al1))
  + n2 al2' (x' cos(al2) - y' sin(al2)), V = g (m y + n1 cos(al1) + n2 cos(al2)), whose momenta
  are those of (21). Its dL/dal1 and dL/dal2 contain the terms -I al1' al2' sin(al1 - al2) and
  +I al1' al2' sin(al1 - al2) that the printed equations for p1' and p2' in (21)-(22)
  (models/r92_double_inverted_pendulum_sweep.yaml) lack; in the second-order Euler-Lagrange
  equations below they appear as I al2'^2 sin(al1 - al2) and -I al1'^2 sin(al1 - al2). Four
  coordinates: kept implicit, second order, in (al1, al2, x, y, u, v). On this form (affine in
  the forces u, v) the ruled test cannot decide (the manifold is ruled, Rouchon 1992 Thm 6);
  since u and v are the whole forces on x and y, flatcli also forms the momenta reduction
  (tests/data/mech_double_inverted_pendulum_momenta.yaml writes it with reduce: momenta) and
  the ruled test runs there: not flat.
source: rouchon-1992-ruled-manifold-criterion.md, section 3.3, eq. (21)-(22) and figure 3
inputs: [u, v]
parameters:
  I: {value: 1}
  I1: {value: 2}
  I2: {value: 3}
  n1: {value: 5}
  n2: {value: 7}
  m: {value: 11}
  g: {value: 10}
mechanics:
  coordinates: [al1, al2, x, y]
  kinetic: >-
    m*(x'**2 + y'**2)/2 + I1*al1'**2/2 + I2*al2'**2/2 + I*al1'*al2'*cos(al1 - al2)
    + n1*al1'*(x'*cos(al1) - y'*sin(al1)) + n2*al2'*(x'*cos(al2) - y'*sin(al2))
  potential: "g*(m*y + n1*cos(al1) + n2*cos(al2))"
  forces:
    x: "u"
    y: "v"
expect:
  flat: false
  tests:
    ruled: not_flat
