flatcli: 1
name: mech_coupled_rigid_bodies
description: >-
  Two planar rigid bodies hinged at O under gravity (mass ratio mu, hinge-to-centre distances r1,
  r2, radii of gyration s1, s2), two body-fixed forces on body 1 and a torque between the bodies;
  the three inputs eliminated, one equation in the configuration (x, y, th1, th2) remains (the sum
  of the last three equations of (8)). Written without a candidate family: the derived test finds
  the flat output (the body point of body 2 at l1 = mu*r2/(1 + mu - r1), l2 = 0, and a linear
  combination of the angles) by its configuration flat output search.
source: >-
  Rathinam, Sluis 1995, "A test for differential flatness by reduction to single input systems",
  section 4.1, eq. (8)-(13); Rathinam, Murray 1998, "Configuration flatness of Lagrangian systems
  underactuated by one control", SIAM J. Control Optim. 36(1), 164-179 (the setting).
variables: [x, y, th1, th2]
parameters:
  mu: {assume: [positive]}
  r1: {assume: [positive]}
  r2: {assume: [positive]}
  s1: {assume: [positive]}   # sigma_1 = sqrt(J1/m1)
  s2: {assume: [positive]}   # sigma_2 = sqrt(J2/m2)
  g: {assume: [positive]}
implicit:
  - "(r1**2 + s1**2)*th1'' - r1*cos(th1)*x'' - r1*sin(th1)*y'' - g*r1*sin(th1) + (r2**2 + s2**2)*th2'' - r2*cos(th2)*x'' - r2*sin(th2)*y'' - g*r2*sin(th2) + (1 + mu)*(x''*cos(th1) + y''*sin(th1) + g*sin(th1)) - r1*th1'' - mu*r2*cos(th2 - th1)*th2'' + mu*r2*sin(th2 - th1)*th2'**2"
expect:
  flat: true
  flat_output: ["x - mu*r2*sin(th2)/(1 + mu - r1)", "y + mu*r2*cos(th2)/(1 + mu - r1)", "th1*(mu*r1**2 - mu*r1 + mu*s1**2 - r1**3 + 2*r1**2 - r1*s1**2 - r1 + s1**2) + th2*(mu*s2**2 - r1*r2**2 - r1*s2**2 + r2**2 + s2**2)"]
  tests:
    derived: flat
