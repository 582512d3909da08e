"""Key metrics of every shipped scenario against tests/regression/baseline.json.

The baseline holds the numbers of the runs the project stands by; a change that
moves the physics or the controllers on purpose re-baselines it with
``python tests/regression/make_baseline.py`` and says why in its commit."""

import json
import math
from pathlib import Path

import pytest

from drake_gh.scenario import load_scenario
from drake_gh.simulate import run_scenario

ROOT = Path(__file__).resolve().parents[1]
BASELINE = json.loads((ROOT / "tests" / "regression" / "baseline.json").read_text())
MVSIM_DATA = ROOT.parent / "shared" / "data" / "mvsim_greenhouse"

import sys  # noqa: E402

sys.path.insert(0, str(ROOT / "tests" / "regression"))
from make_baseline import key_metrics  # noqa: E402


def _close(a, b, path=""):
    if isinstance(a, dict):
        assert sorted(a) == sorted(b), path
        for k in a:
            _close(a[k], b[k], f"{path}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            _close(x, y, f"{path}[{i}]")
    elif isinstance(a, float):
        assert math.isclose(a, b, rel_tol=1e-6, abs_tol=1e-9), f"{path}: {a} != {b}"
    else:
        assert a == b, f"{path}: {a} != {b}"


@pytest.mark.parametrize("name", sorted(BASELINE))
def test_shipped_scenario_matches_its_baseline(name):
    if name == "open_loop_aisle_mvsim" and not MVSIM_DATA.is_dir():
        pytest.skip("the benchmark data folder is not beside the checkout")
    metrics = run_scenario(load_scenario(ROOT / "scenarios" / f"{name}.yaml")).metrics
    _close(key_metrics(metrics), BASELINE[name], name)
