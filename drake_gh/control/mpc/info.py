"""Layout of the MPC's ``mpc_info`` output, named once.

``INFO_COLUMNS`` are the log's column names in the output's order;
``MpcInfoIndex`` gives their indices by name (``PathMpc.info_columns`` is the
same tuple).
"""

INFO_COLUMNS = (
    "mpc_solve_time_s",       # wall time of the solver call
    "mpc_step_time_s",        # wall time of the whole update
    "mpc_status",             # 0 solved, 1 fallback
    "mpc_fallbacks",          # fallbacks so far
    "v_max_cmd",              # beta_v v_max [m/s]
    "a_max_cmd",              # beta_a a_max [m/s^2]
    "lateral_error_m",        # robot left of the path positive
    "heading_error_rad",
    "mpc_solver_own_time_s",  # the solver's own reported time (OSQP run_time, Clarabel solve_time)
)


class MpcInfoIndex:
    """Indices of ``PathMpc.mpc_info`` (from ``INFO_COLUMNS``)."""

    SOLVE_TIME_S = INFO_COLUMNS.index("mpc_solve_time_s")
    STEP_TIME_S = INFO_COLUMNS.index("mpc_step_time_s")
    STATUS = INFO_COLUMNS.index("mpc_status")
    FALLBACKS = INFO_COLUMNS.index("mpc_fallbacks")
    V_MAX_USED = INFO_COLUMNS.index("v_max_cmd")
    A_MAX_USED = INFO_COLUMNS.index("a_max_cmd")
    LATERAL_ERROR_M = INFO_COLUMNS.index("lateral_error_m")
    HEADING_ERROR_RAD = INFO_COLUMNS.index("heading_error_rad")
    SOLVER_OWN_TIME_S = INFO_COLUMNS.index("mpc_solver_own_time_s")
    SIZE = len(INFO_COLUMNS)
