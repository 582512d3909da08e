"""Terrain of the greenhouse: elevation sources, soil sectors, crop rows, wheel-plane attitude.

Pure Python + numpy (no pydrake), so the plant systems can call it every physics step.
"""

from drake_gh.terrain.elevation import (
    ElevationSource,
    FlatElevation,
    ProceduralElevation,
    RampElevation,
)
from drake_gh.terrain.elevation_image import ElevationImageError, ImageElevation
from drake_gh.terrain.greenhouse import Greenhouse, GreenhouseLayout, benchmark_start_pose
from drake_gh.terrain.soil_map import (
    OVERLAP_RULES,
    SectorBox,
    SoilMap,
    SoilMapError,
    benchmark_sectors,
)
from drake_gh.terrain.wheel_plane import (
    AGRICOBIOT_WHEELS_XY,
    WheelPlaneFit,
    attitude_from_slopes,
    gravity_in_body,
)

__all__ = [
    "AGRICOBIOT_WHEELS_XY",
    "ElevationImageError",
    "ElevationSource",
    "FlatElevation",
    "Greenhouse",
    "GreenhouseLayout",
    "ImageElevation",
    "OVERLAP_RULES",
    "ProceduralElevation",
    "RampElevation",
    "SectorBox",
    "SoilMap",
    "SoilMapError",
    "WheelPlaneFit",
    "attitude_from_slopes",
    "benchmark_sectors",
    "benchmark_start_pose",
    "gravity_in_body",
]
