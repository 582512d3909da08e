# Open-loop plant on the benchmark aisle: the robot starts at (10.1, 3.0)
# heading +y and drives up its aisle on a smooth procedural terrain whose
# grade never exceeds 6 % (about 4 % along the aisle) (slopes on; see open_loop_aisle_mvsim.yaml for the
# benchmark's own elevation image),
# crossing compact sand (s=3) -> concrete (s=2) -> gravel sand (s=1) with a
# constant 6 N m on every wheel.  No controller: the wheel speed follows the
# soil damping, rolling resistance and slope (SPEC sections 2-3).
name: open_loop_aisle
description: Open-loop torque drive up the benchmark aisle, slopes on
seed: 0
duration_s: 30.0
physics_period_s: 0.001
log_period_s: 0.01
robot:
  payload_kg: 0.0
terrain:
  elevation:
    kind: procedural
    grade_cap_pct: 6.0
    wavelength_m: 6.0
    n_modes: 2
    seed: 7
initial_pose: {x_m: 10.1, y_m: 3.0, heading_deg: 90.0}
command:
  mode: torque_profile
  torque_profile:
    - {t_s: 0.0, left_nm: 0.0, right_nm: 0.0}
    - {t_s: 1.0, left_nm: 6.0, right_nm: 6.0}
