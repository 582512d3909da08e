"""WheelMotors: the four wheel spin states.

    w_i[k+1] = w_i[k] + h (tau_side(i) - load_i) / Iyy

with both wheels of a side driven by the same motor torque (left: LF, LR;
right: RF, RR) and ``load`` the torque the ground takes from each wheel
(``TerrainFriction``: C_D w + T_rr + R F_lon).  The update is linear, so it is
built from Drake's C++ ``Multiplexer`` and discrete ``LinearSystem``: no
Python runs per step.  The output ``w`` is the state (no feedthrough).
"""

import numpy as np

from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LinearSystem, Multiplexer

from drake_gh.plant.layout import ContactIndex, N_WHEELS
from drake_gh.constants import WHEEL_SIDE
from drake_gh.plant.vehicle import VehicleParams


class WheelMotors(Diagram):
    """Inputs ``tau`` (2: L, R) and ``contact``; output ``w`` (4, rad/s)."""

    def __init__(self, vehicle: VehicleParams, period_s: float):
        super().__init__()
        h, iyy = period_s, vehicle.wheel_spin_inertia_kgm2
        n_in = 2 + ContactIndex.SIZE
        B = np.zeros((N_WHEELS, n_in))
        for i, side in enumerate(WHEEL_SIDE):
            B[i, side] = h / iyy
            B[i, 2 + ContactIndex.LOAD_TORQUE + i] = -h / iyy
        b = DiagramBuilder()
        mux = b.AddNamedSystem("mux", Multiplexer([2, ContactIndex.SIZE]))
        spin = b.AddNamedSystem("spin", LinearSystem(
            np.eye(N_WHEELS), B, np.eye(N_WHEELS), np.zeros((N_WHEELS, n_in)), period_s))
        b.Connect(mux.get_output_port(), spin.get_input_port())
        b.ExportInput(mux.get_input_port(0), "tau")
        b.ExportInput(mux.get_input_port(1), "contact")
        b.ExportOutput(spin.get_output_port(), "w")
        b.BuildInto(self)
        self.set_name("wheel_motors")
        self._spin = spin

    def set_wheel_speeds(self, context, w) -> None:
        """Sets the initial wheel speeds in this system's context."""
        self.GetMutableSubsystemContext(self._spin, context).SetDiscreteState(np.asarray(w, float))
