"""TerrainFriction: MVSim's DefaultFriction, per wheel, at the physics period.

Per wheel i, from the quantities at the start of the step (SPEC section 2)::

    v_w   = body-frame velocity of the wheel centre = (vx - W y_i, vy + W x_i)
    Fmax  = mu m_p g
    F_lat = clamp(-v_w.y m_p / h, +-Fmax)       impulse that cancels lateral slip
    a_des = (v_w.x / R - w_i) / h               spin change for rolling without slip
    T_rr  = C_rr m_p g R tanh(100 w_i)          rolling resistance (switchable)
    t_eff = tau_i - C_D w_i - T_rr
    F_lon = clamp((t_eff - Iyy a_des) / R, +-Fmax)

The wheel spin update w_i += h (t_eff - R F_lon)/Iyy belongs to
``WheelMotors``; this system hands it the load torque C_D w + T_rr + R F_lon.
The tyre forces act on the body at the wheel positions; their sum (world
frame) goes to ``Chassis``, with the slope gravity force beside it.

The soil under each wheel and the slope come from the ``GroundProbe`` (the
same one the ``Terrain`` system reports), queried here once per step as
MVSim's friction queries its zones: one Python callback per physics step
carries everything the ground does to the robot.
"""

import math

from pydrake.systems.framework import LeafSystem

from drake_gh.plant.ground_probe import GroundProbe
from drake_gh.plant.layout import ContactIndex, StateIndex
from drake_gh.plant.vehicle import G, WHEEL_SIDE, VehicleParams


class TerrainFriction(LeafSystem):
    """Inputs ``w`` (4 wheel speeds), ``state`` (chassis), ``tau`` (motor
    torque per side L, R); output ``contact`` (ContactIndex)."""

    def __init__(self, probe: GroundProbe, vehicle: VehicleParams, period_s: float,
                 rolling_resistance: bool = True):
        super().__init__()
        self.probe = probe
        self._h = period_s
        self._wheel_data = tuple((x, y, side) for (x, y), side
                                 in zip(vehicle.wheel_xy_m, WHEEL_SIDE))
        self._m_p = vehicle.mass_per_wheel_kg
        self._R = vehicle.wheel_radius_m
        self._Iyy = vehicle.wheel_spin_inertia_kgm2
        self._rr = bool(rolling_resistance)
        assert (ContactIndex.LOAD_TORQUE, ContactIndex.FORCE_X, ContactIndex.F_LON,
                ContactIndex.F_LAT, ContactIndex.F_MAX, ContactIndex.SLIP,
                ContactIndex.GRAVITY_X, ContactIndex.SIZE) == (0, 4, 7, 11, 15, 19, 23, 25)
        self._w = self.DeclareVectorInputPort("w", 4)
        self._state = self.DeclareVectorInputPort("state", StateIndex.SIZE)
        self._tau = self.DeclareVectorInputPort("tau", 2)
        tickets = {self.input_port_ticket(p.get_index())
                   for p in (self._w, self._state, self._tau)}
        self.DeclareVectorOutputPort("contact", ContactIndex.SIZE, self._calc_contact,
                                     prerequisites_of_calc=tickets)

    def contact(self, w, state, tau, ground=None) -> list:
        """The ``contact`` vector from plain sequences (used by the port and
        tests); ``ground`` (GroundIndex) defaults to the probe at the pose."""
        h, m_p, R = self._h, self._m_p, self._R
        x, y, theta, vxw, vyw, om = state
        if ground is None:
            ground = self.probe.sample(x, y, theta)
        c, s = math.cos(theta), math.sin(theta)
        vx = c * vxw + s * vyw
        vy = -s * vxw + c * vyw
        m_p_g = m_p * G
        lat_gain = m_p / h                  # impulse that cancels lateral speed
        spin_gain = self._Iyy / (R * h)     # Iyy alpha_des / R, per rad/s of spin error
        rr_gain = m_p_g * R if self._rr else 0.0
        load, f_lons, f_lats, f_maxs, slips = [], [], [], [], []
        fx = fy = mz = 0.0
        for i, (xi, yi, side) in enumerate(self._wheel_data):
            f_max = ground[i] * m_p_g
            c_d = ground[4 + i]
            wi = w[i]
            f_lat = -(vy + om * xi) * lat_gain
            if f_lat > f_max:
                f_lat = f_max
            elif f_lat < -f_max:
                f_lat = -f_max
            t_rr = ground[8 + i] * rr_gain * math.tanh(100.0 * wi) if rr_gain else 0.0
            t_eff = tau[side] - c_d * wi - t_rr
            f_lon = t_eff / R - spin_gain * ((vx - om * yi) / R - wi)
            slip = 0.0
            if f_lon > f_max:
                f_lon, slip = f_max, 1.0
            elif f_lon < -f_max:
                f_lon, slip = -f_max, 1.0
            load.append(c_d * wi + t_rr + R * f_lon)
            f_lons.append(f_lon)
            f_lats.append(f_lat)
            f_maxs.append(f_max)
            slips.append(slip)
            fx += f_lon
            fy += f_lat
            mz += xi * f_lat - yi * f_lon
        return (load + [c * fx - s * fy, s * fx + c * fy, mz] + f_lons + f_lats + f_maxs
                + slips + [ground[12], ground[13]])

    def _calc_contact(self, context, output):
        output.SetFromVector(self.contact(
            self._w.Eval(context).tolist(), self._state.Eval(context).tolist(),
            self._tau.Eval(context).tolist()))
