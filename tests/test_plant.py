"""Plant systems alone (FixValue inputs, outputs and discrete updates), then wired.

Expected numbers are hand computations of SPEC section 2 (MVSim's
DefaultFriction with Box2D's semi-implicit Euler), not values read back.
"""

import math

import numpy as np
import pytest

from conftest import CONCRETE, GRAVEL, flat
from drake_gh.plant.chassis import Chassis, ChassisStep
from drake_gh.plant.ground_probe import GroundProbe
from drake_gh.plant.layout import ContactIndex, GroundIndex
from drake_gh.plant.terrain import Terrain
from drake_gh.plant.terrain_friction import TerrainFriction
from drake_gh.constants import G
from drake_gh.plant.vehicle import vehicle_params
from drake_gh.plant.wheel_motors import WheelMotors
from drake_gh.scenario import scenario_from_raw
from drake_gh.simulate import run_scenario
from drake_gh.terrain.ground import build_ground

H = 0.001
R = 0.16
M_P = 70.0 / 4 + 3.0          # 20.5 kg per wheel
M = 82.0
IYY = 0.5 * 3.0 * R ** 2      # 0.0384


def friction_for(sc, rolling=None):
    ground = build_ground(sc)
    v = vehicle_params(sc.robot)
    rr = ground.rolling_resistance if rolling is None else rolling
    return TerrainFriction(GroundProbe(ground, v), v, sc.physics_period_s, rr), v


def eval_contact(friction, w, state, tau):
    ctx = friction.CreateDefaultContext()
    friction.GetInputPort("w").FixValue(ctx, w)
    friction.GetInputPort("state").FixValue(ctx, state)
    friction.GetInputPort("tau").FixValue(ctx, tau)
    return friction.GetOutputPort("contact").Eval(ctx)


def discrete_update(system, ctx):
    values = system.AllocateDiscreteVariables()
    system.CalcForcedDiscreteVariableUpdate(ctx, values)
    return values.get_vector(0).CopyToVector()


# ---------------------------------------------------------------- vehicle

def test_vehicle_quantities():
    v = vehicle_params(flat().robot)
    assert v.mass_per_wheel_kg == pytest.approx(20.5)
    assert v.total_mass_kg == pytest.approx(82.0)
    assert v.wheel_spin_inertia_kgm2 == pytest.approx(0.0384)
    # As Box2D sums the fixtures: a 70 kg box of 0.99 x 0.67 m, and four 3 kg boxes
    # of the wheels' 0.32 x 0.1 m footprints at (+-0.265, +-0.3): 10.371 (MVSim: 10.37).
    assert v.yaw_inertia_kgm2 == pytest.approx(70 * (0.99 ** 2 + 0.67 ** 2) / 12
                                               + 4 * 3 * (0.32 ** 2 + 0.1 ** 2) / 12
                                               + 12 * (0.265 ** 2 + 0.3 ** 2))
    assert round(v.yaw_inertia_kgm2, 3) == 10.371
    assert vehicle_params(flat(payload=70.0).robot).yaw_inertia_kgm2 == pytest.approx(
        10.371 + 70 * (0.99 ** 2 + 0.67 ** 2) / 12, abs=1e-3)
    assert v.track_m == pytest.approx(0.6)


# ---------------------------------------------------------------- friction alone

def test_longitudinal_is_no_slip_impulse_below_the_limit():
    f, _ = friction_for(flat())
    # At rest, 1 N m: a_des = 0, so all of the torque goes into the ground.
    c = eval_contact(f, [0.0] * 4, [0, 0, 0, 0, 0, 0], [1.0, 1.0])
    np.testing.assert_allclose(c[ContactIndex.F_LON:ContactIndex.F_LON + 4], 1.0 / R, rtol=1e-12)
    np.testing.assert_allclose(c[ContactIndex.LOAD_TORQUE:4], 1.0, rtol=1e-12)
    assert not np.any(c[ContactIndex.SLIP:ContactIndex.SLIP + 4])
    # Rolling at 1 rad/s but the body at rest: the impulse that stops the spin.
    c = eval_contact(f, [1.0] * 4, [0, 0, 0, 0, 0, 0], [0.0, 0.0])
    a_des = (0.0 / R - 1.0) / H
    expected = (0.0 - 0.75 * 1.0 - IYY * a_des) / R      # 234.3 N > F_max -> clamped
    f_max = 0.8 * M_P * G
    assert expected > f_max
    np.testing.assert_allclose(c[ContactIndex.F_LON:ContactIndex.F_LON + 4], f_max, rtol=1e-12)


def test_friction_clamps_exactly_at_mu_m_g():
    f, _ = friction_for(flat(soil=GRAVEL))
    c = eval_contact(f, [0.0] * 4, [0, 0, 0, 0, 0, 0], [20.0, -20.0])
    f_max = 0.2 * M_P * G                                 # 40.221 N
    assert f_max == pytest.approx(40.2, abs=0.05)
    lon = c[ContactIndex.F_LON:ContactIndex.F_LON + 4]
    np.testing.assert_allclose(lon, [f_max, -f_max, f_max, -f_max], rtol=1e-12)
    np.testing.assert_allclose(c[ContactIndex.SLIP:ContactIndex.SLIP + 4], 1.0)
    np.testing.assert_allclose(c[ContactIndex.F_MAX:ContactIndex.F_MAX + 4], f_max)


def test_lateral_impulse_cancels_lateral_speed_in_one_step():
    sc = flat()
    f, v = friction_for(sc)
    state = [0, 0, 0.3, -math.sin(0.3) * 0.002, math.cos(0.3) * 0.002, 0.0]  # 2 mm/s sideways
    c = eval_contact(f, [0.0] * 4, state, [0.0, 0.0])
    np.testing.assert_allclose(c[ContactIndex.F_LAT:ContactIndex.F_LAT + 4], -0.002 * M_P / H)
    nxt = ChassisStep(v, H)(state, c)
    c_, s_ = math.cos(0.3), math.sin(0.3)
    assert -s_ * nxt[3] + c_ * nxt[4] == pytest.approx(0.0, abs=1e-15)  # body lateral speed
    # Larger than F_max allows: clamped, the body keeps part of its slide.
    fast = [0, 0, 0, 0, 0.05, 0.0]
    c = eval_contact(f, [0.0] * 4, fast, [0.0, 0.0])
    np.testing.assert_allclose(c[ContactIndex.F_LAT:ContactIndex.F_LAT + 4], -0.8 * M_P * G)


def test_damping_and_rolling_resistance_oppose_the_spin():
    soil = dict(CONCRETE, c_rr=0.01)
    w = 2.0
    state = [0, 0, 0, w * R, 0, 0]
    f_off, _ = friction_for(flat(soil=soil), rolling=False)
    f_on, _ = friction_for(flat(soil=soil), rolling=True)
    off = eval_contact(f_off, [w] * 4, state, [0.0, 0.0])
    on = eval_contact(f_on, [w] * 4, state, [0.0, 0.0])
    # Rolling without slip (a_des = 0): F_lon = (-C_D w - T_rr)/R, a braking force.
    np.testing.assert_allclose(off[ContactIndex.F_LON:ContactIndex.F_LON + 4], -0.75 * w / R)
    t_rr = 0.01 * M_P * G * R * math.tanh(100 * w)
    np.testing.assert_allclose(on[ContactIndex.F_LON:ContactIndex.F_LON + 4], (-0.75 * w - t_rr) / R)
    on_back = eval_contact(f_on, [-w] * 4, [0, 0, 0, -w * R, 0, 0], [0.0, 0.0])
    np.testing.assert_allclose(on_back[ContactIndex.F_LON:ContactIndex.F_LON + 4],
                               (0.75 * w + t_rr) / R)


# ---------------------------------------------------------------- motors, chassis alone

def test_wheel_motors_update():
    v = vehicle_params(flat().robot)
    motors = WheelMotors(v, H)
    ctx = motors.CreateDefaultContext()
    motors.set_wheel_speeds(ctx, [1.0, 2.0, 3.0, 4.0])
    contact = np.zeros(ContactIndex.SIZE)
    contact[0:4] = [0.5, -0.5, 1.0, 0.0]
    motors.GetInputPort("tau").FixValue(ctx, [2.0, -1.0])   # left LF, LR; right RF, RR
    motors.GetInputPort("contact").FixValue(ctx, contact)
    nxt = discrete_update(motors, ctx)
    k = H / IYY
    np.testing.assert_allclose(nxt, [1 + k * 1.5, 2 + k * -0.5, 3 + k * 1.0, 4 + k * -1.0], rtol=1e-12)
    np.testing.assert_allclose(motors.GetOutputPort("w").Eval(ctx), [1, 2, 3, 4])  # state output


def test_chassis_semi_implicit_euler_with_damping():
    v = vehicle_params(flat().robot)
    chassis = Chassis(v, H)
    ctx = chassis.CreateDefaultContext()
    x0 = [1.0, 2.0, 0.5, 0.3, -0.1, 0.2]
    chassis.set_state(ctx, x0)
    contact = np.zeros(ContactIndex.SIZE)
    contact[ContactIndex.FORCE_X], contact[ContactIndex.FORCE_Y] = 40.0, -8.0
    contact[ContactIndex.MOMENT_Z] = 3.0
    contact[ContactIndex.GRAVITY_X], contact[ContactIndex.GRAVITY_Y] = -2.0, 1.0
    chassis.GetInputPort("contact").FixValue(ctx, contact)
    nxt = discrete_update(chassis, ctx)
    d = 1.0 / (1.0 + 0.1 * H)
    vx = (0.3 + H * 38.0 / M) * d
    vy = (-0.1 + H * -7.0 / M) * d
    om = (0.2 + H * 3.0 / v.yaw_inertia_kgm2) * d
    np.testing.assert_allclose(nxt, [1 + H * vx, 2 + H * vy, 0.5 + H * om, vx, vy, om], rtol=1e-13)
    np.testing.assert_allclose(ChassisStep(v, H)(x0, contact), nxt, rtol=1e-13)


# ---------------------------------------------------------------- terrain alone

def terrain_for(sc):
    ground = build_ground(sc)
    return Terrain(GroundProbe(ground, vehicle_params(sc.robot)))


def eval_ground(terrain, x, y, theta):
    ctx = terrain.CreateDefaultContext()
    terrain.GetInputPort("state").FixValue(ctx, [x, y, theta, 0, 0, 0])
    return terrain.GetOutputPort("ground").Eval(ctx)


@pytest.mark.parametrize("grade", [5.0, -3.0, 12.0])
def test_ramp_pitch_is_atan_grade(grade):
    sc = flat(**{"terrain.elevation": {"kind": "ramp", "grade_pct": grade,
                                       "uphill_heading_deg": 90.0}})
    t = terrain_for(sc)
    g = eval_ground(t, 3.0, 4.0, math.pi / 2)       # driving straight up
    assert g[GroundIndex.PITCH] == pytest.approx(math.atan(grade / 100), abs=1e-6)
    assert g[GroundIndex.ROLL] == pytest.approx(0.0, abs=1e-9)
    assert g[GroundIndex.GRADE_PCT] == pytest.approx(grade, abs=1e-6)
    g = eval_ground(t, 3.0, 4.0, 0.0)                # across: uphill on the left
    assert g[GroundIndex.PITCH] == pytest.approx(0.0, abs=1e-9)
    assert g[GroundIndex.ROLL] == pytest.approx(math.atan(grade / 100), abs=1e-6)
    # Gravity: M g sin(phi) pulling downhill (-y in the world).
    phi = math.atan(grade / 100)
    g = eval_ground(t, 3.0, 4.0, math.pi / 2)
    assert g[GroundIndex.GRAVITY_Y] == pytest.approx(-M * G * math.sin(phi), rel=1e-9)
    assert g[GroundIndex.GRAVITY_X] == pytest.approx(0.0, abs=1e-9)


def test_soil_changes_at_the_sector_borders():
    sc = scenario_from_raw({}, "test.yaml")           # the benchmark sectors
    t = terrain_for(sc)
    assert eval_ground(t, 10.1, 12.69, math.pi / 2)[GroundIndex.SOIL] == 3
    assert eval_ground(t, 10.1, 12.70, math.pi / 2)[GroundIndex.SOIL] == 2
    assert eval_ground(t, 10.1, 14.99, math.pi / 2)[GroundIndex.SOIL] == 2
    assert eval_ground(t, 10.1, 15.00, math.pi / 2)[GroundIndex.SOIL] == 1
    assert eval_ground(t, 10.1, 22.0, math.pi / 2)[GroundIndex.SOIL] == 0   # default soil
    # Body centre at y = 12.5 heading +y: front wheels (y + 0.265) on concrete,
    # rear wheels on compact sand.
    g = eval_ground(t, 10.1, 12.5, math.pi / 2)
    np.testing.assert_allclose(g[GroundIndex.MU:GroundIndex.MU + 4], [0.8, 0.8, 0.5, 0.5])
    np.testing.assert_allclose(g[GroundIndex.C_D:GroundIndex.C_D + 4], [0.75, 0.75, 1.0, 1.0])
    np.testing.assert_allclose(g[GroundIndex.C_RR:GroundIndex.C_RR + 4], [0.01, 0.01, 0.05, 0.05])


# ---------------------------------------------------------------- wired plant, open loop

def closed_form(tau, c_d, mass):
    """MVSim's steady wheel speed and time constant (SPEC section 2)."""
    denom = c_d + 0.1 * mass * R ** 2 / 4
    return tau / denom, (IYY + mass * R ** 2 / 4) / denom


def rise(log):
    t, w = log["t"], log["w_lf"]
    w_ss = w[-1]
    i = int(np.argmax(w >= 0.632 * w_ss))
    # linear interpolation of the 63 % crossing between log samples
    t63 = t[i - 1] + (0.632 * w_ss - w[i - 1]) / (w[i] - w[i - 1]) * (t[i] - t[i - 1])
    return w_ss, t63


@pytest.mark.parametrize("payload, w_ss, t63", [(0.0, 1.246, 0.70), (70.0, 1.180, 1.19)])
def test_open_loop_step_matches_spec(payload, w_ss, t63):
    res = run_scenario(flat(torque=1.0, duration=12.0, payload=payload))
    got_w, got_t = rise(res.log)
    assert got_w == pytest.approx(w_ss, rel=0.02)
    assert got_t == pytest.approx(t63, rel=0.02)
    w_cf, tc = closed_form(1.0, 0.75, 82.0 + payload)
    assert got_w == pytest.approx(w_cf, rel=2e-3)
    assert got_t == pytest.approx(tc, rel=0.02)
    # body speed = w R on straight rolling
    assert res.log["vx"][-1] == pytest.approx(got_w * R, rel=1e-3)


def test_mvsim_reference_runs():
    """The real MVSim numbers quoted in SPEC section 2 (5 N m per wheel)."""
    res = run_scenario(flat(torque=5.0, duration=8.0))
    w, t = rise(res.log)
    assert w == pytest.approx(6.2304, rel=1e-3) and t == pytest.approx(0.701, rel=0.02)
    res = run_scenario(flat(soil=GRAVEL, torque=5.0, duration=6.0))
    w, t = rise(res.log)
    assert w == pytest.approx(3.8387, rel=1e-3) and t == pytest.approx(0.431, rel=0.03)


def test_wheels_slip_at_friction_limit_during_acceleration():
    res = run_scenario(flat(soil=GRAVEL, torque=20.0, duration=1.0))
    lon = np.abs(res.log["F_lon_lf"][:20])
    assert np.any(res.log["slip_lf"][:20] > 0.5)
    assert lon.max() == pytest.approx(0.2 * M_P * G, rel=1e-9)   # 40.2 N, never more
    assert res.metrics["time_in_slip_s"] > 0.0


def test_constant_ramp_lowers_steady_speed_by_k_m_g_sin_r():
    tau, grade = 2.0, 5.0
    base = run_scenario(flat(torque=tau, duration=10.0))
    ramp = run_scenario(flat(torque=tau, duration=10.0, **{
        "terrain.elevation": {"kind": "ramp", "grade_pct": grade, "uphill_heading_deg": 0.0}}))
    k = 1.0 / (0.75 + 0.1 * M * R ** 2 / 4)
    phi = math.atan(grade / 100)
    drop = base.log["w_lf"][-1] - ramp.log["w_lf"][-1]
    assert drop == pytest.approx(k * M_P * G * math.sin(phi) * R, rel=0.02)
    assert ramp.log["pitch"][-1] == pytest.approx(phi, abs=1e-6)


def test_fused_and_modular_wiring_give_the_same_numbers():
    raw = {"duration_s": 3.0, "terrain": {"elevation": {"kind": "procedural", "grade_cap_pct": 8,
                                                        "n_modes": 3, "seed": 3}},
           "initial_pose": {"x_m": 10.1, "y_m": 17.0, "heading_deg": 80.0},
           "command": {"torque_profile": [{"t_s": 0, "left_nm": -15.0, "right_nm": 15.0},
                                          {"t_s": 1.5, "left_nm": -6.0, "right_nm": 16.0}]}}
    fused = run_scenario(scenario_from_raw(dict(raw, plant_wiring="fused"), "t.yaml"))
    modular = run_scenario(scenario_from_raw(dict(raw, plant_wiring="modular"), "t.yaml"))
    assert abs(fused.log["theta"][-1] - fused.log["theta"][0]) > 0.05   # it did turn
    # Same arithmetic up to round-off (the C++ LinearSystem sums in another order).
    for k in ("x", "y", "theta", "w_lf", "w_rr", "F_lon_lf", "F_lat_rr", "pitch", "tau_slope_l"):
        np.testing.assert_allclose(fused.log[k], modular.log[k], rtol=0, atol=1e-8, err_msg=k)


def test_no_algebraic_loop_and_named_ports():
    from drake_gh.closed_loop import build_closed_loop

    for wiring in ("fused", "modular"):
        loop = build_closed_loop(flat(plant_wiring=wiring))
        plant = loop.plant
        names = {plant.get_output_port(i).get_name() for i in range(plant.num_output_ports())}
        assert names == {"state", "w", "tilt", "ground", "contact"}
        assert plant.get_input_port(0).get_name() == "tau"
        # state outputs have no direct feedthrough from the torque input
        assert not plant.HasDirectFeedthrough(0, plant.GetOutputPort("state").get_index())
        assert not plant.HasDirectFeedthrough(0, plant.GetOutputPort("w").get_index())
