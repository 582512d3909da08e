"""Terrain: elevation sources, soil sectors, greenhouse rows, wheel-plane attitude."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

from drake_gh.terrain import (
    AGRICOBIOT_WHEELS_XY,
    ElevationImageError,
    FlatElevation,
    Greenhouse,
    GreenhouseLayout,
    ImageElevation,
    ProceduralElevation,
    RampElevation,
    SectorBox,
    SoilMap,
    SoilMapError,
    WheelPlaneFit,
    attitude_from_slopes,
    benchmark_sectors,
    gravity_in_body,
)

BENCH_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data" / "mvsim_greenhouse"


# ---------------------------------------------------------------------------- flat / ramp
def test_flat_height_and_gradient():
    f = FlatElevation(0.25)
    assert f.height(3.0, -7.0) == 0.25
    assert f.gradient(1.0, 2.0) == (0.0, 0.0)
    assert f.max_grade_pct == 0.0
    assert np.array_equal(f.heights(np.zeros((2, 3)), 1.0), np.full((2, 3), 0.25))


def test_ramp_height_by_hand():
    # 5 % uphill towards +y: 10 m along y rises 0.5 m; x does nothing.
    r = RampElevation(5.0, uphill_heading_deg=90.0)
    assert r.height(3.0, 10.0) == pytest.approx(0.5, abs=1e-12)
    assert r.height(-8.0, 10.0) == pytest.approx(0.5, abs=1e-12)
    assert r.height(0.0, -4.0) == pytest.approx(-0.2, abs=1e-12)
    # Uphill towards +x.
    r0 = RampElevation(5.0, uphill_heading_deg=0.0)
    assert r0.height(10.0, 3.0) == pytest.approx(0.5, abs=1e-12)
    # 45 deg with an origin: one metre along x and y from the origin is sqrt(2) m uphill.
    r45 = RampElevation(5.0, uphill_heading_deg=45.0, origin_x_m=1.0, origin_y_m=2.0)
    assert r45.height(1.0, 2.0) == pytest.approx(0.0, abs=1e-12)
    assert r45.height(2.0, 3.0) == pytest.approx(0.05 * math.sqrt(2.0), abs=1e-12)
    assert r45.height(2.0, 1.0) == pytest.approx(0.0, abs=1e-12)  # along the contour line


def test_ramp_gradient_and_grade():
    r = RampElevation(8.0, uphill_heading_deg=90.0)
    gx, gy = r.gradient(4.0, 5.0)
    assert gx == pytest.approx(0.0, abs=1e-15)
    assert gy == pytest.approx(0.08, abs=1e-15)
    r30 = RampElevation(8.0, uphill_heading_deg=30.0)
    gx, gy = r30.gradient(0.0, 0.0)
    assert (gx, gy) == pytest.approx((0.08 * math.cos(math.pi / 6), 0.08 * 0.5), abs=1e-15)
    assert r30.grade_pct(1.0, 1.0) == pytest.approx(8.0, abs=1e-12)
    assert r30.max_grade_pct == 8.0
    assert RampElevation(-3.0).max_grade_pct == 3.0


def test_ramp_heights_match_scalar():
    r = RampElevation(4.0, uphill_heading_deg=123.0, origin_x_m=2.0, origin_y_m=-1.0)
    xs = np.linspace(-5, 25, 7)[None, :]
    ys = np.linspace(-5, 25, 5)[:, None]
    z = r.heights(xs, ys)
    assert z.shape == (5, 7)
    for i in range(5):
        for j in range(7):
            assert z[i, j] == pytest.approx(r.height(float(xs[0, j]), float(ys[i, 0])), abs=1e-14)


# --------------------------------------------------------------------------- attitude on ramps
@pytest.mark.parametrize("heading_deg", [0.0, 30.0, 90.0, 135.0, 200.0, -60.0])
def test_ramp_pitch_is_atan_grade_along_uphill(heading_deg):
    grade = 5.0
    ramp = RampElevation(grade, uphill_heading_deg=heading_deg, origin_x_m=3.0, origin_y_m=-2.0)
    fit = WheelPlaneFit(AGRICOBIOT_WHEELS_XY)
    yaw = math.radians(heading_deg)
    _z0, pitch, roll = fit.attitude_on(ramp, 7.0, 4.0, yaw)
    assert pitch == pytest.approx(math.atan(grade / 100.0), abs=1e-6)
    assert roll == pytest.approx(0.0, abs=1e-6)
    # Driving downhill: nose down.
    _z0, pitch_dn, roll_dn = fit.attitude_on(ramp, 7.0, 4.0, yaw + math.pi)
    assert pitch_dn == pytest.approx(-math.atan(grade / 100.0), abs=1e-6)
    assert roll_dn == pytest.approx(0.0, abs=1e-6)


@pytest.mark.parametrize("heading_deg", [0.0, 90.0, 210.0])
def test_ramp_roll_when_driving_across(heading_deg):
    grade = 6.0
    ramp = RampElevation(grade, uphill_heading_deg=heading_deg)
    fit = WheelPlaneFit(AGRICOBIOT_WHEELS_XY)
    # Uphill on the robot's left (+y body): heading 90 deg to the right of uphill.
    yaw = math.radians(heading_deg - 90.0)
    _z0, pitch, roll = fit.attitude_on(ramp, 1.0, 2.0, yaw)
    assert pitch == pytest.approx(0.0, abs=1e-9)
    assert roll == pytest.approx(math.atan(grade / 100.0), abs=1e-9)  # left side higher -> positive
    _z0, pitch, roll = fit.attitude_on(ramp, 1.0, 2.0, yaw + math.pi)
    assert roll == pytest.approx(-math.atan(grade / 100.0), abs=1e-9)


def test_ramp_height_under_body_centre():
    ramp = RampElevation(5.0, uphill_heading_deg=90.0)
    fit = WheelPlaneFit(AGRICOBIOT_WHEELS_XY)
    z0, _p, _r = fit.attitude_on(ramp, 10.1, 3.0, math.radians(37.0))
    assert z0 == pytest.approx(0.15, abs=1e-12)  # 5 % of 3 m


# ---------------------------------------------------------------------------- procedural
def test_procedural_analytic_bound_equals_cap():
    p = ProceduralElevation(seed=11, grade_cap_pct=5.0, wavelength_m=6.0, n_modes=6)
    assert p.gradient_bound == pytest.approx(0.05, rel=1e-12)
    assert p.max_grade_pct == 5.0
    lam = p.wavelengths_m
    assert np.all(lam >= 6.0 / math.sqrt(2.0) - 1e-12) and np.all(lam <= 6.0 * math.sqrt(2.0) + 1e-12)


@pytest.mark.parametrize("seed", [0, 1, 7])
def test_procedural_grade_never_exceeds_cap(seed):
    cap = 5.0
    p = ProceduralElevation(seed=seed, grade_cap_pct=cap, wavelength_m=4.0, n_modes=6)
    h = 0.02
    xs = np.arange(-2.0, 26.0, h)
    ys = np.arange(-2.0, 24.0, h)
    z = p.heights(xs[None, :], ys[:, None])
    dzdy, dzdx = np.gradient(z, h)
    slope = 100.0 * np.hypot(dzdx, dzdy)
    assert slope.max() <= cap
    assert slope.max() > 0.3 * cap  # not trivially flat
    gx, gy = p.gradients(xs[None, ::5], ys[::5, None])
    assert 100.0 * np.hypot(gx, gy).max() <= cap + 1e-12


def test_procedural_scalar_matches_vectorised_and_gradient():
    p = ProceduralElevation(seed=3, grade_cap_pct=4.0)
    rng = np.random.default_rng(5)
    pts = rng.uniform(-10.0, 30.0, size=(50, 2))
    zv = p.heights(pts[:, 0], pts[:, 1])
    for (x, y), z in zip(pts, zv):
        assert p.height(float(x), float(y)) == pytest.approx(float(z), abs=1e-14)
        gx, gy = p.gradient(float(x), float(y))
        e = 1e-5
        assert gx == pytest.approx((p.height(x + e, y) - p.height(x - e, y)) / (2 * e), abs=1e-8)
        assert gy == pytest.approx((p.height(x, y + e) - p.height(x, y - e)) / (2 * e), abs=1e-8)


def test_procedural_deterministic_for_a_seed():
    a = ProceduralElevation(seed=42, grade_cap_pct=5.0)
    b = ProceduralElevation(seed=42, grade_cap_pct=5.0)
    c = ProceduralElevation(seed=43, grade_cap_pct=5.0)
    xs = np.linspace(0, 20, 41)[None, :]
    ys = np.linspace(0, 20, 37)[:, None]
    assert np.array_equal(a.heights(xs, ys), b.heights(xs, ys))
    assert a.height(3.3, 4.4) == b.height(3.3, 4.4)
    assert not np.allclose(a.heights(xs, ys), c.heights(xs, ys))


def test_procedural_zero_cap_is_flat_and_bad_args_rejected():
    p = ProceduralElevation(seed=1, grade_cap_pct=0.0)
    assert p.height(1.0, 2.0) == 0.0
    with pytest.raises(ValueError):
        ProceduralElevation(seed=1, grade_cap_pct=-1.0)
    with pytest.raises(ValueError):
        ProceduralElevation(seed=1, grade_cap_pct=5.0, wavelength_m=0.0)
    with pytest.raises(ValueError):
        ProceduralElevation(seed=1, grade_cap_pct=5.0, n_modes=0)


# --------------------------------------------------------------------------------- image
# Gray levels of a 4 px wide, 3 px high image (row 0 = top of the file). The minimum
# (5) and maximum (255) are mapped onto min_z = -1 and max_z = 1.5, so z = -1 + 0.01*(g - 5).
_GRAY_4X3 = np.array(
    [
        [5, 15, 25, 35],
        [45, 55, 65, 75],
        [85, 95, 105, 255],
    ],
    dtype=np.uint8,
)
# resolution 0.5, corner (1, 2): node (r, c) at x = 1 + 0.5 r, y = 2 + 0.5 c.


@pytest.fixture
def img_4x3(tmp_path):
    path = tmp_path / "gradient_4x3.png"
    Image.fromarray(_GRAY_4X3, mode="L").save(path)
    return ImageElevation(path, 0.5, 1.0, 2.0, -1.0, 1.5)


def test_image_nodes_by_hand(img_4x3):
    e = img_4x3
    assert (e.n_x, e.n_y) == (3, 4)  # image rows -> x nodes, columns -> y nodes
    assert e.extent_m == pytest.approx((1.0, 2.0, 2.0, 3.5))
    assert e.height(1.0, 2.0) == pytest.approx(-1.0, abs=1e-12)  # darkest pixel -> min_z
    assert e.height(2.0, 3.5) == pytest.approx(1.5, abs=1e-12)  # lightest pixel -> max_z
    assert e.height(1.0, 3.5) == pytest.approx(-0.7, abs=1e-12)  # row 0, col 3: g 35
    assert e.height(1.5, 2.0) == pytest.approx(-0.6, abs=1e-12)  # row 1, col 0: g 45
    assert e.height(2.0, 2.0) == pytest.approx(-0.2, abs=1e-12)  # row 2, col 0: g 85
    assert e.height(1.5, 3.0) == pytest.approx(-0.4, abs=1e-12)  # row 1, col 2: g 65


def test_image_two_triangles_per_cell(img_4x3):
    # Cell (r=1, c=2): z00 -0.4, z01 -0.3 (c+1), z10 0.0 (r+1), z11 1.5.
    # x = 1.5 + 0.5u, y = 3.0 + 0.5v.
    e = img_4x3
    # Cell centre lies on the diagonal 00-11: (z00 + z11)/2 (bilinear would give 0.2,
    # the other diagonal (z01 + z10)/2 = -0.15).
    assert e.height(1.75, 3.25) == pytest.approx(0.55, abs=1e-12)
    # v >= u: triangle (00, 01, 11): z00 + u (z11 - z01) + v (z01 - z00)
    assert e.height(1.5 + 0.5 * 0.25, 3.0 + 0.5 * 0.75) == pytest.approx(
        -0.4 + 0.25 * 1.8 + 0.75 * 0.1, abs=1e-12
    )
    # v < u: triangle (00, 10, 11): z00 + u (z10 - z00) + v (z11 - z10)
    assert e.height(1.5 + 0.5 * 0.75, 3.0 + 0.5 * 0.25) == pytest.approx(
        -0.4 + 0.75 * 0.4 + 0.25 * 1.5, abs=1e-12
    )
    # Exact maximum grade of the mesh: triangle (00, 01, 11) of that cell.
    assert e.max_grade_pct == pytest.approx(100.0 * math.hypot(1.8, 0.1) / 0.5, rel=1e-12)


def test_image_clamps_outside(img_4x3):
    e = img_4x3
    assert e.height(-10.0, -10.0) == pytest.approx(-1.0, abs=1e-12)
    assert e.height(50.0, 50.0) == pytest.approx(1.5, abs=1e-12)
    assert e.height(1.5, -3.0) == pytest.approx(-0.6, abs=1e-12)  # y clamped to 2.0
    assert e.height(9.0, 2.0) == pytest.approx(-0.2, abs=1e-12)  # x clamped to 2.0


def test_image_vectorised_matches_scalar(img_4x3):
    e = img_4x3
    rng = np.random.default_rng(0)
    xs = rng.uniform(0.0, 3.0, 400)
    ys = rng.uniform(1.0, 4.5, 400)
    zv = e.heights(xs, ys)
    zs = np.array([e.height(float(x), float(y)) for x, y in zip(xs, ys)])
    assert np.array_equal(zv, zs)


def test_image_16_bit(tmp_path):
    gray = np.array([[1000, 1100, 1200], [1300, 1400, 2000]], dtype=np.uint16)
    path = tmp_path / "elev16.png"
    Image.fromarray(gray).save(path)
    assert Image.open(path).mode == "I;16"
    e = ImageElevation(path, 1.0, 0.0, 0.0, 0.0, 1.0)
    # z = (g - 1000) / 1000: full 16-bit resolution (an 8-bit reduction would merge 1100 and 1200).
    assert e.height(0.0, 1.0) == pytest.approx(0.1, abs=1e-12)
    assert e.height(0.0, 2.0) == pytest.approx(0.2, abs=1e-12)
    assert e.height(1.0, 1.0) == pytest.approx(0.4, abs=1e-12)
    assert e.height(1.0, 2.0) == pytest.approx(1.0, abs=1e-12)


@pytest.mark.parametrize("mode", ["RGB", "RGBA", "LA", "P"])
def test_image_multichannel_rejected(tmp_path, mode):
    path = tmp_path / f"elev_{mode}.png"
    Image.new(mode, (4, 3)).save(path)  # all channels equal, still rejected
    with pytest.raises(ElevationImageError) as exc:
        ImageElevation(path, 0.3, 0.0, 0.0, 0.0, 1.0)
    msg = str(exc.value)
    assert str(path) in msg and mode in msg and "\n" not in msg


def test_image_missing_and_unreadable(tmp_path):
    missing = tmp_path / "nope.png"
    with pytest.raises(ElevationImageError, match="no such file") as exc:
        ImageElevation(missing, 0.3, 0.0, 0.0, 0.0, 1.0)
    assert str(missing) in str(exc.value)
    junk = tmp_path / "junk.png"
    junk.write_bytes(b"this is not a png")
    with pytest.raises(ElevationImageError, match="cannot read") as exc:
        ImageElevation(junk, 0.3, 0.0, 0.0, 0.0, 1.0)
    assert str(junk) in str(exc.value)
    assert issubclass(ElevationImageError, ValueError)


def test_image_bad_parameters_rejected(tmp_path):
    path = tmp_path / "ok.png"
    Image.fromarray(_GRAY_4X3, mode="L").save(path)
    with pytest.raises(ElevationImageError, match="resolution"):
        ImageElevation(path, 0.0, 0.0, 0.0, 0.0, 1.0)
    with pytest.raises(ElevationImageError, match="resolution"):
        ImageElevation(path, -0.3, 0.0, 0.0, 0.0, 1.0)
    with pytest.raises(ElevationImageError, match="max_z"):
        ImageElevation(path, 0.3, 0.0, 0.0, 1.0, 0.5)
    flat = tmp_path / "uniform.png"
    Image.fromarray(np.full((3, 4), 77, dtype=np.uint8), mode="L").save(flat)
    with pytest.raises(ElevationImageError, match="uniform"):
        ImageElevation(flat, 0.3, 0.0, 0.0, 0.0, 1.0)
    e = ImageElevation(path, 0.3, 0.0, 0.0, 0.2, 0.2)  # equal bounds: flat ground
    assert e.height(0.4, 0.4) == pytest.approx(0.2) and e.max_grade_pct == 0.0


def test_benchmark_image_slope_statistics():
    png = BENCH_DATA / "elevation_mesh1.png"
    if not png.exists():
        pytest.skip(f"benchmark data not found at {png}")
    e = ImageElevation(png, 0.3, -2.5, -5.0, -0.3, 0.3)
    assert (e.n_x, e.n_y) == (100, 100)
    assert e.extent_m == pytest.approx((-2.5, 27.2, -5.0, 24.7))
    z = e.heights(e.nodes_x_m[:, None], e.nodes_y_m[None, :])
    assert z.min() == pytest.approx(-0.3) and z.max() == pytest.approx(0.3)
    dzdx, dzdy = np.gradient(z, 0.3)
    slope = 100.0 * np.hypot(dzdx, dzdy)
    assert np.median(slope) == pytest.approx(3.8, abs=0.1)
    assert np.percentile(slope, 90) == pytest.approx(8.5, abs=0.15)
    assert slope.max() == pytest.approx(13.3, abs=0.15)
    # The triangle mesh is a little steeper than the central differences.
    assert 13.3 <= e.max_grade_pct < 20.0


# ---------------------------------------------------------------------------------- soil
@pytest.fixture
def bench_soil():
    return SoilMap(benchmark_sectors(), default_soil_id=9)


def test_benchmark_sectors_exact():
    s = benchmark_sectors()
    assert [(b.soil_id, b.x_min_m, b.x_max_m, b.y_min_m, b.y_max_m) for b in s] == [
        (3, 2.0, 24.7, 1.09, 12.7),
        (2, 2.0, 24.7, 12.7, 15.0),
        (1, 2.0, 24.7, 15.0, 21.6),
    ]


def test_soil_inside_each_sector(bench_soil):
    assert bench_soil.soil_at(10.1, 3.0) == 3
    assert bench_soil.soil_at(10.1, 13.8) == 2
    assert bench_soil.soil_at(10.1, 18.0) == 1
    assert bench_soil.soil_at(2.0, 1.09) == 3  # min corner belongs to the box


def test_soil_borders_half_open(bench_soil):
    assert bench_soil.soil_at(10.1, 12.7) == 2  # sector 3 -> 2 border
    assert bench_soil.soil_at(10.1, 12.699999) == 3
    assert bench_soil.soil_at(10.1, 15.0) == 1  # sector 2 -> 1 border
    assert bench_soil.soil_at(10.1, 14.999999) == 2


def test_soil_outside_is_default(bench_soil):
    assert bench_soil.soil_at(1.99, 5.0) == 9
    assert bench_soil.soil_at(24.7, 5.0) == 9  # max edge is outside
    assert bench_soil.soil_at(10.0, 21.6) == 9
    assert bench_soil.soil_at(10.0, 1.0) == 9
    assert bench_soil.soil_at(-100.0, -100.0) == 9


def test_soil_grid_matches_scalar(bench_soil):
    xs = np.array([1.0, 2.0, 10.1, 24.69, 24.7])
    ys = np.array([1.0, 1.09, 5.0, 12.7, 14.0, 15.0, 21.59, 21.6])
    g = bench_soil.soil_grid(xs[None, :], ys[:, None])
    assert g.shape == (len(ys), len(xs))
    for i, y in enumerate(ys):
        for j, x in enumerate(xs):
            assert g[i, j] == bench_soil.soil_at(float(x), float(y))


def _overlapping_boxes():
    return [SectorBox(1, 0.0, 2.0, 0.0, 2.0, "A"), SectorBox(2, 1.0, 3.0, 1.0, 3.0, "B")]


def test_overlap_error_names_both_sectors():
    with pytest.raises(SoilMapError) as exc:
        SoilMap(_overlapping_boxes(), default_soil_id=0)
    msg = str(exc.value)
    assert "#0 'A'" in msg and "#1 'B'" in msg
    assert issubclass(SoilMapError, ValueError)


def test_overlap_first_and_last():
    first = SoilMap(_overlapping_boxes(), 0, overlap_rule="first")
    last = SoilMap(_overlapping_boxes(), 0, overlap_rule="last")
    assert first.overlapping_pairs() == [(0, 1)]
    assert first.soil_at(1.5, 1.5) == 1 and last.soil_at(1.5, 1.5) == 2
    assert first.soil_at(0.5, 0.5) == 1 and last.soil_at(0.5, 0.5) == 1
    assert first.soil_at(2.5, 2.5) == 2 and last.soil_at(2.5, 2.5) == 2
    pts = np.array([1.5, 0.5, 2.5])
    assert list(first.soil_grid(pts, pts)) == [1, 1, 2]
    assert list(last.soil_grid(pts, pts)) == [2, 1, 2]
    assert last.sector_index_at(1.5, 1.5) == 1 and first.sector_index_at(1.5, 1.5) == 0


def test_touching_boxes_do_not_overlap():
    edge = [SectorBox(1, 0.0, 1.0, 0.0, 1.0, "A"), SectorBox(2, 1.0, 2.0, 0.0, 1.0, "B")]
    corner = [SectorBox(1, 0.0, 1.0, 0.0, 1.0), SectorBox(2, 1.0, 2.0, 1.0, 2.0)]
    for boxes in (edge, corner, benchmark_sectors()):
        m = SoilMap(boxes, 0, overlap_rule="error")
        assert m.overlapping_pairs() == []
    assert SoilMap(edge, 0).soil_at(1.0, 0.5) == 2


def test_soil_map_rejects_bad_input():
    with pytest.raises(SoilMapError):
        SoilMap([SectorBox(1, 1.0, 1.0, 0.0, 1.0)], 0)  # empty box
    with pytest.raises(SoilMapError):
        SoilMap(benchmark_sectors(), 0, overlap_rule="middle")


# ---------------------------------------------------------------------------- greenhouse
def test_greenhouse_plant_counts_and_jitter():
    gh = Greenhouse(GreenhouseLayout(), seed=0)
    p = gh.plants
    assert p.shape == (5 * (15 + 15 + 10 + 10), 2)
    south = p[p[:, 1] < 13.0]
    north = p[p[:, 1] > 15.0]
    assert len(south) == 5 * 2 * 15 and len(north) == 5 * 2 * 10
    # XML order: row 0 south west line, south east line, north west, north east, then row 1.
    nominal = {0: (3.4, 1.5), 14: (3.4, 1.5 + 14 * 11 / 15), 15: (4.6, 1.5), 30: (3.4, 15.2), 49: (4.6, 15.2 + 9 * 0.6), 50: (7.4, 1.5)}
    for idx, (nx, ny) in nominal.items():
        dx, dy = p[idx, 0] - nx, p[idx, 1] - ny
        assert 0.0 <= dx < 0.35 and 0.0 <= dy < 0.35, idx
    # Every plant within +[0, 0.35) of one of the nominal line x.
    lines = np.array([x + 4 * k for k in range(5) for x in (3.4, 4.6)])
    off = p[:, 0][:, None] - lines[None, :]
    assert np.all(np.any((off >= 0.0) & (off < 0.35), axis=1))


def test_greenhouse_deterministic_for_a_seed():
    a = Greenhouse(GreenhouseLayout(), seed=5).plants
    b = Greenhouse(GreenhouseLayout(), seed=5).plants
    c = Greenhouse(GreenhouseLayout(), seed=6).plants
    assert np.array_equal(a, b)
    assert not np.allclose(a, c)


def test_aisle_free_width_and_start_point():
    gh = Greenhouse(GreenhouseLayout())
    assert gh.aisle_free_width_m == pytest.approx(2.45, abs=1e-12)
    assert gh.aisle_centres_x() == pytest.approx([2.1, 6.1, 10.1, 14.1, 18.1])
    b = gh.aisle_bounds(10.1, 3.0)  # benchmark start, aisle 2
    assert b == pytest.approx((8.95, 11.4), abs=1e-12)
    assert b[1] - b[0] == pytest.approx(2.45, abs=1e-12)
    assert gh.aisle_index(10.1, 3.0) == 2
    assert gh.aisle_bounds(10.1, 18.0) == pytest.approx((8.95, 11.4), abs=1e-12)  # north block
    assert gh.aisle_bounds(8.95, 3.0) == pytest.approx((8.95, 11.4), abs=1e-12)  # left edge included
    assert gh.aisle_bounds(6.1, 3.0) == pytest.approx((4.95, 7.4), abs=1e-12)


def test_aisle_bounds_none_outside_flanked_aisles():
    gh = Greenhouse(GreenhouseLayout())
    assert gh.aisle_bounds(10.1, 13.8) is None  # cross-aisle
    assert gh.aisle_bounds(10.1, 0.5) is None  # south of the rows
    assert gh.aisle_bounds(10.1, 22.0) is None  # north of the rows
    assert gh.aisle_bounds(8.0, 3.0) is None  # inside crop row 1
    assert gh.aisle_bounds(2.1, 3.0) is None  # aisle 0: crop row on one side only
    assert gh.aisle_bounds(22.0, 3.0) is None  # east of the last row


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_no_plant_inside_an_aisle_interval(seed):
    gh = Greenhouse(GreenhouseLayout(), seed=seed)
    for x_c in gh.aisle_centres_x()[1:]:
        for y in (3.0, 18.0):
            lo, hi = gh.aisle_bounds(x_c, y)
            inside = (gh.plants[:, 0] > lo) & (gh.plants[:, 0] < hi)
            assert not inside.any()


def test_row_lines_conservative_segments():
    gh = Greenhouse(GreenhouseLayout(), seed=0)
    lines = gh.row_lines()
    assert len(lines) == 5 * 2 * 2
    flat = np.array(lines).reshape(len(lines), 4)  # x0, y0, x1, y1
    assert flat[0] == pytest.approx([3.4, 1.5, 3.4, 12.5])
    assert flat[1] == pytest.approx([4.95, 1.5, 4.95, 12.5])
    assert flat[2] == pytest.approx([3.4, 15.2, 3.4, 21.2])
    assert flat[-1] == pytest.approx([20.95, 15.2, 20.95, 21.2])
    # Each plant lies in the y span of its block's segments.
    ys = gh.plants[:, 1]
    assert np.all(((ys >= 1.5) & (ys <= 12.5)) | ((ys >= 15.2) & (ys <= 21.2)))


# --------------------------------------------------------------------------- wheel plane
def test_plane_fit_recovers_exact_plane():
    fit = WheelPlaneFit([(0.265, 0.3), (0.265, -0.3), (-0.265, 0.3), (-0.265, -0.3)])
    z = [0.1 + 0.2 * x - 0.3 * y for x, y in AGRICOBIOT_WHEELS_XY]
    z0, sx, sy = fit.fit(z)
    assert (z0, sx, sy) == pytest.approx((0.1, 0.2, -0.3), abs=1e-12)


def test_plane_fit_non_planar_equals_lstsq_and_hand_formula():
    fit = WheelPlaneFit(AGRICOBIOT_WHEELS_XY)
    z = np.array([0.01, -0.02, 0.03, 0.05])  # LF, RF, LR, RR
    a = np.array([[1.0, x, y] for x, y in AGRICOBIOT_WHEELS_XY])
    ref, *_ = np.linalg.lstsq(a, z, rcond=None)
    got = fit.fit(tuple(z))
    assert got == pytest.approx(tuple(ref), abs=1e-12)
    # Rectangle symmetric about the centre: mean, front-minus-rear, left-minus-right.
    lf, rf, lr, rr = z
    assert got[0] == pytest.approx((lf + rf + lr + rr) / 4, abs=1e-12)
    assert got[1] == pytest.approx((lf + rf - lr - rr) / (4 * 0.265), abs=1e-12)
    assert got[2] == pytest.approx((lf - rf + lr - rr) / (4 * 0.3), abs=1e-12)


def test_plane_fit_three_wheels_and_collinear_rejected():
    fit = WheelPlaneFit([(1.0, 0.0), (0.0, 1.0), (0.0, 0.0)])
    assert fit.fit([2.0, 3.0, 1.0]) == pytest.approx((1.0, 1.0, 2.0), abs=1e-12)
    with pytest.raises(ValueError):
        WheelPlaneFit([(0.0, 0.0), (1.0, 1.0), (2.0, 2.0)])


def test_attitude_from_slopes_by_hand():
    assert attitude_from_slopes(0.05, 0.0) == pytest.approx((math.atan(0.05), 0.0), abs=1e-15)
    assert attitude_from_slopes(0.0, 0.05) == pytest.approx((0.0, math.atan(0.05)), abs=1e-15)
    pitch, roll = attitude_from_slopes(0.1, -0.2)
    assert pitch == pytest.approx(math.atan(0.1), abs=1e-15)
    assert roll == pytest.approx(math.asin(-0.2 / math.sqrt(1.05)), abs=1e-15)


def _rot_zyx(yaw, theta, phi):
    cz, sz = math.cos(yaw), math.sin(yaw)
    cy, sy = math.cos(theta), math.sin(theta)
    cx, sx = math.cos(phi), math.sin(phi)
    rz = np.array([[cz, -sz, 0], [sz, cz, 0], [0, 0, 1]])
    ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    return rz @ ry @ rx


@pytest.mark.parametrize("sx,sy", [(0.05, 0.0), (0.0, 0.07), (0.1, -0.2), (-0.08, 0.03)])
def test_attitude_body_z_is_plane_normal_and_gravity(sx, sy):
    pitch, roll = attitude_from_slopes(sx, sy)
    r = _rot_zyx(0.0, -pitch, roll)  # project pitch is nose-up: theta = -pitch
    n = np.array([-sx, -sy, 1.0]) / math.sqrt(1 + sx * sx + sy * sy)
    assert r[:, 2] == pytest.approx(n, abs=1e-12)
    g_body = r.T @ np.array([0.0, 0.0, -9.81])
    assert gravity_in_body(pitch, roll) == pytest.approx(tuple(g_body[:2]), abs=1e-12)


def test_gravity_in_body_signs():
    gx, gy = gravity_in_body(math.atan(0.05), 0.0)
    assert gx == pytest.approx(-9.81 * 0.05 / math.sqrt(1.0025), abs=1e-12)  # uphill pulls back
    assert gy == pytest.approx(0.0, abs=1e-15)
    gx, gy = gravity_in_body(0.0, 0.1, g=10.0)
    assert gx == pytest.approx(0.0, abs=1e-15)
    assert gy == pytest.approx(-10.0 * math.sin(0.1), abs=1e-12)  # left up pushes to -y
