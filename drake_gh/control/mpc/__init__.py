"""Outer loop: a path-following MPC on the unicycle model (SPEC section 5).

Every ``period_s`` (10 ms) the MPC reads the chassis state, finds the robot's
arc length on the reference path and solves a small QP for the twist command
(v, omega), held until the next update.  The parts, each documented in its
module:

- ``config``: ``MpcConfig`` (the scenario's ``control.mpc``) and its check;
- ``error_model``: the path-frame (Frenet) error model and the terminal
  (Riccati) weight;
- ``qp``: the condensed QP in a MathematicalProgram, updated in place, and the
  solvers (OSQP, Clarabel as its rescue);
- ``clearance``: the row-clearance rows;
- ``info``: the layout of the ``mpc_info`` output;
- ``system``: ``PathMpc``, the Drake system (ports, update, fallback);
- ``kinematic``: the MPC alone on a perfect unicycle.
"""

from drake_gh.control.mpc.config import SOLVERS, TERMINAL_COSTS, MpcConfig
from drake_gh.control.mpc.info import INFO_COLUMNS, MpcInfoIndex
from drake_gh.control.mpc.kinematic import KinematicRun, kinematic_closed_loop
from drake_gh.control.mpc.system import PathMpc

__all__ = ["INFO_COLUMNS", "KinematicRun", "MpcConfig", "MpcInfoIndex", "PathMpc", "SOLVERS",
           "TERMINAL_COSTS", "kinematic_closed_loop"]
