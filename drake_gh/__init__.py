"""drake_gh: terrain-adaptive navigation of greenhouse robots on Drake.

The entry points for scenario scripts (imported on first use, so that
``import drake_gh`` stays cheap)::

    import drake_gh
    sc = drake_gh.load_scenario("scenarios/test2_sectors.yaml", ["robot.payload_kg=70"])
    result = drake_gh.run_scenario(sc)                 # the stack command.mode names
    result = drake_gh.run_scenario(sc, stack=my_stack) # or one of your own
    result.log["x"], result.metrics["tracking"]["SAE_n"]
    drake_gh.write_outputs(result, "results/mine")     # log.csv, metrics.json, plot.png

A stack is a function ``my_stack(builder, station, scenario) -> drake_gh.Stack``
that adds systems around the station (``make_station``: plant, IMU,
slope-torque estimator) and hands back the port that drives its ``tau``
input, with the ports it wants logged (``LogPart``/``LogSignal``).  See
``scenarios/custom_controller.py``.
"""

_API = {
    "Scenario": "drake_gh.scenario",
    "ScenarioError": "drake_gh.scenario",
    "load_scenario": "drake_gh.scenario",
    "scenario_from_raw": "drake_gh.scenario",
    "with_changes": "drake_gh.scenario",
    "dump_scenario": "drake_gh.scenario",
    "Station": "drake_gh.station",
    "make_station": "drake_gh.station",
    "Stack": "drake_gh.stacks.stack",
    "stack_for": "drake_gh.stacks",
    "LogPart": "drake_gh.run_log",
    "LogSignal": "drake_gh.run_log",
    "ClosedLoop": "drake_gh.closed_loop",
    "build_closed_loop": "drake_gh.closed_loop",
    "RunResult": "drake_gh.simulate",
    "SimulationError": "drake_gh.simulate",
    "run_scenario": "drake_gh.simulate",
    "write_outputs": "drake_gh.simulate",
    "read_log_csv": "drake_gh.files",
}

__all__ = sorted(_API) + ["__version__"]


def _version() -> str:
    try:
        from importlib.metadata import version

        return version("drake_gh")
    except Exception:  # not installed: running from a source tree
        return "0+unknown"


__version__ = _version()


def __getattr__(name):
    if name in _API:
        import importlib

        value = getattr(importlib.import_module(_API[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'drake_gh' has no attribute {name!r}")


def __dir__():
    return __all__
