"""Open loop: the station driven by the scenario's torque profile per side."""

from drake_gh.control.torque_profile import torque_profile_source
from drake_gh.stacks.stack import Stack


def add_to(builder, station, scenario) -> Stack:
    sc = scenario
    source = builder.AddNamedSystem(
        "torque_profile", torque_profile_source(sc.command.torque_profile, sc.duration_s))
    return Stack(tau=source.get_output_port(), systems={"torque_profile": source})
