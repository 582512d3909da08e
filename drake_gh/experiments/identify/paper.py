"""The paper's recipe (SPEC section 7, ``--recipe paper``): the motor model and
K_ff(s, p) from open-loop steady states.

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
    more slope torque, less speed).

On this plant tau_slope = m_pw g R (sin phi + C_rr cos phi) + C_D w moves with
the speed as well as with the grade: at a held torque the slope torque and the
soil's damping torque trade against each other, so K_s = -K / (1 - C_D K) =
-1 / (0.1 M R^2 / 4) (the chassis' Box2D damping alone) on every soil, and
with K_m = 1 / (C_D + 0.1 M R^2 / 4) from concrete, K_ff = (C_D + 0.1 M R^2/4) /
(0.1 M R^2/4) of concrete on every soil: 15.3 (p 0) and 8.7 (p 70), a positive
feedback of the measured speed, not a slope compensation.
The static recipe (``static.py``) is the one for a torque disturbance.
"""

from __future__ import annotations

import math

import numpy as np

from drake_gh.experiments.identify.cases import (IdentificationConfig, case_scenario,
                                                 least_squares, soils_of, steady)
from drake_gh.scenario import Scenario
from drake_gh.simulate import run_scenario


def wheel_speed(log) -> np.ndarray:
    """Mean speed of the four wheels [rad/s]."""
    return 0.25 * (log["w_lf"] + log["w_rf"] + log["w_lr"] + log["w_rr"])


def motor_model(base: Scenario, soil, payload_kg: float, cfg: IdentificationConfig) -> dict:
    """(a): K_m and the 63 % time of a torque step on flat ground of ``soil``."""
    ta, tb = cfg.step_torque_nm
    t_step = cfg.settle_s
    sc = case_scenario(base, soil, payload_kg, 0.0, [(0.0, ta, ta), (t_step, tb, tb)],
                       2.0 * cfg.settle_s)
    log = run_scenario(sc).log
    t, w = log["t"], wheel_speed(log)
    w_a = steady(t, w, t_step - sc.log_period_s, cfg, f"{sc.name}, before the step")
    w_b = steady(t, w, sc.duration_s, cfg, f"{sc.name}, after the step")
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
        w = steady(t, wheel_speed(log), sc.duration_s, cfg, sc.name)
        ts = steady(t, 0.5 * (log["tau_slope_l"] + log["tau_slope_r"]), sc.duration_s, cfg,
                     sc.name + " (tau_slope)")
        if not w > 0.1:
            raise RuntimeError(f"{sc.name}: the robot does not drive up the grade at "
                               f"{tq:g} N m per wheel (steady wheel speed {w:.3g} rad/s); "
                               "raise the held torque")
        points.append({"grade_pct": g, "w_ss_radps": w, "tau_slope_nm": ts})
    k_s, c0, resid = least_squares([p["tau_slope_nm"] for p in points],
                                   [p["w_ss_radps"] for p in points])
    return {"soil": soil.id, "name": soil.name, "payload_kg": payload_kg, "K_s": k_s,
            "intercept_radps": c0, "max_fit_residual_radps": resid, "points": points}


def identify_paper(base: Scenario, cfg: IdentificationConfig, progress=None) -> dict:
    """Runs (a)-(c) for every soil of the base scenario (its table and its default
    soil) and every payload; returns the numbers (see module docstring).  The
    settings are checked by the caller (``cases.check_config``)."""
    soils = soils_of(base)
    by_name = {s.name: s for s in soils}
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
    return {"recipe": "paper", "config": {k: getattr(cfg, k) for k in cfg.__dataclass_fields__},
            "motor": [motor[p] for p in cfg.payloads_kg], "gains": gains,
            "default_soil": base.terrain.default_soil.id}
