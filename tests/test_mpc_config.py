"""The MPC's config check: every bound names its full dotted key."""

import dataclasses
import subprocess
import sys
from pathlib import Path

import pytest

from drake_gh.control.mpc import INFO_COLUMNS, SOLVERS, MpcConfig, MpcInfoIndex, PathMpc
from drake_gh.schema import ConfigError

ROOT = Path(__file__).resolve().parents[1]

BAD = [
    (dict(period_s=0), "period_s", "must be in (0, 1], got 0"),
    (dict(period_s=2.0), "period_s", "must be in (0, 1], got 2"),
    (dict(period_s=float("nan")), "period_s", "must be a finite number, got nan"),
    (dict(horizon=0), "horizon", "must be in [1, 200], got 0"),
    (dict(horizon=100000), "horizon", "must be in [1, 200], got 100000"),
    (dict(horizon=2.5), "horizon", "must be an integer, got 2.5"),
    (dict(horizon=True), "horizon", "must be an integer, got True"),
    (dict(q_diag=[50.0, 50.0]), "q_diag", "must be 3 values, got 2"),
    (dict(q_diag=[50.0, -1.0, 50.0]), "q_diag[1]", "must be >= 0, got -1"),
    (dict(q_diag=[50.0, 50.0, float("inf")]), "q_diag[2]", "must be a finite number, got inf"),
    (dict(r_diag=[0.5, 1.0, 1.0]), "r_diag", "must be 2 values, got 3"),
    (dict(r_diag=[0.5, 0.0]), "r_diag[1]", "must be > 0, got 0"),
    (dict(v_max_mps=-0.5), "v_max_mps", "must be > 0, got -0.5"),
    (dict(a_max_mps2=0.0), "a_max_mps2", "must be > 0, got 0"),
    (dict(omega_max_radps=float("inf")), "omega_max_radps", "must be a finite number, got inf"),
    (dict(domega_max_radps2=0.0), "domega_max_radps2", "must be > 0, got 0"),
    (dict(row_clearance_m=-0.1), "row_clearance_m", "must be >= 0, got -0.1"),
    (dict(solver="mosek"), "solver", "must be one of osqp, clarabel, got 'mosek'"),
    (dict(terminal_cost="dare"), "terminal_cost", "must be one of lqr, none, got 'dare'"),
    (dict(terminal_speed_step_mps=0.0), "terminal_speed_step_mps", "must be > 0, got 0"),
    (dict(terminal_min_speed_mps=-0.05), "terminal_min_speed_mps", "must be >= 0, got -0.05"),
    (dict(clearance_lookahead_s=[0.05 * (i + 1) for i in range(21)]), "clearance_lookahead_s",
     "must be at most 20 times, got 21"),
    (dict(clearance_lookahead_s=[0.0, 0.5]), "clearance_lookahead_s[0]", "must be in (0, 10], got 0"),
    (dict(clearance_lookahead_s=[0.5, 60.0]), "clearance_lookahead_s[1]",
     "must be in (0, 10], got 60"),
    (dict(clearance_lookahead_s=[0.5, 0.25]), "clearance_lookahead_s[1]",
     "times must increase, got 0.25 after 0.5"),
    (dict(clearance_steps=[0]), "clearance_steps[0]", "must be in [1, 5], got 0"),
    (dict(clearance_steps=[3, 6]), "clearance_steps[1]", "must be in [1, 5], got 6"),
    (dict(horizon=8, clearance_steps=[4, 9]), "clearance_steps[1]", "must be in [1, 8], got 9"),
    (dict(clearance_steps=[4, 2]), "clearance_steps[1]", "steps must increase, got 2 after 4"),
    (dict(clearance_steps=[1.5]), "clearance_steps[0]", "must be an integer, got 1.5"),
    (dict(clearance_screen_m=0.0), "clearance_screen_m", "must be > 0, got 0"),
    (dict(eps_abs=0.0), "eps_abs", "must be > 0, got 0"),
    (dict(eps_rel=-1e-5), "eps_rel", "must be > 0, got -1e-05"),
    (dict(osqp_rho=0.0), "osqp_rho", "must be > 0, got 0"),
    (dict(osqp_scaling=-1), "osqp_scaling", "must be in [0, 100], got -1"),
    (dict(osqp_scaling=1000), "osqp_scaling", "must be in [0, 100], got 1000"),
    (dict(osqp_check_termination=0), "osqp_check_termination", "must be in [1, 10000], got 0"),
    (dict(osqp_max_iter=0), "osqp_max_iter", "must be in [1, 10000], got 0"),
    (dict(osqp_max_iter=10 ** 7), "osqp_max_iter", "must be in [1, 10000], got 10000000"),
    (dict(rescue_hold_steps=-1), "rescue_hold_steps", "must be in [0, 100000], got -1"),
    (dict(rescue_hold_steps=10 ** 9), "rescue_hold_steps", "must be in [0, 100000], got 1000000000"),
    (dict(projection_window_m=0.0), "projection_window_m", "must be > 0, got 0"),
]


@pytest.mark.parametrize("fields, name, message", BAD)
def test_each_bound_names_its_full_key(fields, name, message):
    with pytest.raises(ConfigError) as err:
        MpcConfig(**fields).check("control.mpc")
    assert err.value.key == f"control.mpc.{name}"
    assert err.value.message == message
    # Under another path, the same field.
    with pytest.raises(ConfigError) as err:
        MpcConfig(**fields).check("mpc")
    assert err.value.key == f"mpc.{name}"


def test_every_field_has_a_bad_value_above():
    checked = {name.split("[")[0] for _, name, _ in BAD}
    unchecked = {"warm_start", "rescue_with_clarabel"}  # booleans: the YAML schema types them
    assert checked | unchecked == {f.name for f in dataclasses.fields(MpcConfig)}


def test_the_defaults_and_the_limits_pass():
    MpcConfig().check()
    MpcConfig(horizon=200, clearance_steps=[1, 200], clearance_lookahead_s=[10.0],
              osqp_max_iter=10000, osqp_check_termination=10000, osqp_scaling=100,
              rescue_hold_steps=0, row_clearance_m=0.0, terminal_min_speed_mps=0.0,
              q_diag=[0.0, 0.0, 0.0], period_s=1.0).check()
    assert SOLVERS == ("osqp", "clarabel")


def test_the_checked_copy_is_normalised_and_independent():
    cfg = MpcConfig(horizon=4.0, clearance_steps=[2.0, 4], clearance_lookahead_s=[1, 2])
    out = MpcConfig.checked_copy(cfg)
    assert out is not cfg and out.horizon == 4 and type(out.horizon) is int
    assert out.clearance_steps == [2, 4] and all(type(k) is int for k in out.clearance_steps)
    assert all(type(t) is float for t in out.clearance_lookahead_s)
    out.q_diag[0] = 1.0
    assert cfg.q_diag[0] == 50.0
    with pytest.raises(ConfigError) as err:
        MpcConfig.checked_copy(MpcConfig(horizon=100000))
    assert err.value.key == "control.mpc.horizon"


def test_info_columns_are_the_logs_and_the_index():
    # The MPC columns of log.csv as the README's "Outputs" lists them.
    documented = ("mpc_solve_time_s", "mpc_step_time_s", "mpc_status", "mpc_fallbacks",
                  "v_max_cmd", "a_max_cmd", "lateral_error_m", "heading_error_rad",
                  "mpc_solver_own_time_s")
    assert PathMpc.info_columns == INFO_COLUMNS == documented
    assert all(isinstance(c, str) for c in PathMpc.info_columns)
    assert MpcInfoIndex.SIZE == len(INFO_COLUMNS) == 9
    assert [MpcInfoIndex.SOLVE_TIME_S, MpcInfoIndex.STEP_TIME_S, MpcInfoIndex.STATUS,
            MpcInfoIndex.FALLBACKS, MpcInfoIndex.V_MAX_USED, MpcInfoIndex.A_MAX_USED,
            MpcInfoIndex.LATERAL_ERROR_M, MpcInfoIndex.HEADING_ERROR_RAD,
            MpcInfoIndex.SOLVER_OWN_TIME_S] == list(range(9))


def test_cli_refuses_a_horizon_that_would_exhaust_memory(tmp_path):
    out = tmp_path / "out"
    scenario = ROOT / "scenarios" / "test2_sectors.yaml"
    r = subprocess.run([sys.executable, "-m", "drake_gh", "run", str(scenario), "--out", str(out),
                        "--set", "control.mpc.horizon=100000"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 2
    err = r.stderr.strip()
    assert err.count("\n") == 0 and "Traceback" not in err
    assert str(scenario) in err
    assert err.endswith("control.mpc.horizon: must be in [1, 200], got 100000")
    assert not out.exists()
