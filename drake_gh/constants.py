"""Constants of the benchmark: physics, the AgriCobIoT I vehicle, the greenhouse.

One place for the numbers the paper's benchmark fixes (SPEC sections 2-3).
The config dataclasses take their defaults from here; nothing else writes
these numbers again.  Pure Python: imports nothing.
"""

G = 9.81  # gravitational acceleration [m/s^2], as in MVSim

# Wheel order used everywhere in the project: LF, RF, LR, RR.
WHEEL_NAMES = ("lf", "rf", "lr", "rr")
# Side of each wheel: 0 = left, 1 = right.
WHEEL_SIDE = (0, 1, 0, 1)
SIDE_NAMES = ("l", "r")

# AgriCobIoT I (Husky A200 base), the benchmark's ``agricobiot`` vehicle.
CHASSIS_MASS_KG = 70.0
WHEEL_MASS_KG = 3.0
WHEEL_RADIUS_M = 0.16
WHEEL_WIDTH_M = 0.1
WHEEL_X_M = 0.265           # wheel centres at (+-x, +-y) in the body frame
WHEEL_Y_M = 0.3
BODY_LENGTH_M = 0.99        # chassis footprint (yaw inertia box, drawings)
BODY_WIDTH_M = 0.67
BOX2D_DAMPING_PER_S = 0.1   # Box2D velocity damping, v <- v / (1 + c h)
MAX_PAYLOAD_KG = 75.0
MAX_TORQUE_NM = 25.0        # the twist controller's torque limit
AGRICOBIOT_WHEELS_XY = ((WHEEL_X_M, WHEEL_Y_M), (WHEEL_X_M, -WHEEL_Y_M),
                        (-WHEEL_X_M, WHEEL_Y_M), (-WHEEL_X_M, -WHEEL_Y_M))
TRACK_M = 2.0 * WHEEL_Y_M   # y_L - y_R

# The benchmark greenhouse (greenhouse_control.world.xml).
N_AISLES = 5
AISLE_PITCH_M = 4.0
PLANT_JITTER_M = 0.35
# Soil sectors: (name, soil id, x_min, x_max, y_min, y_max) [m].
BENCHMARK_SECTORS = (
    ("compact_sand", 3, 2.0, 24.7, 1.09, 12.7),
    ("concrete", 2, 2.0, 24.7, 12.7, 15.0),
    ("gravel_sand", 1, 2.0, 24.7, 15.0, 21.6),
)
# The benchmark robot's start: (x [m], y [m], heading [deg]).
START_POSE = (10.1, 3.0, 90.0)
