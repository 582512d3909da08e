"""VehicleDynamics: TerrainFriction, WheelMotors and Chassis in one step.

The physics of the three systems, called in the order MVSim's vehicle step
runs them (friction from the start-of-step state, then the wheel spins and
the body), inside a single discrete update.  It computes exactly what the
wired ``TerrainFriction`` -> ``WheelMotors`` / ``Chassis`` diagram computes
(``tests/test_plant.py`` checks the two against each other), with one Python
callback per physics step instead of one per system: the plant's default
wiring, since at 1 kHz the per-callback cost of Drake's Python systems
dominates.  Set ``plant_wiring: modular`` in a scenario to run the
separate systems instead.
"""

from pydrake.systems.framework import LeafSystem

from drake_gh.plant.chassis import ChassisStep
from drake_gh.plant.layout import ContactIndex, N_WHEELS, StateIndex
from drake_gh.plant.terrain_friction import TerrainFriction
from drake_gh.plant.vehicle import VehicleParams
from drake_gh.plant.wheel_motors import spin_update


class VehicleDynamics(LeafSystem):
    """Input ``tau`` (2: L, R); outputs ``x`` = [state (6), w (4)] (the
    state, no feedthrough; the plant splits it with a C++ Demultiplexer) and
    ``contact`` (ContactIndex) for the current state and torque: the forces
    the next step will apply.  One state vector, because every access to a
    Drake vector from Python costs microseconds at 1 kHz."""

    def __init__(self, friction: TerrainFriction, vehicle: VehicleParams, period_s: float):
        super().__init__()
        self._friction = friction
        self._contact = friction.contact
        self._chassis = ChassisStep(vehicle, period_s)
        self._k = period_s / vehicle.wheel_spin_inertia_kgm2
        self._tau = self.DeclareVectorInputPort("tau", 2)
        x = self.DeclareDiscreteState(StateIndex.SIZE + N_WHEELS)
        self.DeclarePeriodicDiscreteUpdateEvent(period_s, 0.0, self._step)
        self.DeclareForcedDiscreteUpdateEvent(self._step)  # CalcForcedDiscreteVariableUpdate
        self.DeclareStateOutputPort("x", x)
        self.DeclareVectorOutputPort(
            "contact", ContactIndex.SIZE, self._calc_contact,
            prerequisites_of_calc={self.xd_ticket(),
                                   self.input_port_ticket(self._tau.get_index())})

    def _step(self, context, discrete_state):
        x = context.get_discrete_state_vector().value().tolist()
        state, w = x[:6], x[6:]
        tau = self._tau.Eval(context).tolist()
        contact = self._contact(w, state, tau)
        discrete_state.set_value(self._chassis(state, contact)
                                 + spin_update(w, tau, contact, self._k))

    def _calc_contact(self, context, output):
        x = context.get_discrete_state_vector().value().tolist()
        output.SetFromVector(self._contact(x[6:], x[:6], self._tau.Eval(context).tolist()))

    def set_state(self, context, state, w) -> None:
        context.SetDiscreteState(list(state) + list(w))
