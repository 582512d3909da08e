"""Row clearance: the MPC's constraints that keep the body's corners off the rows.

Row clearance (when ``lateral_bounds`` is given)
    Aisles run along the world y axis, so the lateral coordinate of the aisle
    frame is the world x.  Where the reference point lies on a straight path
    segment along y (within 1 deg) and ``lateral_bounds(x_ref, y_ref)`` gives the
    aisle's free interval (x_min, x_max) (tabulated along the path every 2 cm
    at construction), each corner of the body rectangle (half length l, half
    width w) must keep ``x_min + d <= x_corner <= x_max - d``, d =
    ``row_clearance_m``; each corner is bounded on the side of the aisle it
    faces.  The corner's x, ``x + cx cos th - cy sin th``, is linearised in e
    like the model (on the straight segments where the clearance applies,
    e_x and e_y are plain offsets along and across the path), so the rows are
    linear.  With l = 0 this is exactly
    ``x_min + d + w <= x <= x_max - d - w``; with the body's half length the
    heading counts too (a robot turning towards a row swings a front corner out
    first).  Arcs (row-end turns), segments not along y and points where
    ``lateral_bounds`` returns None carry no clearance (bounds +-inf).

    Which predicted positions: step N (``clearance_steps``) and look-ahead
    points ``clearance_lookahead_s`` (0.1, 0.25, 0.5, 1 s) after the horizon's
    end, predicted with the last inputs held.  A 50 ms horizon alone sees a row
    too late: the omega rate limit needs about 0.3 s to straighten a heading
    of 0.15 rad, so every approach to the clearance limit ended infeasible
    (constraining k = 1..N only) and the braking fallback, which also zeroes
    omega, made it worse.  With the held-input look-ahead the approach is
    recursively feasible in the tests (robot pushed towards a row by its path
    from 0.3-0.8 m away: no fallback, at most 0.7 mm beyond the limit, the
    linearisation error).  The rows of steps k < N add nothing (positions within
    40 ms of step N) but nearly parallel active rows, which OSQP converges on
    slowly, and they made infeasible problems out of feasible ones near the
    limit.  The constraint is hard: a robot already inside the clearance band
    and moving towards the row gives an infeasible problem, hence the braking
    fallback and a stop there (a protective stop; it does not drive out by
    itself).  A soft form (one slack with an exact L1 penalty) was tried: the
    penalty weights (> 1e4 per metre) slowed OSQP by an order of magnitude.
    The clearance rows are scaled to unit norm (their coefficients are
    dt^2-small) and signed by their side, so that all read ``row <= bound``.

    Only the rows within ``clearance_screen_m`` (0.1 m) of their bound at the
    last solution are in the program; after each solve all rows are checked, and
    a violated one is added and the problem solved again.  A solution of the
    reduced problem that keeps every row solves the whole problem, so this
    changes the time only: in aisle following no row is near, and OSQP's set-up
    and Drake's copy of the program shrink by half (40 -> 20 rows).
"""

from __future__ import annotations

import math

import numpy as np

from drake_gh.control.mpc.config import MpcConfig
from drake_gh.control.mpc.qp import Condensed, QpProgram
from drake_gh.control.reference import ReferenceHorizon

ALONG_Y_TOL = math.sin(math.radians(1.0))
BOUNDS_DS_M = 0.02


def body_corners(half_length_m: float, half_width_m: float) -> tuple[tuple[float, float], ...]:
    """Body-frame corners (x forward, y left) that keep the clearance: the four
    of the rectangle, or the two sides of the centre line when the half length is 0."""
    hl, hw = half_length_m, half_width_m
    corners = ([(hl, hw), (hl, -hw), (-hl, hw), (-hl, -hw)] if hl > 0.0
               else [(0.0, hw), (0.0, -hw)])
    return tuple(corners)


class AisleBounds:
    """Clearance interval for the robot's corners along the path, every 2 cm of s.

    ``[x_min + d, x_max - d]`` where the clearance applies, ``[-inf, inf]``
    elsewhere (arcs, segments not along y, ``lateral_bounds`` None).  Runs of
    equal intervals are numbered, so that a horizon inside one run is
    recognised with two look-ups.
    """

    def __init__(self, path, lateral_bounds, clearance_m: float):
        d = clearance_m
        m = int(math.ceil(path.length_m / BOUNDS_DS_M)) + 1
        lo = [-math.inf] * m
        hi = [math.inf] * m
        for j in range(m):
            s = min(j * BOUNDS_DS_M, path.length_m)
            seg = path.segments[path.segment_index(s)]
            if seg.is_arc or abs(math.cos(seg.theta0_rad)) > ALONG_Y_TOL:
                continue
            x, y, _, _ = path.point(s)
            b = lateral_bounds(x, y)
            if b is None:
                continue
            lo[j], hi[j] = float(b[0]) + d, float(b[1]) - d
        run = [0] * m
        run_lo = [lo[0]]
        run_hi = [hi[0]]
        for j in range(1, m):
            if lo[j] != lo[j - 1] or hi[j] != hi[j - 1]:
                run_lo.append(lo[j])
                run_hi.append(hi[j])
            run[j] = len(run_lo) - 1
        self.lo = lo
        self.hi = hi
        self.run = run
        self.run_lo = run_lo
        self.run_hi = run_hi

    def interval(self, s: float) -> tuple[float, float]:
        j = min(max(int(s / BOUNDS_DS_M + 0.5), 0), len(self.lo) - 1)
        return (self.lo[j], self.hi[j])


def constrained_steps(config: MpcConfig) -> list[int]:
    """Horizon steps whose predicted positions carry clearance rows (empty
    ``clearance_steps``: the last, N)."""
    return list(config.clearance_steps) or [config.horizon]


def row_count(config: MpcConfig, corners) -> int:
    """Clearance rows: one per corner and constrained point (steps, look-ahead)."""
    return len(corners) * (len(constrained_steps(config)) + len(config.clearance_lookahead_s))


class ClearanceRows:
    """The clearance rows of the QP: one per constrained point (horizon steps
    ``clearance_steps``, then the look-ahead) and corner, ``A d <= ub - Kc z``
    (scaled and signed), and the screening of the ones passed to the program."""

    def __init__(self, config: MpcConfig, corners, bounds: AisleBounds, cond: Condensed,
                 qp: QpProgram):
        self.corners = tuple(corners)
        self._cx = np.array([c[0] for c in corners])
        self._cy = np.array([c[1] for c in corners])
        self.nc = len(corners)
        self._cond = cond
        self.bounds = bounds
        self._eval = qp.clearance_eval
        self._screen_m = config.clearance_screen_m
        # Constrained points: horizon steps k, then the look-ahead.
        self._near_k = constrained_steps(config)
        self._ext_t = cond.ext_t
        self.np = len(self._near_k) + len(self._ext_t)
        nclear = self.nc * self.np
        r0 = qp.rows_fixed
        self._lc = qp.Lc[r0:]  # views: the constant bounds of these rows
        self._uc = qp.Uc[r0:]
        self.A = np.zeros((nclear, cond.nu))
        self.Kc = np.zeros((nclear, cond.nz))
        self._lb = np.full(nclear, -np.inf)
        self._no_rows = np.zeros(0, dtype=np.intp)
        self._sel = self._no_rows      # rows in the program
        self._sel_next = self._no_rows  # rows to pass next period
        self._sel_bytes = b""
        self.active = False
        self._bounds_key = -1
        self._seg = -1  # straight segment the rows were derived on
        self._a_dirty = False  # A changed since the rows were last passed
        self._key = None  # reference headings the rows were derived for
        self._los = []
        self._his = []
        self._side = np.ones(nclear)
        self.row_sign = np.ones(nclear)
        self._screen = np.zeros(nclear)

    def forget_headings(self) -> None:
        """The prediction matrices changed: the rows are derived again."""
        self._key = None

    def update(self, ref: ReferenceHorizon) -> bool:
        """Rows for this horizon: their matrix (``A``, ``Kc``) when the reference
        headings changed (True), their constant bounds when the aisle intervals
        along the points changed."""
        n = self._cond.n
        npt = self.np
        tab = self.bounds
        run = tab.run
        last = len(run) - 1
        rs = ref.s
        # Arc lengths of the constrained points: steps k, then the look-ahead.
        near = self._near_k
        nk = len(near)
        v_end = ref.v[n - 1]
        s_end = rs[n]
        j1 = int(rs[near[0]] / BOUNDS_DS_M + 0.5)
        t_last = self._ext_t[-1] if self._ext_t else 0.0
        jn = int((s_end + v_end * t_last) / BOUNDS_DS_M + 0.5)
        if jn > last:
            jn = last
        if j1 > last:
            j1 = last
        if run[j1] == run[jn]:
            # All points in one run of equal intervals.
            bkey = run[j1]
            if bkey == self._bounds_key:
                return self.active and self._check_headings(ref)
            if tab.run_lo[bkey] == -math.inf:
                los = None
            else:
                los = [tab.run_lo[bkey]] * npt
                his = [tab.run_hi[bkey]] * npt
        else:
            bkey = None
            los = []
            his = []
            for p in range(npt):
                sp = rs[near[p]] if p < nk else s_end + v_end * self._ext_t[p - nk]
                j = int(sp / BOUNDS_DS_M + 0.5)
                if j > last:
                    j = last
                los.append(tab.lo[j])
                his.append(tab.hi[j])
            if all(lo == -math.inf for lo in los):
                los = None
        self._bounds_key = bkey
        if los is None:
            self._lc[:] = -math.inf
            self._uc[:] = math.inf
            self.active = False
            return False
        self.active = True
        self._los = los
        self._his = his
        changed = self._check_headings(ref)
        if not changed:
            self._set_bounds()
        return changed

    def _check_headings(self, ref: ReferenceHorizon) -> bool:
        """Re-derive the rows if the reference headings changed; True if so."""
        seg = ref.segment
        n = self._cond.n
        if seg[1] == seg[n] == self._seg and self._key is not None:
            return False  # the same straight segment: the same headings
        thetas = tuple(ref.theta[1:n + 1])
        self._seg = seg[n] if (seg[1] == seg[n] and ref.curvature[n] == 0.0) else -1
        if thetas == self._key:
            return False
        self._condense(thetas)
        self._key = thetas
        self._set_bounds()
        return True

    def _set_bounds(self) -> None:
        """Scaled constant bounds of the rows, on the side each corner faces."""
        nc = self.nc
        lo_rep = np.repeat(np.asarray(self._los), nc)
        hi_rep = np.repeat(np.asarray(self._his), nc)
        self._uc[:] = np.where(self._side > 0.0, hi_rep, lo_rep) * self.row_sign

    def _condense(self, thetas) -> None:
        """Rows for reference headings thetas (k = 1..N; the look-ahead points
        continue along the heading of k = N).

        Each (point, corner) row bounds the corner's world x on the side of the
        aisle it faces (one-sided): ``x_corner = Kc z + A d`` (rows scaled).
        """
        cond = self._cond
        n = cond.n
        nc = self.nc
        npt = self.np
        nz = cond.nz
        near = self._near_k
        nk = len(near)
        th = np.empty(npt)
        th[:nk] = [thetas[k - 1] for k in near]
        th[nk:] = thetas[-1]
        c = np.cos(th)[:, None]   # (npt, 1)
        s = np.sin(th)[:, None]
        cx = self._cx[None, :]
        cy = self._cy[None, :]
        coef_th = -cx * s - cy * c                 # (npt, nc)
        offset_x = cx * c - cy * s                 # corner's x offset at the reference heading
        rm = np.zeros((npt * nc, cond.Mz.shape[0]))
        xz = np.zeros((npt * nc, nz))              # x_ref of the row's point + offset, from z
        side = np.zeros(npt * nc)
        for p in range(npt):
            # index of the point's error vector in Mz, Md
            q = near[p] - 1 if p < nk else n + (p - nk)
            for j in range(nc):
                r = p * nc + j
                rm[r, 3 * q] = c[p, 0]
                rm[r, 3 * q + 1] = -s[p, 0]
                rm[r, 3 * q + 2] = coef_th[p, j]
                if p < nk:
                    xz[r, cond.z_xref + near[p] - 1] = 1.0
                else:
                    # x_ref,N + cos(theta_N) v_ref,N-1 t
                    xz[r, cond.z_xref + n - 1] = 1.0
                    xz[r, cond.z_uref + 2 * n - 2] = c[p, 0] * self._ext_t[p - nk]
                xz[r, cond.z_one] = offset_x[p, j]
                side[r] = 1.0 if offset_x[p, j] >= 0.0 else -1.0
        a_clear = rm @ cond.Md
        # Rows scaled to unit norm: the near-horizon rows depend on the increments
        # only through dt^2 terms (1e-5 to 1e-4), which stalls OSQP's ADMM;
        # rows below 1e-4 are scaled by 1e4.
        # Each row is then signed by its side, so that all read ``row <= bound``:
        # x_corner <= x_max - d, or -x_corner <= -(x_min + d).
        scale = 1.0 / np.maximum(np.linalg.norm(a_clear, axis=1), 1e-4)
        self._side = side
        signed = side * scale
        self.row_sign = signed
        self._screen = self._screen_m * scale
        self.A = signed[:, None] * a_clear
        self._a_dirty = True
        self.Kc = signed[:, None] * (rm @ cond.Mz + xz)

    def pass_rows(self, ubc: np.ndarray) -> None:
        """To the program: the rows found near their bound last period (see
        ``check``), or none when the clearance does not apply here."""
        if self.active:
            self._pass(self._sel_next, ubc)
        elif self._sel.size:
            self._pass(self._no_rows, ubc)

    def check(self, sol: np.ndarray, ubc: np.ndarray) -> bool:
        """Rows (``A d <= ubc``) at the solution: the violated ones left out are
        added to the program (True: solve again); the ones within
        ``clearance_screen_m`` of their bound go to the program next period.

        A solution of the problem with fewer rows that keeps all of them is the
        solution of the whole problem, so leaving far rows out changes nothing
        but the time.
        """
        excess = self.A @ sol - ubc
        if excess.max() > 1e-6:
            new = np.setdiff1d(np.flatnonzero(excess > 1e-6), self._sel)
            if new.size:
                self._pass(np.union1d(self._sel, new), ubc)
                return True
            # rows already in the program: the solver's tolerance
        excess += self._screen
        self._sel_next = np.flatnonzero(excess > 0.0) if excess.max() > 0.0 else self._no_rows
        return False

    def _pass(self, sel: np.ndarray, ubc: np.ndarray) -> None:
        key = sel.tobytes()
        if key != self._sel_bytes or self._a_dirty:
            self._eval.UpdateCoefficients(self.A[sel], self._lb[:sel.size], ubc[sel])
            self._sel = sel
            self._sel_bytes = key
            self._a_dirty = False
        elif sel.size:
            self._eval.UpdateUpperBound(ubc[sel])

    def predicted_x(self, z: np.ndarray, d: np.ndarray) -> np.ndarray:
        """World x of the corners, (points, corners), for z and the increments d."""
        x = (self.Kc @ z + self.A @ d) / self.row_sign
        return x.reshape(self.np, self.nc)
