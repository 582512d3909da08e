"""SPEC section 7, identification: the motor model and K_ff(s, p) of this plant.

(a) Motor model: an open-loop torque step on flat concrete, the same torque on
    every wheel, from ``tau_a`` to ``tau_b`` once the speed has settled.
    ``K_m = d omega_ss / d tau`` [rad/s per N m] and ``tau_m`` the 63 % time
    of the step.  A step between two torques, not from rest, so that the
    constant rolling-resistance torque (C_rr m_p g R once the wheel turns)
    drops out.
(b) Slope gain: for each soil and payload, steady state at a constant torque
    on constant grades (default -4, -2, 0, 2, 4 %), the robot driving straight
    uphill on a plane of that one soil.  ``K_s = d omega_ss / d tau_slope``,
    the least-squares slope of the steady wheel speed against the steady
    output of the slope-torque estimator (the system the feedforward uses).
(c) ``K_ff = -K_s / K_m``: the gain with which ``u_ff = K_ff tau_slope``
    cancels, at steady state, the speed change the slope causes (K_s < 0:
    more slope torque, less speed).  Written as a gain-schedule file that
    ``control.feedforward.gains_file`` takes in place of the seed's table.

Everything else (vehicle, soils, estimator, rolling resistance, physics
period) comes from a base scenario, by default the shipped Test 2, so the
gains belong to the plant that the runs use.
"""

from __future__ import annotations

import copy
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from drake_gh.control.torque_profile import TorqueBreakpoint
from drake_gh.scenario import InitialPose, Scenario, validate
from drake_gh.terrain.elevation_config import ElevationConfig
from drake_gh.terrain.greenhouse import GreenhouseConfig
from drake_gh.files import atomic_write, write_text
from drake_gh.simulate import run_scenario

__all__ = ["IdentificationConfig", "identify", "case_scenario", "gain_schedule_yaml"]


@dataclass
class IdentificationConfig:
    payloads_kg: list[float] = field(default_factory=lambda: [0.0, 70.0])
    grades_pct: list[float] = field(default_factory=lambda: [-4.0, -2.0, 0.0, 2.0, 4.0])
    # Held torque on every wheel for (b); high enough that the robot moves on
    # every soil, grade and payload (C_rr 0.1 with 70 kg takes 6 N m).
    torque_nm: float = 10.0
    # Step of (a), on the soil named ``step_soil``.
    step_torque_nm: tuple[float, float] = (2.0, 4.0)
    step_soil: str = "concrete"
    settle_s: float = 15.0      # run time of a case (and before and after the step)
    window_s: float = 2.0       # steady state: mean over the last window
    settle_tol_radps: float = 1e-3  # change over the window that counts as settled


def case_scenario(base: Scenario, soil, payload_kg: float, grade_pct: float,
                  torque_profile, duration_s: float) -> Scenario:
    """The base scenario on an open plane of one soil and constant grade, heading
    uphill (+x), driven open loop by ``torque_profile`` [(t, left, right)]."""
    sc = copy.deepcopy(base)
    sc.name = f"identify_{soil.name or soil.id}_p{payload_kg:g}_g{grade_pct:+g}"
    sc.description = "identification case"
    sc.duration_s = float(duration_s)
    sc.robot.payload_kg = float(payload_kg)
    sc.terrain.soils = []
    sc.terrain.sectors = []
    sc.terrain.default_soil = copy.deepcopy(soil)
    sc.terrain.greenhouse = GreenhouseConfig(enabled=False)
    sc.terrain.elevation = (ElevationConfig(kind="ramp", grade_pct=float(grade_pct),
                                            uphill_heading_deg=0.0)
                            if grade_pct else ElevationConfig(kind="flat"))
    sc.initial_pose = InitialPose(x_m=0.0, y_m=0.0, heading_deg=0.0)
    sc.command.mode = "torque_profile"
    sc.command.torque_profile = [TorqueBreakpoint(float(t), float(a), float(b))
                                 for t, a, b in torque_profile]
    sc.control.limits.enabled = False
    sc.control.feedforward.enabled = False
    validate(sc, f"<{sc.name}>")
    return sc


def _wheel_speed(log) -> np.ndarray:
    return 0.25 * (log["w_lf"] + log["w_rf"] + log["w_lr"] + log["w_rr"])


def _steady(t, y, t_end, cfg: IdentificationConfig, what: str) -> float:
    """Mean of y over the last window before t_end; raises if y is still moving."""
    win = (t > t_end - cfg.window_s - 1e-9) & (t <= t_end + 1e-9)
    first, last = y[win][0], y[win][-1]
    if abs(last - first) > cfg.settle_tol_radps:
        raise RuntimeError(f"{what}: not settled after {t_end:g} s "
                           f"(changed by {last - first:.4g} over the last {cfg.window_s:g} s)")
    return float(np.mean(y[win]))


def motor_model(base: Scenario, soil, payload_kg: float, cfg: IdentificationConfig) -> dict:
    """(a): K_m and the 63 % time of a torque step on flat ground of ``soil``."""
    ta, tb = cfg.step_torque_nm
    t_step = cfg.settle_s
    sc = case_scenario(base, soil, payload_kg, 0.0, [(0.0, ta, ta), (t_step, tb, tb)],
                       2.0 * cfg.settle_s)
    log = run_scenario(sc).log
    t, w = log["t"], _wheel_speed(log)
    w_a = _steady(t, w, t_step - sc.log_period_s, cfg, f"{sc.name}, before the step")
    w_b = _steady(t, w, sc.duration_s, cfg, f"{sc.name}, after the step")
    target = w_a + (1.0 - math.exp(-1.0)) * (w_b - w_a)
    after = (t >= t_step) & (w >= target) if w_b > w_a else (t >= t_step) & (w <= target)
    t63 = float(t[np.argmax(after)] - t_step)
    return {"soil": soil.id, "payload_kg": payload_kg, "tau_a_nm": ta, "tau_b_nm": tb,
            "w_a_radps": w_a, "w_b_radps": w_b, "K_m": (w_b - w_a) / (tb - ta), "tau_m_s": t63,
            "t": t.tolist(), "w": w.tolist()}


def slope_gain(base: Scenario, soil, payload_kg: float, cfg: IdentificationConfig) -> dict:
    """(b): steady wheel speed and estimator output on each grade, and their slope."""
    tq = cfg.torque_nm
    points = []
    for g in cfg.grades_pct:
        sc = case_scenario(base, soil, payload_kg, g, [(0.0, tq, tq)], cfg.settle_s)
        log = run_scenario(sc).log
        t = log["t"]
        w = _steady(t, _wheel_speed(log), sc.duration_s, cfg, sc.name)
        ts = _steady(t, 0.5 * (log["tau_slope_l"] + log["tau_slope_r"]), sc.duration_s, cfg,
                     sc.name + " (tau_slope)")
        if not w > 0.1:
            raise RuntimeError(f"{sc.name}: the robot does not drive up the grade at "
                               f"{tq:g} N m per wheel (steady wheel speed {w:.3g} rad/s); "
                               "raise the held torque")
        points.append({"grade_pct": g, "w_ss_radps": w, "tau_slope_nm": ts})
    x = np.array([p["tau_slope_nm"] for p in points])
    y = np.array([p["w_ss_radps"] for p in points])
    k_s, c0 = np.polyfit(x, y, 1)
    resid = float(np.max(np.abs(y - (k_s * x + c0))))
    return {"soil": soil.id, "name": soil.name, "payload_kg": payload_kg, "K_s": float(k_s),
            "intercept_radps": float(c0), "max_fit_residual_radps": resid, "points": points}


def identify(base: Scenario, cfg: IdentificationConfig | None = None, progress=None) -> dict:
    """Runs (a)-(c) for every soil of the base scenario (its table and its default
    soil) and every payload; returns the numbers (see module docstring)."""
    cfg = cfg or IdentificationConfig()
    if len(set(cfg.grades_pct)) < 2:
        raise ValueError(f"grades_pct: needs at least two different grades, got {cfg.grades_pct}")
    if any(abs(g) > 30.0 for g in cfg.grades_pct):
        raise ValueError(f"grades_pct: must be within +-30 %, got {cfg.grades_pct}")
    if any(not 0.0 <= p <= 75.0 for p in cfg.payloads_kg):
        raise ValueError(f"payloads_kg: must be in [0, 75] kg, got {cfg.payloads_kg}")
    if not cfg.torque_nm > 0:
        raise ValueError(f"torque_nm: must be > 0, got {cfg.torque_nm}")
    soils = list(base.terrain.soils) + [base.terrain.default_soil]
    by_name = {s.name: s for s in soils}
    if cfg.step_soil not in by_name:
        raise ValueError(f"step_soil: {cfg.step_soil!r} is not a soil of the scenario "
                         f"({', '.join(by_name)})")
    say = progress or (lambda msg: None)
    motor = {}
    for p in cfg.payloads_kg:
        say(f"  motor model: torque step on {cfg.step_soil}, payload {p:g} kg ...")
        motor[p] = motor_model(base, by_name[cfg.step_soil], p, cfg)
    gains = []
    for s in soils:
        for p in cfg.payloads_kg:
            say(f"  slope gain: {s.name or s.id}, payload {p:g} kg, "
                f"grades {', '.join(f'{g:g}' for g in cfg.grades_pct)} % ...")
            r = slope_gain(base, s, p, cfg)
            r["K_m"] = motor[p]["K_m"]
            r["K_ff"] = -r["K_s"] / r["K_m"]
            gains.append(r)
    return {"config": {k: getattr(cfg, k) for k in cfg.__dataclass_fields__},
            "motor": [motor[p] for p in cfg.payloads_kg], "gains": gains,
            "default_soil": base.terrain.default_soil.id}


def gain_schedule_yaml(result: dict, source: str) -> str:
    """The identified K_ff as a gain-schedule file (the ``GainSchedule`` schema of
    drake_gh/data/gains/paper.yaml); the default soil's gain at the first payload is also
    ``default_k_ff``."""
    from pydrake.common.yaml import yaml_dump_typed

    from drake_gh.control.feedforward import GainSchedule, SoilGains

    payloads = sorted(result["config"]["payloads_kg"])
    by_soil = {}
    for r in result["gains"]:
        by_soil.setdefault(r["soil"], {})[r["payload_kg"]] = r
    soils = [SoilGains(soil=s, name=rows[payloads[0]]["name"],
                       k_ff=[rows[p]["K_ff"] for p in payloads])
             for s, rows in by_soil.items()]
    default = by_soil.get(result["default_soil"])
    schedule = GainSchedule(name="identified", source=source, payload_breakpoints_kg=payloads,
                            soils=soils,
                            default_k_ff=default[payloads[0]]["K_ff"] if default else 0.0)
    return ("# K_ff(s, p) identified on this plant (SPEC section 7): K_ff = -K_s / K_m,\n"
            "# K_s = d w_ss / d tau_slope on constant grades at constant torque,\n"
            "# K_m = d w_ss / d tau of a torque step on flat concrete.\n"
            + yaml_dump_typed(schedule))


def table_markdown(result: dict) -> str:
    lines = ["| soil | p [kg] | K_m [rad/s per N m] | τ_m [s] | K_s [rad/s per N m] | K_ff | "
             "fit residual [rad/s] |", "|---|---|---|---|---|---|---|"]
    tau = {m["payload_kg"]: m["tau_m_s"] for m in result["motor"]}
    for r in result["gains"]:
        lines.append(f"| {r['soil']} {r['name']} | {r['payload_kg']:g} | {r['K_m']:.4f} | "
                     f"{tau[r['payload_kg']]:.2f} | {r['K_s']:.3f} | {r['K_ff']:.3f} | "
                     f"{r['max_fit_residual_radps']:.1e} |")
    return "\n".join(lines) + "\n"


def plot_identification(result: dict, path) -> None:
    """(a) the torque steps, one line per payload, with the 63 % point that gives
    tau_m; (b) the steady wheel speed against the estimator's tau_slope on each
    grade: colour and marker tell the soil, the line style and the marker's fill
    the payload, and each soil's legend entry gives its K_ff at every payload."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import to_rgb
    from matplotlib.lines import Line2D

    from drake_gh.viz.plots import soil_colour

    cfg = result["config"]
    payloads = list(cfg["payloads_kg"])
    styles = ["-", "--", "-.", ":"]
    fills = ["full", "none", "left", "bottom"]
    pay_style = {p: (styles[i % 4], fills[i % 4]) for i, p in enumerate(payloads)}
    pay_colour = ["#1d3557", "#e63946", "#2a9d8f", "#f4a261"]
    markers = ["o", "s", "^", "D", "v", "P", "X", "*"]

    fig, (ax_s, ax_k, ax_l) = plt.subplots(1, 3, figsize=(14.5, 5.0), layout="constrained",
                                           width_ratios=[1.0, 1.0, 0.5])
    t_step = float(cfg["settle_s"])
    ta, tb = cfg["step_torque_nm"]
    for i, m in enumerate(result["motor"]):
        t = np.array(m["t"])
        colour = pay_colour[i % len(pay_colour)]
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

    soils = []
    for r in result["gains"]:
        if (r["soil"], r["name"]) not in soils:
            soils.append((r["soil"], r["name"]))
    soil_handles = []
    for j, (sid, name) in enumerate(soils):
        face = soil_colour(sid)
        edge = tuple(0.55 * c for c in to_rgb(face))
        marker = markers[j % len(markers)]
        ms = max(4.0, 9.0 - 1.3 * j)  # later soils smaller: coinciding points stay visible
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
    pay_handles = [Line2D([], [], ls=pay_style[p][0], marker="o", fillstyle=pay_style[p][1],
                          color="#444", mfc="#999", ms=6, label=f"payload {p:g} kg")
                   for p in payloads]
    ax_k.set_xlabel("estimator's τ_slope at steady state [N m]")
    ax_k.set_ylabel("steady wheel speed ω_ss [rad/s]")
    ax_k.set_title(f"(b) constant grades ({', '.join(f'{g:g}' for g in cfg['grades_pct'])} %) "
                   f"at {cfg['torque_nm']:g} N m per wheel", fontsize=10)
    ax_l.axis("off")
    leg = ax_l.legend(handles=soil_handles, loc="upper left", fontsize=8, borderaxespad=0.0,
                      title=f"(b) soil: colour, marker\nK_ff at {' / '.join(f'{p:g}' for p in payloads)} kg",
                      title_fontsize=8, alignment="left")
    ax_l.add_artist(leg)
    ax_l.legend(handles=pay_handles, loc="center left", fontsize=8, borderaxespad=0.0,
                title="(b) payload: line, marker fill", title_fontsize=8, handlelength=3.0,
                alignment="left")
    ax_k.grid(alpha=0.3)
    fig.savefig(path, format="png", dpi=110)
    plt.close(fig)


def write_identification(result: dict, out_dir, source: str) -> list:
    """identification.json, table.md, gains.yaml and identification.png in out_dir
    (each written to a temporary name and renamed)."""

    out = Path(out_dir)
    files = [out / "identification.json", out / "table.md", out / "gains.yaml",
             out / "identification.png"]
    write_text(files[0], json.dumps(result, indent=1) + "\n")
    write_text(files[1], table_markdown(result))
    write_text(files[2], gain_schedule_yaml(result, source))
    atomic_write(files[3], lambda tmp: plot_identification(result, tmp))
    return files
