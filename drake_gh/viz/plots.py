"""Figures of a run: the path on the greenhouse map and the time histories.

The map shows only the region the robot and the reference path use (plus a
margin that takes in the crop lines bordering the aisles driven): the soils
there, the crop plants, the robot's track, the reference path drawn on top
of it (dashed) and the start and end points.  The time histories share the
time axis: wheel speeds with both sides' references, the tracking errors
(MPC runs), torques, the slope and the soil under the robot, and the
longitudinal forces against the traction limit.  Every line has a legend
entry and every axis its quantity and unit.
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch, Rectangle  # noqa: E402

from drake_gh.constants import WHEEL_NAMES  # noqa: E402

# Soil id -> colour, shared by the run figure and the 3D replay: bright and far
# apart in hue, so that each soil is told from the others (and from the plants,
# the track, the reference and the robot) at a glance.
SOIL_COLOURS = {0: "#d9d9d9", 1: "#ffd23f", 2: "#5bc0eb", 3: "#f28f3b"}
_EXTRA_SOIL_COLOURS = ("#b39ddb", "#9ccc65", "#f48fb1", "#80deea")
PLANT_COLOUR = "#2e7d32"
TRACK_COLOUR = "#c1121f"
REFERENCE_COLOUR = "#14213d"
ROBOT_COLOUR = "#e600e6"
# Left side in blues, right side in reds: wheels, references and torques.
_SIDE = {"l": ("#1f77b4", "#6baed6", "#08306b"), "r": ("#d62728", "#fc9272", "#67000d")}

MAP_MARGIN_M = 2.0  # takes in the crop lines on both sides of an aisle driven


def soil_colour(soil_id: int) -> str:
    soil_id = int(soil_id)
    if soil_id in SOIL_COLOURS:
        return SOIL_COLOURS[soil_id]
    return _EXTRA_SOIL_COLOURS[soil_id % len(_EXTRA_SOIL_COLOURS)]


def soil_names(scenario) -> dict:
    """Soil id -> name, the scenario's table and its default soil."""
    soils = list(scenario.terrain.soils) + [scenario.terrain.default_soil]
    return {int(s.id): (s.name or f"soil {s.id}") for s in soils}


def map_region(xy_sets, margin_m: float = MAP_MARGIN_M):
    """(x0, x1, y0, y1): the bounding box of the given (x, y) arrays, grown by the margin."""
    xs = np.concatenate([np.asarray(p[0], float).ravel() for p in xy_sets])
    ys = np.concatenate([np.asarray(p[1], float).ravel() for p in xy_sets])
    return (float(xs.min()) - margin_m, float(xs.max()) + margin_m,
            float(ys.min()) - margin_m, float(ys.max()) + margin_m)


def draw_greenhouse(ax, scenario, ground, path=None, reference=None, region=None,
                    t_end=None):
    """The soils, the crop plants and (optionally) the robot's path and the
    reference path (each an (x, y) pair of arrays) within ``region``
    (x0, x1, y0, y1; default: the paths with a margin).  Returns the legend's
    handles."""
    if region is None:
        region = map_region([p for p in (path, reference) if p is not None])
    x0, x1, y0, y1 = region
    names = soil_names(scenario)
    default = int(scenario.terrain.default_soil.id)
    ax.set_facecolor(soil_colour(default))
    shown = {default}
    for z in scenario.terrain.sectors:
        if z.x_max_m < x0 or z.x_min_m > x1 or z.y_max_m < y0 or z.y_min_m > y1:
            continue
        ax.add_patch(Rectangle((z.x_min_m, z.y_min_m), z.x_max_m - z.x_min_m,
                               z.y_max_m - z.y_min_m, facecolor=soil_colour(z.soil),
                               edgecolor="none", zorder=0))
        shown.add(int(z.soil))
    handles = [Patch(facecolor=soil_colour(s), edgecolor="#888", lw=0.5,
                     label=f"soil {s}: {names.get(s, '?')}" + (" (outside sectors)"
                                                               if s == default else ""))
               for s in sorted(shown)]
    if ground.greenhouse is not None:
        pl = ground.greenhouse.plants
        inside = (pl[:, 0] >= x0) & (pl[:, 0] <= x1) & (pl[:, 1] >= y0) & (pl[:, 1] <= y1)
        if inside.any():
            handles.append(ax.scatter(pl[inside, 0], pl[inside, 1], s=10, c=PLANT_COLOUR,
                                      zorder=1, label="crop plants"))
    if path is not None:
        handles += ax.plot(path[0], path[1], "-", color=TRACK_COLOUR, lw=2.2, zorder=2,
                           label="robot track")
    if reference is not None:
        handles += ax.plot(reference[0], reference[1], "--", color=REFERENCE_COLOUR, lw=1.2,
                           dashes=(4, 3), zorder=3, label="reference path")
    if path is not None:
        handles += ax.plot(path[0][0], path[1][0], "o", ms=7, mfc="white", mec="k", mew=1.3,
                           zorder=4, ls="none", label="start (t = 0 s)")
        end = "end" if t_end is None else f"end (t = {t_end:g} s)"
        handles += ax.plot(path[0][-1], path[1][-1], "s", ms=7, mfc="k", mec="k", zorder=4,
                           ls="none", label=end)
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    return handles


# Both sides drawn in one panel: the left side's lines wide, the right side's
# narrow on top, so that equal left and right values still show both.
_LW = {"l": 2.4, "r": 1.0}
_DASH = (5, 2)  # rear wheels


def _legend_on_top(ax, handles, ncol, rows, twin=None):
    """The legend in a band added above the data (``rows`` lines of entries), so
    that it hides no line; ``twin`` (a twinx axis) gets the same band."""
    frac = 0.085 * rows + 0.04
    for a in (ax,) if twin is None else (ax, twin):
        lo, hi = a.get_ylim()
        a.set_ylim(lo, lo + (hi - lo) / (1.0 - frac))
    ax.legend(handles=handles, loc="upper left", ncol=ncol, fontsize=7, framealpha=0.9,
              borderaxespad=0.3, handlelength=2.6, columnspacing=1.2)


def _soil_spans(t, soil):
    """(t_start, t_end, soil id) of the stretches of constant soil."""
    soil = np.asarray(soil).astype(int)
    cut = np.flatnonzero(np.diff(soil)) + 1
    starts = np.concatenate([[0], cut])
    ends = np.concatenate([cut, [len(t) - 1]])
    return [(float(t[a]), float(t[b]), int(soil[a])) for a, b in zip(starts, ends)]


def plot_run(result, path) -> None:
    log, sc = result.log, result.scenario
    t = log["t"]
    closed_loop = "w_ref_l" in log
    has_mpc = "lateral_error_m" in log
    reference = None
    mpc = result.loop.mpc
    if mpc is not None:
        ref_path = mpc.trajectory.path
        pts = ref_path.points(np.linspace(0.0, ref_path.length_m, 400))
        reference = (pts[:, 0], pts[:, 1])
    track = (log["x"], log["y"])
    region = map_region([p for p in (track, reference) if p is not None])

    panels = ["w"] + (["e"] if has_mpc else []) + ["tau", "slope", "F"]
    n = len(panels)
    fig_h = 2.0 * n + 1.0
    # The map's column as wide as its equal-aspect picture at the figure's height,
    # plus room for its legend beside it.
    map_h = fig_h - 1.0
    map_w = float(np.clip(map_h * (region[1] - region[0]) / (region[3] - region[2]), 1.6, 6.5))
    legend_w = 1.9
    ts_w = 8.8
    fig = plt.figure(figsize=(map_w + legend_w + ts_w + 0.6, fig_h), layout="constrained")
    gs = fig.add_gridspec(n, 2, width_ratios=[map_w + legend_w, ts_w])
    ax_map = fig.add_subplot(gs[:, 0])
    handles = draw_greenhouse(ax_map, sc, result.loop.ground, track, reference, region,
                              t_end=float(t[-1]))
    ax_map.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.03, 1.0), fontsize=7,
                  borderaxespad=0.0, title="map", title_fontsize=8)
    mode = {"torque_profile": "open loop, torque profile", "twist_profile": "PI, twist profile",
            "mpc": "MPC/PI cascade"}.get(sc.command.mode, sc.command.mode)
    title = f"{sc.name}: {mode}, payload {sc.robot.payload_kg:g} kg"
    if sc.command.mode != "torque_profile":
        title += ", feedforward " + ("on" if sc.control.feedforward.enabled else "off")
    fig.suptitle(title, fontsize=11)
    ax_map.set_title("path on the greenhouse map", fontsize=9)

    axes = {}
    first = None
    for k, name in enumerate(panels):
        axes[name] = fig.add_subplot(gs[k, 1], sharex=first)
        first = first or axes[name]
        axes[name].grid(alpha=0.3)
        axes[name].set_xlim(float(t[0]), float(t[-1]))
        if k < n - 1:
            axes[name].tick_params(labelbottom=False)
    axes[panels[-1]].set_xlabel("time t [s]")
    side_name = {"l": "left", "r": "right"}

    ax = axes["w"]
    lines = []
    for side in ("l", "r"):
        c_front, c_rear, c_ref = _SIDE[side]
        lw = _LW[side]
        lines += ax.plot(t, log[f"w_{side}f"], color=c_front, lw=lw,
                         label=f"ω {side}f (front {side_name[side]})")
        lines += ax.plot(t, log[f"w_{side}r"], color=c_rear, lw=lw, dashes=_DASH,
                         label=f"ω {side}r (rear {side_name[side]})")
        if closed_loop:
            lines += ax.plot(t, log[f"w_ref_{side}"], ":", color=c_ref, lw=0.6 * lw + 0.4,
                             label=f"ω_ref {side.upper()} (raw)")
            lines += ax.plot(t, log[f"w_ref_f_{side}"], "-.", color=c_ref, lw=0.6 * lw + 0.4,
                             label=f"ω_ref {side.upper()} (filtered)")
    ax.set_ylabel("wheel speed ω [rad/s]")
    _legend_on_top(ax, lines, ncol=4, rows=2 if closed_loop else 1)

    if has_mpc:
        ax = axes["e"]
        c_lat, c_head = "#7b2cbf", "#2a9d8f"
        lines = ax.plot(t, 100 * log["lateral_error_m"], color=c_lat, lw=1.3,
                        label="lateral error, left of the path > 0 [cm] (left axis)")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.set_ylabel("lateral error [cm]", color=c_lat)
        r = float(np.max(np.abs(100 * log["lateral_error_m"]))) * 1.05 or 1.0
        ax.set_ylim(-r, r)
        twin = None
        if "heading_error_rad" in log:
            twin = ax.twinx()
            head = np.degrees(log["heading_error_rad"])
            lines += twin.plot(t, head, color=c_head, lw=1.0, dashes=(4, 1.5),
                               label="heading error [deg] (right axis)")
            twin.set_ylabel("heading error [deg]", color=c_head)
            r_h = float(np.max(np.abs(head))) * 1.05 or 1.0
            twin.set_ylim(-r_h, r_h)  # zero at the same height on both axes
        _legend_on_top(ax, lines, ncol=2, rows=1, twin=twin)

    ax = axes["tau"]
    lines = []
    for side in ("l", "r"):
        c_front, c_rear, c_ref = _SIDE[side]
        lw = _LW[side]
        S = side.upper()
        lines += ax.plot(t, log[f"tau_{side}"], color=c_front, lw=lw,
                         label=f"τ {S} (motor torque, {side_name[side]} side)")
        lines += ax.plot(t, log[f"tau_slope_{side}"], color=c_ref, lw=0.6 * lw + 0.4,
                         dashes=(4, 2), label=f"τ_slope {S} (estimate)")
        if f"u_ff_{side}" in log and np.any(log[f"u_ff_{side}"] != 0):
            lines += ax.plot(t, log[f"u_ff_{side}"], ":", color=c_rear, lw=lw,
                             label=f"u_ff {S} (feedforward)")
    ax.set_ylabel("torque [N m]")
    _legend_on_top(ax, lines, ncol=3 if len(lines) > 4 else 2, rows=2)

    ax = axes["slope"]
    lines = ax.plot(t, log["grade_pct"], color="#8d99ae", lw=2.6,
                    label="terrain grade along the heading [%]")
    lines += ax.plot(t, 100.0 * np.tan(log["pitch_imu"]), color="#1d3557", lw=1.0,
                     dashes=(4, 2), label="IMU pitch as a grade, 100·tan(pitch) [%]")
    ax.set_ylabel("slope [%]")
    names = soil_names(sc)
    seen = []
    for a, b, s in _soil_spans(t, log["soil"]):
        ax.axvspan(a, b, color=soil_colour(s), alpha=0.45, lw=0, zorder=0)
        if s not in seen:
            seen.append(s)
    soils = [Patch(facecolor=soil_colour(s), alpha=0.45, label=f"{s} {names.get(s, '?')}")
             for s in sorted(seen)]
    ncol_s = min(len(soils), 2)
    rows = max(2, 1 + (len(soils) + ncol_s - 1) // ncol_s)
    _legend_on_top(ax, lines, ncol=1, rows=rows)
    ax.add_artist(ax.get_legend())
    ax.legend(handles=soils, loc="upper right", ncol=ncol_s, fontsize=7, framealpha=0.9,
              borderaxespad=0.3, title="shading: soil under the robot", title_fontsize=7)

    ax = axes["F"]
    lines = []
    for name in WHEEL_NAMES:
        side, end = name[0], name[1]
        style = {"dashes": _DASH} if end == "r" else {}
        lines += ax.plot(t, np.abs(log[f"F_lon_{name}"]), color=_SIDE[side][0 if end == "f" else 1],
                         lw=0.5 * _LW[side] + 0.2, label=f"|F_lon| {name}", **style)
    lines += ax.plot(t, log["F_max"], "k--", lw=1.2, label="F_max (traction limit, least wheel)")
    slip = np.any(np.vstack([log[f"slip_{n}"] for n in WHEEL_NAMES]) > 0.5, axis=0)
    if slip.any():
        lines.append(ax.fill_between(t, 0, log["F_max"], where=slip, step="post", color="r",
                                     alpha=0.15, lw=0, label="a wheel slips (|F_lon| clamped)"))
    ax.set_ylabel("longitudinal force [N]")
    ax.set_ylim(bottom=0.0)
    _legend_on_top(ax, lines, ncol=3, rows=2)
    fig.savefig(path, format="png", dpi=110)
    plt.close(fig)
