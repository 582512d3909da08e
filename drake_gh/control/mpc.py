"""Outer loop: a path-following MPC on the unicycle model (SPEC section 5).

Every ``period_s`` (10 ms) the MPC reads the chassis state, finds the robot's
arc length on the reference path and solves a small QP for the twist command
(v, omega), held until the next update.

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

Reference
    ``ReferenceTrajectory``: the reference point at k = 0 is the projection
    of the robot on the path (path following, so e_x0 ~ 0); it then advances
    along the path at the profile's speed.

Decision variables (condensed, in input increments)
    The predicted errors are eliminated (``E = Mz z + Md d``, z the per-step
    data) and the 2N unknowns are the input increments ``d_k = u_k - u_{k-1}``
    (u_{-1} the command in force), ``du = S u_{-1} - u_ref + T d`` with T
    block lower-triangular ones.  The rate limits are then bounds on single
    variables, which OSQP's ADMM handles far better than the difference chains
    of the ``du`` form (the same start-up transient: about 130 iterations
    instead of about 1000).  For N = 5: 10 variables against 25 for the sparse
    form; Drake's OSQP wrapper redoes OSQP's set-up (with its factorisation)
    on every ``Solve``, and that cost grows with the problem.

Cost
    ``sum_{k=1..N-1} e_k' Q e_k + e_N' P e_N + sum_{k=0..N-1} du_k' R du_k``,
    Q = 50 I3, R = diag(0.5, 1.0).  With ``terminal_cost = "lqr"`` (default)
    P is the discrete Riccati solution of the model at the horizon's last
    reference inputs (the infinite-horizon cost-to-go, tabulated on a speed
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

Constraints
    ``0 <= v_k <= beta_v v_max``, ``|v_k - v_{k-1}| <= beta_a a_max dt``,
    ``|w_k| <= w_max``, ``|w_k - w_{k-1}| <= dw_max dt`` (k = 0..N-1).  When
    beta_v drops below what the deceleration limit can reach in one period, the
    cap at step k is ``max(beta_v v_max, v_{-1} - (k+1) beta_a a_max dt)``: the
    robot slows down at the acceleration limit instead of the problem being
    infeasible.  The command is clipped to the first step's bounds after the
    solve, so these limits hold exactly, not to the solver's tolerance.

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

Solve
    The MathematicalProgram (one quadratic cost, the limit rows, the clearance
    rows) is built once; each step only its numbers are updated in place
    (``UpdateCoefficients`` of the cost, ``set_bounds`` of the limit rows;
    ``UpdateUpperBound`` of the clearance rows, or their ``UpdateCoefficients``
    when the set of rows or the reference heading changes).  One solver instance
    and one MathematicalProgramResult are reused; OSQP gets the previous
    solution, shifted by one step, as its initial guess (``warm_starting``; it
    saves about half of the ADMM iterations in tracking), with its options
    stored in the program once.  OSQP's polishing is off: OSQP 1.x prints a line
    on every polished solve without active constraints.  With clearance rows
    active OSQP needs a few hundred iterations (ADMM restarts from zero duals on
    every Drake ``Solve``, and the multipliers of these rows are large); when it
    fails (iteration limit, or a false infeasibility), the same program is
    solved with Clarabel (``rescue_with_clarabel``) before falling back, and the
    next ``rescue_hold_steps`` periods go to Clarabel directly.

Fallback
    A failed solve (status not success, or a non-finite number in the
    solution) or a non-finite state or limit input never raises: the command
    brakes, v toward 0 at beta_a a_max, omega toward 0 at dw_max; ``status``
    = 1 and the fallback counter counts it.

Ports
    inputs ``state`` (6, ``StateIndex``) and ``limits`` (beta_v, beta_a in
    (0, 1]; 1, 1 when not connected); outputs ``twist`` (v, omega) and
    ``mpc_info`` (``MpcInfoIndex``), both discrete state (no direct
    feedthrough).  The program, solvers, result and caches are scratch space of
    the system, not state: everything carried from one step to the next
    (command, arc length, initial guess, counters) is in the context, so
    contexts may be stepped one after the other, not concurrently.
"""


import dataclasses
import copy
import math
import time
from dataclasses import dataclass, field

import numpy as np

from pydrake.math import DiscreteAlgebraicRiccatiEquation
from pydrake.solvers import (
    ClarabelSolver,
    MathematicalProgram,
    MathematicalProgramResult,
    OsqpSolver,
    SolverOptions,
)
from pydrake.systems.framework import EventStatus, LeafSystem

from drake_gh.control.reference import ReferenceHorizon, ReferenceTrajectory
from drake_gh.plant.layout import StateIndex
from dataclasses import dataclass, field

__all__ = ["MpcConfig", "MpcInfoIndex", "PathMpc", "SOLVERS", "TERMINAL_COSTS",
           "KinematicRun", "kinematic_closed_loop"]

SOLVERS = ("osqp", "clarabel")
TERMINAL_COSTS = ("lqr", "none")


@dataclass
class MpcConfig:
    """Outer-loop MPC (seed Table 2, SPEC section 5; see control/mpc.py)."""

    period_s: float = 0.01
    horizon: int = 5
    q_diag: list[float] = field(default_factory=lambda: [50.0, 50.0, 50.0])  # e_x, e_y, e_th
    r_diag: list[float] = field(default_factory=lambda: [0.5, 1.0])  # dv, dw
    v_max_mps: float = 0.75
    a_max_mps2: float = 2.0
    omega_max_radps: float = 1.5
    domega_max_radps2: float = 3.2
    row_clearance_m: float = 0.5
    solver: str = "osqp"  # or "clarabel"
    # "lqr": Riccati cost-to-go as the weight of e_N; "none": Q (see the module doc).
    terminal_cost: str = "lqr"
    # The Riccati weight is tabulated on this speed grid (and per path curvature).
    terminal_speed_step_mps: float = 0.025
    # Below this reference speed the lateral error is not controllable: e_N gets Q.
    terminal_min_speed_mps: float = 0.05
    # Row clearance, checked at the horizon steps below and at these times after
    # the horizon's end, the last inputs held (empty: no look-ahead).
    clearance_lookahead_s: list[float] = field(default_factory=lambda: [0.1, 0.25, 0.5, 1.0])
    # Horizon steps k (1..N) whose predicted positions carry clearance rows
    # (empty: the last, N).
    clearance_steps: list[int] = field(default_factory=list)
    # Only clearance rows within this distance [m] of their bound at the initial
    # guess go to the solver (rows the solution then violates are added and the
    # problem solved again, so the result is the same); inf: all rows.
    clearance_screen_m: float = 0.1
    # OSQP tolerances and iteration settings (see bench/mpc_bench.py).
    eps_abs: float = 1e-5
    eps_rel: float = 1e-5
    osqp_rho: float = 0.1
    osqp_scaling: int = 0
    osqp_check_termination: int = 5
    osqp_max_iter: int = 500
    # OSQP gets the previous solution, shifted by one step, as initial guess.
    warm_start: bool = True
    # When OSQP fails, the same program is solved with Clarabel before falling
    # back, and the next periods go to Clarabel directly.
    rescue_with_clarabel: bool = True
    rescue_hold_steps: int = 25
    # Search window of the path projection around the last arc length.
    projection_window_m: float = 1.0

    def check(self, path: str = "control.mpc") -> None:
        from drake_gh.schema import ConfigError

        try:
            checked_mpc_config(self)
        except ValueError as err:
            key, _, why = str(err).partition(": ")
            raise ConfigError(f"{path}{key[3:]}", why) from None


def checked_mpc_config(config) -> MpcConfig:
    """A validated copy of ``config`` (the scenario's ``MpcConfig``, or any
    object with its fields; missing ones take the defaults).  Raises
    ValueError naming the field (``mpc.<field>: ...``)."""
    config = MpcConfig(**{f.name: copy.deepcopy(getattr(config, f.name))
                          for f in dataclasses.fields(MpcConfig) if hasattr(config, f.name)})
    def positive(name):
        v = getattr(config, name)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"mpc.{name}: must be > 0, got {v!r}")

    for name in ("period_s", "v_max_mps", "a_max_mps2", "omega_max_radps",
                 "domega_max_radps2", "terminal_speed_step_mps", "eps_abs", "eps_rel",
                 "osqp_rho", "projection_window_m", "clearance_screen_m"):
        positive(name)
    for name in ("horizon", "osqp_check_termination", "osqp_max_iter"):
        v = getattr(config, name)
        if int(v) != v or v < 1:
            raise ValueError(f"mpc.{name}: must be a positive integer, got {v!r}")
        setattr(config, name, int(v))
    if int(config.rescue_hold_steps) != config.rescue_hold_steps or config.rescue_hold_steps < 0:
        raise ValueError(
            f"mpc.rescue_hold_steps: must be an integer >= 0, got {config.rescue_hold_steps!r}")
    config.rescue_hold_steps = int(config.rescue_hold_steps)
    if int(config.osqp_scaling) != config.osqp_scaling or config.osqp_scaling < 0:
        raise ValueError(f"mpc.osqp_scaling: must be an integer >= 0, got {config.osqp_scaling!r}")
    config.osqp_scaling = int(config.osqp_scaling)
    ts = [float(t) for t in config.clearance_lookahead_s]
    if any(not (math.isfinite(t) and t > 0) for t in ts) or any(b <= a for a, b in zip(ts, ts[1:])):
        raise ValueError("mpc.clearance_lookahead_s: must be increasing times > 0, "
                         f"got {config.clearance_lookahead_s!r}")
    config.clearance_lookahead_s = ts
    ks = [int(k) for k in config.clearance_steps]
    if any(k < 1 or k > config.horizon for k in ks) or any(b <= a for a, b in zip(ks, ks[1:])):
        raise ValueError("mpc.clearance_steps: must be increasing steps in 1..horizon, "
                         f"got {config.clearance_steps!r}")
    config.clearance_steps = ks
    if len(config.q_diag) != 3 or any(not (math.isfinite(q) and q >= 0) for q in config.q_diag):
        raise ValueError(f"mpc.q_diag: must be 3 values >= 0, got {config.q_diag!r}")
    if len(config.r_diag) != 2 or any(not (math.isfinite(r) and r > 0) for r in config.r_diag):
        raise ValueError(f"mpc.r_diag: must be 2 values > 0, got {config.r_diag!r}")
    if not (math.isfinite(config.row_clearance_m) and config.row_clearance_m >= 0):
        raise ValueError(f"mpc.row_clearance_m: must be >= 0, got {config.row_clearance_m!r}")
    if not (math.isfinite(config.terminal_min_speed_mps) and config.terminal_min_speed_mps >= 0):
        raise ValueError(
            f"mpc.terminal_min_speed_mps: must be >= 0, got {config.terminal_min_speed_mps!r}")
    if config.solver not in SOLVERS:
        raise ValueError(f"mpc.solver: must be one of {SOLVERS}, got {config.solver!r}")
    if config.terminal_cost not in TERMINAL_COSTS:
        raise ValueError(
            f"mpc.terminal_cost: must be one of {TERMINAL_COSTS}, got {config.terminal_cost!r}")
    return config


class MpcInfoIndex:
    """Layout of ``PathMpc.mpc_info``."""

    SOLVE_TIME_S = 0     # wall time of the solver call
    STEP_TIME_S = 1      # wall time of the whole update
    STATUS = 2           # 0 solved, 1 fallback
    FALLBACKS = 3        # fallbacks so far
    V_MAX_USED = 4       # beta_v v_max [m/s]
    A_MAX_USED = 5       # beta_a a_max [m/s^2]
    LATERAL_ERROR_M = 6  # robot left of the path positive
    HEADING_ERROR_RAD = 7
    SOLVER_OWN_TIME_S = 8  # the solver's own reported time (OSQP run_time, Clarabel solve_time)
    SIZE = 9


_ALONG_Y_TOL = math.sin(math.radians(1.0))
_BOUNDS_DS_M = 0.02
# Layout of the memory state group.
_MEM_S = 0
_MEM_FALLBACKS = 1
_MEM_RESCUES = 2
_MEM_SKIP = 3       # periods left to solve with Clarabel directly
_MEM_GUESS = 4
_TWO_PI = 2.0 * math.pi


class PathMpc(LeafSystem):
    info_columns = ("mpc_solve_time_s", "mpc_step_time_s", "mpc_status", "mpc_fallbacks",
                    "v_max_cmd", "a_max_cmd", "lateral_error_m", "heading_error_rad",
                    "mpc_solver_own_time_s")
    """Path-following MPC; see the module docstring for the formulation.

    ``lateral_bounds``: optional callable ``(x, y) -> (x_min, x_max) | None``, the
    free lateral interval of the aisle at a point (e.g. ``Greenhouse.aisle_bounds``).
    ``body_half_width_m`` / ``body_half_length_m``: the body rectangle whose corners
    keep the row clearance (AgriCobIoT I: 0.67 m x 0.99 m); a half length of 0
    constrains the centre line only, ``x_min + d + w <= x <= x_max - d - w``.
    """

    def __init__(self, config: MpcConfig, trajectory: ReferenceTrajectory,
                 lateral_bounds=None, body_half_width_m: float = 0.335,
                 body_half_length_m: float = 0.495):
        super().__init__()
        if not isinstance(trajectory, ReferenceTrajectory):
            raise TypeError("trajectory must be a ReferenceTrajectory")
        config = checked_mpc_config(config)
        if not (body_half_width_m >= 0 and body_half_length_m >= 0):
            raise ValueError("body half width and half length must be >= 0")
        self.config = config
        self.trajectory = trajectory
        self.body_half_width_m = float(body_half_width_m)
        self.body_half_length_m = float(body_half_length_m)
        n = config.horizon
        nu = 2 * n
        self._n = n
        self._nu = nu
        self._dt = float(config.period_s)
        self._q = np.diag(np.asarray(config.q_diag, dtype=float))
        self._r = np.diag(np.asarray(config.r_diag, dtype=float))
        self._b = np.array([[self._dt, 0.0], [0.0, 0.0], [0.0, self._dt]])
        # Layout of z, the per-step data the QP depends on linearly:
        # u_prev (2), e0 (3), u_ref,0..N-1 (2N), x_ref,1..N (N), model correction c (3), 1.
        self._z_uref = 5
        self._z_xref = 5 + nu
        self._z_c = 5 + nu + n
        self._z_one = 8 + nu + n
        self._nz = 9 + nu + n
        nz = self._nz
        # du = Dz z + T d (increments d_k = u_k - u_{k-1}).
        self._T = np.kron(np.tril(np.ones((n, n))), np.eye(2))
        self._Dz = np.zeros((nu, nz))
        self._Dz[:, 0:2] = np.kron(np.ones((n, 1)), np.eye(2))
        self._Dz[:, self._z_uref:self._z_uref + nu] = -np.eye(nu)
        self._rbar = np.kron(np.eye(n), self._r)

        # ---------------------------------------------------------- ports, state
        self._state_in = self.DeclareVectorInputPort("state", StateIndex.SIZE)
        self._limits_in = self.DeclareVectorInputPort("limits", 2)
        self._twist_idx = self.DeclareDiscreteState(2)
        self._info_idx = self.DeclareDiscreteState(MpcInfoIndex.SIZE)
        # memory: [arc length hint (nan: search the whole path), fallbacks so far,
        #          Clarabel solves so far, periods left on Clarabel, initial guess (2N)]
        mem0 = np.zeros(_MEM_GUESS + nu)
        mem0[_MEM_S] = np.nan
        self._mem_idx = self.DeclareDiscreteState(mem0)
        self.DeclareStateOutputPort("twist", self._twist_idx)
        self.DeclareStateOutputPort("mpc_info", self._info_idx)
        self.DeclarePeriodicDiscreteUpdateEvent(self._dt, 0.0, self._update)
        # The same update on demand (tests, benchmarks): CalcForcedDiscreteVariableUpdate.
        self.DeclareForcedDiscreteUpdateEvent(self._update)

        # ------------------------------------------------------- clearance set-up
        self._lateral_bounds = lateral_bounds
        self._ext_t = list(config.clearance_lookahead_s)
        self._ext_q = [max(1, int(round(t / self._dt))) for t in self._ext_t]
        if lateral_bounds is not None:
            hl, hw = self.body_half_length_m, self.body_half_width_m
            corners = ([(hl, hw), (hl, -hw), (-hl, hw), (-hl, -hw)] if hl > 0.0
                       else [(0.0, hw), (0.0, -hw)])
            self._corners = tuple(corners)
            self._cx = np.array([c[0] for c in corners])
            self._cy = np.array([c[1] for c in corners])
            self._nc = len(corners)
            # Constrained points: horizon steps k, then the look-ahead.
            self._near_k = list(config.clearance_steps) or [n]
            self._np = len(self._near_k) + len(self._ext_t)
            self._tabulate_bounds()
        else:
            self._corners = ()
            self._nc = 0
            self._np = 0
            self._near_k = []
        nclear = self._nc * self._np

        # ------------------------------------------------------------- program
        # Rows: v_k (N), w_k (N) as sums of increments; increments (2N); then the
        # clearance rows (one per point and corner), of which a second constraint
        # holds the ones near their bound (see _check_clearance).
        self._rows_fixed = 4 * n
        rows = self._rows_fixed + nclear
        a = np.zeros((4 * n, nu))
        a[0:n] = self._T[0::2]
        a[n:2 * n] = self._T[1::2]
        a[2 * n:4 * n] = np.eye(nu)
        self._A_clear = np.zeros((nclear, nu))
        self._lb = np.full(rows, -np.inf)
        self._ub = np.full(rows, np.inf)
        self._prog = MathematicalProgram()
        self._d = self._prog.NewContinuousVariables(nu, "d")
        self._cost = self._prog.AddQuadraticCost(np.eye(nu), np.zeros(nu), self._d, is_convex=True)
        self._cost_eval = self._cost.evaluator()
        self._con = self._prog.AddLinearConstraint(a, -np.ones(4 * n), np.ones(4 * n), self._d)
        self._con_eval = self._con.evaluator()
        # (Added with one free row: the program drops a constraint of no rows.)
        self._clr = self._prog.AddLinearConstraint(np.zeros((1, nu)), [-np.inf], [np.inf], self._d)
        self._clr_eval = self._clr.evaluator()
        self._clr_eval.UpdateCoefficients(np.zeros((0, nu)), np.zeros(0), np.zeros(0))
        self._no_rows = np.zeros(0, dtype=np.intp)
        self._sel = self._no_rows      # clearance rows in the program
        self._sel_next = self._no_rows  # rows to pass next period
        self._sel_bytes = b""
        self._clr_lb = np.full(nclear, -np.inf)
        self._limit_key = None  # (v_max, dv_max) written into _Lc, _Uc
        self._clear_active = False
        self._bounds_key = -1
        self._clear_seg = -1  # straight segment the clearance rows were derived on
        self._a_dirty = False  # _A_clear changed since the rows were last passed
        self._k_dirty = True
        # Constant parts of the row bounds: lb = Lc - offset(z), ub = Uc - offset(z).
        self._Lc = np.full(rows, -np.inf)
        self._Uc = np.full(rows, np.inf)

        # -------------------------------------------------------------- solver
        self._options = SolverOptions()
        if config.solver == "osqp":
            self._solver = OsqpSolver()
            sid = self._solver.solver_id()
            for name, value in (("polishing", 0), ("warm_starting", int(bool(config.warm_start))),
                                ("verbose", 0),
                                ("eps_abs", float(config.eps_abs)),
                                ("eps_rel", float(config.eps_rel)),
                                ("rho", float(config.osqp_rho)),
                                ("scaling", config.osqp_scaling),
                                ("check_termination", config.osqp_check_termination),
                                ("max_iter", config.osqp_max_iter)):
                self._options.SetOption(sid, name, value)
            # Stored in the program, so that no options are passed per call.
            self._prog.SetSolverOptions(self._options)
            self._use_guess = bool(config.warm_start)
        else:
            self._solver = ClarabelSolver()
            self._use_guess = False  # interior point: no warm start
        if not (self._solver.available() and self._solver.enabled()):
            raise RuntimeError(f"solver {config.solver!r} is not available in this pydrake")
        self._rescue = None
        if config.solver == "osqp" and config.rescue_with_clarabel:
            self._rescue = ClarabelSolver()
            if not (self._rescue.available() and self._rescue.enabled()):
                self._rescue = None
        self._result = MathematicalProgramResult()

        # ------------------------------------------------- condensing, caches
        self._ref = ReferenceHorizon(n)
        self._terminal = {}  # (curvature, speed grid index) -> P
        self._model_key = None
        self._clear_key = None
        npred = n + len(self._ext_t)
        self._Mz = np.zeros((3 * npred, nz))  # predicted errors = Mz z + Md d
        self._Md = np.zeros((3 * npred, nu))
        self._H = np.eye(nu)
        self._Kg = np.zeros((nu, nz))
        self._Kc = np.zeros((nclear, nz))
        self._row_scale = np.ones(nclear)
        self._side = np.ones(nclear)
        self._row_sign = np.ones(nclear)
        self._screen = np.zeros(nclear)
        # Row offsets from z of the limit rows: v_k from v_prev, w_k from w_prev.
        self._Koff_fixed = np.zeros((4 * n, nz))
        self._Koff_fixed[0:n, 0] = 1.0
        self._Koff_fixed[n:2 * n, 1] = 1.0
        self._Kall = None
        self._mem_out = np.zeros(_MEM_GUESS + nu)
        self._last_z = np.zeros(nz)

    # ================================================================ set-up
    def _tabulate_bounds(self) -> None:
        """Clearance interval for the robot's corners along the path, every 2 cm of s.

        ``[x_min + d, x_max - d]`` where the clearance applies, ``[-inf, inf]``
        elsewhere (arcs, segments not along y, ``lateral_bounds`` None).  Runs of
        equal intervals are numbered, so that a horizon inside one run is
        recognised with two look-ups.
        """
        path = self.trajectory.path
        d = self.config.row_clearance_m
        m = int(math.ceil(path.length_m / _BOUNDS_DS_M)) + 1
        lo = [-math.inf] * m
        hi = [math.inf] * m
        for j in range(m):
            s = min(j * _BOUNDS_DS_M, path.length_m)
            seg = path.segments[path.segment_index(s)]
            if seg.is_arc or abs(math.cos(seg.theta0_rad)) > _ALONG_Y_TOL:
                continue
            x, y, _, _ = path.point(s)
            b = self._lateral_bounds(x, y)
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
        self._xlo_tab = lo
        self._xhi_tab = hi
        self._run_tab = run
        self._run_lo = run_lo
        self._run_hi = run_hi

    def clearance_interval(self, s: float) -> tuple[float, float]:
        """``(x_min + d, x_max - d)`` that the body corners must keep at arc length s
        (``(-inf, inf)`` where no clearance applies)."""
        if self._nc == 0:
            return (-math.inf, math.inf)
        j = min(max(int(s / _BOUNDS_DS_M + 0.5), 0), len(self._xlo_tab) - 1)
        return (self._xlo_tab[j], self._xhi_tab[j])

    def terminal_weight(self, v: float, w: float) -> np.ndarray:
        """Weight of e_N: the Riccati cost-to-go at reference inputs (v, w), or Q."""
        cfg = self.config
        if cfg.terminal_cost == "none" or v < cfg.terminal_min_speed_mps:
            return self._q
        step = cfg.terminal_speed_step_mps
        i = int(round(v / step))
        kappa = round(w / v, 6)
        key = (kappa, i)
        p = self._terminal.get(key)
        if p is None:
            vg = max(i * step, cfg.terminal_min_speed_mps)
            p = DiscreteAlgebraicRiccatiEquation(self._a_matrix(vg, vg * kappa, kappa),
                                                 self._b_matrix(kappa), self._q, self._r)
            p = 0.5 * (p + p.T)
            self._terminal[key] = p
        return p

    def _a_matrix(self, v: float, w: float, kappa: float = 0.0) -> np.ndarray:
        """State matrix of the path-frame error model at the reference inputs (v, w) on
        a path of curvature kappa (module docstring, Model)."""
        dt = self._dt
        return np.array([[1.0, w * dt, 0.0], [0.0, 1.0, v * dt], [0.0, -kappa * w * dt, 1.0]])

    def _b_matrix(self, kappa: float = 0.0) -> np.ndarray:
        """Input matrix of the error model on a path of curvature kappa."""
        if kappa == 0.0:
            return self._b
        dt = self._dt
        return np.array([[dt, 0.0], [0.0, 0.0], [-kappa * dt, dt]])

    def _condense(self, vs, ws, kappas) -> None:
        """Prediction and cost matrices for the reference inputs vs, ws and the path
        curvatures kappas (k = 0..N-1).

        Predicted errors (k = 1..N, then the look-ahead points) ``= Mz z + Md d``;
        the cost is ``0.5 d' H d + (Kg z)' d``.
        """
        n = self._n
        nu = self._nu
        nz = self._nz
        mz = self._Mz
        md = self._Md
        # e_{k+1} = A_k e_k + B du_k + c, du = Dz z + T d
        ez = np.zeros((3, nz))
        ez[:, 2:5] = np.eye(3)
        ed = np.zeros((3, nu))
        cz = np.zeros((3, nz))
        cz[:, self._z_c:self._z_c + 3] = np.eye(3)
        for k in range(n):
            a = self._a_matrix(vs[k], ws[k], kappas[k])
            b = self._b_matrix(kappas[k])
            ez = a @ ez + b @ self._Dz[2 * k:2 * k + 2] + cz
            ed = a @ ed + b @ self._T[2 * k:2 * k + 2]
            mz[3 * k:3 * k + 3] = ez
            md[3 * k:3 * k + 3] = ed
        # Look-ahead: the last inputs held after the horizon, same model.
        if self._ext_t:
            xi = np.eye(8)
            xi[0:3, 0:3] = self._a_matrix(vs[n - 1], ws[n - 1], kappas[n - 1])
            xi[0:3, 3:5] = self._b_matrix(kappas[n - 1])
            xi[0:3, 5:8] = np.eye(3)
            du_last_z = self._Dz[2 * n - 2:2 * n]
            du_last_d = self._T[2 * n - 2:2 * n]
            for i, q in enumerate(self._ext_q):
                p = np.linalg.matrix_power(xi, q)
                r = 3 * (n + i)
                mz[r:r + 3] = p[0:3, 0:3] @ ez + p[0:3, 3:5] @ du_last_z + p[0:3, 5:8] @ cz
                md[r:r + 3] = p[0:3, 0:3] @ ed + p[0:3, 3:5] @ du_last_d
        qbar = np.kron(np.eye(n), self._q)
        qbar[3 * n - 3:, 3 * n - 3:] = self.terminal_weight(vs[n - 1], ws[n - 1])
        mdn = md[:3 * n]
        gq = mdn.T @ qbar
        tr = self._T.T @ self._rbar
        h = 2.0 * (gq @ mdn + tr @ self._T)
        self._H = 0.5 * (h + h.T)
        self._Kg = 2.0 * (gq @ mz[:3 * n] + tr @ self._Dz)

    def _condense_clearance(self, thetas) -> None:
        """Clearance rows for reference headings thetas (k = 1..N; the look-ahead
        points continue along the heading of k = N).

        Each (point, corner) row bounds the corner's world x on the side of the
        aisle it faces (one-sided): ``x_corner = Kc z + A d`` (rows scaled).
        """
        n = self._n
        nc = self._nc
        npt = self._np
        nz = self._nz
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
        rm = np.zeros((npt * nc, self._Mz.shape[0]))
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
                    xz[r, self._z_xref + near[p] - 1] = 1.0
                else:
                    # x_ref,N + cos(theta_N) v_ref,N-1 t
                    xz[r, self._z_xref + n - 1] = 1.0
                    xz[r, self._z_uref + 2 * n - 2] = c[p, 0] * self._ext_t[p - nk]
                xz[r, self._z_one] = offset_x[p, j]
                side[r] = 1.0 if offset_x[p, j] >= 0.0 else -1.0
        a_clear = rm @ self._Md
        # Rows scaled to unit norm: the near-horizon rows depend on the increments
        # only through dt^2 terms (1e-5 to 1e-4), which stalls OSQP's ADMM;
        # rows below 1e-4 are scaled by 1e4.
        # Each row is then signed by its side, so that all read ``row <= bound``:
        # x_corner <= x_max - d, or -x_corner <= -(x_min + d).
        scale = 1.0 / np.maximum(np.linalg.norm(a_clear, axis=1), 1e-4)
        self._row_scale = scale
        self._side = side
        signed = side * scale
        self._row_sign = signed
        self._screen = self.config.clearance_screen_m * scale
        self._A_clear = signed[:, None] * a_clear
        self._a_dirty = True
        self._Kc = signed[:, None] * (rm @ self._Mz + xz)

    # ================================================================ access
    def get_state_input_port(self):
        return self._state_in

    def get_limits_input_port(self):
        return self._limits_in

    def get_twist_output_port(self):
        return self.GetOutputPort("twist")

    def get_info_output_port(self):
        return self.GetOutputPort("mpc_info")

    @property
    def twist_state_index(self):
        return self._twist_idx

    @property
    def info_state_index(self):
        return self._info_idx

    @property
    def corners(self) -> tuple[tuple[float, float], ...]:
        """Body-frame corners (x forward, y left) that keep the row clearance."""
        return self._corners

    def clarabel_solves(self, context) -> int:
        """Solves done by Clarabel in place of OSQP so far (rescues and the periods after)."""
        return int(context.get_discrete_state(self._mem_idx).get_value()[_MEM_RESCUES])

    def last_result(self) -> MathematicalProgramResult:
        """The result of the last solve (scratch space, overwritten every step)."""
        return self._result

    def last_reference(self) -> ReferenceHorizon:
        """The reference horizon of the last update (scratch space)."""
        return self._ref

    def program(self) -> MathematicalProgram:
        return self._prog

    def set_command(self, context, v_mps: float, omega_radps: float) -> None:
        """Set the command in force (where the rate limits start from)."""
        context.get_mutable_discrete_state(self._twist_idx).SetFromVector([v_mps, omega_radps])

    def predicted_errors(self) -> np.ndarray:
        """Path-frame errors (e_x, e_y, e_th) predicted by the last solve, (N + M, 3):
        k = 1..N, then the look-ahead points (linearised model; tests, plots)."""
        d = self._result.get_x_val()
        return (self._Mz @ self._last_z + self._Md @ d).reshape(-1, 3)

    def predicted_corner_x(self) -> np.ndarray:
        """World x of the clearance corners predicted by the last solve, (N + M, corners)
        (linearised like the constraint); empty without ``lateral_bounds``."""
        if self._nc == 0:
            return np.zeros((0, 0))
        d = self._result.get_x_val()
        x = (self._Kc @ self._last_z + self._A_clear @ d) / self._row_sign
        return x.reshape(self._np, self._nc)

    # ================================================================ update
    def _update(self, context, discrete_state):
        t_start = time.perf_counter()
        cfg = self.config
        n = self._n
        nu = self._nu
        dt = self._dt

        v_prev, w_prev = context.get_discrete_state(self._twist_idx).get_value().tolist()
        mem = context.get_discrete_state(self._mem_idx).get_value()
        s_hint, fallbacks, rescues, skip = mem[:_MEM_GUESS].tolist()

        if self._limits_in.HasValue(context):
            lim = self._limits_in.Eval(context)
            beta_v = float(lim[0])
            beta_a = float(lim[1])
            ok = math.isfinite(beta_v) and math.isfinite(beta_a)
            if ok:
                beta_v = 0.0 if beta_v < 0.0 else (1.0 if beta_v > 1.0 else beta_v)
                beta_a = 1e-6 if beta_a < 1e-6 else (1.0 if beta_a > 1.0 else beta_a)
            else:
                beta_v = beta_a = 1.0
        else:
            beta_v = beta_a = 1.0
            ok = True
        v_max = beta_v * cfg.v_max_mps
        dv_max = beta_a * cfg.a_max_mps2 * dt
        dw_max = cfg.domega_max_radps2 * dt
        w_max = cfg.omega_max_radps

        px, py, th = self._state_in.Eval(context)[StateIndex.X:StateIndex.THETA + 1].tolist()
        ok = ok and math.isfinite(px) and math.isfinite(py) and math.isfinite(th)
        solve_time = own_time = 0.0
        e_lat = e_head = math.nan
        s_new = s_hint

        if ok:
            ref = self._ref
            s_new = self.trajectory.track(px, py, s_hint, cfg.projection_window_m,
                                          context.get_time(), dt, n, ref)
            # Error of the robot in the path frame at k = 0.
            thr = ref.theta[0]
            c0 = math.cos(thr)
            sn0 = math.sin(thr)
            dx = px - ref.x[0]
            dy = py - ref.y[0]
            e_lon = c0 * dx + sn0 * dy
            e_lat = c0 * dy - sn0 * dx
            e_head = (th - thr + math.pi) % _TWO_PI - math.pi
            vs = ref.v
            ws = ref.omega
            kappas = ref.curvature
            zl = [v_prev, w_prev, e_lon, e_lat, e_head]
            for k in range(n):
                zl.append(vs[k])
                zl.append(ws[k])
            zl.extend(ref.x[1:])
            # Model correction: the exact error rates at the current point minus
            # the linearised ones, held over the prediction.
            kap0 = kappas[0]
            if kap0 == 0.0:
                c_lon = dt * v_prev * (math.cos(e_head) - 1.0)
            else:
                # Progress along the arc: v cos(e_th) / (1 - kappa e_y), the
                # denominator kept away from 0 (centre of curvature).
                den = 1.0 - kap0 * e_lat
                if den < 0.2:
                    den = 0.2
                c_lon = dt * (v_prev * math.cos(e_head) / den - v_prev - kap0 * vs[0] * e_lat)
            zl.append(c_lon)
            zl.append(dt * (v_prev * math.sin(e_head) - vs[0] * e_head))
            zl.append(-kap0 * c_lon)
            zl.append(1.0)
            z = np.array(zl)
            self._last_z = z

            key = (tuple(vs[:n]), tuple(ws[:n]), tuple(kappas[:n]))
            if key != self._model_key:
                self._condense(vs, ws, kappas)
                self._model_key = key
                self._clear_key = None
                self._k_dirty = True
            if self._nc:
                self._clearance_update(ref)
            limit_key = (v_max, dv_max)
            if limit_key != self._limit_key:
                self._set_limit_bounds(v_max, dv_max, dw_max, w_max)
                self._limit_key = limit_key
            if self._k_dirty:
                self._Kall = np.vstack([self._Kg, self._Koff_fixed, self._Kc])
                self._k_dirty = False
            # Everything that depends on z in one product: the cost's linear term,
            # then the constraint rows' offsets.
            out = self._Kall @ z
            lb = self._lb
            ub = self._ub
            off = out[nu:]
            np.subtract(self._Lc, off, out=lb)
            np.subtract(self._Uc, off, out=ub)
            if v_prev - dv_max > v_max:
                # Speed above a lowered cap: reach it at the deceleration limit.
                for k in range(n):
                    cap = v_prev - (k + 1) * dv_max
                    ub[k] = (cap if cap > v_max else v_max) - v_prev
            self._cost_eval.UpdateCoefficients(self._H, out[:nu], 0.0, True)
            r0 = self._rows_fixed
            self._con_eval.set_bounds(lb[:r0], ub[:r0])
            guess = mem[_MEM_GUESS:]
            ubc = ub[r0:]
            if self._clear_active:
                # The rows found near their bound last period (see _check_clearance).
                self._pass_clearance(self._sel_next, ubc)
            elif self._sel.size:
                self._pass_clearance(self._no_rows, ubc)

            t_solve = time.perf_counter()
            for _ in range(3):
                if skip > 0.0:
                    # OSQP failed a moment ago: Clarabel directly for a while.
                    self._rescue.Solve(self._prog, None, None, self._result)
                    rescues += 1.0
                    sol = self._result.get_x_val()
                    ok = self._result.is_success() and math.isfinite(sol.sum())
                else:
                    if self._use_guess:
                        self._solver.Solve(self._prog, guess, None, self._result)
                    else:
                        self._solver.Solve(self._prog, None, None, self._result)
                    sol = self._result.get_x_val()
                    ok = self._result.is_success() and math.isfinite(sol.sum())
                    if not ok and self._rescue is not None:
                        self._rescue.Solve(self._prog, None, None, self._result)
                        sol = self._result.get_x_val()
                        ok = self._result.is_success() and math.isfinite(sol.sum())
                        rescues += 1.0
                        if ok:
                            skip = float(cfg.rescue_hold_steps) + 1.0
                # A clearance row left out but violated by the solution: add it, again.
                if not (ok and self._clear_active and self._check_clearance(sol, ubc)):
                    break
            if skip > 0.0:
                skip -= 1.0
            solve_time = time.perf_counter() - t_solve
            details = self._result.get_solver_details()
            own_time = float(getattr(details, "run_time", getattr(details, "solve_time", 0.0)))

        mem_out = self._mem_out
        if ok:
            v_cmd = v_prev + float(sol[0])
            w_cmd = w_prev + float(sol[1])
            # Clip to the first step's bounds (solver tolerance).
            v_hi = v_prev + dv_max
            cap = v_max if v_max > v_prev - dv_max else v_prev - dv_max
            if cap < v_hi:
                v_hi = cap
            v_lo = v_prev - dv_max
            if v_lo < 0.0:
                v_lo = 0.0
            v_cmd = v_lo if v_cmd < v_lo else (v_hi if v_cmd > v_hi else v_cmd)
            w_hi = w_prev + dw_max
            if w_hi > w_max:
                w_hi = w_max
            w_lo = w_prev - dw_max
            if w_lo < -w_max:
                w_lo = -w_max
            w_cmd = w_lo if w_cmd < w_lo else (w_hi if w_cmd > w_hi else w_cmd)
            status = 0.0
            # The solution shifted by one step is the next initial guess.
            mem_out[_MEM_GUESS:_MEM_GUESS + nu - 2] = sol[2:]  # the last two stay 0
        else:
            # Braking fallback.
            v_cmd = v_prev - dv_max
            if v_cmd < 0.0:
                v_cmd = 0.0
            w_cmd = (max(0.0, w_prev - dw_max) if w_prev > 0.0 else min(0.0, w_prev + dw_max))
            status = 1.0
            fallbacks += 1.0
            mem_out[_MEM_GUESS:] = 0.0
        mem_out[_MEM_S] = s_new
        mem_out[_MEM_FALLBACKS] = fallbacks
        mem_out[_MEM_RESCUES] = rescues
        mem_out[_MEM_SKIP] = skip
        discrete_state.set_value(self._twist_idx, np.array((v_cmd, w_cmd)))
        discrete_state.set_value(self._mem_idx, mem_out)
        # In MpcInfoIndex order; the step time is taken last.
        discrete_state.set_value(self._info_idx, np.array((
            solve_time, time.perf_counter() - t_start, status, fallbacks, v_max,
            beta_a * cfg.a_max_mps2, e_lat, e_head, own_time)))
        return EventStatus.Succeeded()

    def _check_clearance(self, sol: np.ndarray, ubc: np.ndarray) -> bool:
        """Clearance rows (``A d <= ubc``) at the solution: the violated ones left out
        are added to the program (True: solve again); the ones within
        ``clearance_screen_m`` of their bound go to the program next period.

        A solution of the problem with fewer rows that keeps all of them is the
        solution of the whole problem, so leaving far rows out changes nothing
        but the time.
        """
        excess = self._A_clear @ sol - ubc
        if excess.max() > 1e-6:
            new = np.setdiff1d(np.flatnonzero(excess > 1e-6), self._sel)
            if new.size:
                self._pass_clearance(np.union1d(self._sel, new), ubc)
                return True
            # rows already in the program: the solver's tolerance
        excess += self._screen
        self._sel_next = np.flatnonzero(excess > 0.0) if excess.max() > 0.0 else self._no_rows
        return False

    def _pass_clearance(self, sel: np.ndarray, ubc: np.ndarray) -> None:
        key = sel.tobytes()
        if key != self._sel_bytes or self._a_dirty:
            self._clr_eval.UpdateCoefficients(self._A_clear[sel], self._clr_lb[:sel.size], ubc[sel])
            self._sel = sel
            self._sel_bytes = key
            self._a_dirty = False
        elif sel.size:
            self._clr_eval.UpdateUpperBound(ubc[sel])

    def _set_limit_bounds(self, v_max: float, dv_max: float, dw_max: float, w_max: float) -> None:
        """Constant parts of the limit rows' bounds (the offsets come from z)."""
        n = self._n
        lc = self._Lc
        uc = self._Uc
        lc[0:n] = 0.0            # v_k >= 0        (offset v_prev)
        uc[0:n] = v_max          # v_k <= v_max
        lc[n:2 * n] = -w_max     # |w_k| <= w_max  (offset w_prev)
        uc[n:2 * n] = w_max
        lc[2 * n:4 * n:2] = -dv_max
        uc[2 * n:4 * n:2] = dv_max
        lc[2 * n + 1:4 * n:2] = -dw_max
        uc[2 * n + 1:4 * n:2] = dw_max

    def _clearance_update(self, ref: ReferenceHorizon) -> None:
        """Clearance rows for this horizon: their matrix (``self._A``, ``self._Kc``)
        when the reference headings changed, their constant bounds (``self._Lc``,
        ``self._Uc``) when the aisle intervals along the points changed."""
        n = self._n
        nc = self._nc
        npt = self._np
        r0 = self._rows_fixed
        run = self._run_tab
        last = len(run) - 1
        rs = ref.s
        # Arc lengths of the constrained points: steps k, then the look-ahead.
        near = self._near_k
        nk = len(near)
        v_end = ref.v[n - 1]
        s_end = rs[n]
        j1 = int(rs[near[0]] / _BOUNDS_DS_M + 0.5)
        t_last = self._ext_t[-1] if self._ext_t else 0.0
        jn = int((s_end + v_end * t_last) / _BOUNDS_DS_M + 0.5)
        if jn > last:
            jn = last
        if j1 > last:
            j1 = last
        if run[j1] == run[jn]:
            # All points in one run of equal intervals.
            bkey = run[j1]
            if bkey == self._bounds_key:
                if self._clear_active:
                    self._check_headings(ref)
                return
            if self._run_lo[bkey] == -math.inf:
                los = None
            else:
                los = [self._run_lo[bkey]] * npt
                his = [self._run_hi[bkey]] * npt
        else:
            bkey = None
            los = []
            his = []
            for p in range(npt):
                sp = rs[near[p]] if p < nk else s_end + v_end * self._ext_t[p - nk]
                j = int(sp / _BOUNDS_DS_M + 0.5)
                if j > last:
                    j = last
                los.append(self._xlo_tab[j])
                his.append(self._xhi_tab[j])
            if all(lo == -math.inf for lo in los):
                los = None
        self._bounds_key = bkey
        if los is None:
            self._Lc[r0:] = -math.inf
            self._Uc[r0:] = math.inf
            self._clear_active = False
            return
        self._clear_active = True
        self._clear_los = los
        self._clear_his = his
        if not self._check_headings(ref):
            self._set_clearance_bounds()

    def _check_headings(self, ref: ReferenceHorizon) -> bool:
        """Re-derive the clearance rows if the reference headings changed; True if so."""
        seg = ref.segment
        n = self._n
        if seg[1] == seg[n] == self._clear_seg and self._clear_key is not None:
            return False  # the same straight segment: the same headings
        thetas = tuple(ref.theta[1:n + 1])
        self._clear_seg = seg[n] if (seg[1] == seg[n] and ref.curvature[n] == 0.0) else -1
        if thetas == self._clear_key:
            return False
        self._condense_clearance(thetas)
        self._clear_key = thetas
        self._k_dirty = True
        self._set_clearance_bounds()
        return True

    def _set_clearance_bounds(self) -> None:
        """Scaled constant bounds of the clearance rows, on the side each corner faces."""
        nc = self._nc
        r0 = self._rows_fixed
        lo_rep = np.repeat(np.asarray(self._clear_los), nc)
        hi_rep = np.repeat(np.asarray(self._clear_his), nc)
        self._Uc[r0:] = np.where(self._side > 0.0, hi_rep, lo_rep) * self._row_sign


# ====================================================== kinematic closed loop
@dataclass
class KinematicRun:
    """Log of :func:`kinematic_closed_loop`, one row per MPC period.

    ``t_s`` (n,), ``pose`` (n, 3) x, y, theta at the start of each period,
    ``twist`` (n, 2) the command computed then, ``info`` (n, 8) ``mpc_info``
    after the update, ``update_wall_s`` (n,) wall time of the whole forced
    update (the callback plus Drake's dispatch), ``final_pose`` (3,).
    """

    t_s: np.ndarray
    pose: np.ndarray
    twist: np.ndarray
    info: np.ndarray
    update_wall_s: np.ndarray
    final_pose: np.ndarray


def kinematic_closed_loop(mpc: PathMpc, pose, duration_s: float,
                          command=(0.0, 0.0), limits=None, t0_s: float = 0.0,
                          integration_step_s: float = 0.001,
                          on_step=None) -> KinematicRun:
    """The MPC alone on a unicycle that tracks the commanded twist perfectly.

    The unicycle starts at ``pose`` (x, y, theta) with ``command`` in force and
    is integrated with forward Euler every ``integration_step_s``; the MPC
    update (the same callback as its periodic event, run with
    ``CalcForcedDiscreteVariableUpdate``) every ``period_s``.  ``limits``
    (beta_v, beta_a) is fixed on the limits port when given.  ``on_step(i,
    context)`` is called after each update (e.g. to read the last result).
    """
    period = mpc.config.period_s
    n_sub = int(round(period / integration_step_s))
    if n_sub < 1 or abs(n_sub * integration_step_s - period) > 1e-12:
        raise ValueError("period_s must be a multiple of integration_step_s")
    h = period / n_sub
    steps = int(round(duration_s / period))
    ctx = mpc.CreateDefaultContext()
    state = np.zeros(StateIndex.SIZE)
    state[0:3] = np.asarray(pose, dtype=float)
    fixed = mpc.get_state_input_port().FixValue(ctx, state)
    if limits is not None:
        mpc.get_limits_input_port().FixValue(ctx, np.asarray(limits, dtype=float))
    mpc.set_command(ctx, float(command[0]), float(command[1]))
    values = mpc.AllocateDiscreteVariables()
    twist_idx = mpc.twist_state_index
    info_idx = mpc.info_state_index
    t_log = np.zeros(steps)
    pose_log = np.zeros((steps, 3))
    twist_log = np.zeros((steps, 2))
    info_log = np.zeros((steps, MpcInfoIndex.SIZE))
    wall = np.zeros(steps)
    x, y, th = (float(v) for v in state[0:3])
    for i in range(steps):
        t = t0_s + i * period
        ctx.SetTime(t)
        fixed.GetMutableData().set_value(state)
        t_w = time.perf_counter()
        mpc.CalcForcedDiscreteVariableUpdate(ctx, values)
        wall[i] = time.perf_counter() - t_w
        ctx.SetDiscreteState(values)
        v, w = (float(a) for a in values.get_value(twist_idx))
        t_log[i] = t
        pose_log[i] = (x, y, th)
        twist_log[i] = (v, w)
        info_log[i] = values.get_value(info_idx)
        if on_step is not None:
            on_step(i, ctx)
        for _ in range(n_sub):
            x += h * v * math.cos(th)
            y += h * v * math.sin(th)
            th += h * w
        state[0] = x
        state[1] = y
        state[2] = th
        state[StateIndex.VX] = v * math.cos(th)
        state[StateIndex.VY] = v * math.sin(th)
        state[StateIndex.OMEGA] = w
    return KinematicRun(t_log, pose_log, twist_log, info_log, wall, np.array([x, y, th]))
