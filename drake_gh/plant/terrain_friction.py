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


def make_tyre(period_s: float, vehicle: VehicleParams, rolling_resistance: bool = True):
    """The per-wheel friction law above as a function of plain floats::

        tyre((mu, c_d, c_rr), x_i, y_i, w_i, tau_i, vx, vy, om)
            -> (F_lat, F_lon, load torque, F_max, slip)

    (vx, vy) the body-frame velocity of the chassis, om its yaw rate.  One
    function for the ``contact`` port and the fused ``VehicleDynamics`` step, its
    constants bound once (it runs four times per physics step)."""
    h = period_s
    m_p = vehicle.mass_per_wheel_kg
    R = vehicle.wheel_radius_m
    m_p_g = m_p * G
    lat_gain = m_p / h                                   # impulse that cancels lateral speed
    spin_gain = vehicle.wheel_spin_inertia_kgm2 / (R * h)  # Iyy alpha_des / R per rad/s
    rr_gain = m_p_g * R if rolling_resistance else 0.0
    tanh = math.tanh

    def tyre(soil, xi, yi, wi, tau, vx, vy, om):
        mu, c_d, c_rr = soil
        f_max = mu * m_p_g
        f_lat = -(vy + om * xi) * lat_gain
        if f_lat > f_max:
            f_lat = f_max
        elif f_lat < -f_max:
            f_lat = -f_max
        t_rr = c_rr * rr_gain * tanh(100.0 * wi) if rr_gain else 0.0
        t_eff = tau - c_d * wi - t_rr
        f_lon = t_eff / R - spin_gain * ((vx - om * yi) / R - wi)
        slip = 0.0
        if f_lon > f_max:
            f_lon = f_max
            slip = 1.0
        elif f_lon < -f_max:
            f_lon = -f_max
            slip = 1.0
        return f_lat, f_lon, c_d * wi + t_rr + R * f_lon, f_max, slip

    return tyre


class TerrainFriction(LeafSystem):
    """Inputs ``w`` (4 wheel speeds), ``state`` (chassis), ``tau`` (motor
    torque per side L, R); output ``contact`` (ContactIndex)."""

    def __init__(self, probe: GroundProbe, vehicle: VehicleParams, period_s: float,
                 rolling_resistance: bool = True):
        super().__init__()
        self.probe = probe
        self.wheel_data = tuple((x, y, side) for (x, y), side
                                in zip(vehicle.wheel_xy_m, WHEEL_SIDE))
        self.tyre = make_tyre(period_s, vehicle, rolling_resistance)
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
        x, y, theta, vxw, vyw, om = state
        c, s = math.cos(theta), math.sin(theta)
        if ground is None:
            *soils, fgx, fgy = self.probe.under_wheels(x, y, c, s)[:6]
        else:
            soils = [(ground[i], ground[4 + i], ground[8 + i]) for i in range(4)]
            fgx, fgy = ground[12], ground[13]
        vx = c * vxw + s * vyw
        vy = -s * vxw + c * vyw
        tyre = self.tyre
        load, f_lons, f_lats, f_maxs, slips = [], [], [], [], []
        fx = fy = mz = 0.0
        for soil, (xi, yi, side), wi in zip(soils, self.wheel_data, w):
            f_lat, f_lon, ld, f_max, slip = tyre(soil, xi, yi, wi, tau[side], vx, vy, om)
            load.append(ld)
            f_lons.append(f_lon)
            f_lats.append(f_lat)
            f_maxs.append(f_max)
            slips.append(slip)
            fx += f_lon
            fy += f_lat
            mz += xi * f_lat - yi * f_lon
        return (load + [c * fx - s * fy, s * fx + c * fy, mz] + f_lons + f_lats + f_maxs
                + slips + [fgx, fgy])

    def _calc_contact(self, context, output):
        output.SetFromVector(self.contact(
            self._w.Eval(context).tolist(), self._state.Eval(context).tolist(),
            self._tau.Eval(context).tolist()))
