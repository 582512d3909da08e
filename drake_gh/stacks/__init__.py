"""Controller stacks: each one module with one ``add_to(builder, station,
scenario) -> Stack`` that adds a controller around a station.

A stack reads the station's outputs it needs, drives its ``tau`` input
(through :attr:`Stack.tau`: the builder connects it and logs it as
``tau_l, tau_r``) and returns its own logged ports with their column names
(:class:`drake_gh.run_log.LogPart`).  ``command.mode`` picks one of
:data:`STACKS`; from Python any function of that shape can be passed to
``build_closed_loop`` instead (``scenarios/custom_controller.py``).
"""

from drake_gh.stacks.stack import Stack

__all__ = ["Stack", "stack_for"]


def _registry():
    from drake_gh.stacks import mpc_cascade, torque_profile, twist_pi

    return {"torque_profile": torque_profile.add_to, "twist_profile": twist_pi.add_to,
            "mpc": mpc_cascade.add_to}


def stack_for(mode: str):
    """The ``add_to`` function of a ``command.mode``."""
    return _registry()[mode]
