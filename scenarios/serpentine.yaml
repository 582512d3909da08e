# Row-end U-turns: the MPC cascade up the benchmark aisle (x = 10.1), a U-turn
# on the open ground north of the crop rows into the next aisle (x = 14.1),
# down it, a U-turn south of the rows and up the aisle after (x = 18.1).
# The path starts at y = 1.0 and each aisle run ends at y = 21.6, so that the
# turns (radius 2 m, half the aisle pitch) lie outside every soil sector, on
# the default soil (mu 0.2), where a skid-steer can turn (SPEC section 2).
#
# The PI reference filter is off here: the paper's tau_f = K_P/K_I = 1.75 s is
# tuned for a velocity step, but behind an MPC that assumes its twist is tracked
# it delays every steering command by seconds; with it the robot misses the
# turn (see README, "Row-end U-turns").
name: serpentine
description: MPC cascade through three aisles with two row-end U-turns
seed: 0
duration_s: 195.0
physics_period_s: 0.001
log_period_s: 0.01
robot:
  payload_kg: 0.0
terrain:
  elevation: {kind: procedural, grade_cap_pct: 6.0, wavelength_m: 6.0, n_modes: 2, seed: 7}
initial_pose: {x_m: 10.1, y_m: 1.0, heading_deg: 90.0}
command:
  mode: mpc
  profile: {kind: step, t_step_s: 1.0, v_mps: 0.5}
  # 0.5 m/s in the aisles, 0.3 m/s in the turns (yaw authority is scarce on the
  # default soil: at 0.5 m/s the robot lags the turn and drives it wider).
  path: {kind: serpentine, length_m: 20.6, n_aisles: 3, turn_radius_m: 2.0, turn_speed_mps: 0.3}
control:
  pi: {ref_filter_tau_s: 0.0}
  feedforward: {enabled: false, gains_file: package://drake_gh/gains/paper.yaml}
  limits: {enabled: false}
