"""Writes tests/regression/baseline.json: key metrics of every shipped scenario.

Run it only when a change moves the physics or the controllers on purpose, and
say why in the commit:  python tests/regression/make_baseline.py
"""

import json
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT))

from drake_gh.scenario import load_scenario  # noqa: E402
from drake_gh.simulate import run_scenario  # noqa: E402

SCENARIOS = ("test2_sectors", "test1_concrete", "constraints", "serpentine", "open_loop_aisle",
             "open_loop_aisle_mvsim")


def key_metrics(m: dict) -> dict:
    out = {"distance_m": m["distance_m"], "final_pose": m["final_pose"],
           "peak_F_lon_over_F_max": m["peak_F_lon_over_F_max"],
           "time_in_slip_s": m["time_in_slip_s"], "max_abs_grade_pct": m["max_abs_grade_pct"],
           "sector_crossings": m["sector_crossings"]}
    if "tracking" in m:
        out["tracking"] = {k: m["tracking"][k] for k in ("SAE_n", "SCI_n", "J",
                                                         "SAE_n_filtered_ref")}
    if "mpc" in m:
        out["mpc"] = {k: m["mpc"][k] for k in ("lateral_error_rms_m", "lateral_error_max_m",
                                               "fallbacks")}
    if "limits" in m:
        out["limits"] = m["limits"]["beta_per_sector"]
    return out


def main() -> None:
    base = {}
    for name in SCENARIOS:
        path = ROOT / "scenarios" / f"{name}.yaml"
        base[name] = key_metrics(run_scenario(load_scenario(path)).metrics)
        print(name, base[name]["distance_m"], file=sys.stderr)
    (Path(__file__).parent / "baseline.json").write_text(json.dumps(base, indent=1) + "\n")


if __name__ == "__main__":
    main()
