"""drake-gh reproduce: the feedforward table (five variants), the constraint
test, their figures, and the command's edges.  One shortened reproduction
(Test 2 at 0 kg, 8 s, the identifications on two grades) is shared by the
checks that read its outputs."""

import json
import os
from pathlib import Path

import numpy as np
import pytest

import drake_gh.experiments.reproduce as rp
from drake_gh.cli import main
from drake_gh.experiments.identify import IdentificationConfig
from drake_gh.experiments.reproduce import tables
from drake_gh.experiments.reproduce.cases import CONSTRAINT_VARIANTS, VARIANTS

ROOT = Path(__file__).resolve().parents[1]
SMALL_ID = {"static": IdentificationConfig(payloads_kg=[0.0], grades_pct=[-2.0, 2.0], hold_s=16.0),
            "paper": IdentificationConfig(payloads_kg=[0.0], grades_pct=[-2.0, 2.0],
                                          settle_s=10.0)}
ARGV = ["reproduce", "--tests", "2", "--payloads", "0", "--set", "duration_s=8", "--write-runs"]


@pytest.fixture(scope="module")
def reproduced(tmp_path_factory):
    out = tmp_path_factory.mktemp("reproduce") / "out"
    replaced = []
    real_replace = os.replace
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(rp, "identification_settings", lambda: SMALL_ID)

        def recording_replace(src, dst, *a, **k):
            replaced.append((Path(src), Path(dst)))
            return real_replace(src, dst, *a, **k)

        mp.setattr(os, "replace", recording_replace)
        assert main(ARGV + ["--out", str(out), "--quiet"]) == 0
    return out, replaced


def _json(out, name):
    return json.loads((out / name).read_text())


def test_every_row_and_column_is_there(reproduced):
    out, _ = reproduced
    t4 = _json(out, "table4.json")
    (row,) = t4["rows"]
    assert (row["test"], row["payload_kg"]) == ("test2", 0)
    assert list(row["variants"]) == list(VARIANTS)
    keys = {"SAE_n", "SAE_n_filtered_ref", "SCI_n", "J", "time_in_slip_s",
            "peak_F_lon_over_F_rmax", "lateral_error_max_m", "travel_time_s", "per_sector"}
    for v, s in row["variants"].items():
        assert keys <= set(s), v
    assert set(row["improvement_pct"]) == set(VARIANTS) - {"noff"}
    assert row["paper"]["SAE_noff"] == 0.53 and row["paper"]["SAE_ff"] == 0.44
    md = (out / "table4.md").read_text()
    head = [c.strip() for c in md.splitlines()[2].strip("|").split("|")]
    assert head == ["test", "p [kg]", "variant", "SAE_n", "Imp.", "SAE_n filt.", "Imp.",
                    "SCI_n", "Imp.", "J", "Imp.", "slip [s]", "peak"]
    for label, _ in VARIANTS.values():
        assert f"| 2 | 0 | {label} |" in md
    c = _json(out, "constraints.json")
    assert [(r["payload_kg"], r["variant"]) for r in c["rows"]] == \
        [(0, v) for v in CONSTRAINT_VARIANTS]
    cmd = (out / "constraints.md").read_text()
    for label, *_ in CONSTRAINT_VARIANTS.values():
        assert f"| 0 | {label} |" in cmd
    for r in c["rows"]:
        for sec in c["sectors"]:
            assert str(sec) in r["per_sector"]
    for name in ("test2.png", "constraints.png", "identify_static/gains.yaml",
                 "identify_paper/gains.yaml"):
        assert (out / name).stat().st_size > 0, name
    assert not (out / "test1.png").exists()


def test_numbers_are_the_runs_and_improvement_is_noff_minus_ff_over_noff(reproduced):
    out, _ = reproduced
    (row,) = _json(out, "table4.json")["rows"]
    noff = row["variants"]["noff"]
    for v, s in row["variants"].items():
        m = _json(out, f"test2_p0_{v}/metrics.json")
        for k in ("SAE_n", "SAE_n_filtered_ref", "SCI_n", "J"):
            assert s[k] == m["tracking"][k], (v, k)
        assert s["time_in_slip_s"] == m["time_in_slip_s"]
        if v == "noff":
            continue
        for k in ("SAE_n", "SAE_n_filtered_ref", "SCI_n", "J"):
            want = 100.0 * (noff[k] - s[k]) / noff[k]
            assert row["improvement_pct"][v][k] == pytest.approx(want, rel=1e-12), (v, k)
    md = (out / "table4.md").read_text()
    imp = row["improvement_pct"]["static"]["SAE_n_filtered_ref"]
    assert f"| {row['variants']['static']['SAE_n_filtered_ref']:.4f} | {imp:+.1f} % |" in md
    # The variants are different runs: the static gains cut the filtered-reference
    # error, the paper recipe's positive speed feedback raises it.
    assert row["variants"]["static"]["SAE_n_filtered_ref"] < 0.5 * noff["SAE_n_filtered_ref"]
    assert row["variants"]["paper_recipe"]["SAE_n_filtered_ref"] > noff["SAE_n_filtered_ref"]


def test_identified_gain_files_are_the_ones_run(reproduced):
    out, _ = reproduced
    t4 = _json(out, "table4.json")
    ident = t4["identification"]
    assert all(abs(k - 1.0) < 1e-3 for k in ident["static"]["K_ff"].values())
    assert all(k > 5.0 for k in ident["paper"]["K_ff"].values())
    for v, recipe in (("static", "static"), ("paper_recipe", "paper")):
        sc = (out / f"test2_p0_{v}/scenario.yaml").read_text()
        assert str((out / f"identify_{recipe}/gains.yaml").resolve()) in sc
    assert "load_observer" in (out / "test2_p0_observer/scenario.yaml").read_text()
    assert "paper.yaml" in (out / "test2_p0_paper_table/scenario.yaml").read_text()


def test_constraint_rows_follow_the_runs(reproduced):
    out, _ = reproduced
    c = _json(out, "constraints.json")
    free = next(r for r in c["rows"] if r["variant"] == "free")
    for r in c["rows"]:
        m = _json(out, f"constraints_p0_{r['variant']}/metrics.json")
        assert r["time_in_slip_s"] == m["time_in_slip_s"]
        for sec, s in r["per_sector"].items():
            assert s["peak_F_lon_over_F_rmax"] == m["per_sector"][sec]["peak_F_lon_over_F_max"]
            a = free["per_sector"][sec]["peak_abs_F_lon_N"]
            assert s["force_reduction_pct"] == pytest.approx(
                100.0 * (a - s["peak_abs_F_lon_N"]) / a)
        # 8 s do not reach y = 21 m: no travel time, and the target says so.
        assert r["travel_time_s"] is None
    assert all(not t["travel_cost_within_target"] for t in c["targets"])


def test_outputs_are_written_under_a_temporary_name_and_renamed(reproduced):
    out, replaced = reproduced
    dests = {d.resolve(): s for s, d in replaced}
    for name in ("table4.json", "table4.md", "constraints.json", "constraints.md", "test2.png",
                 "constraints.png", "identify_static/gains.yaml", "test2_p0_static/log.csv"):
        f = (out / name).resolve()
        assert f in dests, name
        src = dests[f]
        assert src.parent == f.parent and src.name.startswith(f".{f.name}.") \
            and src.name.endswith(".tmp")
    assert not list(out.rglob("*.tmp"))


def test_a_failing_figure_leaves_the_earlier_file_whole(tmp_path, monkeypatch):
    """The figure is drawn into a temporary file: the earlier one stays as it was."""
    import drake_gh.viz.compare as compare

    def half_then_fail(title, scenario, panels, path):
        Path(path).write_bytes(b"\x89PNG half")
        raise RuntimeError("figure failed")

    monkeypatch.setattr(compare, "plot_constraints", half_then_fail)
    out = tmp_path / "out"
    out.mkdir()
    (out / "constraints.png").write_bytes(b"earlier")
    with pytest.raises(RuntimeError, match="figure failed"):
        rp.reproduce(ROOT / "scenarios", out, ["duration_s=2"], progress=False, tests=(),
                     payloads=(0,))
    assert (out / "constraints.png").read_bytes() == b"earlier"
    assert json.loads((out / "constraints.json").read_text())["rows"]
    assert not list(out.rglob("*.tmp"))


def _never(*args, **kwargs):
    raise AssertionError("ran before every case was checked")


@pytest.mark.parametrize("assignment, key", [
    ("control.pi.kp=-1", "control.pi.kp"),
    ("robot.no_such_key=1", "robot.no_such_key"),
    # Only the constraint cases (the last to run) use the limits.
    ("control.limits.safety_factor=0", "control.limits.safety_factor"),
])
def test_bad_set_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, monkeypatch,
                                                        assignment, key):
    monkeypatch.setattr("drake_gh.experiments.reproduce.run_scenario", _never)
    monkeypatch.setattr("drake_gh.experiments.reproduce.identify", _never)
    out = tmp_path / "out"
    rc = main(["reproduce", "--out", str(out), "--set", assignment])
    err = capsys.readouterr().err.strip()
    assert rc == 2
    assert "\n" not in err and "Traceback" not in err and f": {key}: " in err
    assert not out.exists()


def test_bad_payload_and_grades_are_refused(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["reproduce", "--out", str(out), "--payloads", "90"]) == 2
    assert capsys.readouterr().err.strip() == \
        "drake-gh reproduce: --payloads: must be in [0, 75] kg, got 90"
    assert main(["reproduce", "--out", str(out), "--grades", "2", "2"]) == 2
    assert "--grades" in capsys.readouterr().err
    assert not out.exists()


def _summary(sae, sae_f, sci):
    return {"SAE_n": sae, "SAE_n_filtered_ref": sae_f, "SCI_n": sci, "J": sae + sci,
            "SAE": 1.0, "SCI": 1.0, "time_in_slip_s": 0.0, "peak_F_lon_over_F_rmax": 0.5,
            "lateral_error_max_m": 0.01, "per_sector": {}, "travel_time_s": 20.0}


def test_improvement_and_targets_from_the_rows_numbers():
    runs = {("test1", 0, "noff"): _summary(0.4, 0.20, 10.0),
            ("test1", 0, "static"): _summary(0.3, 0.04, 10.4),     # -80 %, +4 %: met
            ("test1", 0, "observer"): _summary(0.3, 0.06, 10.0)}   # -70 %: not met
    (row,) = tables.feedforward_rows(runs)
    assert row["improvement_pct"]["static"]["SAE_n"] == pytest.approx(25.0)
    assert row["improvement_pct"]["static"]["SAE_n_filtered_ref"] == pytest.approx(80.0)
    assert row["improvement_pct"]["static"]["SCI_n"] == pytest.approx(-4.0)
    assert row["paper"]["imp_SAE_pct"] == pytest.approx(100 * (0.53 - 0.41) / 0.53)
    met = {t["variant"]: t["met"] for t in tables.feedforward_targets([row])}
    assert met == {"static": True, "observer": False}
    runs[("test1", 0, "static")] = _summary(0.3, 0.04, 10.6)       # SCI_n +6 %
    (row,) = tables.feedforward_rows(runs)
    assert not tables.feedforward_targets([row])[0]["met"]


def test_travel_time_and_sector_order():
    t = np.arange(0.0, 10.0, 0.01)
    log = {"t": t, "y": 3.0 + 2.0 * t, "soil": np.where(t < 4.0, 3, np.where(t < 6.0, 2, 1))}
    assert tables.travel_time_s(log) == pytest.approx(9.0, abs=0.011)
    assert tables.travel_time_s(log, 30.0) is None
    assert tables.sector_order(log) == [3, 2, 1]
