"""The identification figure: the static recipe's steady PI torque against the
estimator's tau_slope with the fitted lines (and the paper recipe's gains
beside when both ran), or the paper recipe's torque steps and steady speeds."""

from __future__ import annotations

import math

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import to_rgb  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402

from drake_gh.viz.plots import soil_colour  # noqa: E402

PAYLOAD_COLOURS = ["#1d3557", "#e63946", "#2a9d8f", "#f4a261"]
MARKERS = ["o", "s", "^", "D", "v", "P", "X", "*"]


def _payload_styles(payloads) -> dict:
    """payload -> (line style, marker fill)."""
    styles = ["-", "--", "-.", ":"]
    fills = ["full", "none", "left", "bottom"]
    return {p: (styles[i % 4], fills[i % 4]) for i, p in enumerate(payloads)}


def _payload_handles(pay_style: dict) -> list:
    return [Line2D([], [], ls=ls, marker="o", fillstyle=fill, color="#444", mfc="#999", ms=6,
                   label=f"payload {p:g} kg") for p, (ls, fill) in pay_style.items()]


def _soils(result: dict) -> list:
    """(id, name) of the soils in the order identified."""
    soils = []
    for r in result["gains"]:
        if (r["soil"], r["name"]) not in soils:
            soils.append((r["soil"], r["name"]))
    return soils


def _soil_look(j: int, sid: int) -> tuple:
    """(face colour, edge colour, marker, size) of the j-th soil; later soils are
    drawn smaller, so that coinciding points stay visible."""
    face = soil_colour(sid)
    return face, tuple(0.55 * c for c in to_rgb(face)), MARKERS[j % len(MARKERS)], \
        max(4.0, 9.0 - 1.3 * j)


def _legend_panel(ax, soil_handles, pay_handles, soil_title, pay_title) -> None:
    ax.axis("off")
    leg = ax.legend(handles=soil_handles, loc="upper left", fontsize=8, borderaxespad=0.0,
                    title=soil_title, title_fontsize=8, alignment="left")
    ax.add_artist(leg)
    ax.legend(handles=pay_handles, loc="lower left", fontsize=8, borderaxespad=0.0,
              title=pay_title, title_fontsize=8, handlelength=3.0, alignment="left")


def plot_identification(result: dict, path) -> None:
    """The recipe's figure (module docstring), written as PNG to ``path``."""
    if result.get("recipe") == "static":
        plot_static(result, path)
    else:
        plot_paper(result, path)


def plot_static(result: dict, path) -> None:
    """(a) the steady PI torque u against the estimator's tau_slope on each grade,
    both sides' points, with each soil and payload's fitted line (K_ff its slope)
    and the line of slope 1; (b) u - tau_slope against the grade, flat where
    K_ff = 1.  Colour and marker tell the soil, line style and marker fill the
    payload; the legend gives each soil's K_ff, its closed form and, when run,
    the paper recipe's K_ff at every payload."""
    cfg = result["config"]
    payloads = list(cfg["payloads_kg"])
    pay_style = _payload_styles(payloads)
    paper = result.get("paper")
    k_paper = ({(r["soil"], r["payload_kg"]): r["K_ff"] for r in paper["gains"]}
               if paper else {})
    fig, (ax_u, ax_d, ax_l) = plt.subplots(1, 3, figsize=(15.0, 5.2), layout="constrained",
                                           width_ratios=[1.0, 1.0, 0.62])
    soil_handles, lo, hi = [], math.inf, -math.inf
    for j, (sid, name) in enumerate(_soils(result)):
        face, edge, marker, ms = _soil_look(j, sid)
        k_id, k_cf, k_pp = [], [], []
        for r in (g for g in result["gains"] if g["soil"] == sid):
            ls, fill = pay_style[r["payload_kg"]]
            pts = r["points"]
            x = np.array([p[f"tau_slope_{s}_nm"] for p in pts for s in ("l", "r")])
            y = np.array([p[f"u_{s}_nm"] for p in pts for s in ("l", "r")])
            lo, hi = min(lo, x.min()), max(hi, x.max())
            xx = np.linspace(x.min(), x.max(), 2)
            ax_u.plot(xx, r["K_ff"] * xx + r["intercept_nm"], ls, color=edge, lw=1.2, zorder=2)
            ax_u.plot(x, y, marker, ls="none", ms=ms, mfc=face, mec=edge, mew=1.3,
                      fillstyle=fill, zorder=3 + j)
            g = np.array([p["grade_pct"] for p in pts])
            d = np.array([0.5 * (p["u_l_nm"] + p["u_r_nm"] - p["tau_slope_l_nm"]
                                 - p["tau_slope_r_nm"]) for p in pts])
            ax_d.plot(g, d, ls, marker=marker, color=edge, ms=ms, mfc=face, mec=edge, mew=1.3,
                      fillstyle=fill, lw=1.2, zorder=3 + j)
            k_id.append(f"{r['K_ff']:.6f}")
            cf = r["K_ff_closed_form"]
            k_cf.append("—" if cf is None else f"{cf:.6f}")
            if (sid, r["payload_kg"]) in k_paper:
                k_pp.append(f"{k_paper[sid, r['payload_kg']]:.2f}")
        label = (f"s={sid} {name}\n  K_ff {' / '.join(k_id)}\n"
                 f"  closed form {' / '.join(k_cf)}")
        if k_pp:
            label += f"\n  paper recipe {' / '.join(k_pp)}"
        soil_handles.append(Line2D([], [], marker=marker, ls="none", ms=ms, mfc=face, mec=edge,
                                   mew=1.3, label=label))
    ax_u.plot([lo, hi], [lo, hi], color="#999", lw=0.8, ls=":", zorder=1,
              label="u = τ_slope (slope 1)")
    ax_u.legend(fontsize=8, loc="upper left")
    ax_u.set_xlabel("estimator's τ_slope at steady state [N m]")
    ax_u.set_ylabel("steady PI torque u per side [N m]")
    ax_u.set_title(f"(a) closed loop at {cfg['speed_mps']:g} m/s on grades "
                   f"{', '.join(f'{g:g}' for g in cfg['grades_pct'])} %, feedforward off; "
                   "K_ff = slope", fontsize=10)
    ax_u.grid(alpha=0.3)
    ax_d.set_xlabel("grade [%]")
    ax_d.set_ylabel("u − τ_slope, mean of the sides [N m]")
    ax_d.set_title("(b) what τ_slope leaves out: T_rr − C_rr m_pw g R cos φ + 0.1 R m_pw v\n"
                   "(flat: K_ff = 1; it rises where F_slope is clamped at F_rmax)", fontsize=10)
    ax_d.grid(alpha=0.3)
    title = f"soil: colour, marker\nK_ff at {' / '.join(f'{p:g}' for p in payloads)} kg"
    _legend_panel(ax_l, soil_handles, _payload_handles(pay_style), title,
                  "payload: line, marker fill")
    fig.savefig(path, format="png", dpi=110)
    plt.close(fig)


def plot_paper(result: dict, path) -> None:
    """(a) the torque steps, one line per payload, with the 63 % point that gives
    tau_m; (b) the steady wheel speed against the estimator's tau_slope on each
    grade: colour and marker tell the soil, the line style and the marker's fill
    the payload, and each soil's legend entry gives its K_ff at every payload."""
    cfg = result["config"]
    payloads = list(cfg["payloads_kg"])
    pay_style = _payload_styles(payloads)

    fig, (ax_s, ax_k, ax_l) = plt.subplots(1, 3, figsize=(14.5, 5.0), layout="constrained",
                                           width_ratios=[1.0, 1.0, 0.5])
    t_step = float(cfg["settle_s"])
    ta, tb = cfg["step_torque_nm"]
    for i, m in enumerate(result["motor"]):
        t = np.array(m["t"])
        colour = PAYLOAD_COLOURS[i % len(PAYLOAD_COLOURS)]
        ls = pay_style.get(m["payload_kg"], ("-", "full"))[0]
        ax_s.plot(t, m["w"], ls, color=colour, lw=1.6,
                  label=f"payload {m['payload_kg']:g} kg: K_m {m['K_m']:.3f} rad/s per N m, "
                        f"τ_m {m['tau_m_s']:.2f} s")
        w63 = m["w_a_radps"] + (1.0 - math.exp(-1.0)) * (m["w_b_radps"] - m["w_a_radps"])
        ax_s.plot(t_step + m["tau_m_s"], w63, "o", color=colour, ms=6, mfc="white", mew=1.5)
    ax_s.axvline(t_step, color="#666", lw=0.8, ls=":", label="torque step")
    ax_s.plot([], [], "o", color="#444", mfc="white", mew=1.5, label="63 % of the step (t = step + τ_m)")
    ax_s.set_xlabel("time t [s]")
    ax_s.set_ylabel("wheel speed, mean of the four [rad/s]")
    ax_s.set_title(f"(a) torque step {ta:g} → {tb:g} N m per wheel at t = {t_step:g} s, "
                   f"flat {cfg['step_soil']} (soil {result['motor'][0]['soil']})", fontsize=10)
    ax_s.legend(fontsize=8, loc="lower right")
    ax_s.grid(alpha=0.3)

    soils = _soils(result)
    soil_handles = []
    for j, (sid, name) in enumerate(soils):
        face, edge, marker, ms = _soil_look(j, sid)
        k_ff = []
        for r in (g for g in result["gains"] if g["soil"] == sid):
            ls, fill = pay_style[r["payload_kg"]]
            x = np.array([p["tau_slope_nm"] for p in r["points"]])
            y = np.array([p["w_ss_radps"] for p in r["points"]])
            xx = np.linspace(x.min(), x.max(), 2)
            ax_k.plot(xx, r["K_s"] * xx + r["intercept_radps"], ls, color=edge, lw=1.2, zorder=2)
            ax_k.plot(x, y, marker, ls="none", ms=ms, mfc=face, mec=edge, mew=1.3,
                      fillstyle=fill, zorder=3 + j)
            k_ff.append(f"{r['K_ff']:.2f}")
        soil_handles.append(Line2D([], [], marker=marker, ls="none", ms=ms, mfc=face, mec=edge,
                                   mew=1.3, label=f"s={sid} {name}: K_ff {' / '.join(k_ff)}"))
    pay_handles = _payload_handles(pay_style)
    ax_k.set_xlabel("estimator's τ_slope at steady state [N m]")
    ax_k.set_ylabel("steady wheel speed ω_ss [rad/s]")
    ax_k.set_title(f"(b) constant grades ({', '.join(f'{g:g}' for g in cfg['grades_pct'])} %) "
                   f"at {cfg['torque_nm']:g} N m per wheel", fontsize=10)
    _legend_panel(ax_l, soil_handles, pay_handles,
                  f"(b) soil: colour, marker\nK_ff at {' / '.join(f'{p:g}' for p in payloads)} kg",
                  "(b) payload: line, marker fill")
    ax_k.grid(alpha=0.3)
    fig.savefig(path, format="png", dpi=110)
    plt.close(fig)


