# Open-loop plant on the benchmark aisle, on the benchmark's own MVSim
# elevation image (gray mapped onto -0.3..0.3 m, as the benchmark launches it
# with slopes on): the robot starts at (10.1, 3.0) heading +y and drives up,
# crossing compact sand (s=3) -> concrete (s=2) -> gravel sand (s=1) with a
# constant 6 N m on every wheel.  No controller: the wheel speed follows the
# soil damping, rolling resistance and slope (SPEC sections 2-3).
name: open_loop_aisle_mvsim
description: Open-loop torque drive up the benchmark aisle on the MVSim elevation map
seed: 0
duration_s: 30.0
physics_period_s: 0.001
log_period_s: 0.01
robot:
  payload_kg: 0.0
terrain:
  elevation:
    # The benchmark's MVSim elevation map (not shipped: it is read from the
    # benchmark data folder beside the checkout).
    kind: image
    image_path: ../../shared/data/mvsim_greenhouse/elevation_mesh1.png
    resolution_m: 0.3
    corner_min_x_m: -2.5
    corner_min_y_m: -5.0
    min_z_m: -0.3
    max_z_m: 0.3
initial_pose: {x_m: 10.1, y_m: 3.0, heading_deg: 90.0}
command:
  mode: torque_profile
  torque_profile:
    - {t_s: 0.0, left_nm: 0.0, right_nm: 0.0}
    - {t_s: 1.0, left_nm: 6.0, right_nm: 6.0}
