flatcli: 1
name: mi_kapitsa_averaged
description: >-
  Averaged Kapitsa pendulum: the vertical velocity of the suspension point is
  u = u1 + u2 cos(t/eps) with eps small; averaging over the fast oscillation gives two
  auxiliary controls u1, u2, which enter quadratically (not control-affine). Flat with
  (al, v) as flat output; the ruled-manifold test must not reject it (after elimination
  of u1 = v' and u2**2, one equation affine in the velocities remains).
source: >-
  Rouchon 1992, "Flatness and oscillatory control: some theoretical results and case-studies",
  Tech. report PR412, Ecole des Mines de Paris, Section 4.1, eq. (24) ("(24) is flat with
  (al, v) as linearizing output"); Kapitsa 1951 (inverted pendulum with vibrating suspension).
states: [al, p, v]
inputs: [u1, u2]
parameters:
  g: {assume: [positive]}
  l: {assume: [positive]}
equations:
  al: p + u1/l*sin(al)
  p: (g/l - u1**2/l**2*cos(al) - u2**2/(2*l**2)*cos(al))*sin(al) - u1/l*p*cos(al)
  v: u1
expect:
  flat: true
  flat_output: ["al", "v"]
  tests:
    derived: flat          # static feedback linearizable at generic points
    ruled: inconclusive    # necessary condition holds: the image is ruled
