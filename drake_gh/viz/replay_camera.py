"""The replay's camera: a perspective view fitted to the region a run uses."""

import math
from dataclasses import dataclass

import numpy as np

from drake_gh.viz.plots import map_region

VIEW_ASPECT = 1.6            # the window the camera is fitted to (width / height)
VIEW_FOV_DEG = 35.0          # vertical field of view of the camera
VIEW_ELEVATION_DEG = 68.0    # camera above the horizon, seen from the region's centre
VIEW_FILL = 0.96             # the region's corners within this share of the half-frame

__all__ = ["CameraView", "fit_camera", "fit_view", "ground_in_frame", "VIEW_ASPECT"]


@dataclass
class CameraView:
    """A perspective camera in Drake's z-up world (Meshcat's, with +z up on screen)."""

    position: np.ndarray
    target: np.ndarray
    fov_deg: float = VIEW_FOV_DEG
    aspect: float = VIEW_ASPECT

    def project(self, points, width: int, height: int) -> np.ndarray:
        """Pixel coordinates (column, row from the top left) of world points (n, 3)
        in a width x height window."""
        p = np.atleast_2d(np.asarray(points, float))
        fwd, right, up = self._axes()
        d = p - self.position
        depth = d @ fwd
        tan_half = math.tan(math.radians(self.fov_deg) / 2)
        x_ndc = (d @ right) / (depth * tan_half * (width / height))
        y_ndc = (d @ up) / (depth * tan_half)
        return np.column_stack([(x_ndc + 1) * 0.5 * width, (1 - y_ndc) * 0.5 * height])

    def _axes(self):
        fwd = self.target - self.position
        fwd = fwd / np.linalg.norm(fwd)
        right = np.cross(fwd, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        return fwd, right, np.cross(right, fwd)

    def as_dict(self) -> dict:
        return {"position": [float(v) for v in self.position],
                "target": [float(v) for v in self.target], "fov_deg": self.fov_deg,
                "aspect": self.aspect}


def fit_camera(region, z_of, aspect: float = VIEW_ASPECT,
               elevation_deg: float = VIEW_ELEVATION_DEG, fill: float = VIEW_FILL,
               along_y: bool | None = None) -> CameraView:
    """The camera, on the region's long side (east of it when it is longer in y,
    north to the right on screen; south of it otherwise, east to the right),
    ``elevation_deg`` above the horizon, at the distance and aim that bring the
    region's corners (heights ``z_of(x, y)``) just inside the frame, centred.
    ``along_y`` forces the side (True: east)."""
    x0, x1, y0, y1 = region
    xs = np.array([x0, x1, x1, x0, 0.5 * (x0 + x1), 0.5 * (x0 + x1), x0, x1])
    ys = np.array([y0, y0, y1, y1, y0, y1, 0.5 * (y0 + y1), 0.5 * (y0 + y1)])
    corners = np.column_stack([xs, ys, z_of(xs, ys)])
    zc = float(np.mean(corners[:, 2]))
    if along_y is None:
        along_y = (y1 - y0) >= (x1 - x0)
    horizontal = np.array([-1.0, 0.0]) if along_y else np.array([0.0, 1.0])
    el = math.radians(elevation_deg)
    fwd = np.array([horizontal[0] * math.cos(el), horizontal[1] * math.cos(el), -math.sin(el)])
    target = np.array([0.5 * (x0 + x1), 0.5 * (y0 + y1), zc])
    ground_fwd = np.array([horizontal[0], horizontal[1], 0.0])
    tan_half = math.tan(math.radians(VIEW_FOV_DEG) / 2)
    dist = max(x1 - x0, y1 - y0)
    for _ in range(80):
        cam = CameraView(target - dist * fwd, target, aspect=aspect)
        px = cam.project(corners, 2000 * aspect, 2000)
        nx, ny = px[:, 0] / (1000 * aspect) - 1, 1 - px[:, 1] / 1000
        # one unit of normalised screen coordinate at the target's depth, on the ground:
        # D tan(fov/2) aspect across, D tan(fov/2) / sin(elevation) along the view
        _, right, _ = cam._axes()
        target = target + 0.7 * dist * tan_half * (
            0.5 * (nx.min() + nx.max()) * aspect * right
            + 0.5 * (ny.min() + ny.max()) / math.sin(el) * ground_fwd)
        extent = max(nx.max() - nx.min(), ny.max() - ny.min()) / 2
        dist *= (extent / fill) ** 0.7
    return CameraView(target - dist * fwd, target, aspect=aspect)


def ground_in_frame(cam: CameraView, z_ground: float, aspect: float = 2.0,
                    reach_m: float = 25.0, around=None):
    """(x0, x1, y0, y1): the bounding box of the ground plane ``z = z_ground`` that
    the camera sees in a window of that aspect (wider than the fitted one, so that a
    wide window shows terrain to its edges too), at most ``reach_m`` beyond the
    region ``around`` (x0, x1, y0, y1)."""
    fwd, right, up = cam._axes()
    tan_half = math.tan(math.radians(cam.fov_deg) / 2)
    hits = []
    for nx in (-1.0, 1.0):
        for ny in (-1.0, 1.0):
            d = fwd + nx * tan_half * aspect * right + ny * tan_half * up
            if d[2] < -1e-6:
                hits.append(cam.position + d * (z_ground - cam.position[2]) / d[2])
            else:  # above the horizon: far away along the ray's horizontal direction
                h = np.array([d[0], d[1], 0.0])
                hits.append(cam.position + h / np.linalg.norm(h) * 1e4)
    hits = np.array(hits)
    x0, x1 = hits[:, 0].min(), hits[:, 0].max()
    y0, y1 = hits[:, 1].min(), hits[:, 1].max()
    if around is not None:
        a0, a1, b0, b1 = around
        x0, x1 = max(x0, a0 - reach_m), min(x1, a1 + reach_m)
        y0, y1 = max(y0, b0 - reach_m), min(y1, b1 + reach_m)
    return float(x0), float(x1), float(y0), float(y1)


def fit_view(xy_sets, z_of, aspect: float = VIEW_ASPECT):
    """(terrain region, camera, north to the right): the camera of
    :func:`fit_camera` for the paths' bounding box with the map's margin, and
    the ground it sees (terrain drawn to the frame's edges)."""
    region = map_region(xy_sets)
    x0, x1, y0, y1 = region
    along_y = (y1 - y0) >= (x1 - x0)
    cam = fit_camera(region, z_of, aspect, along_y=along_y)
    terrain = ground_in_frame(cam, float(cam.target[2]), around=region)
    return terrain, cam, along_y
