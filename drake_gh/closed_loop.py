"""build_closed_loop(scenario): the one function that wires a whole run.

The station (``drake_gh.station``: plant, IMU, slope-torque estimator) and
one controller stack around it (``drake_gh.stacks``, picked by
``command.mode`` or passed in), the stack's torque into the station, and one
logger for the columns the station and the stack name.  The plant is never
changed for any of this: controllers see it only through the station's ports.
"""

import dataclasses

from pydrake.systems.framework import Diagram, DiagramBuilder

from drake_gh.run_log import RunLogger, add_logger
from drake_gh.stacks import stack_for
from drake_gh.stacks.stack import Stack
from drake_gh.station import Station, make_station
from drake_gh.terrain.ground import Ground


@dataclasses.dataclass
class ClosedLoop:
    diagram: Diagram
    station: Station
    stack: Stack
    scenario: object
    run_logger: RunLogger | None = None

    @property
    def plant(self):
        return self.station.plant

    @property
    def estimator(self):
        return self.station.estimator

    @property
    def ground(self) -> Ground:
        return self.station.ground

    @property
    def vehicle(self):
        return self.station.vehicle

    def system(self, name: str):
        """A system of the stack by role (``pi``, ``mpc``, ``feedforward``,
        ``limits``, ...), or None."""
        return self.stack.systems.get(name)

    @property
    def mpc(self):
        return self.system("mpc")

    @property
    def pi(self):
        return self.system("pi")

    @property
    def feedforward(self):
        return self.system("feedforward")

    @property
    def limits(self):
        return self.system("limits")

    @property
    def k_ff(self):
        return self.system("k_ff")

    @property
    def logger(self):
        return self.run_logger.logger if self.run_logger else None


def build_closed_loop(scenario, ground: Ground | None = None, logging: bool = True,
                      stack=None) -> ClosedLoop:
    """The run's diagram.  ``stack``: an ``add_to(builder, station, scenario)
    -> Stack`` function (default: the one ``command.mode`` names)."""
    sc = scenario
    b = DiagramBuilder()
    station = b.AddNamedSystem("station", make_station(sc, ground))
    add = stack if stack is not None else stack_for(sc.command.mode)
    controller = add(b, station, sc)
    if not isinstance(controller, Stack):
        raise TypeError(f"{getattr(add, '__name__', add)} must return a drake_gh.stacks.Stack")
    b.Connect(controller.tau, station.GetInputPort("tau"))
    run_logger = None
    if logging:
        parts = [station.log_part(controller.tau)] + list(controller.log_parts)
        run_logger = add_logger(b, parts, sc.log_period_s)
    diagram = b.Build()
    diagram.set_name(sc.name)
    return ClosedLoop(diagram, station, controller, sc, run_logger)
