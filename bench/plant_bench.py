"""Real-time factor of the open-loop plant (issue: plant speed target >= 40x).

30 s simulated at h = 1 ms on the benchmark aisle with slopes on
(scenarios/open_loop_aisle.yaml, and the MVSim elevation image variant when
the benchmark data is present).  Each configuration is run REPEATS times in
this process; the best and the median wall time are reported.

    python bench/plant_bench.py [--repeats 5] [--duration 30]
"""

import argparse
import os
import statistics
import sys
import time
from pathlib import Path

from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from drake_gh.closed_loop import build_closed_loop  # noqa: E402
from drake_gh.control.torque_profile import torque_profile_source  # noqa: E402
from drake_gh.plant.plant import Plant  # noqa: E402
from drake_gh.scenario import ScenarioError, load_scenario  # noqa: E402
from drake_gh.terrain.ground import build_ground  # noqa: E402


def plant_only(sc):
    b = DiagramBuilder()
    plant = b.AddSystem(Plant(sc, build_ground(sc)))
    src = b.AddSystem(torque_profile_source(sc.command.torque_profile, sc.duration_s))
    b.Connect(src.get_output_port(), plant.GetInputPort("tau"))
    return b.Build(), plant


def full_run(sc):
    loop = build_closed_loop(sc, logging=True)
    return loop.diagram, loop.plant


def time_once(make, sc) -> float:
    diagram, plant = make(sc)
    sim = Simulator(diagram)
    ctx = sim.get_mutable_context()
    p = sc.initial_pose
    import math

    plant.set_initial_conditions(plant.GetMyMutableContextFromRoot(ctx),
                                 p.x_m, p.y_m, math.radians(p.heading_deg))
    sim.Initialize()
    t0 = time.perf_counter()
    sim.AdvanceTo(sc.duration_s)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--duration", type=float, default=30.0)
    args = ap.parse_args()
    print(f"machine: {os.cpu_count()} cores (this benchmark runs on one), "
          f"python {sys.version.split()[0]}")
    print(f"physics period 1 ms, {args.duration:g} s simulated, {args.repeats} repeats")
    scenarios = [ROOT / "scenarios" / "open_loop_aisle.yaml",
                 ROOT / "scenarios" / "open_loop_aisle_mvsim.yaml"]
    print(f"{'scenario':28s} {'configuration':34s} {'best RTF':>9s} {'median RTF':>11s} "
          f"{'us/step':>8s}")
    for path in scenarios:
        try:
            sc = load_scenario(path, [f"duration_s={args.duration}"])
        except ScenarioError as err:
            print(f"{path.stem:28s} skipped: {err}")
            continue
        modular = load_scenario(path, [f"duration_s={args.duration}", "plant_wiring=modular"])
        for label, make, case in (("plant + torque profile", plant_only, sc),
                                  ("  same, plant_wiring: modular", plant_only, modular),
                                  ("+ IMU estimator, logging 100 Hz", full_run, sc)):
            walls = [time_once(make, case) for _ in range(args.repeats)]
            best, med = min(walls), statistics.median(walls)
            steps = sc.duration_s / sc.physics_period_s
            print(f"{path.stem:28s} {label:34s} {sc.duration_s / best:8.1f}x "
                  f"{sc.duration_s / med:10.1f}x {best / steps * 1e6:8.1f}")
    print("target: >= 40x real time for the open-loop plant")


if __name__ == "__main__":
    main()
