# The paper's six chambers on a geometrically exact strip, coupled across their footprints,
# driven hard enough to curl the strip past half a turn. Lengths in m, times in s, voltages in V.
# (u_H is the paper's equivalent-circuit input: its gain alpha = 30.5 puts 16 kV at ~490 kV on the
# circuit's capacitor, as 1 kV is ~30 kV there; see docs/model.md.)
name: paper-6-chambers-curl
description: Six curling HASEL chambers on a geometrically exact 0.12 m strip, coupled across their footprints, curling past 180 degrees.

beam:
  length: 0.12
  width: 0.075
  thickness: 0.2e-3
  density: 2000
  youngs_modulus: 2.66e7
  rayleigh: {a_M: 5.0e-6, a_K: 2.28e-2}
  theory: geometrically_exact     # large rotations (linear: the paper's Euler-Bernoulli strip)
  max_element_length: 0.005       # nodes at every chamber's start, coupling point and end

chamber_defaults:
  L_p: 0.015
  L_v: 0.01
  L_e: 0.01
  X_h: 0.002
  w: 0.075
  h_f: 18.0e-6
  eps_r: 2.2
  eps0: 8.854e-12
  R: 10.0
  r: 20.0
  L_ind: 140.0
  K_l: 400.0
  K_f: 3.0
  alpha: 30.5
  beta: 2.4
  coupling: relative              # each chamber turns with the rotation across its footprint
  input: u_H

chambers:
  - {start: 0.00, eta: 0.10}
  - {start: 0.02, eta: 0.28}
  - {start: 0.04, eta: 0.46}
  - {start: 0.06, eta: 0.64}
  - {start: 0.08, eta: 0.82}
  - {start: 0.10, eta: 1.00}

inputs:
  u_H: {kind: pulse, amplitude: 16000.0, t_on: 0.5, t_off: 6.0}

simulation:
  t_end: 10.0
  output_interval: 0.01
  rtol: 1.0e-6
