"""The Python API for scenario scripts: ``import drake_gh`` and a controller of
one's own on the station (scenarios/custom_controller.py), run from any folder."""

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import drake_gh

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scenarios" / "custom_controller.py"

# Flat concrete without rolling resistance: one wheel's steady speed is
# K = 1.2461 rad/s per N m of torque (SPEC section 2, tests/test_plant.py).
FLAT_CONCRETE = ["terrain.sectors=[]", "terrain.rolling_resistance=false",
                 "terrain.elevation.kind=flat", "terrain.greenhouse.enabled=false",
                 "terrain.default_soil.mu=0.8", "terrain.default_soil.c_d_nms_per_rad=0.75",
                 "terrain.default_soil.c_rr=0"]
K_CONCRETE = 1.2461


def test_entry_points_are_documented_and_importable():
    for name in ("load_scenario", "make_station", "build_closed_loop", "run_scenario",
                 "write_outputs", "Stack", "LogPart", "LogSignal", "Scenario"):
        assert name in drake_gh.__all__
        assert getattr(drake_gh, name) is not None
    with pytest.raises(AttributeError):
        drake_gh.no_such_thing  # noqa: B018


def test_custom_controller_script_from_another_folder(tmp_path):
    out = tmp_path / "run"
    sets = [a for s in FLAT_CONCRETE + ["duration_s=8"] for a in ("--set", s)]
    proc = subprocess.run([sys.executable, str(SCRIPT), "--out", str(out), "--speed", "0.5"]
                          + sets, cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    for name in ("log.csv", "metrics.json", "scenario.yaml", "plot.png", "custom_controller.png"):
        assert (out / name).is_file(), name
    log = drake_gh.read_log_csv(out / "log.csv")
    # Proportional control of a first-order wheel: w = K k_w w_ref / (1 + K k_w).
    w_ref, k_w = 0.5 / 0.16, 20.0
    expected = K_CONCRETE * k_w * w_ref / (1.0 + K_CONCRETE * k_w)      # 3.0045 rad/s
    late = log["t"] > 6.0
    w_mean = 0.25 * (log["w_lf"] + log["w_rf"] + log["w_lr"] + log["w_rr"])
    assert np.mean(w_mean[late]) == pytest.approx(expected, rel=5e-3)
    # It drives straight: the heading loop holds the aisle's heading.
    assert np.max(np.abs(np.degrees(log["theta"]) - 90.0)) < 0.5
    m = json.loads((out / "metrics.json").read_text())
    assert m["distance_m"] > 2.0 and "tracking" not in m


def test_bad_override_in_the_script_is_one_line(tmp_path):
    proc = subprocess.run([sys.executable, str(SCRIPT), "--out", str(tmp_path / "x"),
                           "--set", "robot.payload_kg=90"], cwd=tmp_path,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().endswith("robot.payload_kg: must be in [0, 75], got 90")
    assert "Traceback" not in proc.stderr and not (tmp_path / "x").exists()


def test_run_scenario_with_a_stack_function_matches_the_shipped_stack():
    """The shipped open-loop stack passed as a function gives the same run as
    command.mode picking it."""
    from drake_gh.stacks import torque_profile

    sc = drake_gh.load_scenario(ROOT / "scenarios" / "open_loop_aisle.yaml", ["duration_s=2"])
    a = drake_gh.run_scenario(sc)
    b = drake_gh.run_scenario(sc, stack=torque_profile.add_to)
    assert list(a.log) == list(b.log)
    for k in a.log:
        np.testing.assert_array_equal(a.log[k], b.log[k])
