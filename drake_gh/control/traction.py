"""TractionLimit: each side's motor torque bounded by what its wheels' ground
can carry (traction control in the inner loop).

By the tyre law of the soil under a wheel (``drake_gh.terrain.soil``),
R F_lon = tau - C_D w - T_rr - Iyy w_dot, so the torque that keeps
|F_lon| <= share * F_rmax lies in the window

    tau in [C_D w + T_rr + Iyy w_dot - share F_rmax R,  C_D w + T_rr + Iyy w_dot + share F_rmax R]

(``SoilModel.torque_window``).  Both wheels of a side get the same torque, so
the side's window is the intersection of its two wheels' windows (front and
rear may stand on different soils at a sector border), intersected with the
motor's own +-max_torque.  The soil under each wheel is the map's (the
station's ``ground`` port), w the measured wheel speeds, w_dot their change
over the last period.  The windows are state, updated every ``period_s``;
the output clamps the PI's torque into them at every step.

The skid-steer needs a margin of its own to turn: every yaw rate slides the
wheels sideways at F_max, and the drive moment beats the lateral friction
moment only when |F_lon| > 4 F_max 0.265 / (4 0.3) = 0.883 F_max (SPEC 2).  A
window of 0.9 F_rmax leaves almost no yaw authority, so while the commanded
yaw rate is at least ``turn_omega_radps`` (a row-end turn) the share is
``turn_share`` (default 1: up to the friction limit, slip not forced by the
controller but no margin either).

Ports: inputs ``tau_pi`` (2, the PI's saturated torque), ``w`` (4), ``ground``
(GroundIndex), ``twist`` (2: v, omega commanded); outputs ``tau`` (2, the
torque applied) and ``window`` (4: tau_min L, R, tau_max L, R), state.
"""

import dataclasses

import numpy as np

from pydrake.systems.framework import BasicVector, LeafSystem

from drake_gh.constants import WHEEL_SIDE
from drake_gh.plant.layout import GroundIndex
from drake_gh.schema import in_range, non_negative, positive


@dataclasses.dataclass
class TractionConfig:
    """Traction limit in the inner loop (``control.traction``)."""

    enabled: bool = False
    # Share of the friction limit F_rmax = mu m g a wheel's |F_lon| may use
    # (0.9: the 10 % margin of EN ISO 3691-4).
    safety_factor: float = 0.9
    # The share while the commanded yaw rate is at least turn_omega_radps.
    turn_share: float = 1.0
    turn_omega_radps: float = 0.15
    period_s: float = 0.005

    def check(self, path: str = "control.traction") -> None:
        in_range(self.safety_factor, 0, 1, f"{path}.safety_factor", lo_open=True)
        in_range(self.turn_share, 0, 1.5, f"{path}.turn_share", lo_open=True)
        non_negative(self, ("turn_omega_radps",), path)
        positive(self, ("period_s",), path)


class TractionLimit(LeafSystem):
    window_columns = ("tau_min_l", "tau_min_r", "tau_max_l", "tau_max_r")

    def __init__(self, config: TractionConfig, soils: dict, vehicle, max_torque_nm: float):
        super().__init__()
        self._cfg = config
        self._soils = dict(soils)
        self._m = vehicle.mass_per_wheel_kg
        self._R = vehicle.wheel_radius_m
        self._Iyy = vehicle.wheel_spin_inertia_kgm2
        self._max = max_torque_nm
        self._tau_pi = self.DeclareVectorInputPort("tau_pi", 2)
        self._w = self.DeclareVectorInputPort("w", 4)
        self._ground = self.DeclareVectorInputPort("ground", GroundIndex.SIZE)
        self._twist = self.DeclareVectorInputPort("twist", 2)
        # State: window (4) then the wheel speeds of the last update (4).
        init = [-max_torque_nm, -max_torque_nm, max_torque_nm, max_torque_nm] + [0.0] * 4
        self._x = self.DeclareDiscreteState(np.array(init))
        self.DeclarePeriodicDiscreteUpdateEvent(config.period_s, 0.0, self._update)
        self.DeclareForcedDiscreteUpdateEvent(self._update)
        self.DeclareInitializationDiscreteUpdateEvent(self._initialise)
        tickets = {self.xd_ticket(), self.input_port_ticket(self._tau_pi.get_index())}
        self.DeclareVectorOutputPort("tau", BasicVector(2), self._calc_tau,
                                     prerequisites_of_calc=tickets)
        self.DeclareVectorOutputPort("window", BasicVector(4), self._calc_window,
                                     prerequisites_of_calc={self.xd_ticket()})

    def windows(self, w, w_prev, wheel_soils, omega_cmd: float) -> list:
        """[tau_min L, R, tau_max L, R] for wheel speeds w (4), the speeds one
        period earlier, the soil id under each wheel and the commanded yaw rate."""
        cfg = self._cfg
        share = cfg.turn_share if abs(omega_cmd) >= cfg.turn_omega_radps else cfg.safety_factor
        lo, hi = [-self._max, -self._max], [self._max, self._max]
        for i, side in enumerate(WHEEL_SIDE):
            w_dot = (w[i] - w_prev[i]) / cfg.period_s
            a, b = self._soils[int(wheel_soils[i])].torque_window(
                self._m, w[i], w_dot, self._R, self._Iyy, share)
            lo[side] = max(lo[side], a)
            hi[side] = min(hi[side], b)
        for side in (0, 1):
            if lo[side] > hi[side]:      # no torque keeps the margin: the least harm
                lo[side] = hi[side] = 0.5 * (lo[side] + hi[side])
        return lo + hi

    def _initialise(self, context, discrete_state):
        w = self._w.Eval(context).tolist()
        ground = self._ground.Eval(context)
        soils = ground[GroundIndex.WHEEL_SOIL:GroundIndex.WHEEL_SOIL + 4]
        discrete_state.get_mutable_vector().SetFromVector(
            self.windows(w, w, soils, float(self._twist.Eval(context)[1])) + w)

    def _update(self, context, discrete_state):
        x = context.get_discrete_state_vector().value()
        w = self._w.Eval(context).tolist()
        ground = self._ground.Eval(context)
        soils = ground[GroundIndex.WHEEL_SOIL:GroundIndex.WHEEL_SOIL + 4]
        window = self.windows(w, x[4:8].tolist(), soils, float(self._twist.Eval(context)[1]))
        discrete_state.get_mutable_vector().SetFromVector(window + w)

    def _calc_tau(self, context, output):
        x = context.get_discrete_state_vector().value()
        t = self._tau_pi.Eval(context)
        output.SetFromVector([min(max(t[0], x[0]), x[2]), min(max(t[1], x[1]), x[3])])

    def _calc_window(self, context, output):
        output.SetFromVector(context.get_discrete_state_vector().value()[:4])
