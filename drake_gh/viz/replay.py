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

import logging
import math
from pathlib import Path

import numpy as np
from matplotlib.colors import to_rgb

from drake_gh.plant.vehicle import vehicle_params
from drake_gh.scenario import load_scenario
from drake_gh.files import read_log_csv
from drake_gh.terrain.ground import build_ground
from drake_gh.viz.plots import SOIL_COLOURS

__all__ = ["ReplayError", "write_replay"]


class ReplayError(ValueError):
    """A run folder that cannot be replayed (one line naming the file)."""


def _terrain_mesh(ground, x0, x1, y0, y1, step_m):
    xs = np.arange(x0, x1 + 0.5 * step_m, step_m)
    ys = np.arange(y0, y1 + 0.5 * step_m, step_m)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    z = ground.elevation.heights(gx, gy)
    verts = np.vstack([gx.ravel(), gy.ravel(), z.ravel()])
    soil = ground.soil_map.soil_grid(gx, gy).ravel()
    palette = {int(k): to_rgb(SOIL_COLOURS.get(int(k), "#dddddd")) for k in np.unique(soil)}
    colours = np.array([palette[int(k)] for k in soil]).T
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

    from drake_gh.stacks.mpc_cascade import make_path
    from drake_gh.files import write_text

    run = Path(run_dir)
    scenario_file, log_file = run / "scenario.yaml", run / "log.csv"
    for f in (scenario_file, log_file):
        if not f.is_file():
            raise ReplayError(f"{f}: not found (is {run} the output folder of a run?)")
    if not fps > 0:
        raise ReplayError(f"--fps: must be > 0, got {fps}")
    sc = load_scenario(scenario_file)
    try:
        log = read_log_csv(log_file)
    except ValueError as err:
        raise ReplayError(str(err)) from None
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
    heights = ground.elevation.heights

    if ground.greenhouse is not None:
        plant = Cylinder(0.12, 0.6)
        green = Rgba(0.23, 0.49, 0.17, 1.0)
        pl = ground.greenhouse.plants
        shown = np.flatnonzero((pl[:, 0] >= x0) & (pl[:, 0] <= x1)
                               & (pl[:, 1] >= y0) & (pl[:, 1] <= y1))
        pz = heights(pl[shown, 0], pl[shown, 1]) + 0.3
        for i, z in zip(shown, pz):
            meshcat.SetObject(f"/plants/{i}", plant, green)
            meshcat.SetTransform(f"/plants/{i}", RigidTransform([pl[i, 0], pl[i, 1], z]))

    def lifted(xs, ys, dz=0.03):
        return np.vstack([xs, ys, heights(xs, ys) + dz])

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
    rows = np.minimum(np.searchsorted(t, t[0] + np.arange(n_frames) / fps), len(t) - 1)
    z = heights(x[rows], y[rows]) + r_w
    for k, i in enumerate(rows):
        pose = RigidTransform(RollPitchYaw(log["roll"][i], -log["pitch"][i], log["theta"][i]),
                              [x[i], y[i], z[k]])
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
