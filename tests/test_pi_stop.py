"""MVSim's stop-and-reset in the inner loop (``control.pi.stop_reset``).

SpeedPiStopReset against SpeedPi on a drive that never stops (the same
torques, step for step), then in the closed loop: braking to a zero command
without pushing along the motion, exactly zero torque and a reset integral at
standstill, and a spin on the spot that stays stopped.
"""

import numpy as np
import pytest

from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import (ConstantVectorSource, Gain, LinearSystem, LogVectorOutput,
                                        TrajectorySource)
from pydrake.trajectories import PiecewisePolynomial

from conftest import flat
from drake_gh.control.pi import PiConfig, SpeedPi
from drake_gh.control.pi_stop import STOP_SPEED_MPS, ZERO_SETPOINT_MPS, SpeedPiStopReset
from drake_gh.closed_loop import build_closed_loop
from drake_gh.run_log import collect_log
from drake_gh.station import initial_pose_rad

H = 0.001
R = 0.16
J, B_VISC = 2.22, 0.75
CONCRETE = {"id": 2, "name": "concrete", "mu": 0.8, "c_rr": 0.01, "c_d_nms_per_rad": 0.75}


def design_drive(pi, w0, r0, applied: bool):
    """The PI on four design-model wheels (J w' + b w = tau, two per side), a
    reference that changes, saturates and never reaches zero, a constant
    feedforward; wheels and filter start at (w0, r0)."""
    b = DiagramBuilder()
    b.AddSystem(pi)
    S = np.zeros((4, 2))
    S[0, 0] = S[2, 0] = S[1, 1] = S[3, 1] = 1.0
    motor = b.AddSystem(LinearSystem((1 - H * B_VISC / J) * np.eye(4), H / J * S, np.eye(4),
                                     np.zeros((4, 2)), H))
    times = np.array([0.0, 0.4, 1.5, 2.5, 3.2, 10.0])
    refs = np.array([[4.0, 3.0], [60.0, -55.0], [-4.0, 6.0], [-6.0, -2.0], [2.5, 8.0],
                     [2.5, 8.0]]).T
    ref = b.AddSystem(TrajectorySource(PiecewisePolynomial.ZeroOrderHold(times, refs)))
    ff = b.AddSystem(ConstantVectorSource([1.5, -0.7]))
    b.Connect(ref.get_output_port(), pi.GetInputPort("w_ref"))
    b.Connect(ff.get_output_port(), pi.GetInputPort("u_ff"))
    b.Connect(motor.get_output_port(), pi.GetInputPort("w"))
    if applied:             # a limit after the PI: 80 % of its torque reaches the wheels
        limit = b.AddSystem(Gain(0.8, 2))
        b.Connect(pi.GetOutputPort("tau"), limit.get_input_port())
        b.Connect(limit.get_output_port(), pi.GetInputPort("tau_applied"))
        b.Connect(limit.get_output_port(), motor.get_input_port())
    else:
        b.Connect(pi.GetOutputPort("tau"), motor.get_input_port())
    logs = {k: LogVectorOutput(pi.GetOutputPort(k), b, H)
            for k in ("tau", "u", "integral", "ref_filtered")}
    logs["w"] = LogVectorOutput(motor.get_output_port(), b, H)
    diagram = b.Build()
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    diagram.GetMutableSubsystemContext(motor, ctx).SetDiscreteState(w0)
    if pi.filtered:
        x0 = np.concatenate([np.zeros(2), r0])
        pi_ctx = diagram.GetMutableSubsystemContext(pi, ctx)
        if isinstance(pi, SpeedPi):
            pi.GetMutableSubsystemContext(pi._state, pi_ctx).SetDiscreteState(x0)
        else:
            pi_ctx.SetDiscreteState(x0)
    sim.AdvanceTo(5.0)
    return {k: v.FindLog(ctx).data() for k, v in logs.items()}


@pytest.mark.parametrize("unit", ["rad_per_s", "m_per_s"])
@pytest.mark.parametrize("tau_f", [0.0, 0.3])
@pytest.mark.parametrize("applied", [False, True])
def test_same_torques_as_speed_pi_while_never_stopped(unit, tau_f, applied):
    w0, r0 = np.array([4.0, 3.0, 4.0, 3.0]), np.array([4.0, 3.0])
    runs = {}
    for stop in (False, True):
        gains = PiConfig(error_unit=unit, ref_filter_tau_s=tau_f, stop_reset=stop)
        cls = SpeedPiStopReset if stop else SpeedPi
        runs[stop] = design_drive(cls(gains, H, R, applied_torque_input=applied), w0, r0, applied)
    base, other = runs[False], runs[True]
    assert np.abs(base["tau"]).max() == pytest.approx(25.0)        # it saturates
    side_speed = R * 0.5 * (base["w"][:2] + base["w"][2:])
    assert np.all(np.abs(side_speed).max(axis=0) > STOP_SPEED_MPS)  # never at rest
    for k in ("tau", "u", "integral", "ref_filtered"):
        np.testing.assert_allclose(other[k], base[k], rtol=0, atol=1e-9, err_msg=k)


def brake_run(stop_reset: bool, profile: dict, duration: float, **pi):
    """A closed-loop run on flat concrete, logged every step; with the PI's
    system and its integral at the end."""
    sc = flat(soil=CONCRETE, duration=duration, **{
        "log_period_s": H, "terrain.rolling_resistance": True,
        "command": {"mode": "twist_profile", "profile": profile},
        "control": {"pi": dict(pi, stop_reset=stop_reset)}})
    loop = build_closed_loop(sc)
    sim = Simulator(loop.diagram)
    ctx = sim.get_mutable_context()
    loop.station.set_initial_pose(ctx, *initial_pose_rad(sc))
    sim.AdvanceTo(duration)
    pi_sys = loop.diagram.GetSubsystemByName("speed_pi")
    integral = pi_sys.GetOutputPort("integral").Eval(pi_sys.GetMyContextFromRoot(ctx))
    return collect_log(loop.run_logger, ctx), pi_sys, integral


def stopped_condition(log):
    zero = ((np.abs(R * log["w_ref_f_l"]) < ZERO_SETPOINT_MPS)
            & (np.abs(R * log["w_ref_f_r"]) < ZERO_SETPOINT_MPS))
    slow = ((np.abs(R * log["w_side_l"]) < STOP_SPEED_MPS)
            & (np.abs(R * log["w_side_r"]) < STOP_SPEED_MPS))
    return zero, zero & slow


DRIVE_THEN_STOP = {"kind": "piecewise", "breakpoints": [
    {"t_s": 0.2, "v_mps": 0.5}, {"t_s": 2.5, "v_mps": 0.0}]}


@pytest.mark.parametrize("tau_f", [0.0, 0.25])
def test_braking_to_a_zero_command_then_exactly_zero_torque(tau_f):
    log, pi_sys, integral = brake_run(True, DRIVE_THEN_STOP, 6.0, error_unit="m_per_s",
                                 ref_filter_tau_s=tau_f)
    assert isinstance(pi_sys, SpeedPiStopReset)
    t = log["t"]
    zero, stopped = stopped_condition(log)
    assert R * log["w_side_l"][t < 2.5].max() > 0.45                 # it drove
    # the torque is exactly 0 at every step of the stop condition, not before
    assert stopped[t > 2.5].any()
    first = np.nonzero(stopped & (t > 2.5))[0][0]
    for side in ("l", "r"):
        tau, w = log[f"tau_{side}"], log[f"w_side_{side}"]
        assert np.all(tau[stopped] == 0.0)
        assert np.all(tau[first:] == 0.0)                           # and it stays at rest
        assert np.all(stopped[first:])
        braking = zero & ~stopped & (t > 2.5)
        # with the filter, the speed follows the filtered command down and is
        # below 0.05 m/s by the time the command is below 0.001 m/s
        assert braking.sum() > 10 if tau_f == 0.0 else braking.sum() == 0
        assert np.all(tau[braking] * w[braking] <= 0.0)              # never along the motion
        assert np.all(w[t > 2.5] >= 0.0)                             # no rebound
    assert np.all(integral == 0.0)                                   # reset


def test_without_stop_reset_the_torque_does_not_go_to_zero():
    log, pi_sys, integral = brake_run(False, DRIVE_THEN_STOP, 6.0, error_unit="m_per_s",
                               ref_filter_tau_s=0.0)
    assert isinstance(pi_sys, SpeedPi)
    _, stopped = stopped_condition(log)
    assert stopped[log["t"] > 2.5].any()
    assert np.any(log["tau_l"][stopped & (log["t"] > 2.5)] != 0.0)
    assert np.all(integral != 0.0)


def pi_step(pi, x, r, w, u_ff=(0.0, 0.0)):
    """Outputs and next state of the PI from state x and fixed inputs."""
    ctx = pi.CreateDefaultContext()
    ctx.SetDiscreteState(np.asarray(x, float))
    pi.GetInputPort("w_ref").FixValue(ctx, np.asarray(r, float))
    pi.GetInputPort("w").FixValue(ctx, np.asarray(w, float))
    pi.GetInputPort("u_ff").FixValue(ctx, np.asarray(u_ff, float))
    out = {k: pi.GetOutputPort(k).Eval(ctx) for k in ("tau", "u")}
    vals = pi.AllocateDiscreteVariables()
    pi.CalcForcedDiscreteVariableUpdate(ctx, vals)
    return out, vals.get_vector(0).CopyToVector()


def test_zero_setpoint_branches_on_fixed_inputs():
    gains = PiConfig(error_unit="m_per_s", ref_filter_tau_s=0.5, stop_reset=True)
    pi = SpeedPiStopReset(gains, H, R)
    a = np.exp(-H / 0.5)
    # both sides moving forwards at 0.16 m/s with a zero command and a large
    # integral: the PI asks +8.8 N m on the left (along the motion): clamped
    # to 0; the right's -25 N m opposes the motion: kept
    out, x1 = pi_step(pi, [20.0, -20.0, 0.0, 0.0], [0.0, 0.0], [1.0, 1.0, 1.0, 1.0])
    np.testing.assert_allclose(out["u"], [20.0 - 70 * R, -20.0 - 70 * R])
    np.testing.assert_allclose(out["tau"], [0.0, -25.0])
    # the integral winds back against the PI's own saturation, not the clamp
    e = R * -1.0
    u = out["u"]
    np.testing.assert_allclose(x1[:2], [20.0 + H * (40 * e + 1.75 * (u[0] - u[0])),
                                        -20.0 + H * (40 * e + 1.75 * (-25.0 - u[1]))])
    # backwards: only a forward torque is allowed
    out, _ = pi_step(pi, [-20.0, 20.0, 0.0, 0.0], [0.0, 0.0], [-1.0, -1.0, -1.0, -1.0])
    np.testing.assert_allclose(out["tau"], [0.0, 25.0])
    # below 0.05 m/s on both sides, zero command: exactly 0 and reset, the
    # feedforward ignored
    w = 0.049 / R
    out, x1 = pi_step(pi, [20.0, -20.0, 0.0009 / R, -0.0009 / R], [0.0, 0.0], [w, -w, w, -w],
                      u_ff=(3.0, 3.0))
    assert np.all(out["tau"] == 0.0) and np.all(out["u"] == 0.0)
    assert np.all(x1 == 0.0)
    # one side at 0.05 m/s: not at rest, the PI runs (clamped)
    out, x1 = pi_step(pi, [20.0, -20.0, 0.0, 0.0], [0.0, 0.0], [w, 0.051 / R, w, 0.051 / R])
    assert out["tau"][0] == 0.0 and out["tau"][1] < 0.0 and x1[0] != 0.0
    # at rest with a command step: the filter keeps its state and rises
    out, x1 = pi_step(pi, [0.0, 0.0, 0.0, 0.0], [3.0, 3.0], [0.0] * 4)
    assert np.all(out["tau"] == 0.0)
    np.testing.assert_allclose(x1, [0.0, 0.0, 3 * (1 - a), 3 * (1 - a)])
    out, x2 = pi_step(pi, x1, [3.0, 3.0], [0.0] * 4)
    np.testing.assert_allclose(x2[2:], 3 * (1 - a * a))


SPIN = {"kind": "piecewise", "breakpoints": [
    {"t_s": 0.5, "v_mps": 0.0, "omega_radps": 1.5708}, {"t_s": 2.5, "v_mps": 0.0}]}


def test_spin_on_the_spot_comes_to_rest_and_stays():
    """MVSim's settings (m/s error, no reference filter): after a 2 s spin the
    yaw rate is back to zero and stays, torques exactly 0; without the reset
    the spin's integral keeps a differential torque and the robot creeps round."""
    runs = {st: brake_run(st, SPIN, 5.0, error_unit="m_per_s", ref_filter_tau_s=0.0)
            for st in (True, False)}
    log, _, integral = runs[True]
    t = log["t"]
    assert log["omega_z"].max() > 1.0                                  # it spun
    late = t > 3.0
    assert np.abs(log["omega_z"][late]).max() < 1e-9
    assert np.ptp(log["theta"][late]) < 1e-9                            # no drift
    assert np.all(log["tau_l"][late] == 0.0) and np.all(log["tau_r"][late] == 0.0)
    assert np.all(integral == 0.0)
    assert np.all(log["omega_z"][t > 2.5] >= 0.0)                      # no rebound
    log0, _, integral0 = runs[False]
    assert np.abs(log0["omega_z"][late]).min() > 0.01                   # creeps on
    assert np.ptp(log0["theta"][late]) > 0.02
    assert np.abs(integral0).min() > 10.0
