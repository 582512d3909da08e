"""The wired closed loop: MVSim's inner-loop step, the seed's Test 2 end to
end, and what the feedforward does."""

import numpy as np
import pytest

from conftest import flat
from drake_gh.scenario import load_scenario
from drake_gh.simulate import run_scenario

from pathlib import Path

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def test_mvsim_inner_loop_step_response():
    """MVSim's own twist_pid settings: error in m/s, no reference filter,
    K_P 70, K_I 40, +-25 N m; 0 -> 0.5 m/s on flat concrete rises without
    overshoot and settles within +-0.01 m/s in about 1.4 s (SPEC section 5)."""
    sc = flat(duration=4.5, **{
        "command": {"mode": "twist_profile", "profile": {"kind": "step", "t_step_s": 0.5,
                                                         "v_mps": 0.5}},
        "control": {"pi": {"error_unit": "m_per_s", "ref_filter_tau_s": 0.0}}})
    log = run_scenario(sc).log
    t = log["t"]
    v = 0.5 * (log["w_side_l"] + log["w_side_r"]) * 0.16
    assert v.max() <= 0.5 + 1e-3                                   # no overshoot
    outside = np.nonzero(np.abs(v - 0.5) > 0.01)[0]
    settle = t[outside[-1]] - 0.5
    assert settle == pytest.approx(1.4, rel=0.2)
    assert log["tau_l"].max() == pytest.approx(25.0)               # torque-limited rise


@pytest.fixture(scope="module")
def test2_runs():
    runs = {}
    for payload in (0.0, 70.0):
        for ff in ("off", "on", "ideal"):
            sets = [f"robot.payload_kg={payload}", "duration_s=24"]
            if ff != "off":
                sets.append("control.feedforward.enabled=true")
            if ff == "ideal":
                sets.append("control.feedforward.uniform_k_ff=1.0")
            runs[payload, ff] = run_scenario(load_scenario(SCENARIOS / "test2_sectors.yaml", sets))
    return runs


@pytest.mark.parametrize("payload", [0.0, 70.0])
@pytest.mark.parametrize("ff", ["off", "on"])
def test_test2_runs_end_to_end(test2_runs, payload, ff):
    res = test2_runs[payload, ff]
    m = res.metrics
    # drives up the aisle, crossing compact sand -> concrete -> gravel sand
    assert [c["to"] for c in m["sector_crossings"]] == [2, 1]
    assert m["final_pose"]["y_m"] > 15.0
    assert m["mpc"]["fallbacks"] == 0
    assert m["mpc"]["lateral_error_max_m"] < 0.05
    for k in ("SAE_l", "SAE_r", "SCI_l", "SCI_r", "SAE_n", "SCI_n", "J"):
        assert np.isfinite(m["tracking"][k]) and m["tracking"][k] > 0
    assert np.all(np.abs(res.log["tau_l"]) <= 25.0 + 1e-9)


@pytest.mark.parametrize("payload", [0.0, 70.0])
def test_ideal_static_feedforward_lowers_sae(test2_runs, payload):
    """K_ff = 1 adds the estimated load torque at the plant input: the PI has
    less to do, so the speed error drops (for both payloads)."""
    off = test2_runs[payload, "off"].metrics["tracking"]
    ideal = test2_runs[payload, "ideal"].metrics["tracking"]
    assert ideal["SAE_n"] < off["SAE_n"]
    assert 0.5 * (ideal["SAE_l"] + ideal["SAE_r"]) < 0.5 * (off["SAE_l"] + off["SAE_r"])


@pytest.mark.parametrize("payload", [0.0, 70.0])
def test_paper_feedforward_changes_sae_measurably(test2_runs, payload):
    off = test2_runs[payload, "off"].metrics["tracking"]["SAE_n"]
    on = test2_runs[payload, "on"].metrics["tracking"]["SAE_n"]
    change = (off - on) / off
    print(f"payload {payload:g} kg: SAE_n off {off:.4f}, paper K_ff {on:.4f}: "
          f"improvement {100 * change:+.2f} %")
    assert on != off and np.isfinite(change)


def test_constraints_scenario_finds_peaks_then_scales_the_limits():
    """Offline mode without a table: a first run without limits gives the
    peak |F_lon| per sector; beta = min(1, 0.9 mu m_pw g / peak) is applied
    per sector and written back into the resolved scenario (the paper's
    constraint test: constraints.yaml without the traction limit)."""
    sc = load_scenario(SCENARIOS / "constraints.yaml", [
        "duration_s=26", "control.traction.enabled=false", "control.limits.yaw_channel=false"])
    res = run_scenario(sc)
    peaks = {p.soil: p.f_long_max_n for p in res.scenario.control.limits.peaks}
    assert set(peaks) >= {1, 2, 3}
    m_pw = 82.0 / 4
    mu = {1: 0.2, 2: 0.8, 3: 0.5}
    log = res.log
    for s, beta in res.metrics["limits"]["beta_per_sector"].items():
        s = int(s)
        if s in mu:
            expected = min(1.0, 0.9 * mu[s] * m_pw * 9.81 / peaks[s])
            assert beta == pytest.approx(expected, rel=1e-6)
    # The MPC uses the limits the previous period computed.
    on_gravel = np.nonzero((log["soil"] == 1) & (log["t"] > 0.5))[0]
    assert len(on_gravel) > 100
    prev = on_gravel - 1
    assert np.allclose(log["v_max_cmd"][on_gravel], 0.75 * log["beta"][prev])
    assert np.allclose(log["a_max_cmd"][on_gravel], 2.0 * log["beta"][prev])
    assert log["beta"][on_gravel[5:]].max() < 1.0   # after the estimator and limits sample


@pytest.mark.parametrize("traction", [False, True])
def test_serpentine_row_end_u_turn_on_the_full_plant(traction):
    """The shipped serpentine scenario, shortened to the last 4.6 m of aisle 2, the
    north U-turn (radius 2 m, on the default soil, at 0.3 m/s) and 4.6 m down aisle 3;
    with the traction limit on too (lifted in the turn, in force in the aisles)."""
    sc = load_scenario(SCENARIOS / "serpentine.yaml", [
        "initial_pose.y_m=17.0", "command.path.length_m=4.6", "command.path.n_aisles=2",
        "duration_s=45", f"control.traction.enabled={str(traction).lower()}"])
    res = run_scenario(sc)
    m, log = res.metrics, res.log
    assert m["mpc"]["fallbacks"] == 0
    # Path: 4.6 + pi * 2 + 4.6 = 15.48 m; the robot drives the arc a little wide
    # (the skid-steer slips sideways in the turn, which the unicycle model of the
    # MPC does not know), so a little more, but not a detour.
    path_m = 4.6 + 2 * np.pi + 4.6
    assert path_m <= m["distance_m"] <= 1.05 * path_m
    # On the arc (beyond the row ends, y > 21.6): within 0.2 m of its 2 m radius
    # about the centre (12.1, 21.6), at the turn speed.
    arc = log["y"] > 21.7
    r = np.hypot(log["x"][arc] - 12.1, log["y"][arc] - 21.6)
    assert np.abs(r - 2.0).max() < 0.2
    assert np.median(log["v_ref_cmd"][arc]) == pytest.approx(0.3, abs=0.02)
    # Ends at the end of the path, (14.1, 17.0) heading -y, at rest.
    assert m["final_pose"]["x_m"] == pytest.approx(14.1, abs=0.03)
    assert m["final_pose"]["y_m"] == pytest.approx(17.0, abs=0.05)
    assert m["final_pose"]["heading_deg"] == pytest.approx(-90.0, abs=2.0)
    assert abs(log["vx"][-1]) < 0.01
    # Reached the turn's apex, y = 21.6 + 2.
    assert log["y"].max() == pytest.approx(23.6, abs=0.35)
    # Back on the centre line of aisle 3 in the crop rows (y < 21.2).
    back = (log["x"] > 13.0) & (log["y"] < 20.0)
    assert np.abs(log["x"][back] - 14.1).max() < 0.1
    assert np.all(np.abs(log["tau_l"]) <= 25.0 + 1e-9)
    if traction:
        # In the crop rows (gravel, y 15.0-21.6) the window holds: no slip there.
        rows = (log["y"] < 21.0) & (log["soil"] == 1)
        slip = np.vstack([log[f"slip_{n}"] for n in ("lf", "rf", "lr", "rr")])
        assert rows.sum() > 100 and slip[:, rows].max() == 0.0
