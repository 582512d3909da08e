"""A run replayed in 3D: ``drake-gh replay RUN_DIR`` writes ``RUN_DIR/replay.html``.

Reads the run's ``scenario.yaml`` and ``log.csv`` (nothing is simulated
again) and builds a Meshcat scene: the terrain of the run as a mesh coloured
by soil, the crop plants, the reference path (MPC runs) and the robot's
track, and the robot itself (body and wheels) animated along the log at its
pose, on the terrain, pitched and rolled like the wheel plane.  The file is
Meshcat's self-contained static HTML: open it in a browser, play the
animation from the controls panel.
"""

from __future__ import annotations

import csv
import logging
import math
from pathlib import Path

import numpy as np

from drake_gh.plant.vehicle import vehicle_params
from drake_gh.scenario import load_scenario
from drake_gh.terrain.ground import build_ground
from drake_gh.viz.plots import SOIL_COLOURS

__all__ = ["ReplayError", "read_log_csv", "write_replay"]


class ReplayError(ValueError):
    """A run folder that cannot be replayed (one line naming the file)."""


def read_log_csv(path) -> dict:
    """``log.csv`` as columns of floats."""
    with open(path, newline="") as f:
        reader = csv.reader(f)
        try:
            header = next(reader)
        except StopIteration:
            raise ReplayError(f"{path}: empty log") from None
        rows = [[float(v) for v in row] for row in reader if row]
    if not rows:
        raise ReplayError(f"{path}: no samples")
    data = np.array(rows)
    return {name: data[:, i] for i, name in enumerate(header)}


def _rgb(hex_colour: str) -> tuple[float, float, float]:
    h = hex_colour.lstrip("#")
    return tuple(int(h[i:i + 2], 16) / 255.0 for i in (0, 2, 4))


def _terrain_mesh(ground, x0, x1, y0, y1, step_m):
    xs = np.arange(x0, x1 + 0.5 * step_m, step_m)
    ys = np.arange(y0, y1 + 0.5 * step_m, step_m)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    z = ground.elevation.heights(gx, gy)
    verts = np.vstack([gx.ravel(), gy.ravel(), z.ravel()])
    soil = np.array([ground.soil_map.soil_at(float(x), float(y))
                     for x, y in zip(gx.ravel(), gy.ravel())])
    colours = np.array([_rgb(SOIL_COLOURS.get(int(s), "#dddddd")) for s in soil]).T
    nx, ny = len(xs), len(ys)
    idx = np.arange(nx * ny).reshape(nx, ny)
    a, b = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel()
    c, d = idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    faces = np.hstack([np.vstack([a, b, c]), np.vstack([a, c, d])]).astype(np.int32)
    return verts, faces, colours


def write_replay(run_dir, out_path=None, fps: float = 20.0, terrain_step_m: float = 0.25) -> Path:
    """Writes the replay of the run in ``run_dir``; returns the file written."""
    from pydrake.geometry import Box, Cylinder, Meshcat, MeshcatAnimation, Rgba
    from pydrake.math import RigidTransform, RollPitchYaw, RotationMatrix

    from drake_gh.closed_loop import make_path
    from drake_gh.simulate import write_text

    run = Path(run_dir)
    scenario_file, log_file = run / "scenario.yaml", run / "log.csv"
    for f in (scenario_file, log_file):
        if not f.is_file():
            raise ReplayError(f"{f}: not found (is {run} the output folder of a run?)")
    if not fps > 0:
        raise ReplayError(f"--fps: must be > 0, got {fps}")
    sc = load_scenario(scenario_file)
    log = read_log_csv(log_file)
    for col in ("t", "x", "y", "theta", "pitch", "roll"):
        if col not in log:
            raise ReplayError(f"{log_file}: no column {col!r}")
    ground = build_ground(sc)
    veh = vehicle_params(sc.robot)
    r_w = veh.wheel_radius_m

    drake_log = logging.getLogger("drake")
    level = drake_log.level
    drake_log.setLevel(logging.WARNING)  # not the "listening at http://localhost" line
    try:
        meshcat = Meshcat()
    finally:
        drake_log.setLevel(level)
    meshcat.Delete()
    x, y = log["x"], log["y"]
    margin = 3.0
    x0, x1 = float(x.min()) - margin, float(x.max()) + margin
    y0, y1 = float(y.min()) - margin, float(y.max()) + margin
    verts, faces, colours = _terrain_mesh(ground, x0, x1, y0, y1, terrain_step_m)
    meshcat.SetTriangleColorMesh("/terrain", verts, faces, colours)
    height = ground.elevation.height

    if ground.greenhouse is not None:
        plant = Cylinder(0.12, 0.6)
        green = Rgba(0.23, 0.49, 0.17, 1.0)
        for i, (px, py) in enumerate(ground.greenhouse.plants):
            if x0 <= px <= x1 and y0 <= py <= y1:
                meshcat.SetObject(f"/plants/{i}", plant, green)
                meshcat.SetTransform(f"/plants/{i}", RigidTransform(
                    [float(px), float(py), height(float(px), float(py)) + 0.3]))

    def lifted(xs, ys, dz=0.03):
        return np.vstack([xs, ys, [height(float(a), float(b)) + dz for a, b in zip(xs, ys)]])

    if sc.command.mode == "mpc":
        path = make_path(sc, ground)
        pts = path.points(np.linspace(0.0, path.length_m, max(2, int(path.length_m / 0.05))))
        meshcat.SetLine("/reference", lifted(pts[:, 0], pts[:, 1]), 2.0, Rgba(0.12, 0.31, 0.47, 1))
    step = max(1, len(x) // 4000)
    meshcat.SetLine("/track", lifted(x[::step], y[::step], 0.04), 2.0, Rgba(0.75, 0.22, 0.17, 1))

    # The robot: body above the wheel centres, four wheels (axes along body y).
    body_h = 0.3
    meshcat.SetObject("/robot/body", Box(sc.robot.body_length_m, sc.robot.body_width_m, body_h),
                      Rgba(0.95, 0.75, 0.1, 1.0))
    meshcat.SetTransform("/robot/body", RigidTransform([0.0, 0.0, 0.5 * body_h]))
    wheel = Cylinder(r_w, sc.robot.wheel_width_m)
    spin_axis = RotationMatrix.MakeXRotation(math.pi / 2)
    for i, (wx, wy) in enumerate(veh.wheel_xy_m):
        meshcat.SetObject(f"/robot/wheel{i}", wheel, Rgba(0.1, 0.1, 0.1, 1.0))
        meshcat.SetTransform(f"/robot/wheel{i}", RigidTransform(spin_axis, [wx, wy, 0.0]))

    t = log["t"]
    animation = MeshcatAnimation(frames_per_second=fps)
    n_frames = int(math.floor((t[-1] - t[0]) * fps)) + 1
    for k in range(n_frames):
        i = min(int(np.searchsorted(t, t[0] + k / fps)), len(t) - 1)
        xi, yi = float(x[i]), float(y[i])
        pose = RigidTransform(RollPitchYaw(float(log["roll"][i]), -float(log["pitch"][i]),
                                           float(log["theta"][i])),
                              [xi, yi, height(xi, yi) + r_w])
        animation.SetTransform(k, "/robot", pose)
    meshcat.SetAnimation(animation)
    # The view: the grid and axes off, the camera south-west of the scene, above it.
    meshcat.SetProperty("/Grid", "visible", False)
    meshcat.SetProperty("/Axes", "visible", False)
    cx, cy = 0.5 * (x0 + x1), 0.5 * (y0 + y1)
    span = max(x1 - x0, y1 - y0)
    meshcat.SetCameraPose(camera_in_world=[cx - 0.2 * span, cy - 0.62 * span, 0.5 * span],
                          target_in_world=[cx, cy, 0.0])
    out = Path(out_path) if out_path is not None else run / "replay.html"
    write_text(out, meshcat.StaticHtml())
    return out
