# Seed Test 1: only concrete (sector 2), slopes on, velocity-reference step to
# 0.12 m/s (the paper's step), cascade control along the aisle.
# Try:  --set robot.payload_kg=70   --set control.feedforward.enabled=true
name: test1_concrete
description: Seed Test 1, cascade control on concrete only with slopes, v step 0.12 m/s
seed: 0
duration_s: 60.0
physics_period_s: 0.001
log_period_s: 0.01
robot:
  payload_kg: 0.0
terrain:
  sectors:
    - {name: concrete, soil: 2, x_min_m: -5.0, x_max_m: 30.0, y_min_m: -5.0, y_max_m: 30.0}
  elevation: {kind: procedural, grade_cap_pct: 6.0, wavelength_m: 6.0, n_modes: 2, seed: 7}
initial_pose: {x_m: 10.1, y_m: 3.0, heading_deg: 90.0}
command:
  mode: mpc
  profile: {kind: step, t_step_s: 1.0, v_mps: 0.12}
  path: {kind: aisle, length_m: 18.0}
control:
  feedforward: {enabled: false, gains_file: package://drake_gh/gains/paper.yaml}
