"""Figures comparing runs of one scenario (``drake-gh reproduce``): the paper's
result figures with no feedforward and the feedforward variants overlaid, and
the constraint test's traction force with and without the limits.

Each figure is a grid with one column per payload; the black vertical lines
mark where the soil under the robot changes (the paper's sector changes).
Every line has a legend entry and every axis its quantity and unit.
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from drake_gh.constants import WHEEL_NAMES  # noqa: E402
from drake_gh.viz.plots import soil_colour, soil_names  # noqa: E402

# Overlaid runs, in order: colour, width, dashes (None: solid).
_STYLES = [("#222222", 2.6, None), ("#f4a261", 1.6, (6, 2)), ("#1f77b4", 1.4, None),
           ("#2a9d8f", 1.2, (3, 1.5)), ("#9b5de5", 1.0, (1.5, 1.5))]


def _style(k: int) -> dict:
    c, lw, dashes = _STYLES[k % len(_STYLES)]
    out = {"color": c, "lw": lw}
    if dashes:
        out["dashes"] = dashes
    return out


def _mean(log, a, b):
    return 0.5 * (np.asarray(log[a]) + np.asarray(log[b]))


def _f_lon_peak(log):
    """max over the four wheels of |F_lon| [N]."""
    return np.max(np.abs(np.vstack([log[f"F_lon_{n}"] for n in WHEEL_NAMES])), axis=0)


def _crossings(log):
    """(t, from, to) where the soil under the robot changes."""
    s = np.asarray(log["soil"]).astype(int)
    idx = np.flatnonzero(np.diff(s)) + 1
    return [(float(log["t"][i]), int(s[i - 1]), int(s[i])) for i in idx]


def _soil_shading(ax, log):
    t, s = np.asarray(log["t"]), np.asarray(log["soil"]).astype(int)
    cut = np.concatenate([[0], np.flatnonzero(np.diff(s)) + 1, [len(t) - 1]])
    for a, b in zip(cut[:-1], cut[1:]):
        ax.axvspan(t[a], t[b], color=soil_colour(s[a]), alpha=0.35, lw=0, zorder=0)


def _sector_lines(ax, log, label_top=False):
    """The soil changes as black vertical lines; with ``label_top`` each is
    labelled above the panel (from -> to soil, time)."""
    t_end = float(log["t"][-1])
    for tc, a, b in _crossings(log):
        ax.axvline(tc, color="k", lw=1.0, zorder=5)
        if label_top:
            right = tc > 0.93 * t_end
            ax.annotate(f"{a}→{b}\n{tc:.2f} s", (tc, 1.0), xycoords=("data", "axes fraction"),
                        xytext=(-2 if right else 2, 2), textcoords="offset points",
                        ha="right" if right else "left", va="bottom", fontsize=7)


def _soil_legend(scenario, logs):
    names = soil_names(scenario)
    seen = sorted({int(s) for log in logs for s in np.unique(np.asarray(log["soil"]))})
    return [Patch(facecolor=soil_colour(s), alpha=0.35, label=f"soil {s}: {names.get(s, '?')}")
            for s in seen]


def _grid(n_rows, n_cols, title, row_h=2.05):
    fig, axes = plt.subplots(n_rows, n_cols, figsize=(7.2 * n_cols + 0.8, row_h * n_rows + 1.6),
                             sharex="col", squeeze=False, layout="constrained")
    fig.suptitle(title, fontsize=12)
    for ax in axes.ravel():
        ax.grid(alpha=0.3)
    return fig, axes


def plot_feedforward(title: str, scenario, panels, path) -> None:
    """``panels``: [(payload_kg, {label: log})], the first label the run without
    feedforward.  Rows: side wheel speed with the references, its error against
    the filtered reference, motor torque, grade with the soil, and the largest
    |F_lon| of the four wheels against F_rmax."""
    rows = ["w", "e", "tau", "grade", "F"]
    fig, axes = _grid(len(rows), len(panels), title)
    all_logs = [log for _, runs in panels for log in runs.values()]
    for j, (payload, runs) in enumerate(panels):
        labels = list(runs)
        base = runs[labels[0]]
        t0 = np.asarray(base["t"])
        col = axes[:, j]
        col[0].set_title(f"payload {payload:g} kg", fontsize=10, loc="left", pad=22)
        for k, (label, log) in enumerate(runs.items()):
            t, st = np.asarray(log["t"]), _style(k)
            col[0].plot(t, _mean(log, "w_side_l", "w_side_r"), label=label, **st)
            col[1].plot(t, _mean(log, "w_ref_f_l", "w_ref_f_r") - _mean(log, "w_side_l",
                                                                         "w_side_r"), **st)
            col[2].plot(t, _mean(log, "tau_l", "tau_r"), **st)
            col[4].plot(t, _f_lon_peak(log), **st)
        col[0].plot(t0, _mean(base, "w_ref_l", "w_ref_r"), ":", color="#d62728", lw=1.3)
        col[0].plot(t0, _mean(base, "w_ref_f_l", "w_ref_f_r"), "-.", color="#d62728", lw=1.0)
        col[0].set_ylabel("wheel speed ω [rad/s]\n(mean of both sides)")
        col[1].axhline(0.0, color="k", lw=0.5)
        col[1].set_ylabel("ω_ref,filtered − ω\n[rad/s]")
        col[2].set_ylabel("motor torque τ [N m]\n(mean of both sides)")
        col[3].plot(t0, base["grade_pct"], color="#264653", lw=1.4)
        col[3].axhline(0.0, color="k", lw=0.5)
        col[3].set_ylabel("grade along the\nheading [%]")
        _soil_shading(col[3], base)
        col[4].plot(t0, base["F_max"], "--", color="#d62728", lw=1.4)
        col[4].set_ylabel("longitudinal force [N]")
        col[4].set_ylim(0.0, 1.08 * float(np.max(base["F_max"])))
        col[-1].set_xlabel("time t [s]")
        col[-1].set_xlim(float(t0[0]), float(t0[-1]))
        for i, ax in enumerate(col):
            _sector_lines(ax, base, label_top=(i == 0))
    handles = [Line2D([], [], label=label, **_style(k)) for k, label in enumerate(panels[0][1])]
    handles += [Line2D([], [], ls=":", color="#d62728", lw=1.3,
                       label="ω_ref raw (no-FF run; row 1)"),
                Line2D([], [], ls="-.", color="#d62728", lw=1.0,
                       label="ω_ref filtered (no-FF run; row 1)"),
                Line2D([], [], ls="--", color="#d62728", lw=1.4,
                       label="F_rmax = μ m_pw g, least wheel (row 5)"),
                Line2D([], [], color="#264653", lw=1.4, label="grade (row 4)"),
                Line2D([], [], color="k", lw=1.0, label="soil change under the robot")]
    handles += _soil_legend(scenario, all_logs)
    fig.legend(handles=handles, loc="outside lower center", ncol=5 if len(panels) > 1 else 3,
               fontsize=8, frameon=False)
    fig.savefig(path, format="png", dpi=100)
    plt.close(fig)


def plot_constraints(title: str, scenario, panels, path) -> None:
    """``panels``: [(payload_kg, {label: log})], the first label the run without
    limits.  Rows: the largest |F_lon| of the four wheels against F_rmax and
    0.9 F_rmax, the same as a share of F_rmax, and the forward speed."""
    fig, axes = _grid(3, len(panels), title, row_h=2.4)
    all_logs = [log for _, runs in panels for log in runs.values()]
    for j, (payload, runs) in enumerate(panels):
        labels = list(runs)
        base = runs[labels[0]]
        t0 = np.asarray(base["t"])
        col = axes[:, j]
        col[0].set_title(f"payload {payload:g} kg", fontsize=10, loc="left", pad=22)
        for k, (label, log) in enumerate(runs.items()):
            t, st = np.asarray(log["t"]), _style(k)
            col[0].plot(t, _f_lon_peak(log), **st)
            use = np.max(np.abs(np.vstack([log[f"F_lon_{n}"] for n in WHEEL_NAMES]))
                         / np.vstack([log[f"F_max_{n}"] if f"F_max_{n}" in log else log["F_max"]
                                      for n in WHEEL_NAMES]), axis=0)
            col[1].plot(t, use, **st)
            col[2].plot(t, log["vx"], **st)
        col[0].plot(t0, base["F_max"], "--", color="#d62728", lw=1.4)
        col[0].plot(t0, 0.9 * np.asarray(base["F_max"]), ":", color="#d62728", lw=1.4)
        col[0].set_ylim(0.0, 1.08 * float(np.max(base["F_max"])))
        col[0].set_ylabel("largest |F_lon| of\nthe wheels [N]")
        col[1].axhline(1.0, ls="--", color="#d62728", lw=1.4)
        col[1].axhline(0.9, ls=":", color="#d62728", lw=1.4)
        col[1].set_ylim(0.0, 1.1)
        col[1].set_ylabel("|F_lon| / F_rmax\n(largest of the wheels)")
        col[2].set_ylabel("forward speed v [m/s]")
        col[2].set_xlabel("time t [s]")
        col[2].set_xlim(float(t0[0]), float(t0[-1]))
        for i, ax in enumerate(col):
            _soil_shading(ax, base)
            _sector_lines(ax, base, label_top=(i == 0))
    handles = [Line2D([], [], label=label, **_style(k)) for k, label in enumerate(panels[0][1])]
    handles += [Line2D([], [], ls="--", color="#d62728", lw=1.4,
                       label="F_rmax = μ m_pw g (least wheel)"),
                Line2D([], [], ls=":", color="#d62728", lw=1.4,
                       label="0.9 F_rmax (EN ISO 3691-4 margin)"),
                Line2D([], [], color="k", lw=1.0, label="soil change under the robot")]
    handles += _soil_legend(scenario, all_logs)
    fig.legend(handles=handles, loc="outside lower center", ncol=4 if len(panels) > 1 else 2,
               fontsize=8, frameon=False)
    fig.savefig(path, format="png", dpi=100)
    plt.close(fig)
