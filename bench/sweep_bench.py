"""Runs per minute of `drake-gh sweep` with one and two workers, and the parallel
efficiency (runs per minute with two workers / twice that with one).

One sweep of RUNS cases of Test 2 (the MPC cascade, DURATION s each, payload varied so
no two runs are the same) into a fresh folder per repeat; the wall time includes
starting the dask LocalCluster and the workers' imports.  Configurations: this
process (`--jobs 1`), a LocalCluster of one worker, a LocalCluster of two workers
(one thread each).  Median of REPEATS.

    python bench/sweep_bench.py [--runs 8] [--duration 20] [--repeats 3]
"""

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ["PYTHONPATH"] = os.pathsep.join(
    [str(ROOT)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p])

from drake_gh.experiments.sweep import run_sweep  # noqa: E402


def one_sweep(runs: int, duration: float, jobs: int, in_process: bool) -> float:
    payloads = ",".join(f"{70 * i / max(runs - 1, 1):.3f}" for i in range(runs))
    scheduler = None
    cluster = None
    with tempfile.TemporaryDirectory() as out:
        t0 = time.perf_counter()
        if not in_process:
            from distributed import LocalCluster
            import logging

            cluster = LocalCluster(n_workers=jobs, threads_per_worker=1, processes=True,
                                   dashboard_address=None, silence_logs=logging.ERROR)
            scheduler = cluster.scheduler_address
        try:
            res = run_sweep(ROOT / "scenarios" / "test2_sectors.yaml",
                            [f"robot.payload_kg={payloads}"], out,
                            [f"duration_s={duration}"], scheduler=scheduler)
        finally:
            if cluster is not None:
                cluster.close()
        wall = time.perf_counter() - t0
    failed = [c["case"] for c in res["cases"] if c["error"]]
    if failed or res["ran"] != runs:
        raise SystemExit(f"sweep_bench: runs failed or skipped: {failed}")
    return runs / wall * 60.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=8, help="runs per sweep")
    ap.add_argument("--duration", type=float, default=20.0, help="simulated seconds per run")
    ap.add_argument("--repeats", type=int, default=3, help="sweeps per configuration (median)")
    a = ap.parse_args()
    for name, value in (("--runs", a.runs), ("--repeats", a.repeats)):
        if value < 1:
            print(f"sweep_bench: {name}: must be >= 1, got {value}", file=sys.stderr)
            return 2
    if not a.duration > 0:
        print(f"sweep_bench: --duration: must be > 0, got {a.duration}", file=sys.stderr)
        return 2
    configs = [("this process (--jobs 1)", 1, True), ("LocalCluster, 1 worker", 1, False),
               ("LocalCluster, 2 workers (--jobs 2)", 2, False)]
    rates = {}
    print(f"{a.runs} runs of test2_sectors.yaml, {a.duration:g} s each; os.cpu_count() = "
          f"{os.cpu_count()}; median of {a.repeats}")
    for name, jobs, in_process in configs:
        xs = [one_sweep(a.runs, a.duration, jobs, in_process) for _ in range(a.repeats)]
        rates[name] = statistics.median(xs)
        print(f"  {name:38s} {rates[name]:7.1f} runs/min  (all: "
              + ", ".join(f"{x:.1f}" for x in xs) + ")")
    one, two = rates[configs[1][0]], rates[configs[2][0]]
    print(f"parallel efficiency (2 workers / 2 x 1 worker): {two / (2 * one):.2f}; "
          f"2 workers / this process: {two / rates[configs[0][0]]:.2f}x")
    return 0


if __name__ == "__main__":
    sys.exit(main())
