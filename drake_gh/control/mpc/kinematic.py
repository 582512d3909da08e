"""The MPC on its own in a closed loop with a perfect unicycle (tests, benchmarks)."""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from drake_gh.control.mpc.system import PathMpc
from drake_gh.plant.layout import StateIndex


@dataclass
class KinematicRun:
    """Log of :func:`kinematic_closed_loop`, one row per MPC period.

    ``t_s`` (n,), ``pose`` (n, 3) x, y, theta at the start of each period,
    ``twist`` (n, 2) the command computed then, ``info`` (n, 9) ``mpc_info``
    after the update (columns ``PathMpc.info_columns``), ``update_wall_s`` (n,)
    wall time of the whole forced update (the callback plus Drake's dispatch),
    ``final_pose`` (3,).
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
                          on_step=None, force_budget_n: float | None = None) -> KinematicRun:
    """The MPC alone on a unicycle that tracks the commanded twist perfectly.

    The unicycle starts at ``pose`` (x, y, theta) with ``command`` in force and
    is integrated with forward Euler every ``integration_step_s``; the MPC
    update (the same callback as its periodic event, run with
    ``CalcForcedDiscreteVariableUpdate``) every ``period_s``.  ``limits``
    (beta_v, beta_a, beta_w, beta_dw) is fixed on the limits port when given,
    ``force_budget_n`` on the force-budget port (an MPC with force rows).  ``on_step(i,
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
    if force_budget_n is not None:
        mpc.GetInputPort("force_budget").FixValue(ctx, [float(force_budget_n)])
    mpc.set_command(ctx, float(command[0]), float(command[1]))
    values = mpc.AllocateDiscreteVariables()
    twist_idx = mpc.twist_state_index
    info_idx = mpc.info_state_index
    t_log = np.zeros(steps)
    pose_log = np.zeros((steps, 3))
    twist_log = np.zeros((steps, 2))
    info_log = np.zeros((steps, len(mpc.info_columns)))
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
