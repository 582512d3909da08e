"""Many variations of one scenario: the Cartesian product of ``--vary`` lists.

``drake-gh sweep SCENARIO --out DIR --vary robot.payload_kg=0,35,70
--vary control.feedforward.enabled=false,true [--set KEY=VALUE ...] [--jobs N]``

Every case is loaded and validated before anything runs, so a bad value stops
the sweep with one line naming the case and the key, and nothing is written.
Cases run in ``jobs`` worker processes; a run does not depend on which worker
runs it or in which order, so the numbers are the same for any ``jobs``.
Writes ``DIR/sweep.csv`` (one row per case: the varied values, then the main
metrics) and ``DIR/sweep.json`` (every case's full metrics), and with
``write_runs`` each case's run outputs in ``DIR/case_NNN/``.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import multiprocessing
from dataclasses import dataclass
from pathlib import Path

from drake_gh.scenario import ScenarioError, load_scenario

__all__ = ["SweepCase", "parse_vary", "sweep_cases", "run_sweep", "SUMMARY_COLUMNS"]

# (column, path into metrics.json); missing entries are left empty.
SUMMARY_COLUMNS = [
    ("distance_m", ("distance_m",)),
    ("final_x_m", ("final_pose", "x_m")),
    ("final_y_m", ("final_pose", "y_m")),
    ("final_heading_deg", ("final_pose", "heading_deg")),
    ("peak_F_lon_over_F_max", ("peak_F_lon_over_F_max",)),
    ("time_in_slip_s", ("time_in_slip_s",)),
    ("SAE_n", ("tracking", "SAE_n")),
    ("SCI_n", ("tracking", "SCI_n")),
    ("J", ("tracking", "J")),
    ("lateral_error_max_m", ("mpc", "lateral_error_max_m")),
    ("lateral_error_rms_m", ("mpc", "lateral_error_rms_m")),
    ("mpc_fallbacks", ("mpc", "fallbacks")),
    ("real_time_factor", ("run", "real_time_factor")),
]


@dataclass(frozen=True)
class SweepCase:
    index: int
    values: tuple          # ((key, text), ...) of the varied keys
    overrides: tuple       # base --set assignments, then the case's

    @property
    def name(self) -> str:
        return f"case_{self.index:03d}"


def parse_vary(spec: str) -> tuple[str, list[str]]:
    """``key=v1,v2,...`` -> (key, [v1, v2, ...]); the values stay text, parsed like --set."""
    if "=" not in spec:
        raise ValueError(f"--vary {spec!r}: expected dotted.key=value1,value2,...")
    key, text = spec.split("=", 1)
    key = key.strip()
    values = [v.strip() for v in text.split(",")]
    if not key or not values or any(v == "" for v in values):
        raise ValueError(f"--vary {spec!r}: expected dotted.key=value1,value2,...")
    return key, values


def sweep_cases(varies, overrides=()) -> list[SweepCase]:
    """The Cartesian product of the --vary lists, in their order (last varies fastest)."""
    parsed = [parse_vary(v) for v in varies]
    keys = [k for k, _ in parsed]
    if len(set(keys)) != len(keys):
        raise ValueError(f"--vary: a key is given twice ({', '.join(keys)})")
    cases = []
    for i, combo in enumerate(itertools.product(*[vals for _, vals in parsed])):
        values = tuple(zip(keys, combo))
        cases.append(SweepCase(i, values, tuple(overrides) + tuple(f"{k}={v}" for k, v in values)))
    return cases


def _metric(metrics: dict, path):
    node = metrics
    for p in path:
        if not isinstance(node, dict) or p not in node:
            return None
        node = node[p]
    return node


def _run_case(args):
    """Worker: one case -> (index, metrics, files written or [], error text or None)."""
    scenario_path, case, out_dir, write_runs = args
    from drake_gh.simulate import SimulationError, run_scenario, write_outputs

    sc = load_scenario(scenario_path, case.overrides)
    try:
        res = run_scenario(sc)
    except SimulationError as err:
        return case.index, None, [], str(err)
    files = []
    if write_runs:
        files = [str(f) for f in write_outputs(res, Path(out_dir) / case.name, plot=True)]
    return case.index, res.metrics, files, None


def run_sweep(scenario_path, varies, out_dir, overrides=(), jobs: int = 1,
              write_runs: bool = False, progress=None) -> dict:
    """Runs every case; returns {"cases": [...], "files": [...]}.  Raises ScenarioError
    (naming the case) before running anything if a case does not load."""
    cases = sweep_cases(varies, overrides)
    if not cases:
        raise ValueError("--vary: nothing to vary")
    for case in cases:  # validate all first: nothing runs, nothing is written
        try:
            load_scenario(scenario_path, case.overrides)
        except ScenarioError as err:
            raise ScenarioError(err.source, err.key,
                                f"{err.message} (sweep {case.name}: "
                                + ", ".join(f"{k}={v}" for k, v in case.values) + ")") from None
    say = progress or (lambda msg: None)
    work = [(str(scenario_path), c, str(out_dir), write_runs) for c in cases]
    results = {}
    if jobs <= 1:
        it = map(_run_case, work)
        pool = None
    else:
        pool = multiprocessing.get_context("spawn").Pool(min(jobs, len(cases)))
        it = pool.imap_unordered(_run_case, work)
    try:
        for done, (index, metrics, files, error) in enumerate(it, 1):
            results[index] = (metrics, files, error)
            case = cases[index]
            status = "failed: " + error if error else "ok"
            say(f"  [{done}/{len(cases)}] {case.name} "
                + ", ".join(f"{k}={v}" for k, v in case.values) + f": {status}")
    finally:
        if pool is not None:
            pool.close()
            pool.join()
    rows = []
    for case in cases:
        metrics, files, error = results[case.index]
        rows.append({"case": case.name, "values": dict(case.values), "error": error,
                     "metrics": metrics, "files": files})
    out = Path(out_dir)
    from drake_gh.files import write_text

    keys = [k for k, _ in cases[0].values]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["case"] + keys + [c for c, _ in SUMMARY_COLUMNS] + ["error"])
    for r in rows:
        m = r["metrics"] or {}
        w.writerow([r["case"]] + [r["values"][k] for k in keys]
                   + ["" if _metric(m, p) is None else _metric(m, p) for _, p in SUMMARY_COLUMNS]
                   + [r["error"] or ""])
    files = [out / "sweep.csv", out / "sweep.json"]
    write_text(files[0], buf.getvalue())
    write_text(files[1], json.dumps({"scenario": str(scenario_path), "overrides": list(overrides),
                                     "vary": list(varies), "cases": rows}, indent=1) + "\n")
    return {"cases": rows, "files": files}
