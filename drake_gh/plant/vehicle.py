"""Derived vehicle quantities (SPEC section 2), from the scenario's robot block.

Everything the plant systems need is computed once here so that no system
re-derives a mass or an inertia on its own.
"""

import dataclasses

from drake_gh import constants as k
from drake_gh.schema import in_range, non_negative, positive


@dataclasses.dataclass
class RobotConfig:
    """AgriCobIoT I (Husky A200 base), the benchmark's ``agricobiot`` vehicle."""

    chassis_mass_kg: float = k.CHASSIS_MASS_KG
    payload_kg: float = 0.0
    wheel_mass_kg: float = k.WHEEL_MASS_KG
    wheel_radius_m: float = k.WHEEL_RADIUS_M
    wheel_width_m: float = k.WHEEL_WIDTH_M
    # Wheel centres at (+-wheel_x_m, +-wheel_y_m) in the body frame.
    wheel_x_m: float = k.WHEEL_X_M
    wheel_y_m: float = k.WHEEL_Y_M
    # Chassis footprint used for the yaw inertia (uniform box) and drawings.
    body_length_m: float = k.BODY_LENGTH_M
    body_width_m: float = k.BODY_WIDTH_M
    # Box2D velocity damping, v <- v / (1 + c*h).
    linear_damping_per_s: float = k.BOX2D_DAMPING_PER_S
    angular_damping_per_s: float = k.BOX2D_DAMPING_PER_S

    def check(self, path: str = "robot") -> None:
        in_range(self.payload_kg, 0, k.MAX_PAYLOAD_KG, f"{path}.payload_kg")
        positive(self, ("chassis_mass_kg", "wheel_mass_kg", "wheel_radius_m", "wheel_width_m",
                        "wheel_x_m", "wheel_y_m", "body_length_m", "body_width_m"), path)
        non_negative(self, ("linear_damping_per_s", "angular_damping_per_s"), path)


@dataclasses.dataclass(frozen=True)
class VehicleParams:
    wheel_xy_m: tuple            # ((x, y), ...) body frame, order LF, RF, LR, RR
    wheel_radius_m: float
    wheel_spin_inertia_kgm2: float   # Iyy = 1/2 m_w R^2
    mass_per_wheel_kg: float     # m_p = (M_chassis + m_pl)/nW + m_w
    total_mass_kg: float         # M = M_chassis + m_pl + nW m_w
    yaw_inertia_kgm2: float      # as Box2D computes it: chassis box + each wheel's footprint box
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
    # Each wheel a box of its own footprint (diameter x width) at its position,
    # as Box2D sums the fixtures of a body (MVSim: 10.37 kg m^2 at payload 0).
    footprint = robot.wheel_mass_kg * ((2.0 * robot.wheel_radius_m) ** 2
                                       + robot.wheel_width_m ** 2) / 12.0
    wheels_yaw = sum(footprint + robot.wheel_mass_kg * (x * x + y * y) for x, y in wheels)
    return VehicleParams(
        wheel_xy_m=wheels,
        wheel_radius_m=robot.wheel_radius_m,
        wheel_spin_inertia_kgm2=0.5 * robot.wheel_mass_kg * robot.wheel_radius_m ** 2,
        mass_per_wheel_kg=m_p,
        total_mass_kg=total,
        yaw_inertia_kgm2=box + wheels_yaw,
        track_m=2.0 * yw,
        linear_damping_per_s=robot.linear_damping_per_s,
        angular_damping_per_s=robot.angular_damping_per_s,
    )
