"""What a controller stack hands back to the builder."""

import dataclasses


@dataclasses.dataclass
class Stack:
    """What a stack hands back: the torque port that drives the station, its
    log parts and handles to its systems (for tests and scripts)."""

    tau: object
    log_parts: list = dataclasses.field(default_factory=list)
    systems: dict = dataclasses.field(default_factory=dict)
