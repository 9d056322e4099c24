flatcli: 1
name: reduction_car_2_trailers
description: >-
  Car with two trailers, each hitched at the middle of the previous rear axle; (x, y) the middle
  of the last trailer's axle, th0 the car heading, th1, th2 the trailer headings, ph the steering
  angle; inputs the car speed v and the steering rate w. Reduction test with the first output the
  abscissa x + lam cos(th2) of the point at signed distance lam from the axle midpoint along the
  last trailer's axis. The family extends to a flat output for every lam: the last output is
  y + lam (sin(th2) - artanh(sin(th2))) (up to a constant), since the velocity of this point
  stays along the trailer's heading; lam = 0 gives the classical flat output (x, y).
source: >-
  Rouchon, Fliess, Levine, Martin 1993, "Flatness and motion planning: the car with n trailers",
  Proc. ECC'93, 1518-1522; Rathinam-Sluis 1995 §3 (reduction test).
states: [x, y, th0, th1, th2, ph]
inputs: [v, w]
parameters:
  d0: {value: 1, assume: [positive]}
  d1: {value: 1, assume: [positive]}
  d2: {value: 1, assume: [positive]}
definitions:
  v1: v*cos(th0 - th1)
  v2: v1*cos(th1 - th2)
equations:
  x: v2*cos(th2)
  y: v2*sin(th2)
  th0: v*tan(ph)/d0
  th1: v*sin(th0 - th1)/d1
  th2: v1*sin(th1 - th2)/d2
  ph: w
candidates:
  - name: point_on_the_last_trailer_axis
    outputs: ["x + lam*cos(th2)"]
    unknowns: [lam]
expect:
  flat: true
  flat_output: ["x", "y"]
  tests:
    reduction: flat          # every lam; lam = 0: z = y
