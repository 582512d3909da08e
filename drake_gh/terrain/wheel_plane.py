"""Robot attitude from the terrain under its wheels.

MVSim tilts a vehicle to the best fit of its wheel contact points on the elevation map;
here the same idea is the least-squares plane through the terrain heights under the
wheels, written in the heading (yaw-only) frame of the robot:

    z = z0 + s_x * xb + s_y * yb,

``xb`` forward, ``yb`` to the left, (xb, yb) the wheel positions of the vehicle file.

Attitude convention (SPEC section 3)
------------------------------------
The body z axis is the plane's upward unit normal,

    n = (-s_x, -s_y, 1) / N,   N = sqrt(1 + s_x^2 + s_y^2)   (in the heading frame).

With Z-Y-X Euler angles (yaw psi, then theta about the new y, then phi about the new x),
``R = Rz(psi) Ry(theta) Rx(phi)``, the body z axis in the heading frame is
``Ry(theta) Rx(phi) e_z = (sin(theta) cos(phi), -sin(phi), cos(theta) cos(phi))``.
Equating it to n gives

    sin(phi) = s_y / N                      ->  roll  = asin(s_y / N)
    tan(theta) = -s_x  (independent of phi) ->  theta = -atan(s_x)

A positive rotation about body +y (y to the left) dips the nose, so the project's pitch,
positive nose up, is ``pitch = -theta = atan(s_x)``: exactly atan(grade) when driving
straight up a ramp (s_x = tan(phi_ramp), s_y = 0). Roll is the standard Z-Y-X roll,
positive when the left side (+y) is higher; driving across a ramp with the uphill side
on the left gives roll = asin(g / sqrt(1 + g^2)) = atan(g).

(MVSim reports MRPT's pitch, the standard theta: its sign is opposite to this one.)

Gravity in the tilted body frame is ``R^T (0, 0, -g)``; its in-plane components are

    gx = -g sin(pitch),   gy = -g cos(pitch) sin(roll):

driving uphill (pitch > 0) is pulled backwards, a positive roll pushes towards -y.
"""

from __future__ import annotations

import math

import numpy as np

from drake_gh.constants import AGRICOBIOT_WHEELS_XY

__all__ = ["WheelPlaneFit", "attitude_from_slopes", "gravity_in_body", "AGRICOBIOT_WHEELS_XY"]

class WheelPlaneFit:
    """Least-squares plane ``z = z0 + s_x xb + s_y yb`` through heights under the wheels.

    The pseudo-inverse ``P = (A^T A)^-1 A^T`` of ``A = [1, x_i, y_i]`` is computed once;
    :meth:`fit` is then three dot products in plain Python floats.
    """

    def __init__(self, wheel_xy_body=AGRICOBIOT_WHEELS_XY):
        xy = [(float(x), float(y)) for x, y in wheel_xy_body]
        if len(xy) < 3:
            raise ValueError(f"WheelPlaneFit needs at least 3 wheels, got {len(xy)}")
        a = np.array([[1.0, x, y] for x, y in xy])
        if np.linalg.matrix_rank(a) < 3:
            raise ValueError(f"WheelPlaneFit: wheel positions are collinear: {xy}")
        p = np.linalg.pinv(a)  # (3, n)
        self.wheel_xy_body: tuple[tuple[float, float], ...] = tuple(xy)
        self.n_wheels = len(xy)
        self.pinv = p
        self.pinv.setflags(write=False)
        self._p0 = tuple(float(v) for v in p[0])
        self._px = tuple(float(v) for v in p[1])
        self._py = tuple(float(v) for v in p[2])

    def fit(self, z) -> tuple[float, float, float]:
        """(z0, s_x, s_y) of the least-squares plane through the wheel heights ``z``."""
        if self.n_wheels == 4:
            z1, z2, z3, z4 = z
            a, b, c, d = self._p0
            e, f, g, h = self._px
            i, j, k, m = self._py
            return (
                a * z1 + b * z2 + c * z3 + d * z4,
                e * z1 + f * z2 + g * z3 + h * z4,
                i * z1 + j * z2 + k * z3 + m * z4,
            )
        if len(z) != self.n_wheels:
            raise ValueError(f"expected {self.n_wheels} heights, got {len(z)}")
        z0 = sx = sy = 0.0
        for zi, p0, px, py in zip(z, self._p0, self._px, self._py):
            z0 += p0 * zi
            sx += px * zi
            sy += py * zi
        return (z0, sx, sy)

    def wheel_positions_world(self, x: float, y: float, yaw: float) -> list[tuple[float, float]]:
        """World (x, y) of the wheel centres for a body at (x, y) with heading ``yaw`` [rad]."""
        c = math.cos(yaw)
        s = math.sin(yaw)
        return [(x + c * xb - s * yb, y + s * xb + c * yb) for xb, yb in self.wheel_xy_body]

    def fit_on(self, elevation, x: float, y: float, yaw: float) -> tuple[float, float, float]:
        """Fit the plane to ``elevation.height`` under the wheels of a body at (x, y, yaw)."""
        h = elevation.height
        return self.fit([h(px, py) for px, py in self.wheel_positions_world(x, y, yaw)])

    def attitude_on(self, elevation, x: float, y: float, yaw: float) -> tuple[float, float, float]:
        """(z0, pitch, roll) of a body at (x, y, yaw) on ``elevation``."""
        z0, sx, sy = self.fit_on(elevation, x, y, yaw)
        pitch, roll = attitude_from_slopes(sx, sy)
        return (z0, pitch, roll)


def attitude_from_slopes(s_x: float, s_y: float) -> tuple[float, float]:
    """(pitch, roll) [rad] of the body whose z axis is the normal of the plane with
    body-frame slopes (s_x, s_y): ``pitch = atan(s_x)`` (nose up positive),
    ``roll = asin(s_y / sqrt(1 + s_x^2 + s_y^2))`` (left side up positive)."""
    return (math.atan(s_x), math.asin(s_y / math.sqrt(1.0 + s_x * s_x + s_y * s_y)))


def gravity_in_body(pitch: float, roll: float, g: float = 9.81) -> tuple[float, float]:
    """In-plane gravity components (gx, gy) [m/s^2] in the tilted body frame:
    ``gx = -g sin(pitch)``, ``gy = -g cos(pitch) sin(roll)``."""
    return (-g * math.sin(pitch), -g * math.cos(pitch) * math.sin(roll))
