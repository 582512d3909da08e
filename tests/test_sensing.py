"""IMU and slope-torque estimator alone (FixValue inputs, discrete updates)."""

import math

import numpy as np
import pytest

from conftest import flat
from drake_gh.estimation.slope_torque import SlopeTorqueEstimator
from drake_gh.plant.imu import Imu
from drake_gh.plant.layout import GroundIndex
from drake_gh.constants import G
from drake_gh.plant.vehicle import vehicle_params
from drake_gh.scenario import EstimatorConfig, ImuConfig, scenario_from_raw
from drake_gh.simulate import run_scenario
from drake_gh.terrain.ground import build_ground


def update(system, ctx):
    values = system.AllocateDiscreteVariables()
    system.CalcForcedDiscreteVariableUpdate(ctx, values)
    return values.get_vector(0).CopyToVector()


def ground_vector(pitch=0.0, roll=0.0, soil=2):
    g = np.zeros(GroundIndex.SIZE)
    g[GroundIndex.PITCH], g[GroundIndex.ROLL], g[GroundIndex.SOIL] = pitch, roll, soil
    return g


def test_imu_adds_bias_and_seeded_noise():
    cfg = ImuConfig(period_s=0.005, pitch_noise_std_rad=0.01, pitch_bias_rad=0.002)
    a, b, c = Imu(cfg, 3, 1.0), Imu(cfg, 3, 1.0), Imu(cfg, 4, 1.0)
    out = []
    for imu in (a, b, c):
        ctx = imu.CreateDefaultContext()
        imu.GetInputPort("ground").FixValue(ctx, ground_vector(0.05, -0.01))
        samples = []
        for k in range(400):
            ctx.SetTime(k * 0.005)
            samples.append(update(imu, ctx))
        out.append(np.array(samples))
    np.testing.assert_array_equal(out[0], out[1])              # same seed, same numbers
    assert not np.allclose(out[0], out[2])                      # another seed, other noise
    pitch = out[0][:, 0]
    assert pitch.mean() == pytest.approx(0.052, abs=3 * 0.01 / 20)   # bias, 3 sigma of the mean
    assert pitch.std() == pytest.approx(0.01, rel=0.15)
    np.testing.assert_allclose(out[0][:, 1], -0.01)             # roll: no noise configured


def test_imu_samples_at_its_period_in_a_run():
    res = run_scenario(flat(**{"terrain.elevation": {"kind": "ramp", "grade_pct": 4.0,
                                                     "uphill_heading_deg": 0.0}},
                            duration=0.1))
    np.testing.assert_allclose(res.log["pitch_imu"], math.atan(0.04), atol=1e-12)


def make_estimator(payload=0.0, **cfg):
    sc_g = scenario_from_raw({"robot": {"payload_kg": payload}}, "t.yaml")  # paper soils
    ground = build_ground(sc_g)
    return SlopeTorqueEstimator(EstimatorConfig(**cfg), vehicle_params(sc_g.robot),
                                ground.soils)


def run_estimator(est, pitch, soil, w, speed, w_ref=None):
    ctx = est.CreateDefaultContext()
    est.GetInputPort("tilt").FixValue(ctx, [pitch, 0.0])
    est.GetInputPort("w").FixValue(ctx, w)
    est.GetInputPort("ground").FixValue(ctx, ground_vector(pitch, 0.0, soil))
    est.GetInputPort("state").FixValue(ctx, [0, 0, 0, speed, 0, 0])
    if w_ref is not None:
        est.GetInputPort("w_ref").FixValue(ctx, w_ref)
    return update(est, ctx)


def test_slope_torque_by_hand():
    est = make_estimator(payload=70.0)
    m_pw = (82.0 + 70.0) / 4                     # 38 kg
    pitch = math.atan(0.05)
    # concrete: mu 0.8, C_rr 0.01, C_D 0.75; left side wheels 2 and 3 rad/s
    f = m_pw * G * math.sin(pitch) + 0.01 * m_pw * G * math.cos(pitch)
    tau = run_estimator(est, pitch, 2, [2.0, 4.0, 3.0, 4.0], 0.5)
    np.testing.assert_allclose(tau, [f * 0.16 + 0.75 * 2.5, f * 0.16 + 0.75 * 4.0], rtol=1e-12)


def test_slope_force_is_clamped_at_the_friction_limit_and_gated_at_rest():
    est = make_estimator()
    m_pw = 82.0 / 4
    steep = math.atan(0.6)                       # F_g far above mu m g on gravel
    tau = run_estimator(est, steep, 1, [1.0] * 4, 0.3)
    np.testing.assert_allclose(tau, 0.2 * m_pw * G * 0.16 + 1.25 * 1.0, rtol=1e-12)
    tau = run_estimator(est, -steep, 1, [1.0] * 4, 0.3)
    np.testing.assert_allclose(tau, -0.2 * m_pw * G * 0.16 + 1.25 * 1.0, rtol=1e-12)
    np.testing.assert_array_equal(run_estimator(est, 0.05, 2, [1.0] * 4, 0.005), [0.0, 0.0])


def test_reference_speed_option():
    est = make_estimator(speed_source="reference")
    tau = run_estimator(est, 0.0, 3, [9.0] * 4, 0.5, w_ref=[2.0, 1.0])
    base = 0.05 * (82.0 / 4) * G * 0.16         # compact sand C_rr 0.05 on flat ground
    np.testing.assert_allclose(tau, [base + 1.0 * 2.0, base + 1.0 * 1.0], rtol=1e-12)
