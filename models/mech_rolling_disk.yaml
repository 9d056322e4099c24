flatcli: 1
name: mech_rolling_disk
description: >-
  The vertical rolling disk written from its Lagrangian with Pfaffian no-slip constraints: contact
  point (x, y), heading th, rolling angle phi, mass m, radius R, inertia I about the vertical and J
  about the axle; T = m (x'^2 + y'^2)/2 + I th'^2/2 + J phi'^2/2, rolling without slipping
  x' = R cos(th) phi', y' = R sin(th) phi', the torques u1 on the axle and u2 about the vertical.
  flatcli eliminates the multipliers of the Lagrange-d'Alembert equations on the kernel of the
  constraints, q' = S(q) eta with (x', y', th', phi') = (R eta1 cos(th), R eta1 sin(th), eta2,
  eta1), and gets the dynamic unicycle with the wheel angle, eta1' = u1/(J + m R^2),
  eta2' = u2/I (states x, y, th, phi, eta1, eta2). Flat, with flat output
  (x - R phi cos(th), y - R phi sin(th)) (the expected output, certified by flatcli): (x, y) alone
  is not one, since the equations do not change under phi -> phi + c.
source: >-
  Bloch 2003, "Nonholonomic Mechanics and Control", Springer (the vertical rolling disk; the
  Lagrange-d'Alembert equations); Murray, Li, Sastry 1994, "A Mathematical Introduction to Robotic
  Manipulation", CRC Press, chapter 6 (Pfaffian constraints, Lagrange-d'Alembert); Murray, Sastry
  1993, "Nonholonomic motion planning: steering using sinusoids", IEEE Trans. Automatic Control
  38(5), 700-716 (its kinematics: chained form, growth vector (2, 3, 4)).
inputs: [u1, u2]
parameters:
  m: {assume: [positive]}
  R: {assume: [positive]}
  I: {assume: [positive]}
  J: {assume: [positive]}
mechanics:
  coordinates: [x, y, th, phi]
  kinetic: "m*(x'**2 + y'**2)/2 + I*th'**2/2 + J*phi'**2/2"
  forces:
    phi: "u1"
    th: "u2"
  constraints:
    - "x' - R*cos(th)*phi'"
    - "y' - R*sin(th)*phi'"
expect:
  flat: true
  flat_output: ["x - R*phi*cos(th)", "y - R*phi*sin(th)"]
  tests:
    derived: flat
