"""Reference paths, speed profiles and the MPC's reference trajectory.

Paths
    ``ReferencePath`` is a planar chain of straight segments and circular arcs,
    parameterised by arc length s [m] from its start.  That covers aisle
    following and row-end U-turns.  ``point(s)`` and ``project(x, y, s_hint)``
    are plain-float code, cheap enough for a 100 Hz Python controller.

Speed profiles
    Functions of time t [s] returning ``(v_ref [m/s], omega_ref [rad/s])``,
    held piecewise constant (the value of a breakpoint holds from its time on,
    right-continuous).  Scalars give floats, arrays give arrays.

Reference trajectory
    ``ReferenceTrajectory`` turns a path and a profile into the MPC's horizon:
    from the robot's arc length s0 (its projection on the path) and the time t,
    the reference advances ``s_{k+1} = s_k + v_k dt`` along the path, with
    ``v_k`` the profile's speed at ``t + k dt`` and ``omega_k = v_k kappa(s_k)``.
    This is path following: the reference point is where the robot is, not
    where a clock says it should be, so a slow robot is never dragged
    forward by a growing longitudinal error.  The profile's own omega (a turn
    on the spot, as in the benchmark's command profile) has no path to follow
    and is not used here; it is meant for open-loop twist commands.
    Near the end of the path the speed is capped so that the reference stops
    at the end with a constant deceleration; with a turn speed, it is capped
    on every arc (row-end turns) and slows down to it, at the same
    deceleration, before the arc begins.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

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

_TWO_PI = 2.0 * math.pi


def wrap_angle(a: float) -> float:
    """Angle wrapped to [-pi, pi)."""
    return (a + math.pi) % _TWO_PI - math.pi


# =========================================================================== paths
@dataclass(frozen=True)
class Segment:
    """A straight line (curvature 0) or a circular arc of the path.

    Starts at (x0_m, y0_m) with heading theta0_rad at arc length s0_m; positive
    curvature turns left (counter-clockwise).
    """

    s0_m: float
    length_m: float
    x0_m: float
    y0_m: float
    theta0_rad: float
    curvature_per_m: float = 0.0

    def __post_init__(self) -> None:
        # Not fields: cached direction of the start tangent.
        object.__setattr__(self, "cos0", math.cos(self.theta0_rad))
        object.__setattr__(self, "sin0", math.sin(self.theta0_rad))

    @property
    def is_arc(self) -> bool:
        return self.curvature_per_m != 0.0

    def local(self, u: float) -> tuple[float, float, float]:
        """(x, y, theta) at distance u from the segment's start."""
        th0 = self.theta0_rad
        k = self.curvature_per_m
        if k == 0.0:
            return (self.x0_m + u * self.cos0, self.y0_m + u * self.sin0, th0)
        th = th0 + k * u
        return (self.x0_m + (math.sin(th) - math.sin(th0)) / k,
                self.y0_m - (math.cos(th) - math.cos(th0)) / k, th)

    def end(self) -> tuple[float, float, float]:
        return self.local(self.length_m)

    def closest(self, x: float, y: float, u_lo: float, u_hi: float) -> tuple[float, float]:
        """(u, squared distance) of the point of [u_lo, u_hi] nearest to (x, y)."""
        k = self.curvature_per_m
        c0 = self.cos0
        s0 = self.sin0
        if k == 0.0:
            u = (x - self.x0_m) * c0 + (y - self.y0_m) * s0
            u = u_lo if u < u_lo else (u_hi if u > u_hi else u)
            dx = x - (self.x0_m + u * c0)
            dy = y - (self.y0_m + u * s0)
            return u, dx * dx + dy * dy
        r = 1.0 / k  # signed radius; the centre is r to the left of the start
        cx = self.x0_m - r * s0
        cy = self.y0_m + r * c0
        # Polar angle of the start point about the centre, and of (x, y).
        phi0 = math.atan2(self.y0_m - cy, self.x0_m - cx)
        if (x - cx) ** 2 + (y - cy) ** 2 < 1e-18:
            u = u_lo  # the centre: every point of the arc is equally near
        else:
            phi = math.atan2(y - cy, x - cx)
            # Swept angle from the start, in the direction of travel, in [0, 2 pi).
            d = ((phi - phi0) * (1.0 if k > 0 else -1.0)) % _TWO_PI
            u = d * abs(r)
            if u < u_lo or u > u_hi:
                # Outside the window: the nearer of its two ends.
                ax, ay, _ = self.local(u_lo)
                bx, by, _ = self.local(u_hi)
                da = (x - ax) ** 2 + (y - ay) ** 2
                db = (x - bx) ** 2 + (y - by) ** 2
                return (u_lo, da) if da <= db else (u_hi, db)
        px, py, _ = self.local(u)
        return u, (x - px) ** 2 + (y - py) ** 2


class ReferencePath:
    """A chain of :class:`Segment`, parameterised by arc length s in [0, length_m].

    Build it with :meth:`start_at` then :meth:`line` / :meth:`arc` (each piece
    starts where the last ended, tangent to it), or with the helpers
    :func:`aisle_path` and :func:`serpentine_path`.
    """

    def __init__(self, x0_m: float, y0_m: float, heading_rad: float):
        self._segments: list[Segment] = []
        self._s_starts: list[float] = []
        self._x, self._y, self._th = float(x0_m), float(y0_m), float(heading_rad)
        self._length = 0.0

    @classmethod
    def start_at(cls, x_m: float, y_m: float, heading_deg: float) -> "ReferencePath":
        return cls(x_m, y_m, math.radians(heading_deg))

    # ------------------------------------------------------------- building
    def _append(self, length_m: float, curvature: float) -> "ReferencePath":
        if not (length_m > 0 and math.isfinite(length_m)):
            raise ValueError(f"segment length must be > 0, got {length_m!r}")
        seg = Segment(self._length, float(length_m), self._x, self._y, self._th, float(curvature))
        self._segments.append(seg)
        self._s_starts.append(self._length)
        self._length += float(length_m)
        self._x, self._y, self._th = seg.end()
        return self

    def line(self, length_m: float) -> "ReferencePath":
        """Append a straight segment along the current heading."""
        return self._append(length_m, 0.0)

    def arc(self, radius_m: float, angle_deg: float) -> "ReferencePath":
        """Append an arc of the given radius; positive angle turns left (CCW)."""
        if not radius_m > 0:
            raise ValueError(f"arc radius must be > 0, got {radius_m!r}")
        if angle_deg == 0:
            raise ValueError("arc angle must be non-zero")
        k = (1.0 if angle_deg > 0 else -1.0) / float(radius_m)
        return self._append(abs(math.radians(angle_deg)) * float(radius_m), k)

    # -------------------------------------------------------------- queries
    @property
    def length_m(self) -> float:
        return self._length

    @property
    def segments(self) -> tuple[Segment, ...]:
        return tuple(self._segments)

    def segment_index(self, s: float) -> int:
        """Index of the segment holding arc length s (clamped to the path)."""
        i = bisect.bisect_right(self._s_starts, s) - 1
        n = len(self._segments)
        return 0 if i < 0 else (n - 1 if i >= n else i)

    def point(self, s: float) -> tuple[float, float, float, float]:
        """(x [m], y [m], theta [rad], curvature [1/m]) at arc length s, clamped to [0, length]."""
        if not self._segments:
            raise ValueError("empty path")
        if s < 0.0:
            s = 0.0
        elif s > self._length:
            s = self._length
        seg = self._segments[self.segment_index(s)]
        x, y, th = seg.local(s - seg.s0_m)
        return x, y, th, seg.curvature_per_m

    def points(self, s) -> np.ndarray:
        """``point`` of every arc length in s, as an array (len(s), 4)."""
        return np.array([self.point(float(si)) for si in np.ravel(s)], dtype=float).reshape(-1, 4)

    def project(self, x: float, y: float, s_hint: float | None = None, window_m: float = 1.0) -> float:
        """Arc length of the path point nearest to (x, y).

        With ``s_hint``, only the stretch ``[s_hint - window_m, s_hint + window_m]``
        is searched: cheap, and the projection never jumps to a neighbouring
        aisle (4 m away) or to the other leg of a U-turn.  Without it (None or
        not finite), the whole path is searched.
        """
        segs = self._segments
        if not segs:
            raise ValueError("empty path")
        if s_hint is None or not math.isfinite(s_hint):
            lo, hi = 0.0, self._length
            i0, i1 = 0, len(segs) - 1
        else:
            lo = max(0.0, s_hint - window_m)
            hi = min(self._length, s_hint + window_m)
            if lo > hi:  # hint beyond an end
                lo = hi = (0.0 if s_hint < 0.0 else self._length)
            i0 = self.segment_index(lo)
            i1 = self.segment_index(hi)
        best_s = lo
        best_d = math.inf
        for i in range(i0, i1 + 1):
            seg = segs[i]
            u_lo = max(0.0, lo - seg.s0_m)
            u_hi = min(seg.length_m, hi - seg.s0_m)
            if u_lo > u_hi:
                continue
            u, d = seg.closest(x, y, u_lo, u_hi)
            if d < best_d:
                best_d = d
                best_s = seg.s0_m + u
        return best_s

    def frame_errors(self, x: float, y: float, theta: float, s: float) -> tuple[float, float, float]:
        """(longitudinal, lateral, heading) error of a pose in the path frame at s.

        Lateral is positive to the left of the path.
        """
        xr, yr, thr, _ = self.point(s)
        c = math.cos(thr)
        sn = math.sin(thr)
        dx = x - xr
        dy = y - yr
        return c * dx + sn * dy, -sn * dx + c * dy, wrap_angle(theta - thr)

    def __repr__(self) -> str:
        return f"ReferencePath({len(self._segments)} segments, {self._length:.3f} m)"


def aisle_path(start_xy: Sequence[float] = (10.1, 3.0), heading_deg: float = 90.0,
               length_m: float = 18.0) -> ReferencePath:
    """A straight path: the benchmark aisle by default.

    From the benchmark start (10.1, 3.0) heading +y, 18 m reach y = 21.0 and cross
    compact sand (y < 12.7), concrete (12.7-15.0) and gravel sand (15.0-21.6).
    """
    return ReferencePath.start_at(float(start_xy[0]), float(start_xy[1]), heading_deg).line(length_m)


def serpentine_path(greenhouse, first_aisle_index: int = 1, n_aisles: int = 2,
                    y_start: float = 1.0, y_end: float = 21.6,
                    turn_radius_m: float | None = None) -> ReferencePath:
    """Up aisle ``first_aisle_index`` along its centre line, U-turn into the next aisle
    (towards +x), down it, U-turn, ... through ``n_aisles`` aisles.

    The aisles are walked on their nominal centre lines (``greenhouse.aisle_centres_x()``)
    between ``y_start`` and ``y_end``; the U-turns lie beyond those ends.  A U-turn is a
    semicircle of radius half the aisle pitch (2.0 m) by default; a smaller
    ``turn_radius_m`` gives quarter circle, straight, quarter circle.

    Where the turns go: skid-steering is hard on high-friction soil (SPEC section 2),
    so the defaults put the turns outside the crop blocks and outside every soil zone,
    on the benchmark's default soil (mu 0.2): north of y = 21.6 (gravel sand ends there,
    the north block at 21.2) and south of y = 1.0 (compact sand starts at 1.09, the
    south block at 1.5).  A turn then reaches y_end + r and y_start - r; whether the
    greenhouse has that room is the scenario's business.
    """
    xs = greenhouse.aisle_centres_x()
    pitch = float(greenhouse.layout.aisle_pitch_m)
    if n_aisles < 1:
        raise ValueError(f"n_aisles must be >= 1, got {n_aisles!r}")
    if not (0 <= first_aisle_index and first_aisle_index + n_aisles <= len(xs)):
        raise ValueError(f"aisles {first_aisle_index}..{first_aisle_index + n_aisles - 1} "
                         f"outside 0..{len(xs) - 1}")
    if not y_end > y_start:
        raise ValueError(f"y_end must be > y_start, got {y_start!r}, {y_end!r}")
    r = 0.5 * pitch if turn_radius_m is None else float(turn_radius_m)
    if not 0 < r <= 0.5 * pitch + 1e-12:
        raise ValueError(f"turn_radius_m must be in (0, {0.5 * pitch}], got {turn_radius_m!r}")
    straight_x = pitch - 2.0 * r
    run = y_end - y_start
    path = ReferencePath.start_at(xs[first_aisle_index], y_start, 90.0)
    for i in range(n_aisles):
        path.line(run)
        if i == n_aisles - 1:
            break
        # Going up (+y) the next aisle is to the right (clockwise turn);
        # going down (-y) it is to the left (counter-clockwise).
        sign = -1.0 if i % 2 == 0 else 1.0
        if straight_x > 1e-9:
            path.arc(r, sign * 90.0).line(straight_x).arc(r, sign * 90.0)
        else:
            path.arc(r, sign * 180.0)
    return path


# ================================================================ speed profiles
class PiecewiseConstantProfile:
    """(v, omega) held from each breakpoint's time on; zero before the first.

    ``breakpoints``: ``[(t_s, v_mps, omega_radps), ...]`` with increasing times
    (pairs ``(t_s, v_mps)`` mean omega = 0).
    """

    def __init__(self, breakpoints: Sequence[Sequence[float]]):
        rows = []
        for bp in breakpoints:
            if len(bp) == 2:
                rows.append((float(bp[0]), float(bp[1]), 0.0))
            elif len(bp) == 3:
                rows.append((float(bp[0]), float(bp[1]), float(bp[2])))
            else:
                raise ValueError(f"breakpoint must be (t, v) or (t, v, omega), got {bp!r}")
        if not rows:
            raise ValueError("at least one breakpoint is needed")
        ts = [r[0] for r in rows]
        if any(not math.isfinite(v) for r in rows for v in r):
            raise ValueError("breakpoints must be finite")
        if any(b <= a for a, b in zip(ts, ts[1:])):
            raise ValueError(f"breakpoint times must increase, got {ts!r}")
        self._t = ts
        self._v = [0.0] + [r[1] for r in rows]
        self._w = [0.0] + [r[2] for r in rows]
        self._t_arr = np.array(ts)
        self._v_arr = np.array(self._v)
        self._w_arr = np.array(self._w)

    @property
    def breakpoints(self) -> list[tuple[float, float, float]]:
        return list(zip(self._t, self._v[1:], self._w[1:]))

    def v(self, t: float) -> float:
        """v_ref [m/s] at a scalar time (the fast path)."""
        return self._v[bisect.bisect_right(self._t, t)]

    def constant_over(self, t0: float, t1: float) -> bool:
        """True if no breakpoint lies in (t0, t1]."""
        return bisect.bisect_right(self._t, t0) == bisect.bisect_right(self._t, t1)

    def omega(self, t: float) -> float:
        """omega_ref [rad/s] at a scalar time."""
        return self._w[bisect.bisect_right(self._t, t)]

    def __call__(self, t):
        """(v_ref, omega_ref) at t: floats for a scalar, arrays for an array."""
        if np.ndim(t) == 0:
            i = bisect.bisect_right(self._t, float(t))
            return self._v[i], self._w[i]
        i = np.searchsorted(self._t_arr, np.asarray(t, dtype=float), side="right")
        return self._v_arr[i], self._w_arr[i]

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.breakpoints!r})"


class StepProfile(PiecewiseConstantProfile):
    """v = 0 before ``t_step_s``, ``v_mps`` from it on; omega = 0.

    The default 0.12 m/s is the seed paper's Test 1 ("a step change in the velocity
    reference to v = 0.12 m/s", its section 5); the step time is not given there.
    """

    def __init__(self, t_step_s: float = 1.0, v_mps: float = 0.12):
        self.t_step_s = float(t_step_s)
        self.v_mps = float(v_mps)
        super().__init__([(self.t_step_s, self.v_mps, 0.0)])


# The benchmark's command profile for low-level tests (SPEC section 7).
BENCHMARK_COMMAND_BREAKPOINTS = (
    (5.0, 0.5, 0.0),
    (35.0, 0.0, 0.0),
    (36.0, 0.0, 1.5708),
    (39.3, 0.0, 0.0),
    (40.4, 0.5, 0.0),
    (49.0, 0.0, 0.0),
)


class BenchmarkCommandProfile(PiecewiseConstantProfile):
    """v = 0 until 5 s, 0.5 m/s until 35 s, stop, omega = 1.5708 rad/s from 36 to
    39.3 s, stop, 0.5 m/s from 40.4 to 49 s, then stop (SPEC section 7)."""

    def __init__(self):
        super().__init__(BENCHMARK_COMMAND_BREAKPOINTS)


# ========================================================== reference trajectory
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
