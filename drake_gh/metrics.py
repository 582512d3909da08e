"""Metrics of a run, from its log (SPEC section 6).

Plant-side metrics here: distance, speeds, attitude, per-sector traction
use (peak |F_lon|/F_max), time in slip and the sector crossing times.
"""

import math

import numpy as np

from drake_gh.plant.vehicle import WHEEL_NAMES, VehicleParams
from drake_gh.scenario import Scenario


def sector_crossings(t: np.ndarray, soil: np.ndarray) -> list:
    """[(time, from_soil, to_soil)] where the soil under the body changes."""
    s = soil.astype(int)
    idx = np.nonzero(np.diff(s))[0] + 1
    return [{"t_s": round(float(t[i]), 4), "from": int(s[i - 1]), "to": int(s[i])} for i in idx]


def compute_metrics(log: dict, scenario: Scenario, vehicle: VehicleParams) -> dict:
    t = log["t"]
    dt = scenario.log_period_s
    x, y = log["x"], log["y"]
    dist = float(np.sum(np.hypot(np.diff(x), np.diff(y)))) if len(t) > 1 else 0.0
    f_lon = np.vstack([log[f"F_lon_{n}"] for n in WHEEL_NAMES])
    f_max = np.vstack([log[f"F_max_{n}"] for n in WHEEL_NAMES])
    slip = np.vstack([log[f"slip_{n}"] for n in WHEEL_NAMES])
    usage = np.max(np.abs(f_lon) / f_max, axis=0)
    any_slip = np.any(slip > 0.5, axis=0)
    soil = log["soil"].astype(int)
    per_sector = {}
    for s in sorted(set(soil.tolist())):
        m = soil == s
        per_sector[str(s)] = {
            "time_s": round(float(np.count_nonzero(m) * dt), 4),
            "peak_F_lon_over_F_max": round(float(usage[m].max()), 4),
            "peak_abs_F_lon_N": round(float(np.abs(f_lon[:, m]).max()), 3),
            "F_max_N": round(float(f_max[:, m].min()), 3),
            "time_in_slip_s": round(float(np.count_nonzero(any_slip & m) * dt), 4),
        }
    theta = log["theta"]
    return {
        "scenario": scenario.name,
        "payload_kg": scenario.robot.payload_kg,
        "final_pose": {"x_m": round(float(x[-1]), 4), "y_m": round(float(y[-1]), 4),
                       "heading_deg": round(math.degrees(float(theta[-1])), 3)},
        "distance_m": round(dist, 4),
        "mean_forward_speed_mps": round(float(np.mean(log["vx"])), 5),
        "final_forward_speed_mps": round(float(log["vx"][-1]), 5),
        "final_wheel_speeds_radps": [round(float(log[f"w_{n}"][-1]), 5) for n in WHEEL_NAMES],
        "max_abs_pitch_deg": round(math.degrees(float(np.max(np.abs(log["pitch"])))), 4),
        "max_abs_grade_pct": round(float(np.max(np.abs(log["grade_pct"]))), 4),
        "peak_F_lon_over_F_max": round(float(usage.max()), 4),
        "time_in_slip_s": round(float(np.count_nonzero(any_slip) * dt), 4),
        "per_sector": per_sector,
        "sector_crossings": sector_crossings(t, log["soil"]),
    }
