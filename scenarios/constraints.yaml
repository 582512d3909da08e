# Seed constraint test: Test 2 with the adaptive MPC limits (seed 3.4).
# beta = 0.9 F_rmax / F_long,max per sector; F_long,max from a first run of
# the same scenario without the limits (the paper's "hazardous areas"), done
# automatically when no peaks are given.  --set control.limits.mode=online
# takes F_long,max from the current estimate instead.
name: constraints
description: Seed Test 2 with adaptive MPC limits (traction below F_rmax with a 10 % margin)
seed: 0
duration_s: 30.0
physics_period_s: 0.001
log_period_s: 0.01
robot:
  payload_kg: 0.0
terrain:
  elevation: {kind: procedural, grade_cap_pct: 6.0, wavelength_m: 6.0, n_modes: 2, seed: 7}
initial_pose: {x_m: 10.1, y_m: 3.0, heading_deg: 90.0}
command:
  mode: mpc
  profile: {kind: step, t_step_s: 1.0, v_mps: 0.7}
  path: {kind: aisle, length_m: 18.5}
control:
  feedforward: {enabled: false, gains_file: gains/paper.yaml}
  limits: {enabled: true, mode: offline, safety_factor: 0.9}
