"""Open-loop motor torque per side, a zero-order-hold profile (C++ source)."""

from dataclasses import dataclass

import numpy as np

from pydrake.trajectories import PiecewisePolynomial
from pydrake.systems.primitives import TrajectorySource


@dataclass
class TorqueBreakpoint:
    """Motor torque per side from t_s on (zero-order hold)."""

    t_s: float = 0.0
    left_nm: float = 0.0
    right_nm: float = 0.0


def torque_profile_source(profile: list[TorqueBreakpoint], duration_s: float) -> TrajectorySource:
    """Output ``y0`` = (tau_left, tau_right) [N m], held from each breakpoint on."""
    times = [bp.t_s for bp in profile]
    values = [[bp.left_nm, bp.right_nm] for bp in profile]
    end = max(duration_s, times[-1]) + 1.0
    if times[0] > 0.0:
        times.insert(0, 0.0)
        values.insert(0, [0.0, 0.0])
    times.append(end)
    values.append(values[-1])
    traj = PiecewisePolynomial.ZeroOrderHold(np.array(times), np.array(values).T)
    return TrajectorySource(traj)
