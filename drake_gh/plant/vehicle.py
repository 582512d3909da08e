"""Derived vehicle quantities (SPEC section 2), from the scenario's robot block.

Everything the plant systems need is computed once here so that no system
re-derives a mass or an inertia on its own.
"""

import dataclasses

from drake_gh.scenario import RobotConfig

G = 9.81  # gravitational acceleration [m/s^2], as in MVSim

# Wheel order used everywhere in the project: LF, RF, LR, RR.
WHEEL_NAMES = ("lf", "rf", "lr", "rr")
# Side of each wheel: 0 = left, 1 = right.
WHEEL_SIDE = (0, 1, 0, 1)


@dataclasses.dataclass(frozen=True)
class VehicleParams:
    wheel_xy_m: tuple            # ((x, y), ...) body frame, order LF, RF, LR, RR
    wheel_radius_m: float
    wheel_spin_inertia_kgm2: float   # Iyy = 1/2 m_w R^2
    mass_per_wheel_kg: float     # m_p = (M_chassis + m_pl)/nW + m_w
    total_mass_kg: float         # M = M_chassis + m_pl + nW m_w
    yaw_inertia_kgm2: float      # box of the chassis mass + wheels as point masses
    track_m: float               # y_L - y_R, for twist <-> wheel speeds
    linear_damping_per_s: float
    angular_damping_per_s: float

    @property
    def n_wheels(self) -> int:
        return len(self.wheel_xy_m)


def vehicle_params(robot: RobotConfig) -> VehicleParams:
    xw, yw = robot.wheel_x_m, robot.wheel_y_m
    wheels = ((xw, yw), (xw, -yw), (-xw, yw), (-xw, -yw))
    n = len(wheels)
    chassis = robot.chassis_mass_kg + robot.payload_kg
    m_p = chassis / n + robot.wheel_mass_kg
    total = chassis + n * robot.wheel_mass_kg
    box = chassis * (robot.body_length_m ** 2 + robot.body_width_m ** 2) / 12.0
    points = sum(robot.wheel_mass_kg * (x * x + y * y) for x, y in wheels)
    return VehicleParams(
        wheel_xy_m=wheels,
        wheel_radius_m=robot.wheel_radius_m,
        wheel_spin_inertia_kgm2=0.5 * robot.wheel_mass_kg * robot.wheel_radius_m ** 2,
        mass_per_wheel_kg=m_p,
        total_mass_kg=total,
        yaw_inertia_kgm2=box + points,
        track_m=2.0 * yw,
        linear_damping_per_s=robot.linear_damping_per_s,
        angular_damping_per_s=robot.angular_damping_per_s,
    )
