"""Body twist (v, omega) <-> wheel speeds of a skid-steer robot.

Both wheels of one side turn at the same speed.  With track b (y_L - y_R,
0.6 m on the AgriCobIoT I) and wheel radius R (0.16 m)::

    w_left  = (v - omega b/2) / R        v     = R (w_left + w_right) / 2
    w_right = (v + omega b/2) / R        omega = R (w_right - w_left) / b

The paper's inner PI works on these wheel speeds in rad/s; MVSim's own PID
works on the side *linear* speeds v -/+ omega b/2 in m/s
(:func:`twist_to_side_speeds`).  Every function accepts scalars or numpy
arrays.

``twist_to_wheel_refs_system`` is the Drake system between the MPC and the PI
loops.  The map is linear, ``w_ref = twist_to_wheel_matrix() @ twist``, so it
is a C++ ``MatrixGain`` (no Python callback; its ports are ``u0``/``y0``).
"""

from __future__ import annotations

import numpy as np

from pydrake.systems.primitives import MatrixGain

from drake_gh.constants import TRACK_M, WHEEL_RADIUS_M

__all__ = [
    "TRACK_M",
    "WHEEL_RADIUS_M",
    "twist_to_wheel_refs",
    "wheel_speeds_to_twist",
    "twist_to_side_speeds",
    "side_speeds_to_twist",
    "twist_to_wheel_matrix",
    "twist_to_wheel_refs_system",
]

def _check(track_m: float, wheel_radius_m: float | None = None) -> None:
    if not track_m > 0:
        raise ValueError(f"track_m must be > 0, got {track_m!r}")
    if wheel_radius_m is not None and not wheel_radius_m > 0:
        raise ValueError(f"wheel_radius_m must be > 0, got {wheel_radius_m!r}")


def twist_to_wheel_refs(v, w, track_m: float = TRACK_M, wheel_radius_m: float = WHEEL_RADIUS_M):
    """(v [m/s], omega [rad/s]) -> (w_left, w_right) wheel speeds [rad/s]."""
    _check(track_m, wheel_radius_m)
    half = 0.5 * track_m * w
    return (v - half) / wheel_radius_m, (v + half) / wheel_radius_m


def wheel_speeds_to_twist(w_left, w_right, track_m: float = TRACK_M,
                          wheel_radius_m: float = WHEEL_RADIUS_M):
    """(w_left, w_right) [rad/s] -> (v [m/s], omega [rad/s]); inverse of :func:`twist_to_wheel_refs`."""
    _check(track_m, wheel_radius_m)
    return (0.5 * wheel_radius_m * (w_left + w_right),
            wheel_radius_m * (w_right - w_left) / track_m)


def twist_to_side_speeds(v, w, track_m: float = TRACK_M):
    """(v [m/s], omega [rad/s]) -> (v_left, v_right) side linear speeds [m/s] (MVSim's setpoints)."""
    _check(track_m)
    half = 0.5 * track_m * w
    return v - half, v + half


def side_speeds_to_twist(v_left, v_right, track_m: float = TRACK_M):
    """(v_left, v_right) [m/s] -> (v [m/s], omega [rad/s]); inverse of :func:`twist_to_side_speeds`."""
    _check(track_m)
    return 0.5 * (v_left + v_right), (v_right - v_left) / track_m


def twist_to_wheel_matrix(track_m: float = TRACK_M, wheel_radius_m: float = WHEEL_RADIUS_M) -> np.ndarray:
    """K (2x2) with ``(w_left, w_right) = K @ (v, omega)``."""
    _check(track_m, wheel_radius_m)
    half = 0.5 * track_m
    return np.array([[1.0, -half], [1.0, half]]) / wheel_radius_m


def twist_to_wheel_refs_system(track_m: float = TRACK_M,
                                wheel_radius_m: float = WHEEL_RADIUS_M) -> MatrixGain:
    """The Drake system between the MPC and the PI loops: a C++ ``MatrixGain``
    (stateless, input twist (v, omega), output (w_left, w_right) rad/s)."""
    gain = MatrixGain(twist_to_wheel_matrix(track_m, wheel_radius_m))
    gain.set_name("twist_to_wheel_refs")
    return gain
