flatcli: 1
name: mi_ball_and_beam_averaged
description: >-
  Averaged ball and beam: the beam acceleration is u = u1 + u2 cos(t/eps)/eps; after the
  change of coordinates z = th' - u2 sin(t/eps) and averaging, u2 becomes a state with
  u2' = w2, and the controls are u1 and w2 (control-affine, so trivially ruled). Flat with
  (r, th) as flat output, whereas the original ball and beam (si_ball_and_beam) is not flat.
source: >-
  Rouchon 1992, "Flatness and oscillatory control: some theoretical results and case-studies",
  Tech. report PR412, Ecole des Mines de Paris, Section 4.2, eq. (28) ("(28) is a flat system
  with (r, th) as linearizing output"); Hauser, Sastry, Kokotovic 1992, IEEE Trans. Automatic
  Control 37(3), 392-398 (ball and beam model).
states: [r, rd, th, z, u2]
inputs: [u1, w2]
parameters:
  B: {assume: [positive]}
  g: {assume: [positive]}
equations:
  r: rd
  rd: -B*g*sin(th) + B*r*(z**2 + u2**2/2)
  th: z
  z: u1
  u2: w2
expect:
  flat: true
  flat_output: ["r", "th"]
  tests:
    derived: flat          # static feedback linearizable away from r*u2 = 0 (decoupling matrix of (r, th))
    ruled: inconclusive    # control-affine: x' = f(x, u) + lambda*G(x)*v stays in the image
