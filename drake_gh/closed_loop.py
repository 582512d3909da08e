"""build_closed_loop(scenario): the one function that wires a whole run.

Controller modes (``command.mode``):

- ``torque_profile``: open loop, the plant driven by a torque profile;
- ``twist_profile``: the inner loop only, PI per side tracking the wheel
  speeds of a twist profile (v, omega);
- ``mpc``: the cascade of the paper, MPC (outer, 10 ms) on the reference path
  at the profile's speed -> twist -> wheel-speed references -> PI (inner,
  physics period) -> motor torque.

In the closed-loop modes the slope-torque estimator feeds the gain-scheduled
feedforward (``control.feedforward.enabled``), and the adaptive limits scale
the MPC's v_max and a_max (``control.limits.enabled``).  The plant is never
changed for any of this: controllers see it only through its ports.
"""

import dataclasses

import numpy as np

from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import (
    ConstantVectorSource,
    LogVectorOutput,
    Multiplexer,
    TrajectorySource,
)
from pydrake.trajectories import PiecewisePolynomial

from drake_gh.control.feedforward import GainScheduledFeedforward, load_gain_schedule
from drake_gh.control.limits import AdaptiveLimits
from drake_gh.control.pi import PiGains, SpeedPi
from drake_gh.control.reference import (
    BenchmarkCommandProfile,
    PiecewiseConstantProfile,
    ReferenceTrajectory,
    aisle_path,
    serpentine_path,
)
from drake_gh.control.torque_profile import torque_profile_source
from drake_gh.control.twist import twist_to_wheel_refs_system
from drake_gh.estimation.slope_torque import SlopeTorqueEstimator
from drake_gh.plant.plant import Plant
from drake_gh.plant.vehicle import VehicleParams, vehicle_params
from drake_gh.scenario import Scenario, resolve_path
from drake_gh.terrain.ground import Ground, build_ground


@dataclasses.dataclass
class ClosedLoop:
    diagram: Diagram
    plant: Plant
    estimator: SlopeTorqueEstimator
    scenario: Scenario
    ground: Ground
    vehicle: VehicleParams
    pi: SpeedPi | None = None
    mpc: object | None = None
    feedforward: GainScheduledFeedforward | None = None
    limits: AdaptiveLimits | None = None
    k_ff: dict | None = None          # soil -> K_ff used
    logger: object | None = None      # VectorLogSink of every logged port
    log_slices: dict = dataclasses.field(default_factory=dict)  # port name -> rows


def make_profile(sc: Scenario):
    p = sc.command.profile
    if p.kind == "step":
        return PiecewiseConstantProfile([(0.0, 0.0, 0.0), (p.t_step_s, p.v_mps, p.omega_radps)])
    if p.kind == "benchmark":
        return BenchmarkCommandProfile()
    return PiecewiseConstantProfile([(b.t_s, b.v_mps, b.omega_radps) for b in p.breakpoints])


def make_path(sc: Scenario, ground: Ground):
    c, pose = sc.command.path, sc.initial_pose
    if c.kind == "aisle":
        return aisle_path((pose.x_m, pose.y_m), pose.heading_deg, c.length_m)
    gh = ground.greenhouse
    first = gh.layout.nearest_aisle(pose.x_m)
    return serpentine_path(gh, first, c.n_aisles, pose.y_m, pose.y_m + c.length_m,
                           c.turn_radius_m)


def profile_source(profile, duration_s: float) -> TrajectorySource:
    """C++ zero-order-hold source of (v, omega) from a piecewise-constant profile."""
    bps = profile.breakpoints
    times = [t for t, _, _ in bps]
    values = [[v, w] for _, v, w in bps]
    if times[0] > 0.0:
        times.insert(0, 0.0)
        values.insert(0, [0.0, 0.0])
    times.append(max(duration_s, times[-1]) + 1.0)
    values.append(values[-1])
    return TrajectorySource(PiecewisePolynomial.ZeroOrderHold(np.array(times), np.array(values).T))


def feedforward_gains(sc: Scenario) -> tuple[dict, float]:
    ff = sc.control.feedforward
    soils = [s.id for s in sc.terrain.soils] + [sc.terrain.default_soil.id]
    if ff.uniform_k_ff >= 0:
        return {s: ff.uniform_k_ff for s in soils}, ff.uniform_k_ff
    gs = load_gain_schedule(resolve_path(sc, ff.gains_file))
    return gs.table(sc.robot.payload_kg), gs.default_k_ff


def pi_gains(sc: Scenario) -> PiGains:
    p = sc.control.pi
    return PiGains(kp=p.kp, ki=p.ki, k_aw=p.k_aw, ref_filter_tau_s=p.ref_filter_tau_s,
                   max_torque_nm=p.max_torque_nm, error_unit=p.error_unit,
                   anti_windup=p.anti_windup)


def build_closed_loop(scenario: Scenario, ground: Ground | None = None,
                      logging: bool = True) -> ClosedLoop:
    sc = scenario
    ground = ground or build_ground(sc)
    vehicle = vehicle_params(sc.robot)
    h = sc.physics_period_s
    b = DiagramBuilder()
    plant = b.AddNamedSystem("plant", Plant(sc, ground, vehicle))
    estimator = b.AddNamedSystem("slope_torque_estimator", SlopeTorqueEstimator(
        sc.estimator, vehicle, ground.soil_coefficients))
    for port in ("tilt", "w", "ground", "state"):
        b.Connect(plant.GetOutputPort(port), estimator.GetInputPort(port))
    loop = ClosedLoop(None, plant, estimator, sc, ground, vehicle)
    logged = {}  # name -> output port

    mode = sc.command.mode
    if mode == "torque_profile":
        command = b.AddNamedSystem(
            "torque_profile", torque_profile_source(sc.command.torque_profile, sc.duration_s))
        b.Connect(command.get_output_port(), plant.GetInputPort("tau"))
        logged["tau"] = command.get_output_port()
    else:
        if mode == "twist_profile":
            twist = b.AddNamedSystem("twist_profile",
                                     profile_source(make_profile(sc), sc.duration_s)).get_output_port()
        else:  # mpc
            from drake_gh.control.mpc import PathMpc

            trajectory = ReferenceTrajectory(make_path(sc, ground), make_profile(sc),
                                             turn_speed_mps=sc.command.path.turn_speed_mps)
            bounds = ground.greenhouse.aisle_bounds if ground.greenhouse is not None else None
            mpc = b.AddNamedSystem("path_mpc", PathMpc(
                sc.control.mpc, trajectory, bounds,
                body_half_width_m=0.5 * sc.robot.body_width_m,
                body_half_length_m=0.5 * sc.robot.body_length_m))
            b.Connect(plant.GetOutputPort("state"), mpc.GetInputPort("state"))
            loop.mpc = mpc
            twist = mpc.GetOutputPort("twist")
            logged["mpc_info"] = mpc.GetOutputPort("mpc_info")
            if sc.control.limits.enabled:
                lim_cfg = sc.control.limits
                peaks = {p.soil: p.f_long_max_n for p in lim_cfg.peaks}
                limits = b.AddNamedSystem("adaptive_limits", AdaptiveLimits(
                    lim_cfg.mode, {k: v[0] for k, v in ground.soil_coefficients.items()},
                    vehicle.total_mass_kg / vehicle.n_wheels, sc.control.mpc.a_max_mps2,
                    sc.control.mpc.period_s, lim_cfg.safety_factor, peaks))
                b.Connect(estimator.GetOutputPort("soil"), limits.GetInputPort("soil"))
                b.Connect(plant.GetOutputPort("tilt"), limits.GetInputPort("tilt"))
                b.Connect(limits.GetOutputPort("limits"), mpc.GetInputPort("limits"))
                loop.limits = limits
                logged["limits"] = limits.GetOutputPort("limits")
        to_wheels = b.AddSystem(twist_to_wheel_refs_system(vehicle.track_m, vehicle.wheel_radius_m))
        b.Connect(twist, to_wheels.get_input_port())
        pi = b.AddNamedSystem("speed_pi", SpeedPi(pi_gains(sc), h, vehicle.wheel_radius_m))
        b.Connect(to_wheels.get_output_port(), pi.GetInputPort("w_ref"))
        b.Connect(to_wheels.get_output_port(), estimator.GetInputPort("w_ref"))
        b.Connect(plant.GetOutputPort("w"), pi.GetInputPort("w"))
        b.Connect(pi.GetOutputPort("tau"), plant.GetInputPort("tau"))
        loop.pi = pi
        if sc.control.feedforward.enabled:
            k_ff, k_default = feedforward_gains(sc)
            ff = b.AddNamedSystem("feedforward", GainScheduledFeedforward(
                k_ff, k_default, sc.control.feedforward.filter_tau_s, sc.estimator.period_s))
            b.Connect(estimator.GetOutputPort("tau_slope"), ff.GetInputPort("tau_slope"))
            b.Connect(estimator.GetOutputPort("soil"), ff.GetInputPort("soil"))
            u_ff = ff.GetOutputPort("u_ff")
            loop.feedforward, loop.k_ff = ff, k_ff
        else:
            u_ff = b.AddNamedSystem("no_feedforward", ConstantVectorSource(np.zeros(2))).get_output_port()
        b.Connect(u_ff, pi.GetInputPort("u_ff"))
        logged.update(tau=pi.GetOutputPort("tau"), u=pi.GetOutputPort("u"), u_ff=u_ff,
                      w_ref=to_wheels.get_output_port(), w_ref_f=pi.GetOutputPort("ref_filtered"),
                      twist=twist)

    if logging:
        for name in ("state", "w", "tilt", "ground", "contact"):
            logged[name] = plant.GetOutputPort(name)
        logged["tau_slope"] = estimator.GetOutputPort("tau_slope")
        # One logger on a C++ Multiplexer of every logged port: one publish
        # event per log period instead of one per port.
        names = list(logged)
        sizes = [logged[n].size() for n in names]
        mux = b.AddNamedSystem("log_mux", Multiplexer(sizes))
        for i, n in enumerate(names):
            b.Connect(logged[n], mux.get_input_port(i))
        loop.logger = LogVectorOutput(mux.get_output_port(), b, sc.log_period_s)
        loop.logger.set_name("log")
        start = 0
        for n, k in zip(names, sizes):
            loop.log_slices[n] = slice(start, start + k)
            start += k
    loop.diagram = b.Build()
    loop.diagram.set_name(sc.name)
    return loop
