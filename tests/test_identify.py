"""SPEC section 7 identification against closed forms of the plant (SPEC section 2).

Paper recipe: steady gain K = 1/(C_D + 0.1 M R^2/4) and time constant
(Iyy + M R^2/4)/(C_D + 0.1 M R^2/4) per wheel; on a grade the estimator's
tau_slope = m_pw g R (sin phi + C_rr cos phi) + C_D w moves with the speed too, so
d w / d tau_slope = -K/(1 - C_D K) = -1/(0.1 M R^2/4).

Static recipe: at a held speed u = R m_pw g sin phi + C_D w + T_rr + 0.1 R m_pw v and
tau_slope = R clamp(m_pw g (sin phi + C_rr cos phi), +-mu m_pw g) + C_D w, so
K_ff = d u / d tau_slope is the least-squares slope of sin phi against
clamp(sin phi + C_rr cos phi, +-mu) over the grades (computed here on its own)."""

import math
from pathlib import Path

import numpy as np
import pytest

from drake_gh.cli import main
from drake_gh.control.feedforward import load_gain_schedule
from drake_gh.experiments.identify import (IdentificationConfig, closed_form_k_ff,
                                           gain_schedule_yaml, hold_point, identify, motor_model,
                                           slope_gain, static_gain)
from drake_gh.scenario import load_scenario
from drake_gh.simulate import run_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
R, IYY, G = 0.16, 0.5 * 3.0 * 0.16 ** 2, 9.81


def _base():
    return load_scenario(SCENARIOS / "test2_sectors.yaml", [])


def _soil(base, name):
    return next(s for s in list(base.terrain.soils) + [base.terrain.default_soil] if s.name == name)


@pytest.mark.parametrize("payload", [0.0, 70.0])
def test_motor_model_is_the_closed_form(payload):
    base = _base()
    m_total = 82.0 + payload
    d = 0.1 * m_total * R * R / 4
    c_d = 0.75  # concrete
    res = motor_model(base, _soil(base, "concrete"), payload, IdentificationConfig())
    assert res["K_m"] == pytest.approx(1.0 / (c_d + d), rel=2e-3)  # 1.2461, 1.1802
    assert res["tau_m_s"] == pytest.approx((IYY + m_total * R * R / 4) / (c_d + d), abs=0.015)


@pytest.mark.parametrize("soil", ["concrete", "gravel_sand"])
def test_slope_gain_is_the_chassis_damping_alone(soil):
    base = _base()
    cfg = IdentificationConfig(grades_pct=[-2.0, 2.0], settle_s=10.0)
    res = slope_gain(base, _soil(base, soil), 0.0, cfg)
    d = 0.1 * 82.0 * R * R / 4
    assert res["K_s"] == pytest.approx(-1.0 / d, rel=0.01)          # -19.05 on every soil
    # The steady speed drops uphill by K m_p g R (sin 2 % - sin -2 %).
    c_d = {"concrete": 0.75, "gravel_sand": 1.25}[soil]
    w = [p["w_ss_radps"] for p in res["points"]]
    drop = (1 / (c_d + d)) * 20.5 * 9.81 * R * 2 * math.sin(math.atan(0.02))
    assert w[0] - w[1] == pytest.approx(drop, rel=0.02)


def test_identify_writes_a_gain_schedule_that_loads(tmp_path):
    base = _base()
    base.terrain.soils = [s for s in base.terrain.soils if s.name == "concrete"]
    base.terrain.sectors = []
    cfg = IdentificationConfig(payloads_kg=[0.0, 70.0], grades_pct=[-2.0, 2.0], settle_s=15.0)
    res = identify(base, cfg, recipe="paper")
    path = tmp_path / "gains.yaml"
    path.write_text(gain_schedule_yaml(res, "test"))
    gs = load_gain_schedule(path)
    k = {(r["soil"], r["payload_kg"]): r["K_ff"] for r in res["gains"]}
    # K_ff = -K_s / K_m = (C_D + d) / d with d the chassis damping term of the payload.
    for p in (0.0, 70.0):
        d = 0.1 * (82.0 + p) * R * R / 4
        assert k[2, p] == pytest.approx((0.75 + d) / d, rel=0.01)
        assert gs.gain(2, p) == pytest.approx(k[2, p], abs=1e-4)
    assert gs.gain(2, 35.0) == pytest.approx(0.5 * (k[2, 0.0] + k[2, 70.0]), abs=1e-4)
    assert gs.default_k_ff == pytest.approx(k[0, 0.0], abs=1e-4)


def test_identify_command_line(tmp_path, capsys):
    out = tmp_path / "ident"
    rc = main(["identify", str(SCENARIOS / "test1_concrete.yaml"), "--out", str(out),
               "--payloads", "0", "--grades", "-2", "2", "--quiet", "--recipe", "paper",
               "--set", "terrain.soils=[{id: 2, name: concrete, mu: 0.8, c_rr: 0.01, "
                        "c_d_nms_per_rad: 0.75}]", "--set", "terrain.sectors=[]"])
    assert rc == 0
    assert {f.name for f in out.iterdir()} == {"identification.json", "table.md", "gains.yaml",
                                               "identification.png"}
    assert load_gain_schedule(out / "gains.yaml").name == "identified"
    capsys.readouterr()
    bad = main(["identify", "--out", str(tmp_path / "bad"), "--set", "robot.payload_kg=90"])
    assert bad == 2 and not (tmp_path / "bad").exists()
    assert "robot.payload_kg: must be in [0, 75], got 90" in capsys.readouterr().err
    bad = main(["identify", "--out", str(tmp_path / "bad"), "--grades", "2"])
    err = capsys.readouterr().err.strip()
    assert bad == 2 and not (tmp_path / "bad").exists()
    assert err == "drake-gh identify: --grades: needs at least two different grades, got [2.0]"


def test_a_torque_that_cannot_climb_is_reported(tmp_path, capsys):
    base = _base()
    cfg = IdentificationConfig(payloads_kg=[70.0], grades_pct=[-4.0, 4.0], torque_nm=0.5,
                               settle_s=10.0)
    with pytest.raises(RuntimeError, match="does not drive up the grade at 0.5 N m"):
        slope_gain(base, _soil(base, "gravel_sand"), 70.0, cfg)


# --------------------------------------------------------------------------
# Static recipe
# --------------------------------------------------------------------------

def _expected_static(grades_pct, soil, payload, v):
    """u and tau_slope per wheel at the held speed, from the plant's torque
    balance and the estimator's formula (SPEC sections 2 and 4)."""
    m = (82.0 + payload) / 4
    w = v / R
    phi = np.arctan(np.asarray(grades_pct, float) / 100)
    t_rr = soil.c_rr * m * G * R * math.tanh(100 * w)
    u = soil.c_d_nms_per_rad * w + t_rr + R * (m * G * np.sin(phi) + 0.1 * m * v)
    f = np.clip(m * G * (np.sin(phi) + soil.c_rr * np.cos(phi)), -soil.mu * m * G, soil.mu * m * G)
    tau_slope = R * f + soil.c_d_nms_per_rad * w
    return u, tau_slope, float(np.polyfit(tau_slope, u, 1)[0])


@pytest.fixture(scope="module")
def static_run():
    """The static recipe on Test 2's soils (its table and its default soil), both
    payloads, on grades off-centre so that the closed form departs from 1 by
    about C_rr tan(phi)."""
    base = _base()
    cfg = IdentificationConfig(payloads_kg=[0.0, 70.0], grades_pct=[-2.0, 3.0, 6.0], hold_s=16.0)
    return base, cfg, identify(base, cfg)


def test_static_gain_is_the_closed_form(static_run):
    base, cfg, res = static_run
    assert res["recipe"] == "static"
    soils = {s.id: s for s in list(base.terrain.soils) + [base.terrain.default_soil]}
    assert {(r["soil"], r["payload_kg"]) for r in res["gains"]} == \
        {(s, p) for s in soils for p in (0.0, 70.0)}
    for r in res["gains"]:
        soil = soils[r["soil"]]
        u, ts, k = _expected_static(cfg.grades_pct, soil, r["payload_kg"], cfg.speed_mps)
        assert r["K_ff"] == pytest.approx(k, rel=1e-5), (soil.name, r["payload_kg"])  # 1.5e-6
        assert r["K_ff_closed_form"] == pytest.approx(k, rel=1e-9)
        # The steady torque and estimate themselves, per side, to 1e-3 N m.
        for p, u_i, ts_i in zip(r["points"], u, ts):
            for side in ("l", "r"):
                assert p[f"u_{side}_nm"] == pytest.approx(u_i, abs=1e-3)
                assert p[f"tau_slope_{side}_nm"] == pytest.approx(ts_i, abs=1e-3)
    k = {(r["soil"], r["payload_kg"]): r["K_ff"] for r in res["gains"]}
    # ~1 on every soil, the same at both payloads; gravel sand's C_rr 0.1 puts it
    # 0.18 % above 1 on these grades, well beyond the identification's error.
    assert k[1, 0.0] == pytest.approx(1.001845, abs=2e-5)
    assert k[0, 0.0] == pytest.approx(1.0, abs=2e-5)          # C_rr 0: exactly 1
    for s in soils:
        assert k[s, 0.0] == pytest.approx(k[s, 70.0], abs=2e-5)


def test_static_gain_rises_where_the_estimate_is_clamped():
    base = _base()
    cfg = IdentificationConfig(grades_pct=[4.0, 8.0, 12.0], hold_s=16.0)
    gravel = _soil(base, "gravel_sand")     # mu 0.2, C_rr 0.1: F_slope clamped above ~10 %
    res = static_gain(base, gravel, 70.0, cfg)
    _, ts, k = _expected_static(cfg.grades_pct, gravel, 70.0, cfg.speed_mps)
    assert k == pytest.approx(1.2755, abs=1e-4)
    assert res["K_ff"] == pytest.approx(k, rel=1e-4)
    assert res["K_ff_closed_form"] == pytest.approx(k, rel=1e-9)


def test_closed_form_edges():
    assert closed_form_k_ff([-4, 4], 0.1, 0.2, 0.5, 0.01) == pytest.approx(1.0, abs=1e-12)
    assert closed_form_k_ff([3.9, 4.1], 0.1, 0.2, 0.5, 0.01) == \
        pytest.approx(1 / (1 - 0.1 * 0.04), rel=1e-4)              # cos / (cos - C_rr sin)
    assert math.isnan(closed_form_k_ff([-4, 4], 0.1, 0.2, 0.005, 0.01))   # below the gate
    assert math.isnan(closed_form_k_ff([12, 15], 0.1, 0.2, 0.5, 0.01))    # both clamped


def test_a_speed_that_is_not_held_is_reported():
    base = _base()
    cfg = IdentificationConfig(grades_pct=[25.0], hold_s=8.0)       # gravel slips at ~20 %
    with pytest.raises(RuntimeError, match="not held|not settled"):
        hold_point(base, _soil(base, "gravel_sand"), 0.0, 25.0, cfg)


def test_static_gains_file_cuts_the_tracking_error(static_run, tmp_path):
    """Test 2 shortened to its compact-sand slopes: the identified static gains
    cut SAE_n against the filtered reference by most of it."""
    _, _, res = static_run
    path = tmp_path / "gains.yaml"
    path.write_text(gain_schedule_yaml(res, "test"))
    k = {(r["soil"], r["payload_kg"]): r["K_ff"] for r in res["gains"]}
    assert load_gain_schedule(path).gain(3, 35.0) == \
        pytest.approx(0.5 * (k[3, 0.0] + k[3, 70.0]), abs=1e-9)
    sae = {}
    for ff in ("off", "on"):
        sets = ["duration_s=12", "control.feedforward.enabled=" + ("true" if ff == "on" else "false"),
                f"control.feedforward.gains_file={path}"]
        sae[ff] = run_scenario(load_scenario(SCENARIOS / "test2_sectors.yaml", sets)
                               ).metrics["tracking"]["SAE_n_filtered_ref"]
    assert sae["on"] < 0.25 * sae["off"], sae                  # measured: 0.058 -> 0.0093


def test_static_command_line(tmp_path, capsys):
    out = tmp_path / "static"
    rc = main(["identify", str(SCENARIOS / "test1_concrete.yaml"), "--out", str(out),
               "--payloads", "0", "--grades", "-2", "2", "--quiet", "--speed", "0.3",
               "--set", "terrain.soils=[{id: 2, name: concrete, mu: 0.8, c_rr: 0.01, "
                        "c_d_nms_per_rad: 0.75}]", "--set", "terrain.sectors=[]"])
    assert rc == 0
    table = capsys.readouterr().out
    assert "K_ff = du/dτ_slope" in table and "closed form" in table
    gs = load_gain_schedule(out / "gains.yaml")
    assert gs.gain(2, 0.0) == pytest.approx(1.0, abs=1e-4)
    assert "static recipe" in (out / "gains.yaml").read_text()
    for argv, err in [(["--recipe", "bogus"],
                       "drake-gh identify: --recipe: must be one of static, paper, both, "
                       "got 'bogus'"),
                      (["--speed", "0"],
                       "drake-gh identify: --speed: must be above the estimator's speed gate "
                       "(0.01 m/s, estimator.min_speed_mps), got 0")]:
        rc = main(["identify", "--out", str(tmp_path / "bad"), *argv])
        assert rc == 2 and not (tmp_path / "bad").exists()
        assert capsys.readouterr().err.strip() == err
