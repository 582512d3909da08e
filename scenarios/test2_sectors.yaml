# Seed Test 2: the benchmark aisle.  The robot starts at (10.1, 3.0) heading
# +y and follows its aisle with the cascade (MPC 10 ms -> PI per side at the
# physics period), crossing compact sand (s=3) -> concrete (s=2) -> gravel
# sand (s=1), slopes on (smooth procedural terrain, grade <= 6 %).
# Try:  --set robot.payload_kg=70   --set control.feedforward.enabled=true
name: test2_sectors
description: Seed Test 2, cascade control up the benchmark aisle across three soils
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
  # Velocity-reference step; speed and time put the sector crossings near the
  # seed figure's 16.50 s and 19.75 s.
  profile: {kind: step, t_step_s: 1.0, v_mps: 0.7}
  path: {kind: aisle, length_m: 18.5}
control:
  feedforward: {enabled: false, gains_file: package://drake_gh/gains/paper.yaml}
  limits: {enabled: false}
