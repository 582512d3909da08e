"""The ground of a scenario: soil models + soil map + elevation + greenhouse rows.

``TerrainConfig`` is the scenario's ``terrain`` block; ``build_ground`` is the
one place that turns it into terrain objects.  The plant's ``Terrain`` and
friction systems, the estimator, the limits, the metrics and the map figures
all use the same :class:`Ground`, and through it the same soil models.
"""

import dataclasses
from dataclasses import dataclass, field

from drake_gh.schema import ConfigError, one_of, require
from drake_gh.terrain.elevation import ElevationSource
from drake_gh.terrain.elevation_config import ElevationConfig
from drake_gh.terrain.greenhouse import Greenhouse, GreenhouseConfig, GreenhouseLayout
from drake_gh.terrain.soil import SoilConfig, default_soil, paper_soils, soil_model
from drake_gh.terrain.soil_map import (
    OVERLAP_RULES,
    SectorConfig,
    SoilMap,
    benchmark_sector_configs,
)


@dataclass
class TerrainConfig:
    soils: list[SoilConfig] = field(default_factory=paper_soils)
    sectors: list[SectorConfig] = field(default_factory=benchmark_sector_configs)
    default_soil: SoilConfig = field(default_factory=default_soil)
    # What to do where two sectors overlap: error | first | last.
    sector_overlap: str = "error"
    # MVSim >= 2026 rolling resistance T_rr = C_rr*m_p*g*R*tanh(100*w);
    # false gives strict MVSim-classic parity.
    rolling_resistance: bool = True
    elevation: ElevationConfig = field(default_factory=ElevationConfig)
    greenhouse: GreenhouseConfig = field(default_factory=GreenhouseConfig)

    def soil_configs(self) -> list[tuple[str, SoilConfig]]:
        """(key path, soil) of every soil, the default one last."""
        return ([(f"soils[{i}]", s) for i, s in enumerate(self.soils)]
                + [("default_soil", self.default_soil)])

    def soil(self, soil_id: int) -> SoilConfig:
        for _, s in self.soil_configs():
            if s.id == soil_id:
                return s
        raise KeyError(soil_id)

    def check(self, path: str = "terrain", base_dir=".") -> None:
        ids = set()
        for key, s in self.soil_configs():
            s.check(f"{path}.{key}")
            require(s.id not in ids, f"{path}.{key}.id", f"duplicate soil id {s.id}")
            ids.add(s.id)
        for i, z in enumerate(self.sectors):
            z.check(f"{path}.sectors[{i}]")
            require(z.soil in ids, f"{path}.sectors[{i}].soil",
                    f"no soil with id {z.soil} in {path}.soils")
        one_of(self.sector_overlap, OVERLAP_RULES, f"{path}.sector_overlap")
        if self.sector_overlap == "error":
            for i, a in enumerate(self.sectors):
                for j in range(i + 1, len(self.sectors)):
                    b = self.sectors[j]
                    if a.box().intersection_area(b.box()) > 0.0:
                        raise ConfigError(
                            f"{path}.sectors[{j}]",
                            f"overlaps {path}.sectors[{i}] ({a.name or i}); "
                            f"set {path}.sector_overlap to first or last to allow it")
        self.elevation.check(f"{path}.elevation", base_dir)
        self.greenhouse.check(f"{path}.greenhouse")


@dataclasses.dataclass
class Ground:
    soil_map: SoilMap
    elevation: ElevationSource
    # soil id -> soil model (drake_gh.terrain.soil): the one soil seam
    soils: dict
    greenhouse: Greenhouse | None
    rolling_resistance: bool



def build_ground(scenario, base_dir=".") -> Ground:
    """The ground of a scenario's ``terrain`` block; its ``seed`` draws the crop
    rows' jitter; relative file paths are taken from ``base_dir`` (a loaded
    scenario's are absolute already)."""
    t = scenario.terrain
    seed = scenario.seed
    soil_map = SoilMap([z.box() for z in t.sectors], t.default_soil.id, t.sector_overlap)
    soils = {s.id: soil_model(s) for _, s in t.soil_configs()}
    greenhouse = None
    if t.greenhouse.enabled:
        greenhouse = Greenhouse(GreenhouseLayout.from_config(t.greenhouse), seed=seed)
    return Ground(soil_map=soil_map, elevation=t.elevation.source(base_dir), soils=soils,
                  greenhouse=greenhouse, rolling_resistance=t.rolling_resistance)
