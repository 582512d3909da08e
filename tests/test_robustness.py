"""The feedforward keeps its gain on conditions no table lists: a payload between
the schedule's entries, a steeper terrain, a soil the schedule does not name --
with the shipped identified schedule (static recipe) and with the load observer."""

import pytest

from drake_gh.control.feedforward import load_gain_schedule
from drake_gh.experiments.identify.static import closed_form_k_ff
from drake_gh.files import resolve_data_path
from drake_gh.scenario import load_scenario
from drake_gh.simulate import run_scenario

from test_regression import ROOT

IDENTIFIED = "package://drake_gh/gains/identified.yaml"
SHORT = ["duration_s=24"]       # through compact sand, concrete and into gravel
# A fourth soil (a wet clay, not in the schedule) where Test 2's gravel sector is.
NEW_SOIL = ["terrain.sectors[2].soil=4"]


def _sae(overrides):
    sc = load_scenario(ROOT / "scenarios" / "test2_sectors.yaml", SHORT + overrides)
    return run_scenario(sc).metrics["tracking"]


def test_shipped_identified_schedule_is_the_closed_form():
    gs = load_gain_schedule(resolve_data_path(IDENTIFIED, "."))
    for g in gs.soils:
        for k in g.k_ff:
            assert k == pytest.approx(1.0, abs=2e-6)
    assert gs.default_k_ff == pytest.approx(1.0, abs=2e-6)
    # The closed form of the recipe's own grades (-4..4 %) on gravel's C_rr, mu.
    assert closed_form_k_ff([-4, -2, 0, 2, 4], 0.10, 0.2, 0.5, 0.01) == pytest.approx(
        gs.soils[0].k_ff[0], abs=1e-6)


@pytest.mark.parametrize("case", [
    ["robot.payload_kg=35"],
    ["robot.payload_kg=35", "terrain.elevation.grade_cap_pct=10"],
    "new_soil",
])
@pytest.mark.parametrize("source", ["identified", "load_observer"])
def test_feedforward_keeps_its_gain_off_the_table(case, source, tmp_path):
    if case == "new_soil":
        p = tmp_path / "clay.yaml"
        p.write_text("base: " + str(ROOT / "scenarios" / "test2_sectors.yaml") + "\n"
                     "terrain:\n  soils:\n"
                     "  - {id: 1, name: gravel_sand, mu: 0.2, c_rr: 0.10, c_d_nms_per_rad: 1.25}\n"
                     "  - {id: 2, name: concrete, mu: 0.8, c_rr: 0.01, c_d_nms_per_rad: 0.75}\n"
                     "  - {id: 3, name: compact_sand, mu: 0.5, c_rr: 0.05, c_d_nms_per_rad: 1.00}\n"
                     "  - {id: 4, name: wet_clay, mu: 0.35, c_rr: 0.08, c_d_nms_per_rad: 1.6}\n")
        base = ["robot.payload_kg=35"] + NEW_SOIL

        def tracking(extra):
            sc = load_scenario(p, SHORT + base + extra)
            return run_scenario(sc).metrics["tracking"]
    else:
        def tracking(extra):
            return _sae(case + extra)
    ff = (["control.feedforward.enabled=true", f"control.feedforward.gains_file={IDENTIFIED}"]
          if source == "identified" else
          ["control.feedforward.enabled=true", "control.feedforward.source=load_observer"])
    off, on = tracking([]), tracking(ff)
    assert on["SAE_n_filtered_ref"] <= 0.25 * off["SAE_n_filtered_ref"]
    assert on["SCI_n"] <= 1.05 * off["SCI_n"]
