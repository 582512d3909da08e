"""Greenhouse geometry: tomato crop rows and the aisles between them.

Mirrors the ``<!-- Plants -->`` section of the benchmark MVSim world
(``greenhouse_control.world.xml``): for each crop row k = 0..4, four plant lines are
laid out, in this order,

* south block, west line: 15 plants at ``x = 3.4 + 4k + J``, ``y = 1.5 + i * 11/15 + J``
* south block, east line: 15 plants at ``x = 4.6 + 4k + J``, same y
* north block, west line: 10 plants at ``x = 3.4 + 4k + J``, ``y = 15.2 + i * 6/10 + J``
* north block, east line: 10 plants at ``x = 4.6 + 4k + J``, same y

with ``J = rand() * 0.35`` drawn afresh for every coordinate (x first, then y), so each
plant is pushed by [0, 0.35) m towards +x and +y; 250 plants in all. The jitter here
comes from ``numpy.random.default_rng(seed)``; it cannot reproduce MVSim's own random
sequence, only its distribution.

Aisle k (k = 0..4) is the open strip west of crop row k, nominally centred at
``x = 2.1 + 4k`` (SPEC section 3; the benchmark robot starts at (10.1, 3.0) in aisle 2).
Between the two blocks, 12.5 < y < 15.2, lies the open cross-aisle on the concrete band.

All distances are to plant *centres*; the MVSim collision box of a ``plant_tomato``
is 1.0 m x 1.0 m around its centre, and foliage width is not modelled here.
"""


from dataclasses import dataclass, field

import numpy as np

from drake_gh.constants import AISLE_PITCH_M, N_AISLES, PLANT_JITTER_M, START_POSE
from drake_gh.schema import non_negative, positive, require

__all__ = ["CropBlockConfig", "GreenhouseConfig", "GreenhouseLayout", "Greenhouse",
           "benchmark_start_pose"]


@dataclass
class CropBlockConfig:
    """A block of crop rows: every row's plant lines run from y_min_m to
    y_max_m with ``plants_per_line`` plants (at y_min + i * length / n)."""

    y_min_m: float = 1.5
    y_max_m: float = 12.5
    plants_per_line: int = 15

    def check(self, path: str) -> None:
        require(self.y_max_m > self.y_min_m, f"{path}.y_max_m",
                f"must be > y_min_m ({self.y_min_m:g}), got {self.y_max_m:g}")
        require(self.plants_per_line >= 1, f"{path}.plants_per_line",
                f"must be >= 1, got {self.plants_per_line}")


def benchmark_blocks() -> list[CropBlockConfig]:
    """The benchmark's south and north blocks, the cross-aisle between them."""
    return [CropBlockConfig(1.5, 12.5, 15), CropBlockConfig(15.2, 21.2, 10)]


@dataclass
class GreenhouseConfig:
    """Crop rows (obstacles for the MPC and maps): the benchmark greenhouse by
    default; any number of aisles, their pitch (aisle width + row width), the
    first aisle's centre line and the blocks of rows along y (row length,
    cross-aisles between blocks)."""

    enabled: bool = True
    n_aisles: int = N_AISLES
    aisle_pitch_m: float = AISLE_PITCH_M
    plant_jitter_m: float = PLANT_JITTER_M
    first_aisle_x_m: float = 2.1
    blocks: list[CropBlockConfig] = field(default_factory=benchmark_blocks)

    def check(self, path: str = "terrain.greenhouse") -> None:
        require(self.n_aisles >= 1, f"{path}.n_aisles", f"must be >= 1, got {self.n_aisles}")
        positive(self, ("aisle_pitch_m",), path)
        non_negative(self, ("plant_jitter_m",), path)
        require(self.aisle_pitch_m > 1.2 + self.plant_jitter_m, f"{path}.aisle_pitch_m",
                f"must exceed the row width 1.2 + plant_jitter_m ({1.2 + self.plant_jitter_m:g}), "
                f"got {self.aisle_pitch_m:g}")
        require(len(self.blocks) >= 1, f"{path}.blocks", "must hold at least one block")
        for i, b in enumerate(self.blocks):
            b.check(f"{path}.blocks[{i}]")
            if i:
                require(b.y_min_m >= self.blocks[i - 1].y_max_m, f"{path}.blocks[{i}].y_min_m",
                        f"must be >= the block before's y_max_m "
                        f"({self.blocks[i - 1].y_max_m:g}), got {b.y_min_m:g}")


def benchmark_start_pose() -> tuple[float, float, float]:
    """(x [m], y [m], heading [deg]) of the benchmark robot: (10.1, 3.0, 90)."""
    return START_POSE


@dataclass
class GreenhouseLayout:
    """Parameters of the crop-row layout (defaults: the benchmark world)."""

    n_aisles: int = N_AISLES  # crop rows = aisles (aisle k lies west of row k)
    aisle_pitch_m: float = AISLE_PITCH_M
    row_x_m: tuple = (3.4, 4.6)  # west and east plant line of row 0
    south_block_y_m: tuple = (1.5, 12.5)  # nominal y span; plants at y0 + i*(y1-y0)/n
    north_block_y_m: tuple = (15.2, 21.2)
    plant_jitter_m: float = PLANT_JITTER_M  # each coordinate + U[0, jitter)
    plants_south: int = 15  # plants per line in the south block
    plants_north: int = 10  # plants per line in the north block
    first_aisle_x_m: float = 2.1  # nominal centre of aisle 0
    # ((y0, y1, plants per line), ...) south to north; None: the two blocks above.
    block_list: tuple | None = None

    def __post_init__(self) -> None:
        if int(self.n_aisles) != self.n_aisles or self.n_aisles < 1:
            raise ValueError(f"n_aisles must be a positive integer, got {self.n_aisles!r}")
        if not self.aisle_pitch_m > 0:
            raise ValueError(f"aisle_pitch_m must be > 0, got {self.aisle_pitch_m!r}")
        if len(self.row_x_m) != 2 or not self.row_x_m[0] < self.row_x_m[1]:
            raise ValueError(f"row_x_m must be (west, east) with west < east, got {self.row_x_m!r}")
        for name in ("south_block_y_m", "north_block_y_m"):
            y0, y1 = getattr(self, name)
            if not y0 < y1:
                raise ValueError(f"{name} must be (y0, y1) with y0 < y1, got {(y0, y1)!r}")
        if self.plant_jitter_m < 0:
            raise ValueError(f"plant_jitter_m must be >= 0, got {self.plant_jitter_m!r}")
        for name in ("plants_south", "plants_north"):
            n = getattr(self, name)
            if int(n) != n or n < 1:
                raise ValueError(f"{name} must be a positive integer, got {n!r}")

    @classmethod
    def from_config(cls, config) -> "GreenhouseLayout":
        """The layout of a scenario's ``terrain.greenhouse`` block."""
        blocks = tuple((float(b.y_min_m), float(b.y_max_m), int(b.plants_per_line))
                       for b in config.blocks)
        if blocks == tuple((b.y_min_m, b.y_max_m, b.plants_per_line) for b in benchmark_blocks()):
            blocks = None      # the benchmark's: the same plants, in the same order
        # Row 0's plant lines 1.3 m and 2.5 m east of aisle 0's centre line at
        # the benchmark's pitch of 4 m, centred between the aisles at any other.
        shift = (config.first_aisle_x_m - 2.1) + 0.5 * (config.aisle_pitch_m - AISLE_PITCH_M)
        return cls(n_aisles=config.n_aisles, aisle_pitch_m=config.aisle_pitch_m,
                   plant_jitter_m=config.plant_jitter_m, row_x_m=(3.4 + shift, 4.6 + shift),
                   first_aisle_x_m=config.first_aisle_x_m, block_list=blocks)

    @property
    def y_span_m(self) -> tuple[float, float]:
        """(south end, north end) of the crop rows."""
        return (self.blocks[0][0], self.blocks[-1][1])

    def aisle_centres_x(self) -> list[float]:
        """Nominal aisle centre lines, ``first_aisle_x + pitch * k`` (2.1 + 4k)."""
        return [float(self.first_aisle_x_m) + k * self.aisle_pitch_m
                for k in range(int(self.n_aisles))]

    def nearest_aisle(self, x: float) -> int:
        """Index of the aisle whose centre line is nearest to x (the first on a tie)."""
        xs = self.aisle_centres_x()
        return min(range(len(xs)), key=lambda k: abs(xs[k] - x))

    @property
    def blocks(self) -> tuple[tuple[float, float, int], ...]:
        """((y0, y1, plants per line), ...) south to north (the benchmark: the
        south and the north block)."""
        if self.block_list is not None:
            return tuple(self.block_list)
        return (
            (float(self.south_block_y_m[0]), float(self.south_block_y_m[1]), int(self.plants_south)),
            (float(self.north_block_y_m[0]), float(self.north_block_y_m[1]), int(self.plants_north)),
        )


class Greenhouse:
    """Crop rows (plant positions, conservative row lines) and aisle lookup."""

    def __init__(self, layout: GreenhouseLayout | None = None, seed: int = 0):
        self.layout = layout if layout is not None else GreenhouseLayout()
        self.seed = int(seed)
        lay = self.layout
        rng = np.random.default_rng(self.seed)
        jit = float(lay.plant_jitter_m)
        pts: list[tuple[float, float]] = []
        for k in range(int(lay.n_aisles)):
            for y0, y1, n in lay.blocks:
                pitch = (y1 - y0) / n
                for line_x in lay.row_x_m:
                    x_line = float(line_x) + k * lay.aisle_pitch_m
                    for i in range(n):
                        px = x_line + rng.random() * jit
                        py = y0 + i * pitch + rng.random() * jit
                        pts.append((px, py))
        #: Jittered plant centres, shape (N, 2), in the XML's order.
        self.plants = np.array(pts, dtype=float).reshape(-1, 2)
        self.plants.setflags(write=False)

    # ------------------------------------------------------------------ rows
    def _west_line_x(self, k: int) -> float:
        """Conservative x of row k's west line, as seen from aisle k (plants are at or east of it)."""
        return float(self.layout.row_x_m[0]) + k * self.layout.aisle_pitch_m

    def _east_line_x(self, k: int) -> float:
        """Conservative x of row k's east line, as seen from aisle k+1 (plants are at or west of it)."""
        return float(self.layout.row_x_m[1]) + k * self.layout.aisle_pitch_m + float(self.layout.plant_jitter_m)

    def row_lines(self) -> list[tuple[tuple[float, float], tuple[float, float]]]:
        """Every plant line as a segment ``((x, y0), (x, y1))``, per row and block.

        Order: row k = 0..n-1, then south and north block, then west and east line.

        The x of a segment is the bound of its jittered plant centres on the side facing
        its aisle, so a clearance measured to the segment never overstates the clearance
        to a plant: plants only move +x, so a west line (facing the aisle to its west)
        sits at its nominal x (3.4 + 4k), and an east line (facing the aisle to its east)
        at nominal + jitter (4.6 + 4k + 0.35). The y span is the nominal block
        [y0, y1]; the plant centres lie in [y0, y0 + (n-1)(y1-y0)/n + jitter), inside it
        as long as the jitter is below the plant pitch (0.35 < 0.6 m here).
        """
        out = []
        for k in range(int(self.layout.n_aisles)):
            for y0, y1, _n in self.layout.blocks:
                xw = self._west_line_x(k)
                xe = self._east_line_x(k)
                out.append(((xw, y0), (xw, y1)))
                out.append(((xe, y0), (xe, y1)))
        return out

    # --------------------------------------------------------------- aisles
    def aisle_centres_x(self) -> list[float]:
        """Nominal aisle centre lines, ``first_aisle_x + pitch * k`` (2.1 + 4k)."""
        return self.layout.aisle_centres_x()

    @property
    def aisle_free_width_m(self) -> float:
        """Free width between the plant lines flanking an aisle.

        ``(3.4 + 4k) - (4.6 + 4(k-1) + 0.35) = pitch - (east - west) - jitter = 2.45 m``
        for the benchmark layout (measured between plant centres).
        """
        lay = self.layout
        return float(lay.aisle_pitch_m - (lay.row_x_m[1] - lay.row_x_m[0]) - lay.plant_jitter_m)

    def aisle_bounds(self, x: float, y: float) -> tuple[float, float] | None:
        """Free lateral interval ``(x_left, x_right)`` of the aisle containing (x, y).

        ``x_left`` is the conservative east line of row k-1, ``x_right`` the west line of
        row k (see :meth:`row_lines`), so for aisle k >= 1 the interval is
        ``[0.95 + 4k, 3.4 + 4k]``, 2.45 m wide. Returned only where crop rows flank the
        point on both sides: x within that interval (ends included) and y within a
        block's nominal span. Returns None elsewhere: in the cross-aisle and the open
        ground around the rows, inside a crop row, and in aisle 0, which has a crop row
        only on its east side (the benchmark greenhouse has its west wall there).
        """
        lay = self.layout
        in_block = False
        for y0, y1, _n in lay.blocks:
            if y0 <= y <= y1:
                in_block = True
                break
        if not in_block:
            return None
        pitch = lay.aisle_pitch_m
        # Aisle k spans [east line of row k-1, west line of row k].
        k0 = int((x - (lay.row_x_m[1] + lay.plant_jitter_m)) // pitch) + 1
        for k in (k0, k0 + 1):  # k0 + 1 catches a left edge rounded into the row before
            if 1 <= k < int(lay.n_aisles):
                x_left = self._east_line_x(k - 1)
                x_right = self._west_line_x(k)
                if x_left <= x <= x_right:
                    return (x_left, x_right)
        return None

    def aisle_index(self, x: float, y: float) -> int | None:
        """Index k of the flanked aisle containing (x, y), or None (see :meth:`aisle_bounds`)."""
        b = self.aisle_bounds(x, y)
        if b is None:
            return None
        return int(round((b[1] - self.layout.row_x_m[0]) / self.layout.aisle_pitch_m))

    def __repr__(self) -> str:
        return f"Greenhouse({self.layout!r}, seed={self.seed!r})"
