"""SpeedPiStopReset: SpeedPi with MVSim's stop-and-reset (``control.pi.stop_reset``).

MVSim's ``twist_pid`` (VehicleDifferential_ControllerTwistPID.cpp) looks, every
control step, at the side setpoints (after the reference filter) and the
sides' measured linear speeds, in m/s whatever the PI's error unit::

    zero    = |R r_f,L| < 0.001 and |R r_f,R| < 0.001
    stopped = zero and |R w_L| < 0.05 and |R w_R| < 0.05

- ``stopped``: both torques (and ``u``) are exactly 0, and both PIs are reset:
  the integral is zeroed, and so is the reference filter's state when the
  command r itself is zero (|R r| < 0.001 on both sides).  MVSim zeroes the
  filter's state at every reset; but the zero test reads the filtered
  setpoint, so from rest a command step r is filtered to (1 - a) r, found
  zero, reset, and the robot never starts unless R r > 0.001/(1 - a) m/s
  (1.75 m/s at h = 1 ms and tau_f = 1.75 s).  Keeping the filter's state
  while the command is nonzero lets it rise past 0.001 m/s in a few steps;
  elsewhere the two coincide (at a reset the filter's state is below
  0.001 m/s anyway).
- ``zero`` while still moving: the PI runs as usual and each side's torque is
  clamped so that it can only oppose that side's motion (w > 0: tau <= 0;
  w < 0: tau >= 0), so that the integral cannot push the robot back through
  zero ("rebound").  The anti-windup term sees the PI's saturated torque, not
  the clamped one, as in MVSim (with ``applied_torque_input`` it sees the
  applied torque, which includes the clamp).
- otherwise: SpeedPi's equations (pi.py), step for step.

Resetting a state on a condition is not something the C++ primitives SpeedPi
is made of can do, so this is one LeafSystem evaluated in Python each step;
it has SpeedPi's ports and is used only when ``stop_reset`` is on.
"""

import math

import numpy as np

from pydrake.systems.framework import BasicVector, EventStatus, LeafSystem

from drake_gh.control.pi import PiConfig, side_mean_matrix

# MVSim's thresholds on the side's linear speed [m/s].
ZERO_SETPOINT_MPS = 0.001
STOP_SPEED_MPS = 0.05


class SpeedPiStopReset(LeafSystem):
    """Discrete state [I (2), r_f (2)] at the physics period; r_f stays 0 and
    ``ref_filtered`` passes ``w_ref`` through when the filter is off."""

    def __init__(self, gains: PiConfig, period_s: float, wheel_radius_m: float,
                 applied_torque_input: bool = False):
        super().__init__()
        self.gains = gains
        self.filtered = gains.ref_filter_tau_s > 0.0
        self._h = period_s
        self._R = wheel_radius_m
        self._s = wheel_radius_m if gains.error_unit == "m_per_s" else 1.0
        self._kaw = gains.k_aw if gains.anti_windup else 0.0
        self._a = math.exp(-period_s / gains.ref_filter_tau_s) if self.filtered else 0.0
        self._tau_max = gains.max_torque_nm
        self._S = side_mean_matrix()
        self._applied = applied_torque_input
        self._r = self.DeclareVectorInputPort("w_ref", 2)
        self._w = self.DeclareVectorInputPort("w", 4)
        self._u_ff = self.DeclareVectorInputPort("u_ff", 2)
        if applied_torque_input:
            self._tau_applied = self.DeclareVectorInputPort("tau_applied", 2)
        self._x = self.DeclareDiscreteState(4)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)      # as LinearSystem does
        # tau and u do not depend on tau_applied (no algebraic loop through a limit)
        deps = {self.discrete_state_ticket(self._x),
                self.input_port_ticket(self._w.get_index()),
                self.input_port_ticket(self._u_ff.get_index())}
        if not self.filtered:
            deps.add(self.input_port_ticket(self._r.get_index()))
        self.DeclareVectorOutputPort("tau", 2, self._calc_tau, deps)
        self.DeclareVectorOutputPort("u", 2, self._calc_u, deps)
        if self.filtered:
            self.DeclareVectorOutputPort("ref_filtered", 2, self._calc_rf,
                                         {self.discrete_state_ticket(self._x)})
        else:
            self.DeclareVectorOutputPort("ref_filtered", 2, self._calc_rf,
                                         {self.input_port_ticket(self._r.get_index())})
        self.DeclareVectorOutputPort("integral", 2, self._calc_integral,
                                     {self.discrete_state_ticket(self._x)})
        self.set_name("speed_pi")

    def _setpoint(self, context, x):
        return x[2:] if self.filtered else self._r.Eval(context)

    def _step(self, context):
        """(u, tau, sat(u), stopped) at this step."""
        x = context.get_discrete_state(self._x).get_value()
        r_f = self._setpoint(context, x)
        w_side = self._S @ self._w.Eval(context)
        R = self._R
        zero = bool(np.all(np.abs(R * r_f) < ZERO_SETPOINT_MPS))
        if zero and np.all(np.abs(R * w_side) < STOP_SPEED_MPS):
            z = np.zeros(2)
            return z, z, z, True
        u = self.gains.kp * self._s * (r_f - w_side) + x[:2] + self._u_ff.Eval(context)
        sat = np.clip(u, -self._tau_max, self._tau_max)
        tau = sat.copy()
        if zero:
            tau = np.where(w_side > 0.0, np.minimum(tau, 0.0),
                           np.where(w_side < 0.0, np.maximum(tau, 0.0), tau))
        return u, tau, sat, False

    def _calc_tau(self, context, out: BasicVector):
        out.SetFromVector(self._step(context)[1])

    def _calc_u(self, context, out: BasicVector):
        out.SetFromVector(self._step(context)[0])

    def _calc_rf(self, context, out: BasicVector):
        x = context.get_discrete_state(self._x).get_value()
        out.SetFromVector(self._setpoint(context, x))

    def _calc_integral(self, context, out: BasicVector):
        out.SetFromVector(context.get_discrete_state(self._x).get_value()[:2])

    def _update(self, context, state):
        x = context.get_discrete_state(self._x).get_value()
        r = self._r.Eval(context)
        u, _, sat, stopped = self._step(context)
        new = np.zeros(4)
        if stopped:
            # the filter restarts from 0 when the command itself is zero (see
            # the module's docstring for why not otherwise)
            zero_cmd = np.all(np.abs(self._R * r) < ZERO_SETPOINT_MPS)
            r_f_now = np.zeros(2) if zero_cmd else x[2:]
        else:
            r_f = self._setpoint(context, x)
            e = self._s * (r_f - self._S @ self._w.Eval(context))
            tau = self._tau_applied.Eval(context) if self._applied else sat
            new[:2] = x[:2] + self._h * (self.gains.ki * e + self._kaw * (tau - u))
            r_f_now = x[2:]
        if self.filtered:
            new[2:] = self._a * r_f_now + (1.0 - self._a) * r
        state.get_mutable_vector(self._x).SetFromVector(new)
        return EventStatus.Succeeded()
