"""LoadObserver: the whole load torque on each side's motors, from the applied
torque and the measured wheel speeds.

What it estimates.  Per side, one wheel's share of the robot is modelled as

    J_n dw/dt = tau - tau_load,      J_n = Iyy + m_pw,n R^2

(the wheel's spin inertia plus its quarter of the robot's mass at the nominal
payload, 0 kg by default: the observer is never told the real payload), tau
the torque applied to each wheel of the side (the PI's saturated output) and
w the side's measured speed (mean of its two wheels).  Everything the nominal
inertia does not explain is "load": slope gravity, rolling resistance, soil
damping, Box2D's chassis damping, the payload's extra inertia and the
skid-steer's turning moment.  No soil map, payload or IMU is used.

Steady estimate.  At a constant speed the estimate equals the applied
torque, tau_load = tau; the MVSim wheel step at constant w makes that
C_D w + T_rr + R F_lon, and the chassis at constant body speed v = R w (Box2D
damping v <- v / (1 + 0.1 h), slope force M g sin(phi)) needs
4 F_lon = 0.1 M v + M g sin(phi).  So

    flat:    tau_load = C_D w + T_rr + R (0.1 M R w) / 4
    grade:   the same + R m_pw g sin(phi),   m_pw = M / 4 (the real mass)

(tests/test_load_observer.py checks both in the full plant).

Which observer: an extended state observer (ESO) of the state (w, tau_load),
the load a constant ("random walk") state.  An ESO is a disturbance observer
whose Q-filter is second order, Q = w_o^2 / (s + w_o)^2 with both poles at
the bandwidth w_o.  It is chosen over the first-order Q-filter DOB because
the DOB's estimate depends directly on the measured speed, with a gain
~ w_o J_n: in the loop that adds to the PI's proportional gain, and on a
slipping wheel -- decoupled from the chassis, inertia Iyy = J_n / 14.7 -- the
discrete loop at 1 ms is already unstable from w_o ~ 12 rad/s (K_P 70 alone
gives h K_P / Iyy = 1.82 of the limit 2).  The ESO's estimate is one of its
states (no feedthrough: the loop tau -> estimate -> u_ff -> PI -> tau is
broken by the state) and reaches the speed through one more integration, so
it stays stable with the PI on a slipping wheel up to w_o ~ 370 rad/s
(:func:`closed_loop_eigenvalues`).

Discretisation.  The nominal model with the torque held over a step (ZOH) is
exactly w[k+1] = w[k] + h (tau[k] - tau_load[k]) / J_n, tau_load[k+1] =
tau_load[k]; the observer is its predictor form

    x^[k+1] = Phi x^[k] + Gamma tau[k] + L (w[k] - w^[k]),
    Phi = [[1, -h/J_n], [0, 1]],  Gamma = [h/J_n, 0]

with L = (2 (1 - p), -(1 - p)^2 J_n / h), which puts both eigenvalues of
Phi - L C at p = exp(-w_o h), the exact image of the continuous double pole
-w_o.  On the nominal model a load step is estimated as the discrete
double-pole step: 1 - (1 + k (1 - p) / p) p^k, i.e. 95 % after 4.74 / w_o.
One discrete ``LinearSystem`` (both sides) and a ``Multiplexer``: C++
primitives, no Python per step.

Feeding it forward.  u_ff = K tau_load with K = 1 cancels the whole load
below w_o, speed-dependent damping included (a positive feedback of the
speed, C w): the loop then sees the nominal inertia alone, J_n dw/dt = u_PI,
and the PI on an integrator is stable for any K_P, K_I > 0; the slow pole
sits at about -K_I/K_P, which the reference filter (tau_f = K_P/K_I)
cancels.  :func:`closed_loop_eigenvalues` gives the discrete poles of PI +
observer + the wheel (rolling with the chassis, or slipping), the test
checks them inside the unit circle.  A motion held still whatever the
torque makes the loop an integrator of the torque up to the saturation, as
with any DOB at K = 1.  The skid-steer's yaw is such a motion: the tyres'
lateral friction holds it until a breakaway moment (SPEC section 2), so fed
back side by side (``observer_feedforward: per_side``) the difference of the
two estimates winds the torques up into a growing limit cycle with the MPC
(Test 1 at 70 kg: +-25 N m within 20 s).  The default, ``common_mode``,
feeds both sides the mean of the two estimates -- slope, soil, payload and
damping load both sides alike -- and leaves the yaw mode to the PI.
"""

import dataclasses
import math

import numpy as np

from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LinearSystem, Multiplexer

from drake_gh.control.pi import side_mean_matrix
from drake_gh.plant.vehicle import RobotConfig, VehicleParams, vehicle_params


def nominal_inertia(vehicle: VehicleParams) -> float:
    """J_n = Iyy + m_pw R^2 of ``vehicle`` (the nominal payload's params)."""
    return vehicle.wheel_spin_inertia_kgm2 + vehicle.mass_per_wheel_kg * vehicle.wheel_radius_m ** 2


def nominal_vehicle(robot: RobotConfig, nominal_payload_kg: float) -> VehicleParams:
    """The robot's params with the nominal payload in place of the real one."""
    return vehicle_params(dataclasses.replace(robot, payload_kg=nominal_payload_kg))


def observer_gains(bandwidth_radps: float, period_s: float, inertia: float) -> tuple:
    """(l_w, l_d): both observer eigenvalues at exp(-bandwidth h)."""
    p = math.exp(-bandwidth_radps * period_s)
    return 2.0 * (1.0 - p), -(1.0 - p) ** 2 * inertia / period_s


def observer_matrices(bandwidth_radps: float, period_s: float, inertia: float):
    """(A, B, C) of both sides; state [w^_L, w^_R, tau_load_L, tau_load_R],
    input [tau (2), w (4 wheels)], output tau_load (2)."""
    h, j = period_s, inertia
    lw, ld = observer_gains(bandwidth_radps, h, j)
    I2, Z2 = np.eye(2), np.zeros((2, 2))
    S = side_mean_matrix()
    A = np.block([[(1.0 - lw) * I2, -h / j * I2], [-ld * I2, I2]])
    B = np.block([[h / j * I2, lw * S], [Z2, ld * S]])
    C = np.hstack([Z2, I2])
    return A, B, C


class LoadObserver(Diagram):
    """Inputs ``tau`` (2: torque applied to each wheel of the side, L, R) and
    ``w`` (4 wheel speeds); output ``tau_load`` (2) [N m], a state (no direct
    feedthrough).  ``inertia``: J_n; the observer's discrete period
    ``period_s`` (the physics period)."""

    def __init__(self, bandwidth_radps: float, period_s: float, inertia: float):
        super().__init__()
        A, B, C = observer_matrices(bandwidth_radps, period_s, inertia)
        b = DiagramBuilder()
        inputs = b.AddNamedSystem("observer_inputs", Multiplexer([2, 4]))
        eso = b.AddNamedSystem("eso", LinearSystem(A, B, C, np.zeros((2, 6)), period_s))
        b.Connect(inputs.get_output_port(), eso.get_input_port())
        b.ExportInput(inputs.get_input_port(0), "tau")
        b.ExportInput(inputs.get_input_port(1), "w")
        b.ExportOutput(eso.get_output_port(), "tau_load")
        b.BuildInto(self)
        self.set_name("load_observer")


def make_load_observer(config, robot: RobotConfig, period_s: float) -> LoadObserver:
    """The observer of a ``FeedforwardConfig`` for ``robot`` at ``period_s``."""
    j_n = nominal_inertia(nominal_vehicle(robot, config.observer_nominal_payload_kg))
    return LoadObserver(config.observer_bandwidth_radps, period_s, j_n)


# --------------------------------------------------------------------------
# Closed-loop analysis: PI + observer + one wheel, linear, at the physics period
# --------------------------------------------------------------------------


@dataclasses.dataclass(frozen=True)
class WheelModel:
    """One wheel in MVSim's step (SPEC section 2), linearised.

    ``rolling``: the no-slip impulse ties the wheel to its share ``mass`` of
    the chassis (states v, w: w[k+1] = v[k]/R, v[k+1] = (v + h F/m)/(1 + c h),
    R F = tau - C_D w - Iyy (v/R - w)/h, c = ``damping``); ``slipping``: the
    force clamped at F_max, the wheel alone (w[k+1] = w + h (tau - C_D w)/Iyy),
    the smallest inertia the loop can see."""

    kind: str
    spin_inertia: float
    radius: float
    c_d: float
    mass: float = 0.0
    damping: float = 0.1

    @classmethod
    def of(cls, kind: str, vehicle: VehicleParams, c_d: float) -> "WheelModel":
        return cls(kind, vehicle.wheel_spin_inertia_kgm2, vehicle.wheel_radius_m, c_d,
                   vehicle.mass_per_wheel_kg, vehicle.linear_damping_per_s)

    def matrices(self, h: float):
        """(A, b, c): x[k+1] = A x + b tau, w = c x."""
        iyy, cd = self.spin_inertia, self.c_d
        if self.kind == "slipping":
            return np.array([[1.0 - h * cd / iyy]]), np.array([h / iyy]), np.array([1.0])
        if self.kind == "rolling":
            m, r, c = self.mass, self.radius, self.damping
            fr = np.array([-iyy / (r * h), -cd + iyy / h])        # R F, without tau
            A = np.vstack([(np.array([1.0, 0.0]) + h / m * fr / r) / (1 + c * h),
                           [1.0 / r, 0.0]])
            return A, np.array([h / (m * r) / (1 + c * h), 0.0]), np.array([0.0, 1.0])
        raise ValueError(f"unknown wheel model {self.kind!r}")


def closed_loop_eigenvalues(pi, bandwidth_radps: float, period_s: float, inertia: float,
                            k: float, wheel: WheelModel) -> np.ndarray:
    """Eigenvalues of one side's discrete loop: ``SpeedPi`` (``pi``, its
    PiConfig; unsaturated, so the anti-windup term is zero; the reference
    filter is outside the loop and the reference does not move the poles),
    the observer, u_ff = ``k`` tau_load and ``wheel``.  ``k = 0`` is the PI
    alone with the observer watching.  State [wheel..., I, w^, tau_load^]."""
    h, j = period_s, inertia
    s = wheel.radius if pi.error_unit == "m_per_s" else 1.0
    kp, ki = pi.kp * s, pi.ki * s
    lw, ld = observer_gains(bandwidth_radps, h, j)
    A_p, b_p, c_p = wheel.matrices(h)
    n_p = len(c_p)
    n = n_p + 3
    i_I, i_wh, i_d = n_p, n_p + 1, n_p + 2
    w_sel = np.concatenate([c_p, np.zeros(3)])
    tau = -kp * w_sel                              # tau = -K_P w + I + k tau_load^
    tau[i_I] += 1.0
    tau[i_d] += k
    A = np.zeros((n, n))
    A[:n_p, :n_p] = A_p
    A[:n_p] += np.outer(b_p, tau)
    A[i_I] = -h * ki * w_sel
    A[i_I, i_I] += 1.0
    A[i_wh] = h / j * tau + lw * w_sel
    A[i_wh, i_wh] += 1.0 - lw
    A[i_wh, i_d] += -h / j
    A[i_d] = ld * w_sel
    A[i_d, i_wh] += -ld
    A[i_d, i_d] += 1.0
    return np.linalg.eigvals(A)
