# Several actuators on one longer strip: three chambers at irregular positions along a 0.2 m
# beam, driven by two independent voltages (u_A: a pulse on chambers 1 and 3, u_B: a square
# wave on chamber 2). The mesh is generated: nodes at every chamber start, coupling point and
# end, no element longer than 5 mm. Lengths in m, times in s, voltages in V, forces in N.
name: multi-actuator-2-voltages
description: Three chambers at irregular positions on a 0.2 m strip, two independent voltages.

beam:
  length: 0.2
  width: 0.075
  thickness: 0.2e-3
  density: 2000
  youngs_modulus: 2.66e7
  rayleigh: {a_M: 5.0e-6, a_K: 2.28e-2}
  max_element_length: 0.005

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

chambers:
  - {start: 0.013, eta: 0.3, input: u_A}
  - {start: 0.071, eta: 0.7, input: u_B, K_f: 2.0}
  - {start: 0.152, eta: 1.0, input: u_A}

inputs:
  u_A: {kind: pulse, amplitude: 1000.0, t_on: 0.5, t_off: 4.0}
  u_B: {kind: square, amplitude: 800.0, period: 2.0, duty: 0.5}
  tip_force: {kind: constant, value: 0.0}

simulation:
  t_end: 6.0
  output_interval: 0.01
  rtol: 1.0e-6
