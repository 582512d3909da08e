"""The scenario's ``terrain.elevation`` block and the source it describes."""

from dataclasses import dataclass
from pathlib import Path

from drake_gh.schema import ConfigError, in_range, one_of, positive, require
from drake_gh.terrain.elevation import (
    ElevationSource,
    FlatElevation,
    ProceduralElevation,
    RampElevation,
)
from drake_gh.terrain.elevation_image import ElevationImageError, load_image_elevation

ELEVATION_KINDS = ("flat", "ramp", "procedural", "image")


@dataclass
class ElevationConfig:
    """Where the ground height comes from.

    kind: ``flat`` | ``ramp`` | ``procedural`` | ``image``.
    """

    kind: str = "flat"
    # ramp
    grade_pct: float = 0.0
    uphill_heading_deg: float = 90.0
    origin_x_m: float = 0.0
    origin_y_m: float = 0.0
    # procedural
    grade_cap_pct: float = 5.0
    wavelength_m: float = 6.0
    n_modes: int = 6
    seed: int = 0
    # image (MVSim elevation_map); a relative path is taken from the scenario file
    image_path: str = ""
    resolution_m: float = 0.3
    corner_min_x_m: float = -2.5
    corner_min_y_m: float = -5.0
    min_z_m: float = -0.3
    max_z_m: float = 0.3

    def check(self, path: str = "terrain.elevation", base_dir=".") -> None:
        """Checks the fields of the chosen kind; for ``image`` also reads the
        image (once: the build reuses it)."""
        one_of(self.kind, ELEVATION_KINDS, f"{path}.kind")
        if self.kind == "ramp":
            in_range(self.grade_pct, -30, 30, f"{path}.grade_pct")
        if self.kind == "procedural":
            in_range(self.grade_cap_pct, 0, 30, f"{path}.grade_cap_pct")
            positive(self, ("wavelength_m",), path)
            require(self.n_modes >= 1, f"{path}.n_modes", f"must be >= 1, got {self.n_modes}")
        if self.kind == "image":
            positive(self, ("resolution_m",), path)
            require(self.max_z_m >= self.min_z_m, f"{path}.max_z_m",
                    f"must be >= min_z_m ({self.min_z_m:g}), got {self.max_z_m:g}")
            require(bool(self.image_path), f"{path}.image_path", "required when kind is image")
            try:
                self.source(base_dir)
            except ElevationImageError as err:
                raise ConfigError(f"{path}.image_path", str(err)) from None

    def source(self, base_dir=".") -> ElevationSource:
        """The elevation source this config describes (an image is read once
        per process and file version)."""
        if self.kind == "flat":
            return FlatElevation(0.0)
        if self.kind == "ramp":
            return RampElevation(self.grade_pct, self.uphill_heading_deg, self.origin_x_m,
                                 self.origin_y_m)
        if self.kind == "procedural":
            return ProceduralElevation(self.seed, self.grade_cap_pct, self.wavelength_m,
                                       self.n_modes)
        if self.kind == "image":
            p = Path(self.image_path)
            return load_image_elevation(p if p.is_absolute() else Path(base_dir) / p,
                                        self.resolution_m, self.corner_min_x_m,
                                        self.corner_min_y_m, self.min_z_m, self.max_z_m)
        raise ValueError(f"unknown elevation kind {self.kind!r}")
