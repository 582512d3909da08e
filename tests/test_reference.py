"""Reference paths, speed profiles and the MPC's reference horizon."""

from __future__ import annotations

import math

import numpy as np
import pytest

from drake_gh.control.reference import (
    BenchmarkCommandProfile,
    PiecewiseConstantProfile,
    ReferenceHorizon,
    ReferencePath,
    ReferenceTrajectory,
    StepProfile,
    aisle_path,
    serpentine_path,
    wrap_angle,
)
from drake_gh.terrain import Greenhouse


# ------------------------------------------------------------------ straight line
def test_aisle_path_is_the_benchmark_aisle():
    p = aisle_path()
    assert p.length_m == pytest.approx(18.0)
    x, y, th, k = p.point(0.0)
    assert (x, y) == pytest.approx((10.1, 3.0))
    assert th == pytest.approx(math.pi / 2)
    assert k == 0.0
    # 9.7 m up the aisle is the compact sand / concrete border y = 12.7.
    x, y, th, k = p.point(9.7)
    assert (x, y) == pytest.approx((10.1, 12.7))
    # Clamped at the ends.
    assert p.point(-1.0)[:2] == pytest.approx((10.1, 3.0))
    assert p.point(30.0)[:2] == pytest.approx((10.1, 21.0))


def test_straight_line_point_and_projection():
    p = aisle_path((1.0, 2.0), 30.0, 10.0)
    x, y, th, _ = p.point(4.0)
    assert (x, y) == pytest.approx((1.0 + 4.0 * math.cos(math.radians(30)),
                                    2.0 + 4.0 * math.sin(math.radians(30))))
    assert th == pytest.approx(math.radians(30))
    # A point 0.3 m to the left of s = 4 projects back onto s = 4.
    nx, ny = -math.sin(th), math.cos(th)
    assert p.project(x + 0.3 * nx, y + 0.3 * ny, 3.5) == pytest.approx(4.0)
    assert p.project(x - 0.7 * nx, y - 0.7 * ny) == pytest.approx(4.0)
    # Beyond the end: the end.
    assert p.project(100.0, 100.0) == pytest.approx(10.0)
    el, lat, eh = p.frame_errors(x + 0.3 * nx, y + 0.3 * ny, th + 0.1, 4.0)
    assert (el, lat, eh) == pytest.approx((0.0, 0.3, 0.1))


# --------------------------------------------------------------------- semicircle
def test_semicircle_length_and_points():
    r = 2.0
    p = ReferencePath.start_at(0.0, 0.0, 0.0).arc(r, 180.0)
    assert p.length_m == pytest.approx(math.pi * r)
    # A quarter of the way round (s = pi r / 2): (r, r), heading 90 deg, curvature 1/r.
    x, y, th, k = p.point(math.pi * r / 2)
    assert (x, y) == pytest.approx((r, r))
    assert th == pytest.approx(math.pi / 2)
    assert k == pytest.approx(1.0 / r)
    x, y, th, _ = p.point(p.length_m)
    assert (x, y) == pytest.approx((0.0, 2 * r), abs=1e-12)
    assert th == pytest.approx(math.pi)
    # Points beside the arc, inside and outside the circle, project radially.
    assert p.project(2.5, 2.0) == pytest.approx(math.pi * r / 2)
    assert p.project(1.5, 2.0) == pytest.approx(math.pi * r / 2)
    c45 = math.cos(math.pi / 4)
    assert p.project(2.2 * c45, 2.0 - 2.2 * c45) == pytest.approx(math.pi * r / 4)


def test_clockwise_arc_and_chaining_is_tangent():
    p = ReferencePath.start_at(0.0, 0.0, 90.0).line(1.0).arc(1.0, -90.0).line(2.0)
    assert p.length_m == pytest.approx(3.0 + math.pi / 2)
    x, y, th, k = p.point(1.0 + math.pi / 2)
    assert (x, y) == pytest.approx((1.0, 2.0))
    assert th == pytest.approx(0.0, abs=1e-12)
    assert p.point(1.0 + 0.1)[3] == pytest.approx(-1.0)
    assert p.point(p.length_m)[:2] == pytest.approx((3.0, 2.0))


def test_path_builder_rejects_bad_segments():
    p = ReferencePath.start_at(0.0, 0.0, 0.0)
    with pytest.raises(ValueError):
        p.line(0.0)
    with pytest.raises(ValueError):
        p.arc(-1.0, 90.0)
    with pytest.raises(ValueError):
        p.arc(1.0, 0.0)
    with pytest.raises(ValueError):
        ReferencePath.start_at(0, 0, 0).point(0.0)


# --------------------------------------------------------------------- serpentine
def test_serpentine_geometry():
    gh = Greenhouse()
    xs = gh.aisle_centres_x()
    p = serpentine_path(gh, 1, 3, y_start=1.0, y_end=21.6)
    run = 20.6
    assert p.length_m == pytest.approx(3 * run + 2 * math.pi * 2.0)
    # End of the first aisle, apex of the first (clockwise) turn, start of aisle 2.
    x, y, th, _ = p.point(run)
    assert (x, y) == pytest.approx((xs[1], 21.6))
    x, y, th, k = p.point(run + math.pi)
    assert (x, y) == pytest.approx((xs[1] + 2.0, 23.6))
    assert th == pytest.approx(0.0, abs=1e-9)
    assert k == pytest.approx(-0.5)
    x, y, th, _ = p.point(run + 2 * math.pi)
    assert (x, y) == pytest.approx((xs[2], 21.6))
    assert wrap_angle(th) == pytest.approx(-math.pi / 2)
    # The second turn, at the south end, is counter-clockwise into aisle 3.
    x, y, th, k = p.point(2 * run + 3 * math.pi)
    assert (x, y) == pytest.approx((xs[2] + 2.0, -1.0))
    assert k == pytest.approx(0.5)
    assert p.point(p.length_m)[:2] == pytest.approx((xs[3], 21.6))


def test_serpentine_with_a_tighter_turn_has_a_straight_in_between():
    gh = Greenhouse()
    p = serpentine_path(gh, 1, 2, y_start=5.0, y_end=21.6, turn_radius_m=1.0)
    run = 16.6
    assert p.length_m == pytest.approx(2 * run + 2 * (math.pi / 2) + 2.0)
    assert p.point(p.length_m)[:2] == pytest.approx((gh.aisle_centres_x()[2], 5.0))
    with pytest.raises(ValueError):
        serpentine_path(gh, 1, 2, turn_radius_m=2.5)
    with pytest.raises(ValueError):
        serpentine_path(gh, 3, 3)


def test_projection_never_jumps_to_the_next_aisle():
    gh = Greenhouse()
    xs = gh.aisle_centres_x()
    p = serpentine_path(gh, 1, 2, y_start=1.0, y_end=21.6)
    # A point on aisle 2's centre line at y = 10, with a hint on the first leg
    # (s = 9 is y = 10 of aisle 1), stays on the first leg.
    s = p.project(xs[2], 10.0, 9.0)
    assert 8.0 <= s <= 10.0
    assert p.point(s)[0] == pytest.approx(xs[1])
    # Without a hint the nearest point is on the second leg.
    s_global = p.project(xs[2], 10.0)
    assert p.point(s_global)[:2] == pytest.approx((xs[2], 10.0))
    # Walking along the path with the previous result as hint follows it through the turn.
    s = 0.0
    for s_true in np.arange(0.0, p.length_m, 0.05):
        x, y, th, _ = p.point(s_true)
        s = p.project(x - 0.1 * math.sin(th), y + 0.1 * math.cos(th), s)
        assert s == pytest.approx(s_true, abs=1e-9)


# ----------------------------------------------------------------------- profiles
def test_benchmark_command_profile_values():
    prof = BenchmarkCommandProfile()
    expect = {4.9: (0.0, 0.0), 5.1: (0.5, 0.0), 34.9: (0.5, 0.0), 35.5: (0.0, 0.0),
              36.5: (0.0, 1.5708), 39.5: (0.0, 0.0), 40.0: (0.0, 0.0), 45.0: (0.5, 0.0),
              50.0: (0.0, 0.0), -1.0: (0.0, 0.0)}
    for t, (v, w) in expect.items():
        assert prof(t) == (v, w), t
        assert prof.v(t) == v and prof.omega(t) == w
    # Held from each breakpoint on.
    assert prof(5.0) == (0.5, 0.0)
    assert prof(39.3) == (0.0, 0.0)
    ts = np.array(list(expect))
    v, w = prof(ts)
    assert np.array_equal(v, [e[0] for e in expect.values()])
    assert np.array_equal(w, [e[1] for e in expect.values()])


def test_step_and_piecewise_profiles():
    step = StepProfile()
    assert step.v_mps == 0.12  # the seed paper's Test 1 step
    assert step(0.99) == (0.0, 0.0) and step(1.0) == (0.12, 0.0)
    s2 = StepProfile(2.0, 0.5)
    assert s2(np.array([1.0, 3.0]))[0].tolist() == [0.0, 0.5]
    pc = PiecewiseConstantProfile([(1.0, 0.2), (2.0, 0.4, 0.1)])
    assert pc(1.5) == (0.2, 0.0) and pc(2.5) == (0.4, 0.1)
    assert pc.breakpoints == [(1.0, 0.2, 0.0), (2.0, 0.4, 0.1)]
    with pytest.raises(ValueError):
        PiecewiseConstantProfile([(1.0, 0.2), (1.0, 0.3)])
    with pytest.raises(ValueError):
        PiecewiseConstantProfile([])
    with pytest.raises(ValueError):
        PiecewiseConstantProfile([(0.0, float("nan"))])


# ---------------------------------------------------------- reference trajectory
def test_horizon_on_a_straight_path():
    traj = ReferenceTrajectory(aisle_path(), StepProfile(1.0, 0.5))
    h = traj.horizon(2.0, 1.0, 0.01, 5)
    assert h.s == pytest.approx([2.0 + 0.005 * k for k in range(6)])
    assert h.x == pytest.approx([10.1] * 6)
    assert h.y == pytest.approx([5.0 + 0.005 * k for k in range(6)])
    assert h.v == [0.5] * 6
    assert h.omega == [0.0] * 6
    assert h.states().shape == (6, 3) and h.inputs().shape == (6, 2)
    # Before the step the reference stands still; the step enters the horizon.
    h = traj.horizon(2.0, 0.975, 0.01, 5)
    assert h.v == [0.0, 0.0, 0.0, 0.5, 0.5, 0.5]
    assert h.s == pytest.approx([2.0, 2.0, 2.0, 2.0, 2.005, 2.01])


def test_horizon_on_an_arc_gives_omega_v_kappa():
    path = ReferencePath.start_at(0.0, 0.0, 0.0).line(1.0).arc(2.0, 180.0)
    traj = ReferenceTrajectory(path, StepProfile(0.0, 0.4))
    h = traj.horizon(0.99, 0.0, 0.01, 5)
    # s = 0.99 still on the line, then on the arc: omega = v / r = 0.2.
    assert h.omega == pytest.approx([0.0, 0.0, 0.0, 0.2, 0.2, 0.2])
    assert h.segment == [0, 0, 0, 1, 1, 1]


def test_reference_speed_stops_at_the_end_of_the_path():
    traj = ReferenceTrajectory(aisle_path(length_m=18.0), StepProfile(0.0, 0.5),
                               stop_decel_mps2=0.5)
    # 0.09 m before the end: v <= sqrt(2 * 0.5 * 0.09) = 0.3.
    assert traj.speed(17.91, 10.0) == pytest.approx(0.3)
    assert traj.speed(10.0, 10.0) == 0.5
    assert traj.speed(18.0, 10.0) == 0.0
    h = traj.horizon(18.0, 10.0, 0.01, 5)
    assert h.v == [0.0] * 6 and h.s == [18.0] * 6


def test_track_is_project_then_horizon():
    gh = Greenhouse()
    path = serpentine_path(gh, 1, 2, y_start=10.0, y_end=21.6)
    traj = ReferenceTrajectory(path, PiecewiseConstantProfile([(0.0, 0.5), (2.0, 0.3)]))
    for s_true, t in [(1.0, 0.5), (5.0, 1.97), (11.3, 3.0), (12.0, 3.0), (20.0, 1.0),
                      (path.length_m - 0.05, 4.0)]:
        x, y, th, _ = path.point(s_true)
        px, py = x - 0.07 * math.sin(th), y + 0.07 * math.cos(th)
        a = ReferenceHorizon(5)
        s0 = traj.track(px, py, s_true - 0.01, 1.0, t, 0.01, 5, a)
        b = traj.horizon(path.project(px, py, s_true - 0.01), t, 0.01, 5)
        assert s0 == pytest.approx(s_true, abs=1e-9)
        for name in ("s", "x", "y", "theta", "v", "omega"):
            assert getattr(a, name) == pytest.approx(getattr(b, name), abs=1e-12), (s_true, name)


def test_turn_speed_caps_arcs_and_slows_down_before_them():
    # 1 m straight, then a half circle of radius 2 m (s 1 .. 1 + 2 pi), then 1 m.
    path = ReferencePath.start_at(0.0, 0.0, 0.0).line(1.0).arc(2.0, 180.0).line(1.0)
    traj = ReferenceTrajectory(path, StepProfile(0.0, 0.5), stop_decel_mps2=0.5,
                               turn_speed_mps=0.3)
    assert traj.speed(2.0, 5.0) == pytest.approx(0.3)           # on the arc
    # 0.1 m before the arc: sqrt(0.3^2 + 2 * 0.5 * 0.1) = 0.4359; 1 m before: not binding.
    assert traj.speed(0.9, 5.0) == pytest.approx(math.sqrt(0.09 + 0.1))
    assert traj.speed(0.0, 5.0) == 0.5
    # After the last arc the profile's speed again, then the stop at the end.
    assert traj.speed(1.0 + 2 * math.pi + 0.2, 5.0) == 0.5
    assert traj.speed(path.length_m - 0.1, 5.0) == pytest.approx(math.sqrt(2 * 0.5 * 0.1))
    # The horizon (fast path on the straight, general loop near the arc) agrees with speed().
    for s0 in (0.0, 0.5, 0.9, 0.99, 3.0):
        h = traj.horizon(s0, 5.0, 0.01, 5)
        assert h.v == pytest.approx([traj.speed(sk, 5.0) for sk in h.s], abs=1e-12), s0
    # Without a deceleration the cap starts where the arc does.
    abrupt = ReferenceTrajectory(path, StepProfile(0.0, 0.5), stop_decel_mps2=0.0,
                                 turn_speed_mps=0.3)
    assert abrupt.speed(0.99, 5.0) == 0.5 and abrupt.speed(1.01, 5.0) == pytest.approx(0.3)
    # No turn speed: the profile's.
    assert ReferenceTrajectory(path, StepProfile(0.0, 0.5)).speed(2.0, 5.0) == 0.5
    with pytest.raises(ValueError):
        ReferenceTrajectory(path, StepProfile(0.0, 0.5), turn_speed_mps=-1.0)


def test_step_profile_at_time_zero_and_a_negative_step_time():
    from drake_gh.control.profile import ProfileConfig, make_profile
    from drake_gh.schema import ConfigError

    prof = make_profile(ProfileConfig(kind="step", t_step_s=0.0, v_mps=0.4))
    assert prof.v(0.0) == 0.4 and prof.v(3.0) == 0.4
    with pytest.raises(ConfigError) as err:
        ProfileConfig(kind="step", t_step_s=-1.0).check()
    assert err.value.key == "command.profile.t_step_s"
