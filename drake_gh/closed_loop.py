"""build_closed_loop(scenario): the one function that wires a whole run.

It adds the plant sub-diagram, what commands it (for now the open-loop torque
profile), the slope-torque estimator and the loggers, and returns them with
handles.  Scripts, tests and benchmarks all build through here.
"""

import dataclasses

from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput, VectorLogSink

from drake_gh.control.torque_profile import torque_profile_source
from drake_gh.estimation.slope_torque import SlopeTorqueEstimator
from drake_gh.plant.plant import Plant
from drake_gh.plant.vehicle import VehicleParams, vehicle_params
from drake_gh.scenario import Scenario
from drake_gh.terrain.ground import Ground, build_ground


@dataclasses.dataclass
class ClosedLoop:
    diagram: Diagram
    plant: Plant
    estimator: SlopeTorqueEstimator
    loggers: dict            # name -> VectorLogSink
    scenario: Scenario
    ground: Ground
    vehicle: VehicleParams


def build_closed_loop(scenario: Scenario, ground: Ground | None = None,
                      logging: bool = True) -> ClosedLoop:
    ground = ground or build_ground(scenario)
    vehicle = vehicle_params(scenario.robot)
    b = DiagramBuilder()
    plant = b.AddNamedSystem("plant", Plant(scenario, ground, vehicle))

    if scenario.command.mode == "torque_profile":
        command = b.AddNamedSystem(
            "torque_profile", torque_profile_source(scenario.command.torque_profile,
                                                    scenario.duration_s))
        tau_port = command.get_output_port()
    else:  # validated in scenario.py
        raise ValueError(f"unknown command mode {scenario.command.mode!r}")
    b.Connect(tau_port, plant.GetInputPort("tau"))

    estimator = b.AddNamedSystem("slope_torque_estimator", SlopeTorqueEstimator(
        scenario.estimator, vehicle, ground.soil_coefficients))
    b.Connect(plant.GetOutputPort("tilt"), estimator.GetInputPort("tilt"))
    b.Connect(plant.GetOutputPort("w"), estimator.GetInputPort("w"))
    b.Connect(plant.GetOutputPort("ground"), estimator.GetInputPort("ground"))
    b.Connect(plant.GetOutputPort("state"), estimator.GetInputPort("state"))

    loggers = {}
    if logging:
        period = scenario.log_period_s
        for name in ("state", "w", "tilt", "ground", "contact"):
            loggers[name] = LogVectorOutput(plant.GetOutputPort(name), b, period)
        loggers["tau"] = LogVectorOutput(tau_port, b, period)
        loggers["tau_slope"] = LogVectorOutput(estimator.GetOutputPort("tau_slope"), b, period)
        for name, sink in loggers.items():
            sink.set_name(f"log_{name}")
    diagram = b.Build()
    diagram.set_name(scenario.name)
    return ClosedLoop(diagram, plant, estimator, loggers, scenario, ground, vehicle)
