"""run_scenario(scenario) -> RunResult: simulate, collect the log, compute metrics;
write_outputs(result, folder): ``log.csv``, ``metrics.json``, ``scenario.yaml``,
``plot.png``, each written atomically (``drake_gh.files``).
"""

import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from pydrake.systems.analysis import Simulator

from drake_gh.closed_loop import ClosedLoop, build_closed_loop
from drake_gh.files import (atomic_write, read_log_csv, remove_stale_outputs, write_log_csv,
                            write_text)
from drake_gh.metrics import compute_metrics
from drake_gh.plant.layout import ContactIndex, GroundIndex, StateIndex
from drake_gh.plant.vehicle import WHEEL_NAMES
from drake_gh.scenario import Scenario, dump_scenario, resolve_path


class SimulationError(RuntimeError):
    """Numerical trouble during a run (non-finite state), with the time."""


# Documented columns of log.csv, in order (README, "Outputs").
LOG_COLUMNS = (
    ["t", "x", "y", "theta", "vx", "vy", "omega_z"]
    + [f"w_{n}" for n in WHEEL_NAMES]
    + ["tau_l", "tau_r", "pitch", "roll", "pitch_imu", "roll_imu", "grade_pct", "soil"]
    + [f"F_lon_{n}" for n in WHEEL_NAMES]
    + [f"F_lat_{n}" for n in WHEEL_NAMES]
    + ["F_max"] + [f"F_max_{n}" for n in WHEEL_NAMES]
    + [f"slip_{n}" for n in WHEEL_NAMES]
    + ["tau_slope_l", "tau_slope_r"]
)
# Added in the closed-loop modes (twist_profile, mpc).
PI_COLUMNS = ["w_side_l", "w_side_r", "w_ref_l", "w_ref_r", "w_ref_f_l", "w_ref_f_r",
              "e_l", "e_r", "u_l", "u_r", "u_ff_l", "u_ff_r", "u_pi_l", "u_pi_r",
              "v_ref_cmd", "omega_ref_cmd"]
# Added in the mpc mode.
MPC_COLUMNS = ["mpc_solve_time_s", "mpc_step_time_s", "mpc_status", "mpc_fallbacks",
               "v_max_cmd", "a_max_cmd", "lateral_error_m", "heading_error_rad",
               "mpc_solver_own_time_s"]
LIMIT_COLUMNS = ["beta"]


@dataclasses.dataclass
class RunResult:
    scenario: Scenario
    log: dict            # column name -> np.ndarray, LOG_COLUMNS order
    metrics: dict
    wall_time_s: float
    loop: ClosedLoop


def _collect_log(loop: ClosedLoop, context) -> dict:
    log = loop.logger.FindLog(context)
    t = log.sample_times()
    raw = log.data()
    data = {k: raw[sl] for k, sl in loop.log_slices.items()}
    st, gr, co = data["state"], data["ground"], data["contact"]
    th = st[StateIndex.THETA]
    c, s = np.cos(th), np.sin(th)
    vxw, vyw = st[StateIndex.VX], st[StateIndex.VY]
    col = {"t": t, "x": st[StateIndex.X], "y": st[StateIndex.Y], "theta": th,
           "vx": c * vxw + s * vyw, "vy": -s * vxw + c * vyw, "omega_z": st[StateIndex.OMEGA]}
    for i, name in enumerate(WHEEL_NAMES):
        col[f"w_{name}"] = data["w"][i]
    col["tau_l"], col["tau_r"] = data["tau"][0], data["tau"][1]
    col["pitch"], col["roll"] = gr[GroundIndex.PITCH], gr[GroundIndex.ROLL]
    col["pitch_imu"], col["roll_imu"] = data["tilt"][0], data["tilt"][1]
    col["grade_pct"], col["soil"] = gr[GroundIndex.GRADE_PCT], gr[GroundIndex.SOIL]
    for i, name in enumerate(WHEEL_NAMES):
        col[f"F_lon_{name}"] = co[ContactIndex.F_LON + i]
    for i, name in enumerate(WHEEL_NAMES):
        col[f"F_lat_{name}"] = co[ContactIndex.F_LAT + i]
    col["F_max"] = co[ContactIndex.F_MAX:ContactIndex.F_MAX + 4].min(axis=0)
    for i, name in enumerate(WHEEL_NAMES):
        col[f"F_max_{name}"] = co[ContactIndex.F_MAX + i]
    for i, name in enumerate(WHEEL_NAMES):
        col[f"slip_{name}"] = co[ContactIndex.SLIP + i]
    col["tau_slope_l"], col["tau_slope_r"] = data["tau_slope"][0], data["tau_slope"][1]
    names = list(LOG_COLUMNS)
    if "w_ref" in data:
        w = data["w"]
        col["w_side_l"], col["w_side_r"] = 0.5 * (w[0] + w[2]), 0.5 * (w[1] + w[3])
        col["w_ref_l"], col["w_ref_r"] = data["w_ref"][0], data["w_ref"][1]
        col["w_ref_f_l"], col["w_ref_f_r"] = data["w_ref_f"][0], data["w_ref_f"][1]
        col["e_l"], col["e_r"] = col["w_ref_l"] - col["w_side_l"], col["w_ref_r"] - col["w_side_r"]
        col["u_l"], col["u_r"] = data["u"][0], data["u"][1]
        col["u_ff_l"], col["u_ff_r"] = data["u_ff"][0], data["u_ff"][1]
        col["u_pi_l"], col["u_pi_r"] = col["u_l"] - col["u_ff_l"], col["u_r"] - col["u_ff_r"]
        col["v_ref_cmd"], col["omega_ref_cmd"] = data["twist"][0], data["twist"][1]
        names += PI_COLUMNS
    if "mpc_info" in data:
        for i, name in enumerate(MPC_COLUMNS):
            col[name] = data["mpc_info"][i]
        names += MPC_COLUMNS
    if "limits" in data:
        col["beta"] = data["limits"][0]
        names += LIMIT_COLUMNS
    return {k: np.asarray(col[k], float) for k in names}


def resolve_offline_limits(scenario: Scenario, progress: bool = False) -> Scenario:
    """For ``control.limits`` in offline mode without a peaks table: the peak
    |F_lon| per sector of an earlier run without the limits, read from
    ``offline_log`` or, when none is given, from a first run of this very
    scenario with the limits off (the paper's way).  Returns the scenario
    with the table filled in, so that its resolved YAML reproduces the run."""
    lim = scenario.control.limits
    if not (scenario.command.mode == "mpc" and lim.enabled and lim.mode == "offline"
            and not lim.peaks):
        return scenario
    from drake_gh.control.limits import peaks_from_log
    from drake_gh.scenario import SectorPeak

    if lim.offline_log:
        peaks = peaks_from_log(read_log_csv(resolve_path(scenario, lim.offline_log)))
    else:
        if progress:
            print(f"  {scenario.name}: first run without adaptive limits, to find "
                  "F_long,max per sector", file=sys.stderr, flush=True)
        free = dataclasses.replace(scenario, control=dataclasses.replace(
            scenario.control, limits=dataclasses.replace(lim, enabled=False)))
        free.source_dir = scenario.source_dir
        peaks = peaks_from_log(run_scenario(free, progress=progress).log)
    out = dataclasses.replace(scenario, control=dataclasses.replace(
        scenario.control, limits=dataclasses.replace(
            lim, peaks=[SectorPeak(int(k), round(float(v), 6)) for k, v in peaks.items()])))
    out.source_dir = scenario.source_dir
    return out


def run_scenario(scenario: Scenario, progress: bool = False, loop: ClosedLoop | None = None,
                 chunk_s: float = 1.0) -> RunResult:
    """Simulates the scenario from its initial pose for its duration.

    Raises SimulationError if the state becomes non-finite.
    """
    if loop is None:
        scenario = resolve_offline_limits(scenario, progress)
        loop = build_closed_loop(scenario)
    simulator = Simulator(loop.diagram)
    context = simulator.get_mutable_context()
    p = scenario.initial_pose
    loop.plant.set_initial_conditions(
        loop.diagram.GetMutableSubsystemContext(loop.plant, context),
        p.x_m, p.y_m, math.radians(p.heading_deg))
    plant_ctx = loop.diagram.GetSubsystemContext(loop.plant, context)
    state_port = loop.plant.GetOutputPort("state")
    w_port = loop.plant.GetOutputPort("w")

    t_end = scenario.duration_s
    wall0 = time.perf_counter()
    simulator.Initialize()
    last_print = wall0
    t = 0.0
    while t < t_end - 1e-12:
        t = min(t + chunk_s, t_end)
        simulator.AdvanceTo(t)
        x = np.concatenate([state_port.Eval(plant_ctx), w_port.Eval(plant_ctx)])
        if not np.all(np.isfinite(x)):
            raise SimulationError(f"non-finite plant state at t = {context.get_time():.3f} s")
        now = time.perf_counter()
        if progress and now - last_print > 2.0:
            rtf = t / (now - wall0)
            print(f"  {scenario.name}: {t:6.1f} / {t_end:.1f} s simulated ({rtf:.0f}x real time)",
                  file=sys.stderr, flush=True)
            last_print = now
    wall = time.perf_counter() - wall0
    log = _collect_log(loop, context)
    metrics = compute_metrics(log, scenario, loop.vehicle)
    metrics["run"] = {
        "simulated_s": t_end,
        "wall_time_s": round(wall, 4),
        "real_time_factor": round(t_end / wall, 2) if wall > 0 else None,
        "physics_steps": int(round(t_end / scenario.physics_period_s)),
    }
    return RunResult(scenario, log, metrics, wall, loop)


def resolved_scenario_yaml(sc: Scenario) -> str:
    """The scenario as run, with the file paths it names made absolute."""
    def absolute(path: str) -> str:
        return str(resolve_path(sc, path).resolve()) if path else path

    e = sc.terrain.elevation
    terrain = dataclasses.replace(sc.terrain, elevation=dataclasses.replace(
        e, image_path=absolute(e.image_path)))
    ff, lim = sc.control.feedforward, sc.control.limits
    control = dataclasses.replace(
        sc.control, feedforward=dataclasses.replace(ff, gains_file=absolute(ff.gains_file)),
        limits=dataclasses.replace(lim, offline_log=absolute(lim.offline_log)))
    return dump_scenario(dataclasses.replace(sc, terrain=terrain, control=control))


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
