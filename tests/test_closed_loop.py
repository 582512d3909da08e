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
