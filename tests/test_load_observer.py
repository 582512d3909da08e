"""The load observer: alone on its nominal model, in the full plant against
the hand formula of the steady load, in closed loop (discrete poles, Test 1
and 2), and off the gain table's cases (payload, grade, soil)."""

import math
from pathlib import Path

import numpy as np
import pytest

from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LinearSystem, MatrixGain

from conftest import CONCRETE, flat
from drake_gh.constants import G
from drake_gh.control.feedforward import FeedforwardConfig
from drake_gh.control.load_observer import (
    LoadObserver, WheelModel, closed_loop_eigenvalues, nominal_inertia,
    nominal_vehicle, observer_gains)
from drake_gh.control.pi import PiConfig, SpeedPi
from drake_gh.closed_loop import build_closed_loop
from drake_gh.plant.vehicle import RobotConfig, vehicle_params
from drake_gh.scenario import ScenarioError, load_scenario
from drake_gh.simulate import run_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
H = 0.001
OBSERVER = ["control.feedforward.enabled=true", "control.feedforward.source=load_observer"]


def test_nominal_inertia_is_the_wheel_and_its_share_of_the_robot_without_payload():
    v = nominal_vehicle(RobotConfig(payload_kg=70.0), 0.0)
    assert nominal_inertia(v) == pytest.approx(0.0384 + 20.5 * 0.16 ** 2)
    assert nominal_inertia(nominal_vehicle(RobotConfig(), 70.0)) == pytest.approx(
        0.0384 + 38.0 * 0.16 ** 2)


def test_recovers_a_constant_load_on_its_nominal_model():
    """The nominal model stepped by hand (w[k+1] = w + h (tau - d)/J_n), the
    observer fed through fixed inputs: its estimate follows the double-pole
    step 1 - (1 + k (1 - p)/p) p^k exactly, 95 % at 4.74 / w_o."""
    bw, j = 50.0, 0.5632
    obs = LoadObserver(bw, H, j)
    ctx = obs.CreateDefaultContext()
    tau, load = np.array([6.0, -2.0]), np.array([4.0, -3.0])
    w = np.zeros(2)
    p = math.exp(-bw * H)
    est = []
    for k in range(400):
        obs.GetInputPort("tau").FixValue(ctx, tau)
        obs.GetInputPort("w").FixValue(ctx, [w[0], w[1], w[0], w[1]])
        est.append(obs.GetOutputPort("tau_load").Eval(ctx).copy())
        expected = load * (1 - p ** k * (1 + k * (1 - p) / p))
        np.testing.assert_allclose(est[-1], expected, atol=1e-9)
        ctx.SetDiscreteState(obs.EvalUniquePeriodicDiscreteUpdate(ctx).get_vector().value())
        w = w + H * (tau - load) / j
    est = np.array(est)
    k95 = int(np.argmax(np.abs(est[:, 0]) >= 0.95 * abs(load[0])))
    assert k95 * H == pytest.approx(4.744 / bw, abs=2 * H)
    assert np.all(np.abs(est[int(2 / bw / H)]) < 0.7 * np.abs(load))      # not faster either


def test_output_is_a_state():
    obs = LoadObserver(50.0, H, 0.5632)
    for port in ("tau", "w"):
        assert not obs.HasDirectFeedthrough(obs.GetInputPort(port).get_index(),
                                            obs.GetOutputPort("tau_load").get_index())


def _flat_run(payload=0.0, grade_pct=0.0, speed=0.5, c_rr=0.01):
    soil = dict(CONCRETE, c_rr=c_rr)
    sc = flat(soil=soil, duration=20.0, payload=payload, **{
        "terrain.rolling_resistance": True,
        "terrain.elevation": {"kind": "ramp", "grade_pct": grade_pct, "uphill_heading_deg": 0.0},
        "command": {"mode": "twist_profile",
                    "profile": {"kind": "step", "t_step_s": 0.5, "v_mps": speed}},
        "control.feedforward": {"enabled": True, "source": "load_observer"}})
    return sc, run_scenario(sc).log


@pytest.fixture(scope="module")
def steady_runs():
    return {g: _flat_run(payload=35.0, grade_pct=g) for g in (0.0, 5.0)}


def test_steady_estimate_on_flat_ground_is_the_hand_formula(steady_runs):
    """C_D w + T_rr + R F_lon with 4 F_lon = 0.1 M v (Box2D's damping), at a
    payload the observer is not told (35 kg), without drift."""
    sc, log = steady_runs[0.0]
    v = vehicle_params(sc.robot)
    R, m_p = v.wheel_radius_m, v.mass_per_wheel_kg
    last = log["t"] >= log["t"][-1] - 2.0
    for side in ("l", "r"):
        w = log[f"w_side_{side}"][last]
        formula = (0.75 * w + 0.01 * m_p * G * R * np.tanh(100 * w)
                   + R * 0.1 * v.total_mass_kg * R * w / 4)
        est = log[f"tau_load_{side}"][last]
        np.testing.assert_allclose(est, formula, atol=5e-5)
        assert np.ptp(est) < 2e-4                                         # no drift
        np.testing.assert_allclose(est, log[f"tau_{side}"][last], atol=1e-4)   # = applied torque
    assert np.mean(w) == pytest.approx(0.5 / R, rel=1e-3)


def test_steady_estimate_moves_by_the_slope_torque_on_a_grade(steady_runs):
    sc, flat_log = steady_runs[0.0]
    _, ramp_log = steady_runs[5.0]
    v = vehicle_params(sc.robot)
    slope = v.wheel_radius_m * v.mass_per_wheel_kg * G * math.sin(math.atan(0.05))
    for side in ("l", "r"):
        shift = ramp_log[f"tau_load_{side}"][-100:].mean() - flat_log[f"tau_load_{side}"][-100:].mean()
        assert shift == pytest.approx(slope, rel=2e-3)


def _closed_loop_matrix(pi_cfg, ff_cfg, wheel, j):
    """The wired SpeedPi + LoadObserver + feedforward gain + a linear wheel per
    side, as one discrete map: its columns the update of each unit state."""
    A_p, b_p, c_p = wheel.matrices(H)
    n_p = len(c_p)
    b = DiagramBuilder()
    pi = b.AddSystem(SpeedPi(pi_cfg, H, 0.16))
    obs = b.AddSystem(LoadObserver(ff_cfg.observer_bandwidth_radps, H, j))
    gain = b.AddSystem(MatrixGain(ff_cfg.observer_matrix()))
    plant = b.AddSystem(LinearSystem(np.kron(np.eye(2), A_p), np.kron(np.eye(2), b_p[:, None]),
                                     np.kron(np.eye(2), c_p[None, :]), np.zeros((2, 2)), H))
    to_wheels = b.AddSystem(MatrixGain(np.array([[1, 0], [0, 1], [1, 0], [0, 1]], float)))
    b.Connect(plant.get_output_port(), to_wheels.get_input_port())
    b.Connect(to_wheels.get_output_port(), pi.GetInputPort("w"))
    b.Connect(to_wheels.get_output_port(), obs.GetInputPort("w"))
    b.Connect(pi.GetOutputPort("tau"), plant.get_input_port())
    b.Connect(pi.GetOutputPort("tau"), obs.GetInputPort("tau"))
    b.Connect(obs.GetOutputPort("tau_load"), gain.get_input_port())
    b.Connect(gain.get_output_port(), pi.GetInputPort("u_ff"))
    d = b.Build()
    ctx = d.CreateDefaultContext()
    pi.GetInputPort("w_ref").FixValue(pi.GetMyContextFromRoot(ctx), [0.0, 0.0])
    sizes = [ctx.get_discrete_state(i).size() for i in range(ctx.num_discrete_state_groups())]
    n = sum(sizes)

    def set_state(x):
        for i, part in enumerate(np.split(x, np.cumsum(sizes)[:-1])):
            ctx.SetDiscreteState(i, part)

    A = np.zeros((n, n))
    for i in range(n):
        x = np.zeros(n)
        x[i] = 1e-3
        set_state(x)
        upd = d.EvalUniquePeriodicDiscreteUpdate(ctx)
        A[:, i] = np.concatenate([upd.get_vector(g).value() for g in range(len(sizes))]) / 1e-3
    return np.linalg.eigvals(A), n_p


@pytest.mark.parametrize("kind", ["rolling", "slipping"])
def test_closed_loop_analysis_is_the_wired_loop(kind):
    """The analysis' poles are those of the wired systems: common mode with
    K = 1, the yaw (differential) mode with K = 0."""
    pi_cfg, ff_cfg = PiConfig(ref_filter_tau_s=0.0), FeedforwardConfig()
    j = nominal_inertia(nominal_vehicle(RobotConfig(), 0.0))
    wheel = WheelModel.of(kind, vehicle_params(RobotConfig(payload_kg=70.0)), 1.0)
    wired, _ = _closed_loop_matrix(pi_cfg, ff_cfg, wheel, j)
    bw = ff_cfg.observer_bandwidth_radps
    expected = np.concatenate([closed_loop_eigenvalues(pi_cfg, bw, H, j, 1.0, wheel),
                               closed_loop_eigenvalues(pi_cfg, bw, H, j, 0.0, wheel)])
    assert np.allclose(np.sort_complex(wired), np.sort_complex(expected), atol=1e-7)


@pytest.mark.parametrize("bandwidth", [FeedforwardConfig().observer_bandwidth_radps, 200.0])
def test_discrete_closed_loop_poles_inside_the_unit_circle(bandwidth):
    """Table 2's PI, the observer at the default and at the largest allowed
    bandwidth, K = 1, every soil's C_D, payload 0 to 75 kg, the wheel rolling
    with the chassis or slipping on its own; past ~370 rad/s the slipping
    wheel's loop is unstable (the bound is not vacuous)."""
    pi_cfg = PiConfig()
    j = nominal_inertia(nominal_vehicle(RobotConfig(), 0.0))
    for payload in (0.0, 35.0, 75.0):
        v = vehicle_params(RobotConfig(payload_kg=payload))
        for c_d in (0.75, 1.0, 1.25):
            for kind in ("rolling", "slipping"):
                z = closed_loop_eigenvalues(pi_cfg, bandwidth, H, j, 1.0, WheelModel.of(kind, v, c_d))
                assert np.max(np.abs(z)) < 1.0, (payload, c_d, kind)
    slipping = WheelModel.of("slipping", vehicle_params(RobotConfig()), 0.75)
    assert np.max(np.abs(closed_loop_eigenvalues(pi_cfg, 400.0, H, j, 1.0, slipping))) > 1.0


def test_observer_gains_place_both_eigenvalues():
    lw, ld = observer_gains(50.0, H, 0.5632)
    M = np.array([[1 - lw, -H / 0.5632], [-ld, 1.0]])
    np.testing.assert_allclose(np.linalg.eigvals(M), [math.exp(-0.05)] * 2, atol=1e-6)


def test_config_keys_are_checked(tmp_path):
    base = SCENARIOS / "test2_sectors.yaml"
    for override, key in [("control.feedforward.source=imu", "control.feedforward.source"),
                          ("control.feedforward.observer_bandwidth_radps=0",
                           "control.feedforward.observer_bandwidth_radps"),
                          ("control.feedforward.observer_bandwidth_radps=250",
                           "control.feedforward.observer_bandwidth_radps"),
                          ("control.feedforward.observer_feedforward=both",
                           "control.feedforward.observer_feedforward"),
                          ("control.feedforward.observer_nominal_payload_kg=-1",
                           "control.feedforward.observer_nominal_payload_kg")]:
        with pytest.raises(ScenarioError, match=key.replace(".", r"\.")):
            load_scenario(base, [override])
    with pytest.raises(ScenarioError, match=r"control\.feedforward\.filter_tau_s"):
        load_scenario(base, OBSERVER + ["control.feedforward.filter_tau_s=0.1"])
    # the observer needs no gain file
    sc = load_scenario(base, OBSERVER + ["control.feedforward.gains_file=nope.yaml"])
    assert not sc.control.feedforward.uses_gains_file


def test_diagram_builds_and_logs_the_estimate():
    sc = load_scenario(SCENARIOS / "test2_sectors.yaml", OBSERVER + ["duration_s=0.5"])
    cl = build_closed_loop(sc)
    assert cl.system("load_observer") is not None
    Simulator(cl.diagram).AdvanceTo(0.05)                        # no algebraic loop
    log = run_scenario(sc).log
    assert {"tau_load_l", "tau_load_r", "u_ff_l", "u_ff_r"} <= set(log)
    np.testing.assert_allclose(log["u_ff_l"], 0.5 * (log["tau_load_l"] + log["tau_load_r"]))
    off = run_scenario(load_scenario(SCENARIOS / "test2_sectors.yaml", ["duration_s=0.5"])).log
    assert "tau_load_l" not in off


def _tracking(path, sets):
    res = run_scenario(load_scenario(SCENARIOS / path, sets))
    return res, res.metrics["tracking"]


@pytest.mark.parametrize("payload", [0.0, 70.0])
def test_test2_with_the_observer(payload):
    """Stable with the PI at 1 ms in the whole Test 2: no fallback, torques
    inside the saturation, the estimate bounded; SAE_n against the filtered
    reference at least 75 % lower than without feedforward, SCI_n within 5 %."""
    sets = [f"robot.payload_kg={payload}"]
    _, off = _tracking("test2_sectors.yaml", sets)
    res, on = _tracking("test2_sectors.yaml", sets + OBSERVER)
    log = res.log
    assert res.metrics["mpc"]["fallbacks"] == 0
    assert res.metrics["mpc"]["lateral_error_max_m"] < 0.05
    assert np.max(np.abs(log["tau_l"])) < 25.0 and np.max(np.abs(log["tau_r"])) < 25.0
    assert np.max(np.abs(log["tau_load_l"])) < 25.0
    assert on["SAE_n_filtered_ref"] < 0.25 * off["SAE_n_filtered_ref"]
    assert on["SCI_n"] < 1.05 * off["SCI_n"]


@pytest.mark.parametrize("sets", [
    ["robot.payload_kg=35", "terrain.elevation.grade_cap_pct=10"],
    ["robot.payload_kg=35", "terrain.soils[2].mu=0.35", "terrain.soils[2].c_d_nms_per_rad=1.6"],
], ids=["35kg-grade10", "35kg-new-soil"])
def test_test2_off_the_gain_table(sets):
    """Nothing of the observer knows the payload, the grade or the soil."""
    _, off = _tracking("test2_sectors.yaml", sets)
    res, on = _tracking("test2_sectors.yaml", sets + OBSERVER)
    assert res.metrics["mpc"]["fallbacks"] == 0
    assert on["SAE_n_filtered_ref"] < 0.25 * off["SAE_n_filtered_ref"]
    assert on["SCI_n"] < 1.05 * off["SCI_n"]


def test_per_side_feedforward_drives_the_yaw_mode_into_a_limit_cycle():
    """Why the common mode is the default: fed back side by side, the load of
    the yaw mode -- held by the tyres' lateral friction like a blocked wheel
    -- is integrated until the torque saturates (Test 1, concrete, 70 kg);
    the common mode keeps the torque small."""
    sets = ["robot.payload_kg=70", "duration_s=30"] + OBSERVER
    per_side, _ = _tracking("test1_concrete.yaml", sets + [
        "control.feedforward.observer_feedforward=per_side"])
    common, on = _tracking("test1_concrete.yaml", sets)
    assert np.max(np.abs(per_side.log["tau_l"])) == pytest.approx(25.0)
    assert np.max(np.abs(common.log["tau_l"])) < 8.0
