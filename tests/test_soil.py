"""The soil seam: one soil model per soil, used by friction, the fused step,
the estimator, the limits and the metrics; a second law is one class."""

import math

import numpy as np
import pytest

from drake_gh.constants import G
from drake_gh.plant.vehicle import vehicle_params
from drake_gh.scenario import ScenarioError, scenario_from_raw
from drake_gh.simulate import run_scenario
from drake_gh.terrain import soil as soil_mod
from drake_gh.terrain.ground import build_ground
from drake_gh.terrain.soil import MvsimSoil, SoilConfig, register_soil_law, soil_model

from conftest import CONCRETE, flat


class SlurrySoil(MvsimSoil):
    """A test-only law: ground that cannot push (no longitudinal tyre force),
    only damps the wheel; the lateral impulse is MVSim's."""

    law = "slurry"

    def make_tyre(self, period_s, mass_per_wheel_kg, wheel_radius_m, spin_inertia_kgm2,
                  rolling_resistance=True):
        mvsim = super().make_tyre(period_s, mass_per_wheel_kg, wheel_radius_m,
                                  spin_inertia_kgm2, rolling_resistance)
        c_d = self.c_d

        def tyre(xi, yi, wi, tau, vx, vy, om):
            f_lat, _, _, f_max, _ = mvsim(xi, yi, wi, tau, vx, vy, om)
            return f_lat, 0.0, c_d * wi, f_max, 0.0

        return tyre


@pytest.fixture
def slurry(monkeypatch):
    monkeypatch.setitem(soil_mod.SOIL_LAWS, "slurry", SlurrySoil)
    return dict(CONCRETE, law="slurry")


def test_the_default_law_is_mvsims_default_friction():
    m = soil_model(SoilConfig(id=2, mu=0.8, c_rr=0.01, c_d_nms_per_rad=0.75))
    assert isinstance(m, MvsimSoil) and m.coefficients == (0.8, 0.75, 0.01)
    assert m.f_max(20.5) == pytest.approx(0.8 * 20.5 * G)                # 160.9 N
    assert m.rolling_force(20.5, math.atan(0.05)) == pytest.approx(
        0.01 * 20.5 * G * math.cos(math.atan(0.05)))
    assert m.damping_torque(2.0) == 1.5
    # The tyre law at rest with 1 N m: no slip, all the torque into the ground.
    tyre = m.make_tyre(0.001, 20.5, 0.16, 0.0384, rolling_resistance=False)
    f_lat, f_lon, load, f_max, slip = tyre(0.265, 0.3, 0.0, 1.0, 0.0, 0.0, 0.0)
    assert (f_lat, slip) == (0.0, 0.0) and f_max == pytest.approx(160.884)
    assert f_lon == pytest.approx(1.0 / 0.16) and load == pytest.approx(1.0)


def test_a_second_law_is_one_class_chosen_by_its_name(slurry):
    """Open loop, 1 N m per wheel on slurry: the ground takes only C_D w, so
    each wheel spins up to tau/C_D with t63 = Iyy/C_D and the body stays put
    (with MVSim's law the same wheel settles at 1.2461 rad/s)."""
    for wiring in ("fused", "modular"):
        res = run_scenario(flat(soil=slurry, torque=1.0, duration=2.0, plant_wiring=wiring))
        log = res.log
        for n in ("lf", "rf", "lr", "rr"):
            assert log[f"w_{n}"][-1] == pytest.approx(1.0 / 0.75, rel=1e-6)   # 1.3333 rad/s
            assert np.all(log[f"F_lon_{n}"] == 0.0)
        t63 = log["t"][np.argmax(log["w_lf"] >= (1 - math.exp(-1)) / 0.75)]
        assert t63 == pytest.approx(0.0384 / 0.75, abs=0.011)           # 0.0512 s, log at 10 ms
        assert abs(log["x"][-1]) < 1e-12 and abs(log["y"][-1]) < 1e-12
        assert res.metrics["distance_m"] == 0.0
        assert res.metrics["per_sector"]["2"]["F_rmax_N"] == pytest.approx(0.8 * 20.5 * G, abs=1e-3)


def test_every_user_of_a_soil_gets_the_same_model(slurry):
    sc = flat(soil=slurry)
    ground = build_ground(sc)
    model = ground.soils[2]
    assert isinstance(model, SlurrySoil)
    from drake_gh.closed_loop import build_closed_loop

    loop = build_closed_loop(sc)
    assert loop.ground.soils[2] is loop.station.ground.soils[2]
    probe = loop.plant.probe
    assert probe.under_wheels(0.0, 0.0, 1.0, 0.0)[0] is loop.ground.soils[2]
    assert loop.estimator._soils[2] is loop.ground.soils[2]
    assert set(loop.plant.friction.tyres) == {loop.ground.soils[2]}


def test_an_unknown_law_names_its_key():
    with pytest.raises(ScenarioError) as err:
        scenario_from_raw({"terrain": {"soils": [dict(CONCRETE, law="quicksand")]}}, "x.yaml")
    assert str(err.value) == ("x.yaml: terrain.soils[0].law: must be one of mvsim, got "
                              "'quicksand'")


def test_register_needs_a_name():
    class Nameless(MvsimSoil):
        law = ""

    with pytest.raises(ValueError, match="needs a class attribute 'law'"):
        register_soil_law(Nameless)
    assert "" not in soil_mod.SOIL_LAWS


def test_estimator_and_limits_read_the_model():
    """f_max and the rolling and damping terms of the estimate are the model's."""
    from drake_gh.control.limits import offline_betas
    from drake_gh.estimation.slope_torque import EstimatorConfig, SlopeTorqueEstimator

    sc = scenario_from_raw({}, "t.yaml")               # paper soils, benchmark sectors
    ground = build_ground(sc)
    v = vehicle_params(sc.robot)
    est = SlopeTorqueEstimator(EstimatorConfig(), v, ground.soils)
    pitch = math.atan(0.04)
    gravel = ground.soils[1]
    tl, tr = est.estimate(pitch, 1, 2.0, 3.0, 0.5)
    base = (v.mass_per_wheel_kg * G * math.sin(pitch)
            + gravel.rolling_force(v.mass_per_wheel_kg, pitch)) * 0.16
    assert (tl, tr) == pytest.approx((base + 1.25 * 2.0, base + 1.25 * 3.0))
    betas = offline_betas({1: 50.0}, ground.soils, v.mass_per_wheel_kg, 0.9)
    assert betas[1] == pytest.approx(0.9 * gravel.f_max(v.mass_per_wheel_kg) / 50.0)
