"""The MPC's settings: ``MpcConfig`` (the scenario's ``control.mpc``) and its check.

``MpcConfig.check(path)`` raises :class:`drake_gh.schema.ConfigError` naming
the dotted key of the first bad field (``control.mpc.horizon``).  Besides the
signs and types the formulation needs, the sizes are bounded so that a config
cannot exhaust memory or time: the horizon (the QP has 2N variables, the
condensed matrices grow with N^2), the look-ahead points and the solver's
iteration counts.

This module imports nothing of ``drake_gh`` but :mod:`drake_gh.schema`.
"""

import copy
import dataclasses
import math
import numbers
from dataclasses import dataclass, field

from drake_gh.schema import fmt, in_range, non_negative, one_of, positive, require

SOLVERS = ("osqp", "clarabel")
TERMINAL_COSTS = ("lqr", "none")

MAX_HORIZON = 200
MAX_LOOKAHEAD_POINTS = 20
MAX_LOOKAHEAD_S = 10.0
MAX_PERIOD_S = 1.0
MAX_OSQP_ITER = 10000
MAX_OSQP_SCALING = 100
MAX_RESCUE_HOLD_STEPS = 100000

# Real-valued fields (finite), and those of them that must be > 0.
_REALS = ("period_s", "v_max_mps", "a_max_mps2", "omega_max_radps", "domega_max_radps2",
          "row_clearance_m", "terminal_speed_step_mps", "terminal_min_speed_mps",
          "clearance_screen_m", "eps_abs", "eps_rel", "osqp_rho", "projection_window_m")
_POSITIVE = ("v_max_mps", "a_max_mps2", "omega_max_radps", "domega_max_radps2",
             "terminal_speed_step_mps", "clearance_screen_m", "eps_abs", "eps_rel", "osqp_rho",
             "projection_window_m")


def _is_number(value) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def _is_integer(value) -> bool:
    return _is_number(value) and int(value) == value


def _show(value) -> str:
    return fmt(value) if _is_number(value) else repr(value)


def _number(value, key: str) -> None:
    require(_is_number(value), key, f"must be a finite number, got {_show(value)}")


def _positive(value, key: str) -> None:
    _number(value, key)
    require(value > 0, key, f"must be > 0, got {fmt(value)}")


def _non_negative(value, key: str) -> None:
    _number(value, key)
    require(value >= 0, key, f"must be >= 0, got {fmt(value)}")


def _integer(value, lo: int, hi: int, key: str) -> None:
    require(_is_integer(value), key, f"must be an integer, got {_show(value)}")
    in_range(value, lo, hi, key)


def _count(value) -> str:
    return f"{len(value)}" if isinstance(value, (list, tuple)) else _show(value)


def _values(value, size: int, key: str) -> None:
    require(isinstance(value, (list, tuple)) and len(value) == size, key,
            f"must be {size} values, got {_count(value)}")


@dataclass
class MpcConfig:
    """Outer-loop MPC (seed Table 2, SPEC section 5; see drake_gh/control/mpc/)."""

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
        """Raises ConfigError(``<path>.<field>``, message) for the first bad field."""
        def key(name: str) -> str:
            return f"{path}.{name}"

        for name in _REALS:
            _number(getattr(self, name), key(name))
        in_range(self.period_s, 0, MAX_PERIOD_S, key("period_s"), lo_open=True)
        positive(self, _POSITIVE, path)
        non_negative(self, ("row_clearance_m", "terminal_min_speed_mps"), path)
        _integer(self.horizon, 1, MAX_HORIZON, key("horizon"))
        _integer(self.osqp_scaling, 0, MAX_OSQP_SCALING, key("osqp_scaling"))
        _integer(self.osqp_check_termination, 1, MAX_OSQP_ITER, key("osqp_check_termination"))
        _integer(self.osqp_max_iter, 1, MAX_OSQP_ITER, key("osqp_max_iter"))
        _integer(self.rescue_hold_steps, 0, MAX_RESCUE_HOLD_STEPS, key("rescue_hold_steps"))
        one_of(self.solver, SOLVERS, key("solver"))
        one_of(self.terminal_cost, TERMINAL_COSTS, key("terminal_cost"))
        _values(self.q_diag, 3, key("q_diag"))
        for i, q in enumerate(self.q_diag):
            _non_negative(q, key(f"q_diag[{i}]"))
        _values(self.r_diag, 2, key("r_diag"))
        for i, r in enumerate(self.r_diag):
            _positive(r, key(f"r_diag[{i}]"))
        ts = self.clearance_lookahead_s
        require(isinstance(ts, (list, tuple)) and len(ts) <= MAX_LOOKAHEAD_POINTS,
                key("clearance_lookahead_s"),
                f"must be at most {MAX_LOOKAHEAD_POINTS} times, got {_count(ts)}")
        for i, t in enumerate(ts):
            k = key(f"clearance_lookahead_s[{i}]")
            _number(t, k)
            in_range(t, 0, MAX_LOOKAHEAD_S, k, lo_open=True)
            require(i == 0 or t > ts[i - 1], k,
                    f"times must increase, got {fmt(t)} after {fmt(ts[i - 1])}")
        ks = self.clearance_steps
        require(isinstance(ks, (list, tuple)), key("clearance_steps"),
                f"must be a list of steps, got {_show(ks)}")
        for i, step in enumerate(ks):
            k = key(f"clearance_steps[{i}]")
            _integer(step, 1, self.horizon, k)
            require(i == 0 or step > ks[i - 1], k,
                    f"steps must increase, got {fmt(step)} after {fmt(ks[i - 1])}")

    @classmethod
    def checked_copy(cls, config, path: str = "control.mpc") -> "MpcConfig":
        """A checked copy of ``config`` (an ``MpcConfig``, or any object with its
        fields; missing ones take the defaults), integers as ``int`` and the
        look-ahead times as ``float``.  Raises :class:`drake_gh.schema.ConfigError`
        naming the field."""
        out = cls(**{f.name: copy.deepcopy(getattr(config, f.name))
                     for f in dataclasses.fields(cls) if hasattr(config, f.name)})
        out.check(path)
        for name in ("horizon", "osqp_scaling", "osqp_check_termination", "osqp_max_iter",
                     "rescue_hold_steps"):
            setattr(out, name, int(getattr(out, name)))
        out.clearance_lookahead_s = [float(t) for t in out.clearance_lookahead_s]
        out.clearance_steps = [int(k) for k in out.clearance_steps]
        return out
