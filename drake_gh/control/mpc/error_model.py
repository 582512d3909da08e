"""The MPC's prediction model: the robot's error in the path frame, and the
terminal weight of its cost.

Model
    Unicycle ``x' = v cos th, y' = v sin th, th' = omega``, written as the
    error in the *path frame* (Frenet): ``e_y`` the signed distance of the
    robot from the path (left positive), ``e_th`` its heading minus the path's
    tangent at its own projection, and ``e_x = s - s_ref`` its arc length
    minus the reference's (progress).  On a path of curvature kappa::

        e_x' = v cos e_th / (1 - kappa e_y) - v_ref
        e_y' = v sin e_th
        e_th' = omega - kappa v cos e_th / (1 - kappa e_y)

    Linearised about the reference (e = 0, v_ref, w_ref = kappa v_ref), with
    ``du = u - u_ref`` the input deviation, forward Euler at ``dt = period_s``::

        e_{k+1} = A_k e_k + B_k du_k + c
        A_k = [[1, w_k dt, 0], [0, 1, v_k dt], [0, -kappa_k w_k dt, 1]]
        B_k = [[dt, 0], [0, 0], [-kappa_k dt, dt]]

    (v_k, w_k, kappa_k) the reference inputs and curvature.  This is the model of
    path following: the reference point of every error is the robot's own
    projection on the path, as it is at k = 0 (where e_x ~ 0) every period.  The
    time-parameterised tracking model (error against a reference pose that moves
    on its own, ``e_x' = w e_y + dv``, ``e_y' = -w e_x + v e_th``) couples e_x
    into e_y on an arc: there it pays to fall *behind* the reference to turn
    inwards, an e_x that the projection wipes out every period, so on a U-turn
    that model asked for a negative speed, got v = 0 and the robot stopped for
    good beside the arc.  On straight segments (kappa = 0) the two models are the
    same.  A_k, B_k depend on the reference speeds and curvature only, not on the
    heading, so along a straight aisle or a constant-radius turn at constant
    speed the condensed matrices stay the same from step to step and are cached;
    only the linear cost term and the bounds change (in the world frame B would
    depend on theta_ref).  ``c`` is the exact error rate at the current point
    (above, at the command in force) minus the linearised one, held over the
    prediction: without it a robot at rest with a heading error is predicted to
    drift sideways at the *reference* speed, which made the row clearance
    infeasible whenever the robot had slowed down near a row.

Terminal weight
    The cost (``qp``) weighs e_N with P.  With ``terminal_cost = "lqr"``
    (default) P is the discrete Riccati solution of the model at the horizon's
    last reference inputs (the infinite-horizon cost-to-go, tabulated on a speed
    grid per path curvature); with ``"none"``, P = Q, the cost exactly as
    written in SPEC section 5.  Why the terminal weight: a 50 ms horizon cannot
    see a lateral error, whose only effect within it is second order (e_y moves
    by v dt^2 per unit of omega and step): with P = Q the optimal omega is about
    0.025 rad/s per metre of lateral error, i.e. no lateral control.  With the
    Riccati weight the unconstrained MPC is the LQR of the same Q and R (lateral
    gain about 6.8 rad/s per m and 7.3 rad/s per rad at 0.5 m/s) and the
    constraints are still enforced.  The lateral closed-loop pole of these
    weights sits at about -v [1/s] (time constant 2 s at 0.5 m/s): the paper's Q
    weighs 1 rad of heading like 1 m of offset.  Below ``terminal_min_speed_mps``
    the lateral error is not controllable and P = Q.
"""

from __future__ import annotations

import math

import numpy as np

from pydrake.math import DiscreteAlgebraicRiccatiEquation

from drake_gh.control.mpc.config import MpcConfig
from drake_gh.control.reference import ReferenceHorizon

_TWO_PI = 2.0 * math.pi


class ErrorModel:
    """A, B of the path-frame error model at ``dt = period_s``, the weights Q, R
    and the table of terminal weights P."""

    def __init__(self, config: MpcConfig):
        self.config = config
        self.dt = float(config.period_s)
        self.q = np.diag(np.asarray(config.q_diag, dtype=float))
        self.r = np.diag(np.asarray(config.r_diag, dtype=float))
        self._b = np.array([[self.dt, 0.0], [0.0, 0.0], [0.0, self.dt]])
        self._terminal = {}  # (curvature, speed grid index) -> P

    def a_matrix(self, v: float, w: float, kappa: float = 0.0) -> np.ndarray:
        """State matrix of the path-frame error model at the reference inputs (v, w) on
        a path of curvature kappa (module docstring, Model)."""
        dt = self.dt
        return np.array([[1.0, w * dt, 0.0], [0.0, 1.0, v * dt], [0.0, -kappa * w * dt, 1.0]])

    def b_matrix(self, kappa: float = 0.0) -> np.ndarray:
        """Input matrix of the error model on a path of curvature kappa."""
        if kappa == 0.0:
            return self._b
        dt = self.dt
        return np.array([[dt, 0.0], [0.0, 0.0], [-kappa * dt, dt]])

    def terminal_weight(self, v: float, w: float) -> np.ndarray:
        """Weight of e_N: the Riccati cost-to-go at reference inputs (v, w), or Q."""
        cfg = self.config
        if cfg.terminal_cost == "none" or v < cfg.terminal_min_speed_mps:
            return self.q
        step = cfg.terminal_speed_step_mps
        i = int(round(v / step))
        kappa = round(w / v, 6)
        key = (kappa, i)
        p = self._terminal.get(key)
        if p is None:
            vg = max(i * step, cfg.terminal_min_speed_mps)
            p = DiscreteAlgebraicRiccatiEquation(self.a_matrix(vg, vg * kappa, kappa),
                                                 self.b_matrix(kappa), self.q, self.r)
            p = 0.5 * (p + p.T)
            self._terminal[key] = p
        return p

    def correction(self, v_prev: float, e_lat: float, e_head: float,
                   v_ref: float, kappa: float) -> tuple[float, float, float]:
        """``c``: the exact error rates at the current point (command in force
        ``v_prev``) minus the linearised ones, times dt, held over the prediction."""
        dt = self.dt
        if kappa == 0.0:
            c_lon = dt * v_prev * (math.cos(e_head) - 1.0)
        else:
            # Progress along the arc: v cos(e_th) / (1 - kappa e_y), the
            # denominator kept away from 0 (centre of curvature).
            den = 1.0 - kappa * e_lat
            if den < 0.2:
                den = 0.2
            c_lon = dt * (v_prev * math.cos(e_head) / den - v_prev - kappa * v_ref * e_lat)
        return c_lon, dt * (v_prev * math.sin(e_head) - v_ref * e_head), -kappa * c_lon


def path_errors(px: float, py: float, th: float, ref: ReferenceHorizon) -> tuple[float, float, float]:
    """(e_x, e_y, e_th) of the pose (px, py, th) against the horizon's first
    reference point (its projection on the path)."""
    thr = ref.theta[0]
    c0 = math.cos(thr)
    sn0 = math.sin(thr)
    dx = px - ref.x[0]
    dy = py - ref.y[0]
    e_lon = c0 * dx + sn0 * dy
    e_lat = c0 * dy - sn0 * dx
    e_head = (th - thr + math.pi) % _TWO_PI - math.pi
    return e_lon, e_lat, e_head
