# Closed-loop tip control of the paper's actuator with the IDA-PBC controller (docs/control.md):
# tip steps (1 mm at 0.2 s, 2.5 mm at 2 s, each a 1 ms ramp in the table), a smooth trajectory (a cosine swing between 2.5 and
# 0.5 mm, 4-8 s), then a -0.2 mN tip load from 9 s that the integral action rejects.
# The controller drives u_H (its signal below is ignored). Lengths in m, times in s, V, N.
name: paper-6-chambers-tip-control-exact
description: IDA-PBC tip control on the geometrically exact beam - steps, a smooth trajectory and a tip-load step.

beam:
  length: 0.12
  width: 0.075
  thickness: 0.2e-3
  density: 2000
  youngs_modulus: 2.66e7
  rayleigh: {a_M: 5.0e-6, a_K: 2.28e-2}
  theory: geometrically_exact     # large rotations; the same actuator otherwise
  nodes: [0, 0.015, 0.021, 0.035, 0.041, 0.055, 0.061, 0.075, 0.081, 0.095, 0.101, 0.115, 0.12]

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

inputs:
  u_H: {kind: constant, value: 0.0}        # driven by the controller
  tip_force: {kind: step, amplitude: -2.0e-4, t_on: 9.0}

controller:
  kind: ida_pbc             # or pi: the PI tip controller FMU's law (gains Kp, Ki, Kt, or none)
  reference:                # tip deflection, m
    kind: table
    points: [
      [0, 0],
      [0.2, 0],
      [0.201, 0.001],
      [2, 0.001],
      [2.001, 0.0025],
      [4, 0.0025],
      [4.1, 0.00245106],
      [4.2, 0.00230902],
      [4.3, 0.00208779],
      [4.4, 0.00180902],
      [4.5, 0.0015],
      [4.6, 0.00119098],
      [4.7, 0.000912215],
      [4.8, 0.000690983],
      [4.9, 0.000548943],
      [5, 0.0005],
      [5.1, 0.000548943],
      [5.2, 0.000690983],
      [5.3, 0.000912215],
      [5.4, 0.00119098],
      [5.5, 0.0015],
      [5.6, 0.00180902],
      [5.7, 0.00208779],
      [5.8, 0.00230902],
      [5.9, 0.00245106],
      [6, 0.0025],
      [6.1, 0.00245106],
      [6.2, 0.00230902],
      [6.3, 0.00208779],
      [6.4, 0.00180902],
      [6.5, 0.0015],
      [6.6, 0.00119098],
      [6.7, 0.000912215],
      [6.8, 0.000690983],
      [6.9, 0.000548943],
      [7, 0.0005],
      [7.1, 0.000548943],
      [7.2, 0.000690983],
      [7.3, 0.000912215],
      [7.4, 0.00119098],
      [7.5, 0.0015],
      [7.6, 0.00180902],
      [7.7, 0.00208779],
      [7.8, 0.00230902],
      [7.9, 0.00245106],
      [8, 0.0025],
      [12, 0.0025]
    ]
  gains: {k_P: 0.5, k_D: 0.02, velocity_filter: 50.0, k_v: 0.04, tip_filter: 30.0, k_I: 5.0, model_lag: 0.05,
          reference_filter: 15.0, gain_lag: 0.1}
  limits: {u_min: 0.0, u_max: 1000.0}
  period: 0.005

simulation:
  t_end: 12.0
  output_interval: 0.005    # the closed loop records every controller period
  rtol: 1.0e-6
