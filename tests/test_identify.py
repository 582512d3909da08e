"""SPEC section 7 identification against closed forms of the plant (SPEC section 2):
steady gain K = 1/(C_D + 0.1 M R^2/4) and time constant (Iyy + M R^2/4)/(C_D + 0.1 M R^2/4)
per wheel; on a grade the estimator's tau_slope = m_pw g R (sin phi + C_rr cos phi) + C_D w
moves with the speed too, so d w / d tau_slope = -K/(1 - C_D K) = -1/(0.1 M R^2/4)."""

import math
from pathlib import Path

import pytest

from drake_gh.cli import main
from drake_gh.control.feedforward import load_gain_schedule
from drake_gh.experiments.identify import (IdentificationConfig, gain_schedule_yaml, identify,
                                           motor_model, slope_gain)
from drake_gh.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
R, IYY = 0.16, 0.5 * 3.0 * 0.16 ** 2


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
    res = identify(base, cfg)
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
               "--payloads", "0", "--grades", "-2", "2", "--quiet",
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
