# The paper's actuator with a load at its free end: `tip_force` (N, positive upwards) drives the
# tip's vertical force port; its conjugate output is the tip velocity.
# Lengths in m, times in s, voltages in V, forces in N.
name: paper-6-chambers-tip-load
description: The paper's actuator lifting a tip load - a 0.5 mN downward force from 2 s on - during a 1 kV pulse.

beam:
  length: 0.12
  width: 0.075            # A = width*thickness and I = width*thickness^3/12 unless area/inertia are given
  thickness: 0.2e-3
  density: 2000
  youngs_modulus: 2.66e7
  rayleigh: {a_M: 5.0e-6, a_K: 2.28e-2}
  # Either explicit nodes (must include 0, length and every chamber's coupling point) ...
  nodes: [0, 0.015, 0.021, 0.035, 0.041, 0.055, 0.061, 0.075, 0.081, 0.095, 0.101, 0.115, 0.12]
  # ... or, instead of nodes, `max_element_length: 0.005`: a mesh generated with a node at every
  # coupling point and at every chamber interface, no element longer than that.

chamber_defaults:         # every chamber key may be given here, and overridden per chamber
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

chambers:                 # start: where the chamber begins along the beam; coupling point at start + L_e + L_v/2
  - {start: 0.00, eta: 0.10, input: u_H}
  - {start: 0.02, eta: 0.28, input: u_H}
  - {start: 0.04, eta: 0.46, input: u_H}
  - {start: 0.06, eta: 0.64, input: u_H}
  - {start: 0.08, eta: 0.82, input: u_H}
  - {start: 0.10, eta: 1.00, input: u_H}

inputs:                   # named input signals; chambers name theirs, `tip_force` drives the free end
  u_H: {kind: pulse, amplitude: 1000.0, t_on: 0.5, t_off: 6.0}
  # other kinds: constant {value}, step {amplitude, t_on}, ramp {slope, t_on, t_off},
  # sine {amplitude, frequency, offset, phase}, square {amplitude, period, duty},
  # table {file: data.csv} or {points: [[t, value], ...]} (piecewise linear)
  tip_force: {kind: step, amplitude: -5.0e-4, t_on: 2.0}

simulation:
  t_end: 10.0
  output_interval: 0.01
  rtol: 1.0e-6            # absolute tolerances are derived per state from its natural scale
