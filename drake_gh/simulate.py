"""run_scenario(scenario) -> RunResult: simulate, collect the log, compute metrics;
write_outputs(result, folder): ``log.csv``, ``metrics.json``, ``scenario.yaml``,
``plot.png``, each written atomically (``drake_gh.files``).
"""

import dataclasses
import json
import sys
import time
from pathlib import Path

import numpy as np

from pydrake.systems.analysis import Simulator

from drake_gh.closed_loop import ClosedLoop, build_closed_loop
from drake_gh.control.limits import with_offline_peaks
from drake_gh.files import atomic_write, remove_stale_outputs, write_log_csv, write_text
from drake_gh.metrics import compute_metrics
from drake_gh.run_log import collect_log
from drake_gh.scenario import Scenario, dump_scenario
from drake_gh.station import initial_pose_rad


class SimulationError(RuntimeError):
    """Numerical trouble during a run (non-finite state), with the time."""


@dataclasses.dataclass
class RunResult:
    scenario: Scenario
    log: dict            # column name -> np.ndarray, LOG_COLUMNS order
    metrics: dict
    wall_time_s: float
    loop: ClosedLoop


def resolve_offline_limits(scenario: Scenario, progress: bool = False) -> Scenario:
    """The scenario with its offline limits' F_long,max table filled in (from
    ``offline_log`` or a first run without the limits: ``control.limits``)."""
    lim = scenario.control.limits

    def run_free(free: Scenario) -> dict:
        if progress:
            print(f"  {scenario.name}: first run without adaptive limits, to find "
                  "F_long,max per sector", file=sys.stderr, flush=True)
        return run_scenario(free, progress=progress).log

    return with_offline_peaks(scenario, run_free, lim.offline_log or None)


def run_scenario(scenario: Scenario, progress: bool = False, loop: ClosedLoop | None = None,
                 chunk_s: float = 1.0, stack=None) -> RunResult:
    """Simulates the scenario from its initial pose for its duration.

    ``stack``: a controller stack of your own (``add_to(builder, station,
    scenario) -> Stack``) instead of the one ``command.mode`` names; ``loop``:
    an already built closed loop.  Raises SimulationError if the state
    becomes non-finite.
    """
    if loop is None:
        if stack is None:
            scenario = resolve_offline_limits(scenario, progress)
        loop = build_closed_loop(scenario, stack=stack)
    simulator = Simulator(loop.diagram)
    context = simulator.get_mutable_context()
    loop.station.set_initial_pose(context, *initial_pose_rad(scenario))
    station_ctx = loop.station.GetMyContextFromRoot(context)
    state_port = loop.station.GetOutputPort("state")
    w_port = loop.station.GetOutputPort("w")

    t_end = scenario.duration_s
    wall0 = time.perf_counter()
    simulator.Initialize()
    last_print = wall0
    t = 0.0
    while t < t_end - 1e-12:
        t = min(t + chunk_s, t_end)
        simulator.AdvanceTo(t)
        x = np.concatenate([state_port.Eval(station_ctx), w_port.Eval(station_ctx)])
        if not np.all(np.isfinite(x)):
            raise SimulationError(f"non-finite plant state at t = {context.get_time():.3f} s")
        now = time.perf_counter()
        if progress and now - last_print > 2.0:
            rtf = t / (now - wall0)
            print(f"  {scenario.name}: {t:6.1f} / {t_end:.1f} s simulated ({rtf:.0f}x real time)",
                  file=sys.stderr, flush=True)
            last_print = now
    wall = time.perf_counter() - wall0
    log = collect_log(loop.run_logger, context)
    metrics = compute_metrics(log, scenario, loop.vehicle, loop.ground.soils)
    metrics["run"] = {
        "simulated_s": t_end,
        "wall_time_s": round(wall, 4),
        "real_time_factor": round(t_end / wall, 2) if wall > 0 else None,
        "physics_steps": int(round(t_end / scenario.physics_period_s)),
    }
    return RunResult(scenario, log, metrics, wall, loop)


def resolved_scenario_yaml(sc: Scenario) -> str:
    """The scenario as run (its file paths are absolute since it was loaded)."""
    return dump_scenario(sc)


def write_outputs(result: RunResult, out_dir, plot: bool = True) -> list:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_log_csv(out / "log.csv", result.log)
    write_text(out / "metrics.json", json.dumps(result.metrics, indent=2, sort_keys=False) + "\n")
    write_text(out / "scenario.yaml", resolved_scenario_yaml(result.scenario))
    files = ["log.csv", "metrics.json", "scenario.yaml"]
    if plot:
        from drake_gh.viz.plots import plot_run

        atomic_write(out / "plot.png", lambda tmp: plot_run(result, tmp))
        files.append("plot.png")
    remove_stale_outputs(out, files)  # an earlier run's plot.png, replay.html, ...
    return [out / f for f in files]
