flatcli: 1
name: mi_crane_3d
description: >-
  Three-dimensional overhead crane: trolley position (x, y) in the horizontal plane, rope length
  R, rope direction n = (sin(th) cos(ph), sin(th) sin(ph), -cos(th)) (th the angle from the
  vertical, ph its azimuth); the trolley accelerations u1 = x'', u2 = y'' and the rope
  acceleration u3 = R'' are the inputs (after feedback on the motor forces). The load is at
  P = (x, y, 0) + R n and only the rope tension acts on it besides gravity, so P'' + g e_z is
  parallel to n: its components on e_th = dn/dth and on e_ph = (dn/dph)/sin(th) vanish,
  R th'' + 2 R' th' - R ph'^2 sin(th) cos(th) + g sin(th) + cos(th) (x'' cos(ph) + y'' sin(ph)) = 0,
  R sin(th) ph'' + 2 R' ph' sin(th) + 2 R th' ph' cos(th) - x'' sin(ph) + y'' cos(ph) = 0
  (at ph = 0, y = 0 the two-dimensional crane mi_crane_2d). Not static feedback linearizable,
  flat with the load position as flat output (off the vertical rope, sin(th) = 0, where the
  azimuth is not a coordinate).
source: >-
  Fliess, Levine, Martin, Rouchon 1995, "Flatness and defect of non-linear systems: introductory
  theory and examples", Int. J. Control 61(6), 1327-1361 (the crane, flat output the load
  position); Levine 2009, "Analysis and Control of Nonlinear Systems: A Flatness-based
  Approach", Springer (the three-dimensional crane). Equations written here from the load's
  dynamics m P'' = -T n - m g e_z in spherical coordinates of the rope.
states: [x, xd, y, yd, R, Rd, th, thd, ph, phd]
inputs: [u1, u2, u3]
parameters:
  g: {assume: [positive]}
equations:
  x: xd
  xd: u1
  y: yd
  yd: u2
  R: Rd
  Rd: u3
  th: thd
  thd: phd**2*sin(th)*cos(th) - (2*Rd*thd + g*sin(th) + cos(th)*(u1*cos(ph) + u2*sin(ph)))/R
  ph: phd
  phd: (u1*sin(ph) - u2*cos(ph) - 2*Rd*phd*sin(th) - 2*R*thd*phd*cos(th))/(R*sin(th))
expect:
  flat: true
  flat_output: ["x + R*sin(th)*cos(ph)", "y + R*sin(th)*sin(ph)", "-R*cos(th)"]
  tests:
    derived: [flat, inconclusive]   # not static feedback linearizable: the derived test alone does not decide
