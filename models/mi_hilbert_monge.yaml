flatcli: 1
name: mi_hilbert_monge
description: >-
  Driftless system with 5 states and 2 inputs associated with Hilbert's Monge equation
  z' (x')^5 = (y'' x' - y' x'')^2: controllable (growth vector (2, 3, 5)), not a Goursat
  flag, and NOT flat.
source: >-
  Hilbert 1912, "Ueber den Begriff der Klasse von Differentialgleichungen", Math. Annalen 73,
  95-108; Rouchon 1992, "Flatness and oscillatory control: some theoretical results and case-studies",
  Tech. report PR412, Ecole des Mines de Paris, Section 2.4, Theorem 4.
states: [x, al, be, z, y]
inputs: [u1, u2]
equations:
  x: u1
  al: u2
  be: al*u1
  z: al**2*u1
  y: be*u1
expect:
  flat: false
  tests:
    derived: [inconclusive, not_flat]   # controllable, not static FL, not Goursat: the flag alone does not decide
    ruled: inconclusive                 # control-affine, hence ruled: Theorems 5 and 6 are necessary only (Rouchon 1992 §3.4)
