"""Reference paths of the MPC, and their config.

``ReferencePath`` is a planar chain of straight segments and circular arcs,
parameterised by arc length s [m] from its start.  That covers aisle
following and row-end U-turns.  ``point(s)`` and ``project(x, y, s_hint)``
are plain-float code, cheap enough for a 100 Hz Python controller.
"""


import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from drake_gh.schema import one_of, positive, require

__all__ = ["PathConfig", "Segment", "ReferencePath", "aisle_path", "serpentine_path",
           "wrap_angle"]

PATH_KINDS = ("aisle", "serpentine")


@dataclass
class PathConfig:
    """Reference path of the MPC, from the initial pose.

    kind: ``aisle`` (straight ahead for length_m) or ``serpentine`` (up the
    aisle, a row-end U-turn into the next one, and back).
    """

    kind: str = "aisle"
    length_m: float = 18.0
    n_aisles: int = 2
    turn_radius_m: float = 2.0
    # Speed cap on the row-end turns (reached at 0.5 m/s^2 before each turn); 0 = none.
    turn_speed_mps: float = 0.0

    def check(self, path: str = "command.path") -> None:
        one_of(self.kind, PATH_KINDS, f"{path}.kind")
        positive(self, ("length_m", "turn_radius_m"), path)
        require(self.n_aisles >= 1, f"{path}.n_aisles", f"must be >= 1, got {self.n_aisles}")
        require(self.turn_speed_mps >= 0, f"{path}.turn_speed_mps",
                f"must be >= 0, got {self.turn_speed_mps:g}")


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


