# The low-scale curling HASEL model (6) of Cisneros et al. (2024): the same chamber blocks on a
# lumped strain-limiting sheet instead of a beam. The sheet carries each chamber's K_f; its
# inertia (kg m^2) and damping (N m s/rad) are per chamber (one value: the same for all).
# Lengths in m, times in s, voltages in V.
name: low-scale-4-chambers
description: Four chambers on a lumped sheet, 1 kV pulse (the low-scale model (6)).

sheet:
  inertia: 2.0e-7
  damping: 1.0e-4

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
  input: u_H

chambers:                 # eta = 1: (6) has no correction factor
  - {start: 0.00}
  - {start: 0.02}
  - {start: 0.04}
  - {start: 0.06}

inputs:
  u_H: {kind: pulse, amplitude: 1000.0, t_on: 0.5, t_off: 6.0}

simulation:
  t_end: 10.0
  output_interval: 0.01
  rtol: 1.0e-6
