import copy

import pytest

from drake_gh.scenario import scenario_from_raw

# Flat ground of one soil, no sectors, no crop rows: the open-loop checks of
# SPEC section 2 (independent hand computations).
CONCRETE = {"id": 2, "name": "concrete", "mu": 0.8, "c_rr": 0.0, "c_d_nms_per_rad": 0.75}
GRAVEL = {"id": 1, "name": "gravel_sand", "mu": 0.2, "c_rr": 0.0, "c_d_nms_per_rad": 1.25}


def flat(soil=CONCRETE, torque=1.0, duration=10.0, payload=0.0, **extra):
    raw = {
        "duration_s": duration,
        "robot": {"payload_kg": payload},
        "terrain": {"soils": [], "sectors": [], "default_soil": dict(soil),
                    "rolling_resistance": False, "greenhouse": {"enabled": False}},
        "initial_pose": {"x_m": 0.0, "y_m": 0.0, "heading_deg": 0.0},
        "command": {"torque_profile": [{"t_s": 0.0, "left_nm": torque, "right_nm": torque}]},
    }
    for k, v in extra.items():
        node = raw
        *path, last = k.split(".")
        for p in path:
            node = node.setdefault(p, {})
        node[last] = copy.deepcopy(v)
    return scenario_from_raw(raw, "test.yaml")


@pytest.fixture
def flat_scenario():
    return flat
