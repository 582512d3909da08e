"""Speed profiles: functions of time t [s] returning ``(v_ref [m/s], omega_ref
[rad/s])``, held piecewise constant (the value of a breakpoint holds from its
time on, right-continuous).  Scalars give floats, arrays give arrays.  And
their config.
"""


import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from drake_gh.schema import increasing_times, one_of, require

__all__ = ["ProfileConfig", "TwistBreakpoint", "PiecewiseConstantProfile", "StepProfile",
           "BenchmarkCommandProfile", "make_profile"]

PROFILE_KINDS = ("step", "benchmark", "piecewise")


@dataclass
class TwistBreakpoint:
    """Twist reference from t_s on (zero-order hold)."""

    t_s: float = 0.0
    v_mps: float = 0.0
    omega_radps: float = 0.0


@dataclass
class ProfileConfig:
    """Speed profile of the reference (twist_profile and mpc modes).

    kind: ``step`` (0 before t_step_s, v_mps after: the paper's velocity
    step), ``benchmark`` (the benchmark's command profile, SPEC section 7),
    ``piecewise`` (``breakpoints``).
    """

    kind: str = "step"
    t_step_s: float = 1.0
    v_mps: float = 0.5
    omega_radps: float = 0.0
    breakpoints: list[TwistBreakpoint] = field(default_factory=list)

    def check(self, path: str = "command.profile") -> None:
        one_of(self.kind, PROFILE_KINDS, f"{path}.kind")
        if self.kind == "step":
            require(self.t_step_s >= 0, f"{path}.t_step_s", f"must be >= 0, got {self.t_step_s:g}")
        if self.kind == "piecewise":
            increasing_times(self.breakpoints, f"{path}.breakpoints")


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


def make_profile(config: ProfileConfig) -> PiecewiseConstantProfile:
    """The profile a ``command.profile`` block describes."""
    if config.kind == "step":
        step = (config.t_step_s, config.v_mps, config.omega_radps)
        return PiecewiseConstantProfile([(0.0, 0.0, 0.0), step] if config.t_step_s > 0 else [step])
    if config.kind == "benchmark":
        return BenchmarkCommandProfile()
    return PiecewiseConstantProfile([(b.t_s, b.v_mps, b.omega_radps) for b in config.breakpoints])
