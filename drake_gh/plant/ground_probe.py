"""GroundProbe: the terrain under the four wheels of a robot at a pose.

One function, used by both the ``Terrain`` system (attitude, grade and soil
for the IMU, the estimator and the logs) and the ``TerrainFriction`` system
(soil coefficients under each wheel and slope gravity, every physics step),
so the two can never disagree.  Plain Python floats: it runs at 1 kHz.

Attitude: pitch and roll of the least-squares plane through the terrain
heights under the wheels (MVSim fits the same); pitch positive nose up,
grade = 100 tan(pitch) along the heading.  Slope gravity is MVSim-classic, a
body force M g_b with g_b the in-plane part of gravity in the tilted chassis
frame, g_bx = -g sin(pitch), g_by = -g cos(pitch) sin(roll), rotated to the
world frame.
"""

import math

from drake_gh.plant.layout import GroundIndex
from drake_gh.plant.vehicle import G, VehicleParams
from drake_gh.terrain.ground import Ground
from drake_gh.terrain.wheel_plane import WheelPlaneFit


class GroundProbe:
    def __init__(self, ground: Ground, vehicle: VehicleParams):
        self.ground = ground
        self._wheels = tuple(vehicle.wheel_xy_m)
        if len(self._wheels) != 4:
            raise ValueError("GroundProbe expects four wheels")
        self._mass = vehicle.total_mass_kg
        self._fit = WheelPlaneFit(list(self._wheels)).fit

    def sample(self, x: float, y: float, theta: float) -> list:
        """The ``ground`` vector (GroundIndex layout) for a pose."""
        soil_at = self.ground.soil_map.soil_at
        coeffs = self.ground.soil_coefficients
        height = self.ground.elevation.height
        c = math.cos(theta)
        s = math.sin(theta)
        (x1, y1), (x2, y2), (x3, y3), (x4, y4) = self._wheels
        p1 = (x + c * x1 - s * y1, y + s * x1 + c * y1)
        p2 = (x + c * x2 - s * y2, y + s * x2 + c * y2)
        p3 = (x + c * x3 - s * y3, y + s * x3 + c * y3)
        p4 = (x + c * x4 - s * y4, y + s * x4 + c * y4)
        m1, d1, r1 = coeffs[soil_at(*p1)]
        m2, d2, r2 = coeffs[soil_at(*p2)]
        m3, d3, r3 = coeffs[soil_at(*p3)]
        m4, d4, r4 = coeffs[soil_at(*p4)]
        _, s_x, s_y = self._fit((height(*p1), height(*p2), height(*p3), height(*p4)))
        pitch = math.atan(s_x)
        sin_roll = s_y / math.sqrt(1.0 + s_x * s_x + s_y * s_y)
        gx = -G * math.sin(pitch)
        gy = -G * math.cos(pitch) * sin_roll
        m = self._mass
        return [m1, m2, m3, m4, d1, d2, d3, d4, r1, r2, r3, r4,
                m * (c * gx - s * gy), m * (s * gx + c * gy),
                pitch, math.asin(sin_roll), 100.0 * s_x, float(soil_at(x, y))]


assert GroundIndex.SIZE == 18  # the list above is written in this layout
