# Every aisle of the benchmark greenhouse: the serpentine of serpentine.yaml
# from aisle 0 (x = 2.1) through all five aisles, four row-end U-turns
# (radius 2 m) on the open ground north of y = 21.6 and south of y = 1.0,
# where the benchmark's soil sectors end: the turns are on the default soil
# (mu 0.2), where a skid-steer can turn (SPEC section 2).  128 m of path,
# at rest at the end of aisle 4 (x = 18.1, y = 21.6).
base: serpentine.yaml
name: greenhouse_full
description: MPC cascade through all five aisles of the benchmark greenhouse, four row-end U-turns
duration_s: 330.0
initial_pose: {x_m: 2.1, y_m: 1.0, heading_deg: 90.0}
command:
  path: {kind: serpentine, length_m: 20.6, n_aisles: 5, turn_radius_m: 2.0, turn_speed_mps: 0.3}
