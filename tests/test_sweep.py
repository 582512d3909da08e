"""drake-gh sweep: the Cartesian product of --vary lists, validated before anything
runs, the same numbers for any number of worker processes."""

import csv
import json
from pathlib import Path

import pytest

from drake_gh.cli import main
from drake_gh.experiments.sweep import parse_vary, sweep_cases
from drake_gh.scenario import load_scenario
from drake_gh.simulate import run_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
TIMING = {"real_time_factor"}


def test_cases_are_the_cartesian_product_in_order():
    cases = sweep_cases(["robot.payload_kg=0,35,70", "control.feedforward.enabled=false,true"],
                        ["duration_s=2"])
    assert len(cases) == 6
    assert cases[1].values == (("robot.payload_kg", "0"), ("control.feedforward.enabled", "true"))
    assert cases[5].overrides == ("duration_s=2", "robot.payload_kg=70",
                                  "control.feedforward.enabled=true")
    assert [c.name for c in cases[:2]] == ["case_000", "case_001"]
    assert parse_vary("a.b = 1, 2") == ("a.b", ["1", "2"])
    for bad in ("a.b", "a.b=", "a.b=1,,2", "=1,2"):
        with pytest.raises(ValueError):
            parse_vary(bad)
    with pytest.raises(ValueError, match="given twice"):
        sweep_cases(["a=1", "a=2"])


def _rows(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def test_sweep_writes_one_row_per_case_the_same_for_any_jobs(tmp_path):
    args = ["sweep", str(SCENARIOS / "test2_sectors.yaml"), "--set", "duration_s=3",
            "--vary", "robot.payload_kg=0,70", "--vary", "control.feedforward.enabled=false,true",
            "--quiet"]
    assert main(args + ["--out", str(tmp_path / "one")]) == 0
    assert main(args + ["--out", str(tmp_path / "two"), "--jobs", "2", "--write-runs"]) == 0
    one, two = _rows(tmp_path / "one" / "sweep.csv"), _rows(tmp_path / "two" / "sweep.csv")
    assert [r["case"] for r in one] == ["case_000", "case_001", "case_002", "case_003"]
    assert [(r["robot.payload_kg"], r["control.feedforward.enabled"]) for r in one] == [
        ("0", "false"), ("0", "true"), ("70", "false"), ("70", "true")]
    for a, b in zip(one, two):
        assert {k: v for k, v in a.items() if k not in TIMING} == \
               {k: v for k, v in b.items() if k not in TIMING}
    # A row is the run's own metrics: case_002 is a plain run with payload 70.
    ref = run_scenario(load_scenario(SCENARIOS / "test2_sectors.yaml",
                                     ["duration_s=3", "robot.payload_kg=70",
                                      "control.feedforward.enabled=false"])).metrics
    assert float(one[2]["SAE_n"]) == pytest.approx(ref["tracking"]["SAE_n"], abs=1e-5)
    assert float(one[2]["distance_m"]) == pytest.approx(ref["distance_m"], abs=1e-4)
    data = json.loads((tmp_path / "two" / "sweep.json").read_text())
    assert data["cases"][3]["values"] == {"robot.payload_kg": "70",
                                          "control.feedforward.enabled": "true"}
    assert (tmp_path / "two" / "case_003" / "metrics.json").exists()


def test_a_bad_case_stops_the_sweep_before_anything_runs(tmp_path, capsys):
    out = tmp_path / "bad"
    rc = main(["sweep", str(SCENARIOS / "test2_sectors.yaml"), "--out", str(out),
               "--vary", "robot.payload_kg=0,90", "--quiet"])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and not out.exists() and "\n" not in err
    assert err.endswith("test2_sectors.yaml: robot.payload_kg: must be in [0, 75], got 90 "
                        "(sweep case_001: robot.payload_kg=90)")
    rc = main(["sweep", str(SCENARIOS / "test2_sectors.yaml"), "--out", str(out),
               "--vary", "robot.payload_kg", "--quiet"])
    assert rc == 2 and not out.exists()
    assert "expected dotted.key=value1,value2" in capsys.readouterr().err
