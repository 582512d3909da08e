"""Figures of a run: the path on the greenhouse map and the time histories."""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Rectangle  # noqa: E402

from drake_gh.plant.vehicle import WHEEL_NAMES  # noqa: E402

SOIL_COLOURS = {0: "#e8e8e8", 1: "#e9d7a7", 2: "#bfc5cc", 3: "#d9b98c"}


def draw_greenhouse(ax, scenario, ground, path=None, reference=None):
    """Sectors, crop plants and (optionally) the robot's path and the reference
    path (each an (x, y) pair of arrays)."""
    for z in scenario.terrain.sectors:
        ax.add_patch(Rectangle((z.x_min_m, z.y_min_m), z.x_max_m - z.x_min_m,
                               z.y_max_m - z.y_min_m, facecolor=SOIL_COLOURS.get(z.soil, "#ddd"),
                               edgecolor="none", alpha=0.8, zorder=0))
        ax.text(z.x_max_m - 0.3, 0.5 * (z.y_min_m + z.y_max_m), f"s={z.soil}\n{z.name}",
                ha="right", va="center", fontsize=7, color="#555")
    if ground.greenhouse is not None:
        pl = ground.greenhouse.plants
        ax.scatter(pl[:, 0], pl[:, 1], s=6, c="#3a7d2c", zorder=1, label="plants")
    if reference is not None:
        ax.plot(reference[0], reference[1], "--", color="#1f4e79", lw=1.0, zorder=2,
                label="reference")
    if path is not None:
        ax.plot(path[0], path[1], "-", color="#c0392b", lw=1.5, zorder=3, label="robot")
        ax.plot(path[0][0], path[1][0], "o", color="#c0392b", zorder=4)
        ax.plot(path[0][-1], path[1][-1], "s", color="#c0392b", zorder=4)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def plot_run(result, path) -> None:
    log, sc = result.log, result.scenario
    t = log["t"]
    fig = plt.figure(figsize=(13, 8.5), constrained_layout=True)
    gs = fig.add_gridspec(4, 2, width_ratios=[1.0, 1.6])
    ax_map = fig.add_subplot(gs[:, 0])
    reference = None
    mpc = result.loop.mpc
    if mpc is not None:
        ref_path = mpc.trajectory.path
        pts = ref_path.points(np.linspace(0.0, ref_path.length_m, 400))
        reference = (pts[:, 0], pts[:, 1])
    draw_greenhouse(ax_map, sc, result.loop.ground, (log["x"], log["y"]), reference)
    if reference is not None:
        ax_map.legend(loc="lower right", fontsize=7)
    title = f"{sc.name}: path (payload {sc.robot.payload_kg:g} kg"
    if sc.command.mode != "torque_profile":
        title += ", FF " + ("on" if sc.control.feedforward.enabled else "off")
    ax_map.set_title(title + ")")

    ax_w = fig.add_subplot(gs[0, 1])
    for n in WHEEL_NAMES:
        ax_w.plot(t, log[f"w_{n}"], lw=1, label=f"w_{n}")
    if "w_ref_l" in log:
        ax_w.plot(t, log["w_ref_l"], "k:", lw=1, label="ref L (raw)")
        ax_w.plot(t, log["w_ref_f_l"], "k--", lw=1, label="ref L (filtered)")
    if "lateral_error_m" in log:
        ax_e = ax_w.twinx()
        ax_e.plot(t, 100 * log["lateral_error_m"], color="m", lw=0.8, alpha=0.7)
        ax_e.set_ylabel("lateral error [cm]", color="m")
    ax_w.set_ylabel("wheel speed [rad/s]")
    ax_w.legend(ncol=4, fontsize=7)
    ax_w.grid(alpha=0.3)

    ax_t = fig.add_subplot(gs[1, 1], sharex=ax_w)
    ax_t.plot(t, log["tau_l"], label="tau_l")
    ax_t.plot(t, log["tau_r"], "--", label="tau_r")
    ax_t.plot(t, log["tau_slope_l"], label="tau_slope_l (estimate)")
    ax_t.plot(t, log["tau_slope_r"], ":", label="tau_slope_r (estimate)")
    if "u_ff_l" in log and np.any(log["u_ff_l"] != 0):
        ax_t.plot(t, log["u_ff_l"], label="u_ff_l (feedforward)")
    ax_t.set_ylabel("torque [N m]")
    ax_t.legend(ncol=2, fontsize=7)
    ax_t.grid(alpha=0.3)

    ax_p = fig.add_subplot(gs[2, 1], sharex=ax_w)
    ax_p.plot(t, log["grade_pct"], label="grade along heading [%]")
    ax_p.plot(t, np.degrees(log["pitch_imu"]), lw=0.8, label="IMU pitch [deg]")
    ax_p.set_ylabel("slope")
    ax_s = ax_p.twinx()
    ax_s.step(t, log["soil"], where="post", color="k", lw=0.8, alpha=0.6)
    ax_s.set_ylabel("soil s")
    ax_s.set_yticks([0, 1, 2, 3])
    ax_p.legend(fontsize=7, loc="upper left")
    ax_p.grid(alpha=0.3)

    ax_f = fig.add_subplot(gs[3, 1], sharex=ax_w)
    for n in WHEEL_NAMES:
        ax_f.plot(t, np.abs(log[f"F_lon_{n}"]), lw=0.8, label=f"|F_lon_{n}|")
    ax_f.plot(t, log["F_max"], "k--", lw=1.2, label="F_max")
    slip = np.any(np.vstack([log[f"slip_{n}"] for n in WHEEL_NAMES]) > 0.5, axis=0)
    if slip.any():
        ax_f.fill_between(t, 0, log["F_max"], where=slip, color="r", alpha=0.15, label="slip")
    ax_f.set_ylabel("force [N]")
    ax_f.set_xlabel("t [s]")
    ax_f.legend(ncol=3, fontsize=7)
    ax_f.grid(alpha=0.3)
    fig.savefig(path, format="png", dpi=110)
    plt.close(fig)
