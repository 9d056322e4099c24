flatcli: 1
name: car_families
description: Kinematic car with two candidate families that the reduction test does not complete to a flat output.
source: test fixture
states: [x, y, th]
inputs: [v, w]
equations:
  x: v*cos(th)
  y: v*sin(th)
  th: w
candidates:
  - name: heading_square
    outputs: ["th + lam*th**2"]
    unknowns: [lam]
  - name: radius
    outputs: ["x**2 + y**2 + lam*th"]
    unknowns: [lam]
