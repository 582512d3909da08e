"""Layouts of the plant's vectors ``ground`` (Terrain) and ``contact``
(TerrainFriction).

Every physics step the plant exchanges one vector, ``contact``: everything
the ground does to the robot (tyre forces, the torque it takes from each
wheel, slope gravity).  Keeping it in a single port, rather than one port
per quantity, is what keeps the 1 kHz plant fast: every Python output port
costs a callback per step, while the C++ consumers (``WheelMotors``,
``Chassis``) pick their entries with constant matrices.  ``ground`` is read
at sensor and log rates only.  Indices are named here once; nothing else
hard-codes them.
"""

from drake_gh.constants import WHEEL_NAMES

N_WHEELS = 4


class GroundIndex:
    """``Terrain.ground``: what the ground under the robot is."""

    MU = 0            # 4 values, per wheel LF, RF, LR, RR
    C_D = 4           # 4 values, soil damping [N m s/rad]
    C_RR = 8          # 4 values, rolling-resistance coefficient
    GRAVITY_X = 12    # slope gravity force on the body, world frame [N]
    GRAVITY_Y = 13
    PITCH = 14        # least-squares wheel plane, nose up positive [rad]
    ROLL = 15         # left side up positive [rad]
    GRADE_PCT = 16    # 100 tan(pitch), along the heading
    SOIL = 17         # sector number s under the body centre
    WHEEL_SOIL = 18   # 4 values, the soil id under each wheel
    SIZE = 22


class ContactIndex:
    """``TerrainFriction.contact``: what the ground does to the robot."""

    LOAD_TORQUE = 0   # 4 values: C_D w + T_rr + R F_lon, torque the ground takes from each wheel
    FORCE_X = 4       # total tyre force on the body, world frame [N]
    FORCE_Y = 5
    MOMENT_Z = 6      # [N m]
    F_LON = 7         # 4 values, longitudinal tyre force, body frame [N]
    F_LAT = 11        # 4 values, lateral tyre force [N]
    F_MAX = 15        # 4 values, mu m_p g
    SLIP = 19         # 4 values, 1 when |F_lon| is clamped at F_max
    GRAVITY_X = 23    # slope gravity body force, world frame [N] (GroundProbe)
    GRAVITY_Y = 24
    SIZE = 25


# Chassis state: world position, heading, world-frame velocity, yaw rate.
class StateIndex:
    X = 0
    Y = 1
    THETA = 2
    VX = 3   # world frame
    VY = 4
    OMEGA = 5
    SIZE = 6


# Row names of the plant's output ports, in the layouts above: the log's
# column names come from here (drake_gh.station), never from a second list.
def _per_wheel(prefix: str) -> tuple:
    return tuple(f"{prefix}_{n}" for n in WHEEL_NAMES)


STATE_ROWS = ("x", "y", "theta", "vx_world", "vy_world", "omega_z")
W_ROWS = _per_wheel("w")
TILT_ROWS = ("pitch_imu", "roll_imu")
GROUND_ROWS = (_per_wheel("mu") + _per_wheel("c_d") + _per_wheel("c_rr")
               + ("F_gx", "F_gy", "pitch", "roll", "grade_pct", "soil") + _per_wheel("soil"))
CONTACT_ROWS = (_per_wheel("load_torque") + ("force_x", "force_y", "moment_z")
                + _per_wheel("F_lon") + _per_wheel("F_lat") + _per_wheel("F_max")
                + _per_wheel("slip") + ("F_gx", "F_gy"))

assert len(STATE_ROWS) == StateIndex.SIZE and len(GROUND_ROWS) == GroundIndex.SIZE
assert len(CONTACT_ROWS) == ContactIndex.SIZE
assert GROUND_ROWS[GroundIndex.SOIL] == "soil" and CONTACT_ROWS[ContactIndex.F_LON] == "F_lon_lf"
assert CONTACT_ROWS[ContactIndex.SLIP] == "slip_lf" and GROUND_ROWS[GroundIndex.PITCH] == "pitch"
