"""The ground of a scenario: soil map + elevation source + greenhouse rows.

``build_ground(scenario)`` is the one place that turns the scenario's terrain
block into terrain objects; the plant's ``Terrain`` system, the controllers
(soil at the robot's position, crop rows) and the map figures all use it.
"""

import dataclasses

from drake_gh.scenario import Scenario, resolve_path
from drake_gh.terrain.elevation import (
    ElevationSource,
    FlatElevation,
    ImageElevation,
    ProceduralElevation,
    RampElevation,
)
from drake_gh.terrain.greenhouse import Greenhouse, GreenhouseLayout
from drake_gh.terrain.soil_map import SectorBox, SoilMap


@dataclasses.dataclass
class Ground:
    soil_map: SoilMap
    elevation: ElevationSource
    # soil id -> (mu, c_d [N m s/rad], c_rr)
    soil_coefficients: dict
    soil_names: dict
    greenhouse: Greenhouse | None
    rolling_resistance: bool

    def coefficients_at(self, x: float, y: float) -> tuple:
        return self.soil_coefficients[self.soil_map.soil_at(x, y)]


def make_elevation(sc: Scenario) -> ElevationSource:
    e = sc.terrain.elevation
    if e.kind == "flat":
        return FlatElevation(0.0)
    if e.kind == "ramp":
        return RampElevation(e.grade_pct, e.uphill_heading_deg, e.origin_x_m, e.origin_y_m)
    if e.kind == "procedural":
        return ProceduralElevation(e.seed, e.grade_cap_pct, e.wavelength_m, e.n_modes)
    if e.kind == "image":
        return ImageElevation(resolve_path(sc, e.image_path), e.resolution_m,
                              e.corner_min_x_m, e.corner_min_y_m, e.min_z_m, e.max_z_m)
    raise ValueError(f"unknown elevation kind {e.kind!r}")


def build_ground(sc: Scenario) -> Ground:
    t = sc.terrain
    boxes = [SectorBox(z.soil, z.x_min_m, z.x_max_m, z.y_min_m, z.y_max_m, z.name)
             for z in t.sectors]
    soil_map = SoilMap(boxes, t.default_soil.id, t.sector_overlap)
    coeffs = {s.id: (s.mu, s.c_d_nms_per_rad, s.c_rr) for s in t.soils}
    coeffs[t.default_soil.id] = (t.default_soil.mu, t.default_soil.c_d_nms_per_rad,
                                 t.default_soil.c_rr)
    names = {s.id: s.name for s in t.soils}
    names[t.default_soil.id] = t.default_soil.name
    greenhouse = None
    if t.greenhouse.enabled:
        greenhouse = Greenhouse(GreenhouseLayout.from_config(t.greenhouse), seed=sc.seed)
    return Ground(soil_map=soil_map, elevation=make_elevation(sc), soil_coefficients=coeffs,
                  soil_names=names, greenhouse=greenhouse,
                  rolling_resistance=t.rolling_resistance)
