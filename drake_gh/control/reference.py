"""The MPC's reference trajectory, from a path and a speed profile.

``ReferenceTrajectory`` turns a path (``control.path``) and a profile
(``control.profile``) into the MPC's horizon: from the robot's arc length s0
(its projection on the path) and the time t, the reference advances
``s_{k+1} = s_k + v_k dt`` along the path, with ``v_k`` the profile's speed
at ``t + k dt`` and ``omega_k = v_k kappa(s_k)``.  This is path following:
the reference point is where the robot is, not where a clock says it should
be, so a slow robot is never dragged forward by a growing longitudinal
error.  The profile's own omega (a turn on the spot, as in the benchmark's
command profile) has no path to follow and is not used here; it is meant
for open-loop twist commands.  Near the end of the path the speed is capped
so that the reference stops at the end with a constant deceleration; with a
turn speed, it is capped on every arc (row-end turns) and slows down to it,
at the same deceleration, before the arc begins.

The paths' and profiles' public names are importable from here as well.
"""


import bisect
import math

import numpy as np

from drake_gh.control.path import (  # noqa: F401  (the reference's public names)
    ReferencePath,
    Segment,
    aisle_path,
    serpentine_path,
    wrap_angle,
)
from drake_gh.control.profile import (  # noqa: F401
    BenchmarkCommandProfile,
    PiecewiseConstantProfile,
    StepProfile,
)

__all__ = [
    "Segment",
    "ReferencePath",
    "aisle_path",
    "serpentine_path",
    "PiecewiseConstantProfile",
    "StepProfile",
    "BenchmarkCommandProfile",
    "ReferenceHorizon",
    "ReferenceTrajectory",
    "wrap_angle",
]

class ReferenceHorizon:
    """Reference over an MPC horizon, k = 0..n, as plain float lists.

    ``x, y, theta`` [m, m, rad] the reference poses, ``v, omega`` [m/s, rad/s] the
    reference inputs, ``s`` [m] the arc lengths, ``curvature`` [1/m],
    ``segment`` the path segment index of each point.
    """

    __slots__ = ("s", "x", "y", "theta", "curvature", "v", "omega", "segment")

    def __init__(self, n: int):
        m = n + 1
        self.s = [0.0] * m
        self.x = [0.0] * m
        self.y = [0.0] * m
        self.theta = [0.0] * m
        self.curvature = [0.0] * m
        self.v = [0.0] * m
        self.omega = [0.0] * m
        self.segment = [0] * m

    def states(self) -> np.ndarray:
        """(n+1, 3) array of (x, y, theta)."""
        return np.column_stack([self.x, self.y, self.theta])

    def inputs(self) -> np.ndarray:
        """(n+1, 2) array of (v, omega)."""
        return np.column_stack([self.v, self.omega])


class ReferenceTrajectory:
    """A path and a speed profile, sampled along the path for the MPC.

    ``stop_decel_mps2``: the reference speed is capped at sqrt(2 a (L - s)) so that
    it comes to rest at the path's end (0 disables the cap; the speed then drops to
    zero at the end).  ``turn_speed_mps`` (0: none): the speed cap on arcs; before
    an arc the speed is capped at sqrt(v_turn^2 + 2 a d), d the distance to the
    arc, so the reference reaches the turn speed where the arc begins (a =
    ``stop_decel_mps2``; with 0, the cap starts at the arc).
    """

    def __init__(self, path: ReferencePath, profile, stop_decel_mps2: float = 0.5,
                 turn_speed_mps: float = 0.0):
        if path.length_m <= 0:
            raise ValueError("the reference path is empty")
        if not stop_decel_mps2 >= 0:
            raise ValueError(f"stop_decel_mps2 must be >= 0, got {stop_decel_mps2!r}")
        if not turn_speed_mps >= 0:
            raise ValueError(f"turn_speed_mps must be >= 0, got {turn_speed_mps!r}")
        self.path = path
        self.profile = profile
        self.stop_decel_mps2 = float(stop_decel_mps2)
        self.turn_speed_mps = float(turn_speed_mps)
        arcs = [seg for seg in path.segments if seg.is_arc] if turn_speed_mps > 0 else []
        self._arc_starts = [seg.s0_m for seg in arcs]
        self._arc_ends = [seg.s0_m + seg.length_m for seg in arcs]
        self._vt2 = self.turn_speed_mps ** 2
        # A profile's scalar speed function: .v(t) when it has one, else its call.
        v_fn = getattr(profile, "v", None)
        self._v_of_t = v_fn if callable(v_fn) else (lambda t: float(profile(t)[0]))
        c_fn = getattr(profile, "constant_over", None)
        self._constant_over = c_fn if callable(c_fn) else None
        self._segments = path.segments
        self._s_starts = [seg.s0_m for seg in self._segments]

    @property
    def length_m(self) -> float:
        return self.path.length_m

    def project(self, x: float, y: float, s_hint: float | None = None, window_m: float = 1.0) -> float:
        return self.path.project(x, y, s_hint, window_m)

    def track(self, x: float, y: float, s_hint: float, window_m: float, t: float, dt: float,
              n: int, out: ReferenceHorizon) -> float:
        """``project`` then ``horizon`` in one call (the MPC's per-step use); returns s0.

        A robot on a straight segment, well inside it, is projected without the
        general search.
        """
        segs = self._segments
        if s_hint == s_hint:  # not nan
            i = bisect.bisect_right(self._s_starts, s_hint) - 1
            if 0 <= i < len(segs):
                seg = segs[i]
                if seg.curvature_per_m == 0.0 and seg.s0_m <= s_hint - window_m \
                        and s_hint + window_m <= seg.s0_m + seg.length_m:
                    u = (x - seg.x0_m) * seg.cos0 + (y - seg.y0_m) * seg.sin0
                    lo = s_hint - window_m - seg.s0_m
                    hi = s_hint + window_m - seg.s0_m
                    u = lo if u < lo else (hi if u > hi else u)
                    s0 = seg.s0_m + u
                    self.horizon(s0, t, dt, n, out)
                    return s0
        s0 = self.path.project(x, y, s_hint, window_m)
        self.horizon(s0, t, dt, n, out)
        return s0

    def turn_cap_sq(self, s: float) -> float:
        """Square of the turn-speed cap at arc length s (inf where there is none)."""
        starts = self._arc_starts
        if not starts:
            return math.inf
        i = bisect.bisect_right(starts, s) - 1
        if i >= 0 and s < self._arc_ends[i]:
            return self._vt2
        if i + 1 < len(starts) and self.stop_decel_mps2 > 0.0:
            return self._vt2 + 2.0 * self.stop_decel_mps2 * (starts[i + 1] - s)
        return math.inf  # (no deceleration: the cap starts where the arc does)

    def capped(self, v: float, s: float) -> float:
        """A profile speed v at arc length s, capped to stop at the end of the path (and to
        the turn speed on and before arcs)."""
        rest = self.path.length_m - s
        if rest <= 0.0:
            return 0.0
        two_a = 2.0 * self.stop_decel_mps2
        if two_a > 0.0 and v * v > two_a * rest:
            v = math.sqrt(two_a * rest)
        cap_sq = self.turn_cap_sq(s)
        if v * v > cap_sq:
            v = math.sqrt(cap_sq)
        return v

    def speed(self, s: float, t: float) -> float:
        """Reference speed at arc length s and time t: the profile's, ``capped``."""
        return self.capped(self._v_of_t(t), s)

    def horizon(self, s0: float, t: float, dt: float, n: int,
                out: ReferenceHorizon | None = None) -> ReferenceHorizon:
        """Reference at k = 0..n, times t + k dt, starting from arc length s0.

        ``out`` (a ReferenceHorizon of the same n) is filled in place when given.
        """
        h = out if out is not None else ReferenceHorizon(n)
        segs = self._segments
        starts = self._s_starts
        last_seg = len(segs) - 1
        length = self.path.length_m
        v_of_t = self._v_of_t
        two_a = 2.0 * self.stop_decel_mps2
        capped = self.capped
        hs, hx, hy, hth, hk, hv, hw, hseg = (h.s, h.x, h.y, h.theta, h.curvature, h.v,
                                             h.omega, h.segment)
        s = 0.0 if s0 < 0.0 else (length if s0 > length else s0)
        i = bisect.bisect_right(starts, s) - 1
        if i < 0:
            i = 0
        seg = segs[i]
        if seg.curvature_per_m == 0.0 and self._constant_over is not None \
                and self._constant_over(t, t + n * dt):
            # Fast path: one speed and one straight segment over the whole horizon,
            # away from the end-of-path speed cap.
            v = v_of_t(t)
            s_n = s + n * v * dt
            rest = length - s_n
            if s_n <= seg.s0_m + seg.length_m and rest > 0.0 and not (
                    two_a > 0.0 and v * v > two_a * rest) and v * v <= self.turn_cap_sq(s_n):
                # (before an arc the turn cap only falls with s: checked at s_n)
                x0 = seg.x0_m - seg.s0_m * seg.cos0
                y0 = seg.y0_m - seg.s0_m * seg.sin0
                c = seg.cos0
                sn = seg.sin0
                th = seg.theta0_rad
                step = v * dt
                for k in range(n + 1):
                    sk = s + k * step
                    hs[k] = sk
                    hx[k] = x0 + sk * c
                    hy[k] = y0 + sk * sn
                    hth[k] = th
                    hk[k] = 0.0
                    hv[k] = v
                    hw[k] = 0.0
                    hseg[k] = i
                return h
        for k in range(n + 1):
            v = capped(v_of_t(t + k * dt), s)
            while i < last_seg and s >= starts[i + 1]:
                i += 1
            seg = segs[i]
            x, y, th = seg.local(s - seg.s0_m)
            kap = seg.curvature_per_m
            hs[k] = s
            hx[k] = x
            hy[k] = y
            hth[k] = th
            hk[k] = kap
            hv[k] = v
            hw[k] = v * kap
            hseg[k] = i
            s += v * dt
            if s > length:
                s = length
        return h
